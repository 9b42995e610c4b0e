"""Each third-party API that moves between releases has one home in the package, so that the
next release is a one-folder change: rerun only in swarm/outputs/recording/, evosax only in
swarm/optimize/cmaes.py, Warp's host API only in swarm/engine/ (its device code is kernels/)."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "swarm"

HOMES = {
    "rerun": ("outputs/recording/",),
    "evosax": ("optimize/cmaes.py",),
    "warp": ("engine/",),
}


def imported_roots(path: Path) -> set[str]:
    roots = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            roots |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
    return roots


def sources():
    return sorted(p for p in PACKAGE.rglob("*.py") if "kernels" not in p.relative_to(PACKAGE).parts
                  and "scenarios" not in p.relative_to(PACKAGE).parts)


@pytest.mark.parametrize("library", sorted(HOMES))
def test_library_is_imported_only_in_its_home(library):
    outside = [str(p.relative_to(PACKAGE)) for p in sources() if library in imported_roots(p)
               and not str(p.relative_to(PACKAGE)).startswith(HOMES[library])]
    assert not outside, f"{library} imported outside {HOMES[library]}: {outside}"


@pytest.mark.parametrize("library", sorted(HOMES))
def test_library_is_used_in_its_home(library):
    """The rule above must not pass vacuously (a renamed folder, a moved module)."""
    assert any(library in imported_roots(p) for p in sources()
               if str(p.relative_to(PACKAGE)).startswith(HOMES[library]))
