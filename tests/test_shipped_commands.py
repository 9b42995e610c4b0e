"""Every shipped scenario runs with its own command, as a user types it (`swarm run`, `design`,
`optimize` with fewer generations, `analyze phase-diagram` on a coarser grid), writes every
output that command promises, and each recording it writes passes the real rerun CLI's
`rrd verify`. This is what a fresh install with today's dependencies must do; .ci/run runs it
in a fresh virtual environment with the newest releases and again with the oldest declared ones.
"""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from swarm.scenario import load, shipped_dir

pytestmark = pytest.mark.slow

SHIPPED = sorted(shipped_dir().glob("*.toml"))

#: the shortened form of each command (the shipped files ask for hours on two cores)
SHORTER = {
    # fewer fresh members for the validation, the bound and the envelope (the shipped counts
    # are the measured certificates' and take minutes each)
    "design": ["--set", "design.validation_count=40", "--set", "design.bound_members=8",
               "--set", "design.envelope_members=4"],
    "optimize": ["--generations", "2", "--population", "6"],
    "analysis": ["--resolution", "6"],
    # two members per family and two stress cases (the shipped loop plays 1,000 in every case)
    "control": ["--simulate", "--set", "control.members=2", "--set", 'control.cases=["as designed", "field +5 %"]'],
}
#: exit codes a command may end with and still have written its outputs (design: 3 = a target
#: share cannot be reached, reported with its bound, which the paper's pair does honestly)
EXPECTED_EXIT = {"run": {0}, "design": {0, 1, 3}, "optimize": {0}, "analysis": {0}, "control": {0, 1}}


def command_of(path) -> tuple[str, list[str]]:
    sections = load(path).sections
    if "control" in sections:
        return "control", ["control", str(path), *SHORTER["control"]]
    if "design" in sections:
        return "design", ["design", str(path), *SHORTER["design"]]
    if "optimize" in sections:
        return "optimize", ["optimize", str(path), *SHORTER["optimize"]]
    if "analysis" in sections:
        return "analysis", ["analyze", "phase-diagram", str(path), *SHORTER["analysis"]]
    return "run", ["run", str(path)]


def test_every_shipped_scenario_has_a_command():
    kinds = {command_of(p)[0] for p in SHIPPED}
    assert kinds == {"run", "design", "optimize", "analysis", "control"}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_scenario_runs_with_its_command(path, tmp_path):
    kind, argv = command_of(path)
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "swarm", *argv, "--out", str(out), "--no-progress", "--json"],
                       capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert p.returncode in EXPECTED_EXIT[kind], p.stderr[-3000:]
    assert "Traceback" not in p.stderr, p.stderr[-3000:]
    report = json.loads(p.stdout)
    assert isinstance(report, dict)
    written = sorted(f for f in out.rglob("*") if f.is_file() and ".parts" not in f.parts)
    suffixes = {f.suffix for f in written}
    assert all(f.stat().st_size > 0 for f in written)
    # what each command writes: `swarm run` the outputs its --out folder takes (the scenario's
    # [output] paths, and a recording, table and figure under default names where it names none),
    # the others their recording and the table, figure, JSON or scenario files of their kind
    if kind == "run":
        from swarm.workflows.run import output_paths

        wanted = {Path(p).suffix for p in output_paths(load(path), str(out)).values()}
        assert wanted and wanted == suffixes, written
    else:
        assert {"design": {".rrd", ".csv", ".png", ".json", ".toml"}, "optimize": {".rrd", ".csv", ".toml"},
                "analysis": {".rrd", ".csv", ".png"}, "control": {".json"}}[kind] <= suffixes, written
    assert not [f for f in out.rglob(".*") if f.is_file()]  # no temporaries left behind
    if importlib.util.find_spec("rerun_cli") is not None:
        for rrd in (f for f in written if f.suffix == ".rrd"):
            v = subprocess.run([sys.executable, "-m", "rerun_cli", "rrd", "verify", str(rrd)],
                               capture_output=True, text=True, timeout=300)
            assert v.returncode == 0, (rrd.name, v.stdout[-2000:], v.stderr[-2000:])
