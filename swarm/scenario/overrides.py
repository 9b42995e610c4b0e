"""`--set KEY=VALUE` overrides: KEY is a dotted path with list indices
(`solver.order`, `swimmers[0].c1`, `field.segments[1].periods`); VALUE is read as a
TOML value (number, boolean, array, inline table, quoted string) or else a bare string."""

from __future__ import annotations

import copy
import re
import tomllib

from ..errors import ScenarioError
from . import literals

MAX_INDEX_DIGITS = 18  # an index of more digits names no element of any list

_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_-]*)((?:\[\d+\])*)$")


def parse_value(text: str, key: str = "KEY"):
    """One TOML value; text that is no TOML value is a bare string. Text that holds more
    than the one value (e.g. a newline followed by another key) is refused, not cut short."""
    try:
        doc = literals.loads(f"v = {text}")
    except tomllib.TOMLDecodeError:
        if "\n" in text or "\r" in text:
            raise ScenarioError(f"--set {key}: the value spans several lines but is not one TOML value") from None
        return text
    except RecursionError:
        raise ScenarioError(f"--set: the value {text[:40]}... is nested too deeply") from None
    if set(doc) != {"v"}:
        extra = next(k for k in doc if k != "v")
        raise ScenarioError(f"--set {key}: the value holds more than one value (a line break, then {extra!r}); "
                            "give one value per --set")
    literals.check(doc["v"], f"--set {key}")
    return doc["v"]


def split_key(key: str) -> list:
    parts = []
    for piece in key.split("."):
        m = _PART.match(piece)
        if not m:
            raise ScenarioError(f"--set {key}: malformed key (use e.g. solver.order or swimmers[0].c1)")
        parts.append(m.group(1))
        for i in re.findall(r"\[(\d+)\]", m.group(2)):
            if len(i) > MAX_INDEX_DIGITS:
                raise ScenarioError(f"--set {m.group(1)}[{i[:12]}...]: an index of {len(i)} digits names no element")
            parts.append(int(i))
    return parts


def apply_overrides(raw: dict, overrides) -> dict:
    out = copy.deepcopy(raw)
    for item in overrides:
        if "=" not in item:
            raise ScenarioError(f"--set {item}: expected KEY=VALUE")
        key, value = item.split("=", 1)
        parts = split_key(key.strip())
        node = out
        for i, p in enumerate(parts[:-1]):
            where = key.split("=")[0]
            if isinstance(p, int):
                if not isinstance(node, list) or p >= len(node):
                    raise ScenarioError(f"--set {where}: index [{p}] does not exist")
                node = node[p]
            else:
                if not isinstance(node, dict):
                    raise ScenarioError(f"--set {where}: {p!r} is not inside a table")
                node = node.setdefault(p, [] if isinstance(parts[i + 1], int) else {})
        last = parts[-1]
        if isinstance(last, int):
            if not isinstance(node, list) or last >= len(node):
                raise ScenarioError(f"--set {key}: index [{last}] does not exist")
        elif not isinstance(node, dict):
            raise ScenarioError(f"--set {key}: not inside a table")
        node[last] = parse_value(value.strip(), key.strip())
    return out
