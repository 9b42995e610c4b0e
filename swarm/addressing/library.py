"""The waveform library of an addressing study: explicit waveforms or grids over their
parameters, each a periodic field of swarm.fields, kept inside the safety limits.

    lib = library([triangle(1.02, 0.55, 0.59), triangle(0.9, 0.45, 0.59)])
    lib = grid("triangle", hi=[0.8, 0.9, 1.02], lo=np.linspace(0.35, 0.55, 3), dbdt=0.59)

Every field kind registered for the library (swarm.fields.registry, docs/pages/reference/fields.md) can be
an entry, with the kind's library parameters. Schedulable kinds (triangles: hi, lo, dbdt,
clip) can be joined into a turning-point schedule (SPEC section 2) and so take part in
schedule design; the others (cosines: hmin, hmax, dbdt or omega) appear in the
addressing matrix only.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from ..fields import Field, FieldError, registry
from ..fields.registry import LIBRARY
from ..fields.safety import unsafe_message


@dataclass(frozen=True)
class Waveform:
    """One library entry: its kind, its parameters and the periodic field they define."""

    kind: str
    params: dict
    field: Field = field(compare=False, repr=False)

    @property
    def period(self) -> float:
        return float(self.field.period)

    @property
    def schedulable(self) -> bool:
        """True for the kinds that join into a turning-point schedule (triangles)."""
        return type(self.field).schedulable

    @property
    def label(self) -> str:
        return type(self.field).label(self.params)

    def describe(self) -> dict:
        """JSON form: kind, parameters and period."""
        return {"kind": self.kind, **{k: float(v) for k, v in self.params.items()}, "period": self.period}


def triangle(hi: float, lo: float, dbdt: float, clip: float = 1.0) -> Waveform:
    """A clipped triangle from hi down to lo and back at slew rate dbdt (hi > lo)."""
    return make("triangle", hi=hi, lo=lo, dbdt=dbdt, clip=clip)


def cosine(hmin: float, hmax: float, dbdt: float | None = None, omega: float | None = None) -> Waveform:
    """A cosine between hmin and hmax; give the peak slew rate dbdt or omega."""
    return make("cosine", hmin=hmin, hmax=hmax, dbdt=dbdt, omega=omega)


def make(kind: str, **params) -> Waveform:
    """A waveform from its kind and its library parameters (docs/pages/reference/fields.md)."""
    cls = registry.get(kind, LIBRARY)
    f = registry.build(cls, params, LIBRARY)
    return Waveform(kind, f.library_params(), f)


@dataclass
class Library:
    """The waveforms of a study, in order, and the grid points left out (with the reason)."""

    waveforms: list[Waveform]
    dropped: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.waveforms)

    def __getitem__(self, i) -> Waveform:
        return self.waveforms[i]

    def __iter__(self):
        return iter(self.waveforms)

    @property
    def fields(self) -> list[Field]:
        return [w.field for w in self.waveforms]

    @property
    def periods(self) -> np.ndarray:
        return np.array([w.period for w in self.waveforms])

    def describe(self) -> list[dict]:
        return [w.describe() for w in self.waveforms]


def grid_points(kind: str, axes: dict) -> list[dict]:
    """The product of the parameter axes (each a number or a sequence) as parameter dicts."""
    keys = list(axes)
    values = [np.atleast_1d(np.asarray(axes[k], float)) for k in keys]
    return [dict(zip(keys, map(float, combo))) for combo in itertools.product(*values)]


def library(entries, allow_unsafe: bool = False) -> Library:
    """A Library from waveforms and grids.

    `entries` holds Waveform objects and (kind, axes, explicit) tuples, as produced by
    swarm.addressing.spec. Explicit waveforms beyond the safety limits raise FieldError
    unless allow_unsafe; grid points beyond them, or with hi <= lo (hmax <= hmin), are
    dropped and listed in `dropped`. Duplicates are kept once.
    """
    out, dropped, seen = [], [], set()
    for e in entries:
        if isinstance(e, Waveform):
            cands, explicit = [(e, None)], True
        else:
            kind, axes, explicit = e
            cands = []
            for p in grid_points(kind, axes):
                try:
                    cands.append((make(kind, **p), p))
                except FieldError as err:
                    if explicit:
                        raise
                    dropped.append(f"{kind} {_fmt(p)}: {err}")
        for w, p in cands:
            v = w.field.violations()
            if v and not allow_unsafe:
                if explicit:
                    raise FieldError(unsafe_message(w.label, v))
                dropped.append(f"{w.label}: unsafe ({v[0]})")
                continue
            key = (w.kind, tuple(sorted(w.params.items())))
            if key not in seen:
                seen.add(key)
                out.append(w)
    if not out:
        raise FieldError("no waveform is left in the library" + (f" ({len(dropped)} dropped: {dropped[0]}, ...)"
                                                                 if dropped else ""))
    return Library(out, dropped)


def grid(kind: str, allow_unsafe: bool = False, **axes) -> Library:
    """A Library over the product of the given parameter axes (unsafe points dropped)."""
    return library([(kind, axes, False)], allow_unsafe)


def _fmt(p: dict) -> str:
    return ", ".join(f"{k}={v:g}" for k, v in p.items())
