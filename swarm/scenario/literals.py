"""TOML text as Python values, whatever the length of its whole numbers.

Python refuses to convert a whole number of more than 4300 digits from text (a guard
against slow conversions), and tomllib lets that ValueError out with no position. Here the
text is parsed with the guard lifted, and every whole number beyond MAX_DIGITS digits is then
refused by its key path: no value of a scenario is anywhere near so long (the largest is a
seed below 2^128, 39 digits), and the rest of the loader (messages, the TOML writer) may
convert the numbers it holds back to text."""

from __future__ import annotations

import sys
import threading
import tomllib

from ..errors import ScenarioError, digits

MAX_DIGITS = 4300  # Python's own default limit of int <-> str conversion
_LOCK = threading.Lock()


def loads(text: str) -> dict:
    """tomllib.loads(text), with whole numbers of any length (check them with `check`)."""
    with _LOCK:
        old = sys.get_int_max_str_digits()
        sys.set_int_max_str_digits(0)
        try:
            return tomllib.loads(text)
        finally:
            sys.set_int_max_str_digits(old)


def check(raw, where: str = "") -> None:
    """A whole number of more than MAX_DIGITS digits anywhere in `raw` is a ScenarioError
    naming its key path (below `where`, e.g. "--set swimmers[0].seed")."""
    found = _long_int(raw, where)
    if found is not None:
        key, n = found
        raise ScenarioError(f"{key or 'the value'}: a whole number of {digits(n)} digits is too long (at most "
                            f"{MAX_DIGITS}; no value of a scenario comes near)")


def _long_int(v, where: str):
    """(key path, value) of the first whole number longer than MAX_DIGITS digits, or None."""
    if isinstance(v, int) and not isinstance(v, bool):
        return (where, v) if v.bit_length() > MAX_DIGITS * 3.3 and digits(v) > MAX_DIGITS else None
    items = v.items() if isinstance(v, dict) else enumerate(v) if isinstance(v, list) else ()
    for k, x in items:
        sub = f"{where}[{k}]" if isinstance(k, int) else (f"{where}.{k}" if where else str(k))
        found = _long_int(x, sub)
        if found is not None:
            return found
    return None
