"""A sweep of one field kind: its parameters as scalars or 1-D arrays, broadcast against each
other, one field per element (`Triangle.sweep(hi=np.linspace(0.8, 1.02, 5), lo=0.5,
dbdt=0.59)`). The FieldSweep is a list of fields, so it is what steady_state and simulate
take as `field=`: without `field_index`, swimmer i runs under field i (N fields for N
swimmers); with it, swimmer i under fields[field_index[i]]."""

from __future__ import annotations

import numpy as np

from .table import FieldError


class FieldSweep(list):
    """The fields of a sweep, in order; `values` holds each swept parameter as an array of the
    sweep's length (what a table of the results joins)."""

    def __init__(self, fields, values: dict):
        super().__init__(fields)
        self.values = values

    def __repr__(self) -> str:
        kind = type(self[0]).__name__ if self else "no"

        def span(v):
            v = np.asarray(v)
            return f"{v[0]:g}" if np.all(v == v[0]) else f"{v.min():g}..{v.max():g}"

        return f"FieldSweep({len(self)} {kind} fields: " + ", ".join(f"{k} {span(v)}" for k, v in self.values.items()) + ")"


def sweep(cls, params: dict) -> FieldSweep:
    """The fields cls(**each) for each element of `params` broadcast (module docstring);
    `units` (swarm.Units) and None values are passed to every field as they are."""
    fixed = {k: v for k, v in params.items() if v is None or k == "units"}
    swept = {}
    for k, v in params.items():
        if k in fixed:
            continue
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise FieldError(f"{k}: must be a number or a 1-D array of numbers, got {v!r:.80}") from None
        if a.ndim > 1:
            raise FieldError(f"{k}: must be a number or a 1-D array, got shape {a.shape}")
        swept[k] = a
    try:
        n = np.broadcast_shapes(*(a.shape for a in swept.values()))
    except ValueError:
        raise FieldError("sweep: the array parameters have different lengths "
                         f"({', '.join(f'{k} {a.size}' for k, a in swept.items() if a.ndim)})") from None
    values = {k: np.broadcast_to(a, n if n else (1,)).copy() for k, a in swept.items()}
    m = next(iter(values.values())).size if values else 1
    fields = []
    for i in range(m):
        try:
            fields.append(cls(**{k: float(a[i]) for k, a in values.items()}, **fixed))
        except FieldError as e:
            raise FieldError(f"sweep element {i}: {e}") from None
    return FieldSweep(fields, values)
