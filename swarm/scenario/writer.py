"""A readable TOML layout for scenario files: sections in the order of the reference,
`[[swimmers]]` as tables, nested tables and lists of tables inline (one per line).
Scalars are formatted by tomli_w; `tomllib.loads(dumps(d)) == d` for every scenario dict."""

from __future__ import annotations

import tomli_w

ORDER = ("scenario", "solver", "swimmers", "field", "run", "output", "design", "optimize", "analysis")


def _scalar(v) -> str:
    return tomli_w.dumps({"v": v})[4:].strip()


def value(v, indent: str = "") -> str:
    """One TOML value; dicts become inline tables, lists of tables one element per line."""
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {value(x)}" for k, x in v.items()) + " }" if v else "{}"
    if isinstance(v, (list, tuple)):
        if v and all(isinstance(x, dict) for x in v):
            inner = indent + "    "
            return "[\n" + "".join(f"{inner}{value(x, inner)},\n" for x in v) + indent + "]"
        return "[" + ", ".join(value(x, indent) for x in v) + "]"
    return _scalar(v)


def _key(k: str) -> str:
    return tomli_w.dumps({k: 0}).split(" = ")[0]


def _body(t: dict) -> str:
    return "".join(f"{_key(k)} = {value(v)}\n" for k, v in t.items())


def dumps(data: dict) -> str:
    keys = [k for k in ORDER if k in data] + [k for k in data if k not in ORDER]
    top = [k for k in keys if not isinstance(data[k], (dict, list))]
    out = [_body({k: data[k] for k in top})] if top else []
    for k in keys:
        v = data[k]
        if isinstance(v, dict):
            out.append(f"[{_key(k)}]\n" + _body(v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            out += [f"[[{_key(k)}]]\n" + _body(x) for x in v]
        elif isinstance(v, list):
            out.append(f"{_key(k)} = {value(v)}\n")
    return "\n".join(out)
