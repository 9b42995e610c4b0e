"""The waveform library of an addressing study: explicit waveforms or grids over their
parameters, each a periodic field of swarm.fields, kept inside the safety limits.

    lib = library([triangle(1.02, 0.55, 0.59), triangle(0.9, 0.45, 0.59)])
    lib = grid("triangle", hi=[0.8, 0.9, 1.02], lo=np.linspace(0.35, 0.55, 3), dbdt=0.59)

Triangle waveforms (hi, lo, dbdt, clip) can be joined into a turning-point schedule
(SPEC section 2) and so take part in schedule design; cosine waveforms (hmin, hmax,
dbdt or omega) appear in the addressing matrix only.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from ..fields import Cosine, Field, FieldError, Triangle
from ..fields.safety import unsafe_message

TRIANGLE_KEYS = ("hi", "lo", "dbdt", "clip")
COSINE_KEYS = ("hmin", "hmax", "dbdt", "omega")
KINDS = ("triangle", "cosine")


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
        """True for triangles: only they join into a turning-point schedule."""
        return self.kind == "triangle"

    @property
    def label(self) -> str:
        p = self.params
        if self.kind == "triangle":
            clip = "" if p["clip"] == 1.0 else f", clip {p['clip']:g}"
            return f"tri {p['hi']:g}/{p['lo']:g} @{p['dbdt']:g}{clip}"
        return f"cos {p['hmin']:g}-{p['hmax']:g} w{p['omega']:.3g}"

    def describe(self) -> dict:
        """JSON form: kind, parameters and period."""
        return {"kind": self.kind, **{k: float(v) for k, v in self.params.items()}, "period": self.period}


def triangle(hi: float, lo: float, dbdt: float, clip: float = 1.0) -> Waveform:
    """A clipped triangle from hi down to lo and back at slew rate dbdt (hi > lo)."""
    hi, lo, dbdt, clip = float(hi), float(lo), float(dbdt), float(clip)
    if not hi > lo:
        raise FieldError(f"lo: must be below hi ({lo!r} >= {hi!r})")
    return Waveform("triangle", {"hi": hi, "lo": lo, "dbdt": dbdt, "clip": clip}, Triangle(hi, lo, dbdt, 0.0, clip))


def cosine(hmin: float, hmax: float, dbdt: float | None = None, omega: float | None = None) -> Waveform:
    """A cosine between hmin and hmax; give the peak slew rate dbdt or omega."""
    f = Cosine(hmin, hmax, dbdt=dbdt, omega=omega)
    return Waveform("cosine", {"hmin": f.hmin, "hmax": f.hmax, "dbdt": f.dbdt, "omega": f.omega}, f)


def make(kind: str, **params) -> Waveform:
    """A waveform from its kind and parameters (the keys of TRIANGLE_KEYS / COSINE_KEYS)."""
    if kind == "triangle":
        return triangle(params["hi"], params["lo"], params["dbdt"], params.get("clip", 1.0))
    if kind == "cosine":
        return cosine(params["hmin"], params["hmax"], params.get("dbdt"), params.get("omega"))
    raise FieldError(f"kind: must be one of {', '.join(map(repr, KINDS))}, got {kind!r}")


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
