"""Version ranges are honest: every lower bound in pyproject.toml is a pin of .ci/oldest.txt
(the environment CI tests it in), no dependency has an upper bound, .ci/tested.txt pins every
direct dependency exactly, and `swarm --version` names what is installed."""

import os
import re
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

from swarm import versions

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def pins(name: str) -> dict[str, str]:
    out = {}
    for line in (ROOT / ".ci" / name).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            pkg, _, ver = line.partition("==")
            assert ver, f".ci/{name}: {line!r} is not an exact pin"
            out[norm(pkg.strip())] = ver.strip()
    return out


def declared() -> list[str]:
    extras = PYPROJECT["optional-dependencies"]
    return PYPROJECT["dependencies"] + [r for k in ("cluster", "notebook", "test") for r in extras[k]
                                        if not r.startswith("swarm-swimmers")]


def split(req: str) -> tuple[str, str, str]:
    m = re.fullmatch(r"([A-Za-z0-9][A-Za-z0-9._-]*)(\[[^\]]*\])?\s*(.*)", req.strip())
    return norm(m.group(1)), m.group(2) or "", m.group(3)


def test_every_lower_bound_is_an_oldest_pin():
    oldest = pins("oldest.txt")
    for req in declared():
        name, _, spec = split(req)
        m = re.fullmatch(r">=\s*([0-9][0-9A-Za-z.]*)", spec)
        assert m, f"pyproject.toml: {req!r} has no single lower bound (or has an upper bound)"
        assert oldest.get(name) == m.group(1), f"{name}: pyproject says >={m.group(1)}, .ci/oldest.txt {oldest.get(name)}"


def test_tested_pins_every_direct_dependency():
    tested = pins("tested.txt")
    for req in declared():
        name = split(req)[0]
        assert name in tested, f".ci/tested.txt does not pin {name}"


@pytest.mark.skipif(not os.environ.get("SWARM_EXPECT_PINS"), reason="only where CI installed a constraints file")
def test_installed_versions_are_the_pins():
    expected = pins(os.environ["SWARM_EXPECT_PINS"])
    for name, ver in expected.items():
        assert metadata.version(name) == ver, f"{name}: installed {metadata.version(name)}, pinned {ver}"


def test_version_line_names_the_installed_dependencies():
    p = subprocess.run([sys.executable, "-m", "swarm", "--version"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    line = p.stdout.strip()
    assert "\n" not in line and line.startswith("swarm ")
    for name in versions.HEADLINE:
        assert f"{name} {metadata.version(name)}" in line, (name, line)


def test_dependency_names_come_from_the_package_metadata():
    names = set(versions.dependencies())
    assert names == {split(r)[0] for r in PYPROJECT["dependencies"]}
    assert set(versions.HEADLINE) <= names


# --- every version a comment or a page names is one swarm supports ----------------------------

def floors() -> dict[str, tuple]:
    """Lower bound of every declared dependency, by the names text calls it: the distribution's
    name and its first word (warp-lang: "warp", rerun-sdk: "rerun")."""
    out = {}
    for req in declared():
        m = re.match(r"([A-Za-z0-9_.-]+)(?:\[[^\]]*\])?\s*>=\s*([0-9.]+)", req)
        if m:
            floor = tuple(int(x) for x in m.group(2).split("."))
            for name in {norm(m.group(1)), norm(m.group(1)).split("-")[0]}:
                out[name] = floor
    return out


def named_versions(text: str, names) -> list[tuple[str, tuple, int]]:
    """(name, version, line) of every "NAME X.Y[.Z]" (or NAME-X.Y, NAME vX.Y) in `text`."""
    pattern = re.compile(r"\b(" + "|".join(map(re.escape, names)) + r")[ -]v?(\d+)\.(\d+)(?:\.(\d+))?\b", re.I)
    return [(m.group(1).lower(), tuple(int(g) for g in m.groups()[1:] if g is not None),
             text.count("\n", 0, m.start()) + 1) for m in pattern.finditer(text)]


def texts():
    """Every source file's comments and strings and every documentation page."""
    yield from sorted((ROOT / "swarm").rglob("*.py"))
    yield from sorted((ROOT / "kernels").rglob("*.py"))
    yield from sorted((ROOT / "docs" / "pages").rglob("*.md"))
    yield from [ROOT / "README.md", *sorted((ROOT / "benchmarks").glob("*.md"))]


def test_every_version_named_is_at_or_above_its_floor():
    bounds = floors()
    below = [f"{path.relative_to(ROOT)}:{line}: {name} {'.'.join(map(str, v))} < {'.'.join(map(str, bounds[name]))}"
             for path in texts() if path.is_file() and "kernels" not in path.relative_to(ROOT).parts[1:]
             for name, v, line in named_versions(path.read_text(), bounds)
             if v < bounds[name][:len(v)]]
    assert below == []


def test_the_version_check_reads_names_and_floors():
    bounds = floors()
    assert bounds["warp"] == (1, 18, 0) and bounds["rerun"] == bounds["rerun-sdk"]
    found = named_versions("Warp 1.14 failed; numpy 2.4.6 and warp-lang 1.20.1 do not", bounds)
    assert found == [("warp", (1, 14), 1), ("numpy", (2, 4, 6), 1), ("warp-lang", (1, 20, 1), 1)]


def test_a_search_imports_nothing_of_flax_checkpoint_storage():
    """evosax pulls flax, and flax orbax-checkpoint with tensorstore, grpc and google-cloud
    (docs: versions, what an install holds); a search must not need them."""
    import subprocess
    import sys

    code = ("import sys; import swarm; from swarm.optimize.cmaes import strategy_names; strategy_names(); "
            "from evosax.algorithms import algorithms; "
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'orbax', 'tensorstore', 'grpc', 'google', 'gcsfs'}))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "[]", r.stdout
