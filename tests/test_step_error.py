"""The noisy step's own error on a scenario's field (swarm.bench.step_error): the scheme without
noise against the deterministic engine, per group, at several steps per period."""

import json

import pytest

from swarm.bench.step_error import main, step_error, text
from swarm.units import DEFAULT_UNITS
from swarm.scenario import loads

# two floor swimmers (design-floor-2's pair, three members each) under S2's waveform, from rest
SCENARIO = """
[scenario]
name = "step-error-check"
[[swimmers]]
name = "S1"
l1 = 13.939868360757828
l2 = 16.980329304933548
c1 = 4.178180202841759
c2 = 11.535859823226929
count = 3
seed = 0
[[swimmers]]
name = "S2"
l1 = 7.9950327053666115
l2 = 13.995779678225517
c1 = 1.4191074650734663
c2 = 3.198265440762043
count = 3
seed = 1
[uncertainty]
spread = { l = 0.01, c = 0.03 }
[field]
kind = "triangle"
hi = 0.8948190093040467
lo = 0.07137125730514526
dbdt = 0.59
[run]
mode = "simulate"
cycles = 10
start = "rest"
[environment]
wall = { height = 1.5 }
"""


def test_the_noisy_steps_error_on_the_floor_shrinks_at_least_at_second_order():
    r = step_error(loads(SCENARIO), steps=(400, 1600))
    assert r["displacement"]["S2"] > 1.0  # the members swim: the error is measured on real strokes
    coarse, fine = (row["groups"] for row in r["rows"])
    for name in ("S1", "S2"):
        assert abs(coarse[name]["mean"]) <= coarse[name]["max"]
        assert coarse[name]["max"] > 1e-4  # a step 4 x coarser is visibly off
        # second order would give 16 x less; a first-order scheme or a wrong reference gives 4 x or less
        assert abs(fine[name]["mean"]) < abs(coarse[name]["mean"]) / 8
        assert fine[name]["max"] < coarse[name]["max"] / 8


def test_the_step_error_command_prints_each_step_and_refuses_a_bad_step(capsys, tmp_path):
    path = tmp_path / "floor.toml"
    path.write_text(SCENARIO)
    assert main([str(path), "--set", "run.cycles=2", "--steps", "400,800"]) == 0
    out = capsys.readouterr().out
    rows = [line.split()[0] for line in out.splitlines()[2:]]
    assert rows == ["400", "800"] and "S1 (displacement" in out and "S2 (displacement" in out
    assert main([str(path), "--set", 'run.mode="steady"', "--periods", "1", "--steps", "400", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["t1"] == pytest.approx(2 * 0.8234477520 / 0.59, rel=1e-6) and r["t0"] == 0.0
    for bad in ("0", "four"):
        with pytest.raises(SystemExit):
            main([str(path), "--steps", bad])
        assert "--steps" in capsys.readouterr().err


def test_the_step_error_command_names_a_bad_scenario_and_counts_failed_swimmers(capsys, tmp_path):
    assert main([str(tmp_path / "nowhere.toml")]) == 2
    assert "nowhere.toml: no such scenario file" in capsys.readouterr().err
    assert main(["paper-triangle-optimum", "--set", "solver.tool=3"]) == 2
    assert "solver.tool: unknown key; did you mean 'tol'?" in capsys.readouterr().err
    r = {"scenario": "s", "t0": 0.0, "t1": 1.0, "swimmers": 4, "displacement": {"A": 2.0, "B": None}, "max_motion": 0.0,
         "rows": [{"steps_per_period": 800, "dt": 0.01, "substeps": 1.0, "time_s": 0.5,
                   "groups": {"A": {"mean": 0.01, "max": 0.02, "failed": 1}, "B": {"mean": None, "max": None, "failed": 2}}}]}
    out = text(r, DEFAULT_UNITS)
    assert "+0.0100 (max 0.0200; +0.50 %, 1 failed)" in out and "no swimmer finished ok (2 failed)" in out
    assert "nan" not in out


def test_steps_refined_at_the_collapses_are_more_accurate_at_fewer_substeps():
    fixed = step_error(loads(SCENARIO), steps=(800,))["rows"][0]
    refined = step_error(loads(SCENARIO + "max_motion = 0.03\n"), steps=(400,))["rows"][0]
    assert refined["substeps"] > 1.05  # some steps were refined...
    assert refined["substeps"] * 400 < 0.75 * 800  # ...and still far fewer substeps than the fixed steps take
    worst = lambda row: max(g["max"] for g in row["groups"].values())  # noqa: E731
    assert worst(refined) < worst(fixed) / 4
    assert fixed["substeps"] == 1.0
