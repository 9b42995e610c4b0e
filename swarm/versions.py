"""The versions of swarm's dependencies in use, so that a user can say what they ran.

The list of dependencies is the one in pyproject.toml (read from the installed package's
metadata, or from pyproject.toml beside the sources of a checkout that is not installed)."""

from __future__ import annotations

import re
import sys
import tomllib
from functools import lru_cache
from importlib import metadata
from pathlib import Path

DISTRIBUTION = "swarm-swimmers"
#: the dependencies `swarm --version` names first (the rest follow in pyproject order)
HEADLINE = ("warp-lang", "rerun-sdk", "jax", "evosax", "numpy")


def _name(requirement: str) -> str:
    return re.match(r"[A-Za-z0-9][A-Za-z0-9._-]*", requirement.strip()).group(0)


@lru_cache(maxsize=None)
def dependencies() -> tuple[str, ...]:
    """The names of the required (not optional) dependencies."""
    try:
        reqs = [r for r in metadata.requires(DISTRIBUTION) or () if "extra ==" not in r]
    except metadata.PackageNotFoundError:
        pyproject = Path(__file__).resolve().parents[1] / "pyproject.toml"
        reqs = tomllib.loads(pyproject.read_text())["project"]["dependencies"] if pyproject.is_file() else []
    return tuple(_name(r) for r in reqs)


def version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def versions() -> dict[str, str | None]:
    """{name: installed version} of Python, swarm and every required dependency."""
    from . import __version__

    names = [n for n in HEADLINE if n in dependencies()] + [n for n in dependencies() if n not in HEADLINE]
    return {"python": ".".join(map(str, sys.version_info[:3])), "swarm": __version__,
            **{n: version(n) for n in names}}


def version_line() -> str:
    """`swarm --version`: swarm's version and the headline dependencies'."""
    v = versions()
    deps = ", ".join(f"{n} {v[n] or 'not installed'}" for n in HEADLINE if n in v)
    return f"swarm {v['swarm']} ({deps}; python {v['python']})"
