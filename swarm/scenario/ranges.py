"""Ranges, axes and number lists: one reader for a scenario key and for a command-line flag.

The kinds: `interval` [lower, upper]; `count` / `counts` (points per axis); `numbers` (a
fixed count of numbers); `axis`, a parameter value that is a number, a list of numbers or
a distribution table {linspace = [a, b, n]} (swimmers also {uniform = [lo, hi]} and
{normal = [mean, sd]}): the [[swimmers]] keys and the [design] waveform axes.

A scenario gives `x12 = [4.0, 30.0]` or `resolution = [3, 2]`; a flag gives `--x12 4,30` or
`--resolution 3,2`. Both go through the functions here, so both accept the same values and
fail with the same message, naming the key path or the flag:

    interval([4.0, 30.0], "analysis.x12", low=2.0)  -> (4.0, 30.0)
    interval("4,30", "--x12", low=2.0)              -> (4.0, 30.0)
    counts(3, "analysis.resolution")                -> (3, 3)
    numbers("18.75,25,7.5,10", (4, 6), "--swimmer[0]")
"""

from __future__ import annotations

import numpy as np

from ..errors import ScenarioError
from ..limits import TooLargeError, check_swimmers
from .schema import number, shown, type_name
from .schema import numbers as schema_numbers


def _items(value) -> list:
    """A TOML array, a tuple, a single value or comma-separated text as a list of items."""
    if isinstance(value, str):
        return [v.strip() for v in value.split(",") if v.strip() != ""]
    if isinstance(value, (list, tuple)):
        return list(value)
    return [value]


def _number(v, path: str, kind=float):
    """One item: text (from a flag) parsed as `kind`, a scenario value read by schema.number."""
    if isinstance(v, str):
        try:
            v = int(v) if kind is int else float(v)
        except ValueError:
            raise ScenarioError(f"{path}: expected a {'whole ' if kind is int else ''}number, got {shown(v)}") from None
    if kind is int and isinstance(v, float):
        raise ScenarioError(f"{path}: expected a whole number, got {shown(v)}")
    return number(v, path, "int" if kind is int else "number")


def numbers(value, n: int | tuple[int, ...], path: str, kind=float) -> list:
    """`n` (or one of the counts in `n`) finite numbers of `kind` from `value`."""
    allowed = (n,) if isinstance(n, int) else tuple(n)
    what = " or ".join(map(str, allowed))
    items = _items(value)
    many = isinstance(value, (list, tuple)) or (isinstance(value, str) and "," in value)
    vals = [_number(v, f"{path}[{i}]" if many else path, kind) for i, v in enumerate(items)]
    if len(vals) not in allowed:
        raise ScenarioError(f"{path}: expected {what} {'whole ' if kind is int else ''}numbers, got {shown(value)}")
    return vals


def pair(value, path: str) -> tuple[float, float]:
    """[lower, upper]: two finite numbers (in any order)."""
    try:
        a, b = numbers(value, 2, path)
    except ScenarioError:
        raise ScenarioError(f"{path}: expected [lower, upper], two numbers, got {shown(value)}") from None
    return a, b


def interval(value, path: str, low: float = 0.0) -> tuple[float, float] | None:
    """[lower, upper] with `low` < lower < upper (None stays None)."""
    if value is None:
        return None
    a, b = pair(value, path)
    if not low < a < b:
        raise ScenarioError(f"{path}: need {low:g} < low < high, got {shown(value)}")
    return a, b


def count(value, path: str, least: int = 2) -> int | None:
    """A whole number >= `least` (None stays None)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise ScenarioError(f"{path}: must be a whole number >= {least}, got {shown(value)}")
    return value


def counts(value, path: str, least: int = 2) -> tuple[int, int] | None:
    """Points per axis of a 2-D grid: N (N x N) or [n_1, n_2], each a whole number >= `least`."""
    if value is None:
        return None
    try:
        vals = numbers(value, (1, 2), path, int)
    except ScenarioError:
        vals = None
    if vals is None or any(v < least for v in vals):
        raise ScenarioError(f"{path}: expected a whole number >= {least} or [n_c, n_l], got {shown(value)}")
    return (vals[0], vals[0]) if len(vals) == 1 else (vals[0], vals[1])


DISTRIBUTIONS = {"uniform": "lo, hi", "normal": "mean, sd", "linspace": "a, b, n"}  # name: its numbers


def axis(value, path: str, kinds=tuple(DISTRIBUTIONS)):
    """A parameter value: ('number', x), ('list', array), ('grid', array) for {linspace =
    [a, b, n]} (n whole, >= 1), or ('draw', (kind, a, b)) for {uniform = [lo, hi]} (lo < hi)
    and {normal = [mean, sd]} (sd >= 0); `kinds` are the distribution tables allowed."""
    tables = ", ".join(f"{{{k} = [{DISTRIBUTIONS[k]}]}}" for k in kinds)
    if isinstance(value, bool) or not isinstance(value, (int, float, list, dict)):
        raise ScenarioError(f"{path}: expected a number, a list or a distribution table ({tables}), "
                            f"got {type_name(value)} {shown(value)}")
    if isinstance(value, (int, float)):
        return "number", number(value, path)
    if isinstance(value, list):
        return "list", np.array(schema_numbers(value, path, least=1), float)
    if len(value) != 1 or next(iter(value)) not in kinds:
        raise ScenarioError(f"{path}: a distribution table is one of {tables}, got {shown(value)}")
    (kind, args), = value.items()
    want = len(DISTRIBUTIONS[kind].split(","))
    args = schema_numbers(args, f"{path}.{kind}")
    if len(args) != want:
        raise ScenarioError(f"{path}.{kind}: expected {want} numbers, got {shown(args)}")
    a, b = args[0], args[1]
    if kind == "uniform" and not a < b:
        raise ScenarioError(f"{path}.uniform: lower bound must be below upper bound, got {shown(args)}")
    if kind == "normal" and b < 0:
        raise ScenarioError(f"{path}.normal: standard deviation must be >= 0, got {shown(b)}")
    if kind == "linspace":
        n = args[2]
        if int(n) != n or n < 1:
            raise ScenarioError(f"{path}.linspace: the count must be a whole number >= 1, got {shown(n)}")
        try:
            check_swimmers(n, f"{int(n)} points")
        except TooLargeError as e:
            raise ScenarioError(f"{path}.linspace: {e}") from None
        return "grid", np.linspace(a, b, int(n))
    if kind == "normal":
        b = abs(b)  # -0.0 is a standard deviation of 0
    return "draw", (kind, a, b)
