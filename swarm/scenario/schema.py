"""Checked reading of TOML tables: every key is taken with its expected type, and whatever
is left over is an unknown key. Every error names the full key path (`swimmers[1].c1`)."""

from __future__ import annotations

import contextlib
import difflib
import math
import re
import unicodedata

from ..errors import ScenarioError, plain, shown  # noqa: F401  (shown: importable from here too)
from ..limits import INT32_MAX

MAX_STRING = 100_000  # characters in any string value
MAX_NAME = 200  # characters in a scenario or group name (and bytes of UTF-8 in a name that names files)
SEED_LIMIT = 2**128  # seeds are whole numbers in [0, SEED_LIMIT)
SEED_RANGE = "must be a whole number from 0 to 2^128 - 1"


def derived_name(name: str, suffix: str = "") -> str:
    """The name of a scenario swarm writes from `name` (`name-design`, `name-best-w2`, a
    file's stem): `name` shortened so that the whole stays within MAX_NAME characters and
    bytes, so that a name valid in the input never makes a written scenario invalid."""
    def fits(s):
        return len(s) <= MAX_NAME and len(s.encode("utf-8", "surrogatepass")) <= MAX_NAME

    cut = min(len(name), MAX_NAME)
    while cut and not fits(name[:cut] + suffix):
        cut -= 1
    return name[:cut] + suffix


def offset_seed(seed: int, k: int) -> int:
    """The seed `k` steps from `seed` (fresh members: seed + i for group i), wrapped into
    [0, SEED_LIMIT): every seed derived from a valid seed is one a scenario may give."""
    return (int(seed) + int(k)) % SEED_LIMIT


def type_name(v) -> str:
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, (int, float)):
        return "number"
    if isinstance(v, str):
        return "string"
    if isinstance(v, list):
        return "array"
    if isinstance(v, dict):
        return "table"
    return type(v).__name__


def number(v, path: str, kind: str = "number"):
    """The one reader of a numeric value: `kind` "number" -> a finite float, "int" -> a whole
    number (an int; a float with no fraction part is accepted). Refuses booleans, quoted
    numbers, other types and values beyond float64 range, naming `path` (a key path with
    the element index, e.g. `field.t[3]`)."""
    v = plain(v)
    whole = kind == "int"
    want = "a whole number" if whole else "a number"
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        hint = ""
        if isinstance(v, str) and _NUMERIC.match(v.strip()):
            hint = " (a quoted number: write it without quotes)"
        raise ScenarioError(f"{path}: expected {want}, got {type_name(v)} {shown(v)}{hint}")
    if isinstance(v, int):
        if whole:
            return v
        try:
            return float(v)
        except OverflowError:
            raise ScenarioError(f"{path}: {shown(v)} is beyond the range of float64 numbers "
                                f"(at most {_FLOAT_MAX:.4g})") from None
    if not math.isfinite(v):
        raise ScenarioError(f"{path}: must be finite, got {shown(v)}")
    if whole:
        if not v.is_integer():
            raise ScenarioError(f"{path}: expected a whole number, got {shown(v)}")
        return int(v)
    return v


def numbers(v, path: str, kind: str = "number", least: int = 0) -> list:
    """An array of numbers (each read by `number`, named `path[i]`), at least `least` long;
    nested arrays and tables are refused with the element's index."""
    v = plain(v)
    if not isinstance(v, list):
        raise ScenarioError(f"{path}: expected an array of numbers, got {type_name(v)} {shown(v)}")
    if len(v) < least:
        raise ScenarioError(f"{path}: expected at least {least} numbers, got {len(v)}")
    return [number(x, f"{path}[{i}]", kind) for i, x in enumerate(v)]


_NUMERIC = re.compile(r"^[+-]?(\d[\d_]*\.?[\d_]*|\.\d+)([eE][+-]?\d+)?$|^[+-]?(inf|nan)$", re.I)
_FLOAT_MAX = 1.7976931348623157e308


_RECORDS: list | None = None  # while `recording()` is active: one entry per key read


@contextlib.contextmanager
def recording():
    """Collect every key the loader reads ({path, kind, default, required, choices}): the
    documentation's scenario reference is generated from this (docs/hooks.py)."""
    global _RECORDS
    outer, _RECORDS = _RECORDS, []
    try:
        yield _RECORDS
    finally:
        _RECORDS = outer


def check_name(v: str, key: str, file: bool = False):
    """A name (Table.name) of at most MAX_NAME characters and no control character; `file`: it
    names files and folders, so at most MAX_NAME bytes of UTF-8, no path separator and not '.'
    or '..'. ScenarioError naming `key` otherwise."""
    if len(v) > MAX_NAME:
        raise ScenarioError(f"{key}: a name of {len(v)} characters is too long (at most {MAX_NAME})")
    size = len(v.encode("utf-8", "surrogatepass"))
    if file and size > MAX_NAME:
        raise ScenarioError(f"{key}: a name of {size} bytes is too long for the file names made from it (at most "
                            f"{MAX_NAME} bytes of UTF-8)")
    bad = next((c for c in v if unicodedata.category(c) == "Cc"), None)
    if bad is not None:
        raise ScenarioError(f"{key}: must not hold a control character, got {shown(v)} (with {bad!r})")
    if file and ({"/", "\\"} & set(v) or v in (".", "..")):
        raise ScenarioError(f"{key}: names the output files and folders, so it must not hold '/' or "
                            f"'\\' nor be '.' or '..', got {shown(v)}")


