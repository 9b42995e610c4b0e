"""The registry of field kinds: every waveform kind is one Field class that declares its
kind, its parameters, how it is built from them, how it is labelled, and where it may be
used. Scenario parsing ([field]), the design library ([design] waveforms) and the
optimization space ([optimize] field_class) all read it, so a new kind is one class:

    @register
    class Skew(Field):
        kind = "skew"
        PARAMS = (Param("hi"), Param("lo"), Param("dbdt", positive=True, bounds=(0.0, SLEW_LIMIT, True),
                                                  search_default=SLEW_LIMIT))
        USES = (SCENARIO, LIBRARY, SPACE)
        ...

(docs/pages/how-to/extending.md has the complete example.) The parameters are small declarative objects
in the style of diffrax's solvers: a name, whether it is required or its default, its
type, its bounds in an optimization space, and the uses it takes part in.

The slew-rate rule, one for every kind: a field you write (a scenario's [field], a design
waveform) states its slew rate (dbdt, or omega for a cosine); an optimization space that
neither varies nor fixes it runs at the slew limit 0.59 (`search_default`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .table import FieldError

SCENARIO, LIBRARY, SPACE = "scenario", "library", "space"
USES = (SCENARIO, LIBRARY, SPACE)
TYPES = ("number", "bool", "array", "count")
MIN_GAP = 0.01  # smallest gap between a waveform's two levels that a search candidate may have


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED = _Required()  # the default of a parameter that must be given


@dataclass(frozen=True)
class Param:
    """One parameter of a field kind.

    default: REQUIRED, None (optional: absent unless given) or the value used when absent;
    type: "number", "bool", "array" or "count" (a whole number up to `most`, `why` says
    what limits it); positive: a number (or every grid value) must be > 0; bounds: (lower,
    upper, lower excluded), the domain of the parameter in an optimization space; uses: the
    uses it takes part in (a kind's own uses by default); search_default: the value an
    optimization space gives it when neither varied nor fixed; items: for an array of tables,
    the keys of every item; doc: one line for docs/pages/reference/fields.md."""

    name: str
    default: object = REQUIRED
    type: str = "number"
    positive: bool = False
    bounds: tuple | None = None
    uses: tuple | None = None
    search_default: float | None = None
    items: tuple = ()
    most: int | None = None
    why: str = ""
    doc: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


_KINDS: dict[str, type] = {}


def params_for(cls, use: str) -> tuple[Param, ...]:
    """The parameters of field class `cls` in `use` (declaration order)."""
    return tuple(p for p in cls.PARAMS if use in (p.uses or cls.USES))


def register(cls):
    """Add a Field class to the registry (usable as a class decorator); its declaration is
    checked here, so a malformed kind fails at import, not in a user's run."""
    kind = getattr(cls, "kind", None)
    if not isinstance(kind, str) or not kind or kind == "field":
        raise TypeError(f"{cls.__name__}: a field kind needs a class attribute kind = '<name>'")
    if kind in _KINDS and _KINDS[kind] is not cls:
        raise ValueError(f"{cls.__name__}: field kind {kind!r} is already registered by {_KINDS[kind].__name__}")
    names = [p.name for p in cls.PARAMS]
    if len(set(names)) != len(names):
        raise ValueError(f"{cls.__name__}: a parameter is declared twice ({names})")
    for use in cls.USES:
        if use not in USES:
            raise ValueError(f"{cls.__name__}: unknown use {use!r} (known: {', '.join(USES)})")
    for p in cls.PARAMS:
        if p.type not in TYPES:
            raise ValueError(f"{cls.__name__}.{p.name}: unknown type {p.type!r} (known: {', '.join(TYPES)})")
        if SPACE in (p.uses or cls.USES) and p.type == "number" and p.bounds is None:
            raise ValueError(f"{cls.__name__}.{p.name}: a parameter of an optimization space needs bounds")
    for group in cls.ONE_OF:
        for n in group:
            if n not in names:
                raise ValueError(f"{cls.__name__}: ONE_OF names {n!r}, which is not a parameter")
    _KINDS[kind] = cls
    return cls


def unregister(kind: str) -> None:
    """Remove a kind (tests register a kind of their own and remove it afterwards)."""
    _KINDS.pop(kind, None)


def kinds(use: str | None = None) -> tuple[str, ...]:
    """The registered kinds, in registration order; with `use`, those usable there."""
    return tuple(k for k, c in _KINDS.items() if use is None or use in c.USES)


def get(kind: str, use: str | None = None):
    """The Field class of `kind`; FieldError 'kind: must be one of ...' when it is not
    registered (for `use`)."""
    cls = _KINDS.get(kind)
    if cls is None or (use is not None and use not in cls.USES):
        raise FieldError(f"kind: must be one of {', '.join(map(repr, kinds(use)))}, got {kind!r}")
    return cls


def listed(names, quote: str = "") -> str:
    """'a', 'a and b', 'a, b and c' (each name between `quote`s)."""
    q = [f"{quote}{n}{quote}" for n in names]
    return q[0] if len(q) == 1 else ", ".join(q[:-1]) + " and " + q[-1]


def one_of_groups(cls, use: str) -> tuple[tuple[str, ...], ...]:
    """The kind's groups of which exactly one is given, each cut to the parameters of `use`
    (a triangle's dbdt | period | frequency is dbdt alone in a design library)."""
    names = {p.name for p in params_for(cls, use)}
    return tuple(g for g in (tuple(n for n in group if n in names) for group in cls.ONE_OF) if g)


def one_of_problem(cls, given, use: str = SCENARIO) -> tuple[str | None, str] | None:
    """Check the kind's groups of which exactly one must be given (e.g. dbdt | omega) against
    the names `given`: None when fine, else (the key to name or None, message). In an
    optimization space a group with none given takes its first member's search_default; a
    group of one parameter in `use` is that parameter, required."""
    for group in one_of_groups(cls, use):
        present = [n for n in group if n in given]
        what = listed(group)
        if len(present) > 1:
            return present[1], f"give one of {what}, not both"
        if not present and not (use == SPACE and _param(cls, group[0]).search_default is not None):
            if len(group) == 1:
                return group[0], "missing (required)"
            return None, f"give exactly one of {what} (neither is given)"
    return None


def _param(cls, name: str) -> Param:
    return next(p for p in cls.PARAMS if p.name == name)


def build(cls, values: dict, use: str = SCENARIO, units=None):
    """The field of class `cls` from `values` (given parameters; the defaults of the others
    are filled in); parameters in physical units (a frequency in Hz) are converted with
    `units` (swarm.Units; default DEFAULT_UNITS) by the kind's `resolve`. FieldError
    '<key>: ...' when a value is wrong."""
    from ..units import DEFAULT_UNITS

    full = {p.name: (None if p.default is REQUIRED else p.default) for p in cls.PARAMS}
    full.update(values)
    cls.check(full, use)
    return cls.from_params(cls.resolve(full, DEFAULT_UNITS if units is None else units))


def library_entry(kind: str, values: dict) -> dict:
    """A design-library waveform table from a field's parameters: its kind, every required
    library parameter and the optional ones that differ from their default."""
    cls = get(kind, LIBRARY)
    return {"kind": kind, **{p.name: values[p.name] for p in params_for(cls, LIBRARY)
                             if p.name in values and (p.required or values[p.name] != p.default)}}


def gap_violation(gap) -> np.ndarray:
    """How far a search candidate's gap between two levels is below MIN_GAP (0 when not)."""
    return np.where(gap >= MIN_GAP, 0.0, MIN_GAP - gap)


USE_NAMES = {SCENARIO: "scenario [field]", LIBRARY: "design library", SPACE: "optimization space"}


def reference(cls) -> str:
    """The Markdown section of docs/pages/reference/fields.md for field class `cls`, made from its
    declaration (a test checks that the page holds it for every registered kind)."""

    def default(p: Param) -> str:
        if p.required:
            return "required" + (f" (space: {p.search_default:g})" if p.search_default is not None else "")
        if p.default is None:
            grouped = any(p.name in g for g in cls.ONE_OF)
            space = f" (space: {p.search_default:g})" if p.search_default is not None else ""
            return ("one of the group" if grouped else "optional") + space
        return f"`{str(p.default).lower() if isinstance(p.default, bool) else p.default}`"

    def bounds(p: Param) -> str:
        if p.bounds is None:
            return ""
        lo, hi, open_lo = p.bounds
        return f"{'(' if open_lo else '['}{lo:g}, {hi:g}]"

    doc = (cls.__doc__ or "").strip().split("\n\n")[0]
    lines = [f"## {cls.kind}", "", " ".join(line.strip() for line in doc.splitlines()), "",
             "Used in: " + ", ".join(USE_NAMES[u] for u in cls.USES) + "."
             + (" Schedulable: joins a turning-point schedule in schedule design." if cls.schedulable else ""), ""]
    lines += ["| parameter | default | type | used in | space bounds | meaning |",
              "| --- | --- | --- | --- | --- | --- |"]
    for p in cls.PARAMS:
        lines.append(f"| `{p.name}` | {default(p)} | {p.type} | {', '.join(p.uses or cls.USES)} | {bounds(p)} "
                     f"| {p.doc} |")
    for use in cls.USES:
        for group in one_of_groups(cls, use):
            if len(group) > 1:
                lines += ["", f"{USE_NAMES[use].capitalize()}: give exactly one of {listed(group, '`')}."]
    return "\n".join(lines) + "\n"
