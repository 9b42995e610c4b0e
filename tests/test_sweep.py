"""`swarm analyze sweep SCENARIO KEY=START:STOP:N`: the steady-state speed against one key,
a table and a figure; the same numbers as single steady-state runs at each value."""

import csv
import json

import numpy as np
import pytest

import swarm
from swarm.analysis.sweep import parse_sweep
from swarm.cli import main
from swarm.errors import ScenarioError

SCENARIO = """
[scenario]
name = "sw"
[[swimmers]]
name = "A"
l1 = 13.2
l2 = 17.0
c1 = 8.1
c2 = 9.8
[[swimmers]]
name = "B"
l1 = [10.0, 11.0]
l2 = 17.0
c1 = 8.1
c2 = 9.8
[field]
kind = "triangle"
hi = 1.02
lo = 0.55
dbdt = 0.59
"""


@pytest.fixture
def scenario(tmp_path):
    p = tmp_path / "sw.toml"
    p.write_text(SCENARIO)
    return p


def test_parse_sweep():
    key, v = parse_sweep("field.frequency=5:40:8")
    assert key == "field.frequency" and np.allclose(v, np.linspace(5, 40, 8))
    assert parse_sweep("swimmers[0].c1 = 2:2:1")[1].tolist() == [2.0]


@pytest.mark.parametrize("text, message", [
    ("field.frequency", "expected KEY=START:STOP:N"),
    ("field.frequency=5:40", "expected START:STOP:N"),
    ("field.frequency=a:40:3", "must be numbers"),
    ("field.frequency=5:40:0", "N must be from 1"),
    ("field.frequency=5:inf:3", "must be finite"),
    ("field.frequency=5:5:3", "START and STOP are equal"),
    ("field..x=1:2:2", "malformed key"),
])
def test_parse_sweep_errors(text, message):
    with pytest.raises(ScenarioError, match=message):
        parse_sweep(text)


def test_frequency_sweep_matches_single_runs(scenario, tmp_path, capsys):
    assert main(["analyze", "sweep", str(scenario), "field.frequency=10:25:4", "--out", str(tmp_path / "o"),
                 "--json", "--no-progress"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["files"] == {"table": str(tmp_path / "o" / "sw-sweep.csv"), "figure": str(tmp_path / "o" / "sw-sweep.png")}
    assert (tmp_path / "o" / "sw-sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with open(tmp_path / "o" / "sw-sweep.csv") as f:
        table = list(csv.DictReader(f))
    assert [(float(r["field.frequency"]), r["group"]) for r in table] == [
        (f, g) for f in (10.0, 15.0, 20.0, 25.0) for g in ("A", "B")]
    pop = swarm.Population(l1=[13.2, 10.0, 11.0], l2=17.0, c1=8.1, c2=9.8)
    tau = swarm.DEFAULT_UNITS.tau
    for f in (10.0, 25.0):  # each value: the field with that frequency, alone
        field = swarm.Triangle(1.02, 0.55, 2 * abs(1.02 - 0.55) / (1 / (f * tau)))  # the key's own conversion
        v = swarm.steady_state(pop, field).velocity
        rows = {r["group"]: r for r in table if float(r["field.frequency"]) == f}
        assert float(rows["A"]["velocity"]) == pytest.approx(v[0], rel=1e-9)
        assert float(rows["B"]["velocity"]) == pytest.approx(v[1:].mean(), rel=1e-9)
        assert float(rows["B"]["frequency_hz"]) == pytest.approx(f, rel=1e-12)
        assert float(rows["B"]["velocity_um_s"]) == pytest.approx(swarm.DEFAULT_UNITS.velocity_um_s(v[1:].mean()))
    speeds = [float(r["velocity"]) for r in table if r["group"] == "A"]
    assert speeds == sorted(speeds)  # faster with frequency, below the slew limit


def test_swimmer_key_sweep_runs_each_point(scenario, tmp_path, capsys):
    assert main(["analyze", "sweep", str(scenario), "swimmers[0].c1=6:10:3", "--png", "-", "--csv", "-",
                 "--json", "--no-progress"]) == 0
    rows = [r for r in json.loads(capsys.readouterr().out)["rows"] if r["group"] == "A"]
    pop = swarm.Population(l1=13.2, l2=17.0, c1=8.0, c2=9.8)
    v = swarm.steady_state(pop, swarm.Triangle(1.02, 0.55, 0.59)).velocity[0]
    assert rows[1]["swimmers[0].c1"] == 8.0 and rows[1]["velocity"] == pytest.approx(v, rel=1e-9)
    assert len({r["velocity"] for r in rows}) == 3


def test_solver_key_sweep_uses_each_points_settings(scenario, capsys):
    assert main(["analyze", "sweep", str(scenario), "solver.order=1:6:2", "--png", "-", "--csv", "-", "--json",
                 "--no-progress"]) == 0
    rows = [r for r in json.loads(capsys.readouterr().out)["rows"] if r["group"] == "A"]
    pop = swarm.Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8)
    field = swarm.Triangle(1.02, 0.55, 0.59)
    for r, order in zip(rows, (1, 6)):
        assert r["velocity"] == pytest.approx(swarm.steady_state(pop, field, order=order).velocity[0], rel=1e-9)
    assert rows[0]["velocity"] != pytest.approx(rows[1]["velocity"], rel=1e-3)


@pytest.mark.parametrize("sweep, message", [
    ("field.frequency=5:40:3", r"sweep field.frequency = 40: field: exceeds the in-vivo safety limits"),
    ("run.foo=1:2:2", r"sweep run.foo = 1: run.foo: unknown key"),
    ("field.frequency=5:40", r"KEY=START:STOP:N: expected START:STOP:N"),
])
def test_bad_sweeps_are_one_line(scenario, tmp_path, capsys, sweep, message):
    assert main(["analyze", "sweep", str(scenario), sweep, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and not (tmp_path / "o").exists()


def test_the_how_to_page_shows_what_the_sweep_prints(tmp_path, capsys, monkeypatch):
    """docs/pages/how-to/frequency-sweep.md: its scenario, its command, its table, row for row."""
    import re
    import shlex
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "pages" / "how-to" / "frequency-sweep.md").read_text()
    toml = re.search(r'```toml title="my-frequency.toml"\n(.*?)```', page, re.S).group(1)
    command = re.search(r"```bash\n(swarm analyze sweep .*?)\n```", page).group(1)
    shown = re.search(r"```text\n(field\.frequency .*?)```", page, re.S).group(1).strip().splitlines()
    (tmp_path / "my-frequency.toml").write_text(toml)
    monkeypatch.chdir(tmp_path)
    assert main([*shlex.split(command)[1:], "--no-progress"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[1:1 + len(shown)] == shown
    assert (tmp_path / "out" / "my-frequency-sweep.csv").is_file() and (tmp_path / "out" / "my-frequency-sweep.png").is_file()