class Table:
    """A TOML table being read: `take` each known key, then `done()` rejects the rest."""

    def __init__(self, data, path: str):
        if not isinstance(data, dict):
            raise ScenarioError(f"{path}: expected a table, got {type_name(data)}")
        self.data, self.path, self.seen = data, path, set()
        self.known = set()  # every key read or noted here (what an unknown key is told)

    def key(self, k: str) -> str:
        return f"{self.path}.{k}" if self.path else k

    def has(self, k: str) -> bool:
        return k in self.data

    def note(self, k, kind, default=None, required=False, choices=None):
        """Record that key k is known here (for the generated scenario reference) without
        reading it; `take`, `value` and `raw` note the keys they read."""
        self.known.add(k)
        if _RECORDS is not None:
            _RECORDS.append({"path": self.key(k), "kind": kind, "default": default, "required": required,
                             "choices": choices})

    def _read(self, k, kind, default=None, required=False, choices=None):
        self.seen.add(k)
        self.note(k, kind, default, required, choices)

    def missing(self, k: str) -> ScenarioError:
        """The error for a required key that is not there; a key written nearby that nobody
        reads yet is named as the likely misspelling (`cc1 = 8.1` for c1)."""
        unread = [d for d in self.data if d not in self.seen]
        near = difflib.get_close_matches(str(k), [str(d) for d in unread], n=1, cutoff=0.6)
        hint = f"; is {near[0]!r} meant to be {k!r}?" if near else ""
        return ScenarioError(f"{self.key(k)}: missing (required){hint}")

    def value(self, k: str, required: bool = False):
        """The value of key k of any type (the caller classifies it), or None when absent."""
        self._read(k, "number, list or distribution", None, required)
        if k not in self.data:
            if required:
                raise self.missing(k)
            return None
        return self.data[k]

    def raw(self, k: str, default=None):
        self._read(k, "value", default)
        return self.data.get(k, default)

    def take(self, k: str, kind, default=None, required: bool = False, choices=None, check=None, why: str = ""):
        """The value of key k, checked against `kind` ("number", "int", "numbers" (an array
        of numbers), "string", "bool", "table", "array"), `choices` and `check` (a predicate; `why` explains it)."""
        self._read(k, kind, default, required, choices)
        if k not in self.data:
            if required:
                raise self.missing(k)
            return default
        v = self.data[k]
        if kind in ("number", "int"):
            v = number(v, self.key(k), kind)
        elif kind == "numbers":
            v = numbers(v, self.key(k))
        elif not {"string": isinstance(v, str), "bool": isinstance(v, bool), "table": isinstance(v, dict),
                  "array": isinstance(v, list)}[kind]:
            raise ScenarioError(f"{self.key(k)}: expected a {kind}, got {type_name(v)} {shown(v)}")
        if kind == "string" and len(v) > MAX_STRING:
            raise ScenarioError(f"{self.key(k)}: a string of {len(v)} characters is too long (at most {MAX_STRING})")
        if choices is not None and v not in choices:
            raise ScenarioError(f"{self.key(k)}: must be one of {', '.join(map(repr, choices))}, got {shown(v)}")
        if check is not None and not check(v):
            raise ScenarioError(f"{self.key(k)}: {why}, got {shown(v)}")
        return v

    def count(self, k: str, default=None, least: int = 1, most: int = INT32_MAX, required: bool = False,
              why: str = ""):
        """A whole number in [least, most] (`why` says what the upper limit is for)."""
        v = self.take(k, "int", default, required, check=lambda n: n >= least, why=f"must be >= {least}")
        if v is not None and v > most:
            raise ScenarioError(f"{self.key(k)}: must be <= {most}{' (' + why + ')' if why else ''}, got {shown(v)}")
        return v

    def seed(self, k: str, default: int = 0) -> int:
        """A random seed: a whole number in [0, SEED_LIMIT)."""
        return self.take(k, "int", default, check=lambda n: 0 <= n < SEED_LIMIT, why=SEED_RANGE)

    def name(self, k: str, required: bool = True, file: bool = False) -> str:
        """A non-empty name of at most MAX_NAME characters, none of them a control character
        (a name stands in one-line messages and table cells); `file`: it also names files and
        folders, so no path separator and not '.' or '..'."""
        v = self.take(k, "string", None, required, check=lambda s: s.strip() != "", why="must not be empty")
        if v is not None:
            check_name(v, self.key(k), file)
        return v

    def number(self, k: str, default=None, required=False, positive=False, nonneg=False):
        if positive:
            return self.take(k, "number", default, required, check=lambda x: x > 0, why="must be positive")
        if nonneg:
            return self.take(k, "number", default, required, check=lambda x: x >= 0, why="must be >= 0")
        return self.take(k, "number", default, required)

    def done(self, known=None):
        """Reject the keys nobody took; a misspelt key gets the nearest known one suggested."""
        extra = [k for k in self.data if k not in self.seen]
        if extra:
            names = list(known) if known is not None else sorted(self.seen | self.known)
            raise ScenarioError(f"{self.key(extra[0])}: unknown key{suggest(extra[0], names)} "
                                f"(known keys here: {', '.join(names)})")


def suggest(word: str, names) -> str:
    """"; did you mean 'x'?" for the known name nearest to a misspelt one, else ""."""
    near = difflib.get_close_matches(str(word), [str(n) for n in names], n=1, cutoff=0.6)
    if not near:
        near = [n for n in names if str(n).lower() == str(word).lower()]
    return f"; did you mean {near[0]!r}?" if near else ""
