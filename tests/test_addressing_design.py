"""Schedule design end to end: verified by simulation, re-planning, infeasible targets, the
`swarm design` command and its outputs, populations with spread."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import swarm
from swarm.addressing import DesignSpec, addressing_matrix, design, library, triangle
from swarm.workflows.design import run_design
from swarm.addressing import designer as designer_mod
from swarm.addressing.verify import Outcome, build_schedule
from swarm.cli import main as cli
from swarm.scenario import load

ROOT = Path(__file__).resolve().parents[1]
PAIR = ROOT / "scenarios" / "design-paper-pair.toml"
THREE = ROOT / "scenarios" / "design-three-families.toml"
JSON_KEYS = {"matrix", "schedule", "targets", "achieved", "duration", "rounds", "scenario_file"}


@pytest.fixture(scope="module")
def pair_design(tmp_path_factory):
    out = tmp_path_factory.mktemp("pair")
    return run_design(load(PAIR), out_dir=str(out)), out


def test_pair_moved_by_10_and_20_within_5_percent(pair_design):
    d, _ = pair_design
    assert d.result.outcome == "ok"
    ach = d.to_json()["achieved"]
    assert abs(ach["A"] - 10.0) <= 0.05 * 10.0 and abs(ach["B"] - 20.0) <= 0.05 * 20.0
    # independent check: simulate the designed turning-point schedule with the full dynamics
    segs = d.result.final.segments
    sched = build_schedule(d.matrix.library, segs, "rest")  # from rest: h ramps up from 0 (the default start)
    assert sched.turning_points[0] == 0.0 and sched.period == pytest.approx(d.result.final.duration)
    tr = swarm.simulate(d.scenario.population, sched, 0.0, sched.duration, samples=2,
                        x0=d.scenario.population.rest_positions())
    assert np.allclose(tr.displacement, [ach["A"], ach["B"]], rtol=0, atol=1e-9)
    # both segments are used: A's waveform and B's, each a whole number of periods
    assert sorted(s.waveform for s in segs) == [0, 1] and all(s.periods >= 1 for s in segs)


def test_design_json_has_exactly_the_issue_keys(pair_design):
    d, _ = pair_design
    js = json.loads(json.dumps(d.to_json()))
    assert set(js) == JSON_KEYS
    assert set(js["matrix"]) == {"groups", "waveforms", "velocity"}
    assert js["matrix"]["groups"] == ["A", "B"] and np.array(js["matrix"]["velocity"]).shape == (2, 2)
    assert all(set(s) == {"waveform", "periods"} and isinstance(s["periods"], int) for s in js["schedule"])
    assert js["targets"] == {"A": 10.0, "B": 20.0} and js["rounds"] >= 1
    assert isinstance(js["duration"], float) and Path(js["scenario_file"]).is_file()
    periods = [w["period"] for w in js["matrix"]["waveforms"]]
    # whole periods of each segment, give or take the joining and closing ramps
    assert js["duration"] == pytest.approx(sum(s["periods"] * periods[s["waveform"]] for s in js["schedule"]),
                                           rel=0.05)


def test_written_scenario_reproduces_the_achieved_displacements(pair_design, capsys):
    d, out = pair_design
    path = d.to_json()["scenario_file"]
    sc = load(path)
    assert sc.field.kind == "schedule" and sc.run.mode == "simulate" and sc.run.start == "rest"
    assert cli(["run", path, "--json", "--out", str(out / "run")]) == 0
    run = json.loads(capsys.readouterr().out)
    got = {s["group"]: s["displacement"] for s in run["swimmers"]}
    for g, v in d.to_json()["achieved"].items():
        assert got[g] == pytest.approx(v, abs=1e-9)


def test_outputs_heatmap_table_recording_report(pair_design):
    d, out = pair_design
    w = d.written
    assert Path(w["heatmap"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = Path(w["table"]).read_text().splitlines()
    assert lines[0].startswith("group,waveform,label") and len(lines) == 1 + 2 * 2
    rep = json.loads(Path(w["report"]).read_text())
    assert rep["outcome"] == "ok" and rep["reproduced_max_diff"] == 0.0
    assert [r["round"] for r in rep["rounds_detail"]] == list(range(1, len(d.result.rounds) + 1))
    from swarm.outputs.recording import read_recording

    rec = read_recording(w["recording"])
    assert "/world/A/beads" in rec.entities and "/plots/field" in rec.entities
    assert {"/design/velocity", "/design/heatmap", "/design/report"} <= set(rec.entities)
    t = rec.static["/design/velocity"]["Tensor:data"][0]
    assert t["shape"] == [2, 2] and np.allclose(t["buffer"], d.matrix.group_velocity().ravel())
    v = subprocess.run([sys.executable, "-m", "rerun_cli", "rrd", "verify", w["recording"]], capture_output=True,
                       text=True, timeout=120, env={**os.environ, "CI": "1"})
    assert v.returncode == 0, v.stderr
    assert {"/design/velocity", "/design/heatmap", "/design/report"} <= {view.get("origin") for view in rec.views}
    t0, t1 = rec.time_span()
    assert t0 == pytest.approx(0.0) and t1 == pytest.approx(d.result.final.duration)


def test_three_families(tmp_path):
    d = run_design(load(THREE), out_dir=str(tmp_path))
    v = d.matrix.group_velocity()
    assert [int(np.argmax(v[:, j])) for j in range(3)] == [0, 1, 2]  # one family per waveform
    assert d.result.outcome == "ok"
    for g, t in {"A": 10.0, "B": 15.0, "C": 8.0}.items():
        assert abs(d.result.final.achieved[g] - t) <= 0.05 * t


def test_replanning_from_the_achieved_state():
    """Three waveforms for the pair and a 2% tolerance: the first plan misses (transients),
    re-planning on the simulated state meets it; every round is reported."""
    pop = swarm.Population([13.2, 13.0], [17.0, 17.0], [8.1, 6.0], [9.8, 6.9])
    lib = library([triangle(1.02, 0.55, 0.59), triangle(0.9, 0.45, 0.59), triangle(1.02, 0.45, 0.59)])
    m = addressing_matrix(pop, [("A", slice(0, 1)), ("B", slice(1, 2))], lib)
    # the paper's collapsed start, whose transients the first plan does not know
    r = design(pop, m, DesignSpec(lib, {"A": 8.0, "B": 12.0}, tolerance=0.02, max_rounds=3, start="collapsed"))
    assert not r.rounds[0].within and r.rounds[-1].within and r.outcome == "ok"
    assert len(r.rounds) >= 2 and r.rounds[1].kind in ("adjust", "replan", "append")
    for rd in r.rounds:
        assert set(rd.achieved) == {"A", "B"} and set(rd.error) == {"A", "B"}


def test_replanning_corrects_a_systematic_transient(monkeypatch):
    """With a fake simulation that loses 0.5 per segment, the loop must still land."""
    lib = library([triangle(1.02, 0.55, 0.59), triangle(0.9, 0.45, 0.59)])
    rates = np.array([[0.77, 0.006], [-0.02, 0.72]])  # (swimmer, waveform) per cycle

    def fake_evaluate(population, lib_, cands, **run):
        out = []
        for c in cands:
            seg_r = np.array([rates[:, s.waveform] for s in c])
            seg_d = np.array([rates[:, s.waveform] * s.periods - 0.5 for s in c])
            out.append(Outcome(c, build_schedule(lib_, c, "collapsed").duration, seg_d.sum(axis=0), np.zeros(2, np.int32),
                               seg_d, seg_r))
        return out

    class M:  # the parts of an AddressingMatrix the loop reads
        groups, slices, library = ["A", "B"], [slice(0, 1), slice(1, 2)], lib
        ok = np.ones((2, 2), bool)
        displacement = rates

        def group_displacement(self):
            return rates

    monkeypatch.setattr(designer_mod, "evaluate", fake_evaluate)
    pop = swarm.Population([13.2, 13.0], 17.0, [8.1, 6.0], [9.8, 6.9])
    r = design(pop, M(), DesignSpec(lib, {"A": 10.0, "B": 20.0}, tolerance=0.03, max_rounds=3))
    assert not r.rounds[0].within  # the steady-state model is 1.0 off
    assert r.outcome == "ok" and r.rounds[-1].kind == "adjust"


def test_infeasible_targets_report(tmp_path, capsys):
    rc = cli(["design", str(PAIR), "--json", "--out", str(tmp_path), "--set", "design.targets={A=-5.0,B=10.0}",
              "--set", "design.waveforms=[{hi=0.9,lo=0.45,dbdt=0.59}]", "--set", "design.start=collapsed"])
    cap = capsys.readouterr()
    assert rc == 3
    js = json.loads(cap.out)
    assert set(js) == JSON_KEYS and js["targets"] == {"A": -5.0, "B": 10.0}
    assert "INFEASIBLE" in cap.err and "no waveform moves A backward" in cap.err
    assert "closest reachable point" in cap.err
    assert abs(js["achieved"]["B"] - 10.0) < 1.0  # the closest point still moves B


def test_design_cli_invalid_input_exits_2(tmp_path, capsys):
    rc = cli(["design", str(PAIR), "--out", str(tmp_path), "--set", "design.targets={C=1.0}"])
    assert rc == 2 and "design.targets.C" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # nothing was written


@pytest.mark.slow
def test_spread_families(tmp_path):
    """4 families x 100 swimmers with spread: the family means land within 5%, and the
    report gives the distribution per family and the degraded (robust) selectivity."""
    d = run_design(load(ROOT / "scenarios" / "design-spread.toml"), out_dir=str(tmp_path))
    assert d.result.outcome == "ok"
    rep = d.report()
    for g in "ABCD":
        s = rep["spread"][g]
        assert s["count"] == 100 and s["std"] > 0 and s["min"] <= s["mean"] <= s["max"]
        assert abs(s["mean"] - 10.0) <= 0.5 and 0.0 <= s["within"] <= 1.0
    nominal = np.array(rep["nominal_velocity"])  # each family's mean design, no spread
    population = np.array(rep["matrix"]["velocity"])
    for i, s in enumerate(rep["selectivity"]):
        assert s["robust_margin"] < s["margin"]
        assert abs(population[i, s["waveform"]]) < abs(nominal[i, s["waveform"]])  # spread slows the family
    assert "nominal design -> population means -> worst members" in d.text()


def test_grid_library_with_many_segments(tmp_path, capsys):
    """A 2 % band on the 16-point grid needs more than four segments: the order search then
    starts from the highest field down and tries seeded permutations."""
    root = Path(__file__).resolve().parents[1]
    rc = cli(["design", str(root / "scenarios" / "design-grid.toml"), "--json", "--out", str(tmp_path),
              "--set", "design.tolerance=0.02", "--no-progress"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert len(out["schedule"]) > 4
    for g, target in out["targets"].items():
        assert abs(out["achieved"][g] - target) <= 0.02 * abs(target)
