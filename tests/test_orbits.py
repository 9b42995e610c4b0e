"""Which orbit a swimmer is on: `swarm run`'s check of the orbit reached from rest, the
start-up pulse it suggests, and the optimizer's swimmer_start = "rest"."""

import json
import subprocess
import sys

import numpy as np
import pytest

from swarm.engine import simulate
from swarm.errors import ScenarioError
from swarm.optimize import evaluate_candidates, parse_optimize
from swarm.orbits import OTHER, SAME, startup_pulse
from swarm.outputs.recording.reader import read_recording
from swarm.scenario import load, loads, shipped_dir
from swarm.workflows.run import run_scenario


def shipped(name):
    return load(shipped_dir() / f"{name}.toml")


def test_cosine_optimum_is_flagged_with_both_velocities(tmp_path):
    """SPEC section 9's cosine optimum: 0.408 a/tau from the collapsed start, about 0.11 from rest."""
    sc = shipped("paper-cosine-optimum")
    res = run_scenario(sc, out_dir=str(tmp_path), progress=False)
    o = res.orbits
    assert o.verdict[0] == OTHER
    assert res.steady.velocity[0] == pytest.approx(0.408, abs=5e-4)
    assert o.velocity[0] == pytest.approx(0.1101, abs=5e-4)
    text = res.text()
    assert "settles on another orbit" in text and "0.40828" in text and "0.11012" in text
    row = res.to_json()["swimmers"][0]["orbit_from_rest"]
    assert row["verdict"] == OTHER and row["velocity"] == pytest.approx(0.1101, abs=5e-4) and row["pulse_reaches"]
    assert res.to_json()["orbit_from_rest"]["flagged"] == 1
    rec = read_recording(tmp_path / "paper-cosine-optimum.rrd")
    sw = rec.static["/orbits/swimmers"]
    assert sw["verdict"] == [OTHER] and sw["velocity_from_rest"][0] == pytest.approx(0.1101, abs=5e-4)
    assert "0.11012" in rec.static["/orbits"]["TextDocument:text"][0]


def test_triangle_optimum_is_not_flagged():
    res = run_scenario(shipped("paper-triangle-optimum"), progress=False, write=False)
    assert res.orbits.verdict.tolist() == [SAME] and not res.orbits.flagged.any()
    assert res.orbits.velocity[0] == pytest.approx(res.steady.velocity[0], abs=1e-5)
    assert res.orbits.pulse is None
    assert "each settles on the orbit reported" in res.text()


def test_the_suggested_pulse_reaches_the_fast_orbit_of_the_cosine_optimum():
    """The pulse as the summary prints it (a samples field from rest), then the cosine from
    its t_enter: the last cycle swims at the collapsed start's 0.408 a/tau."""
    sc = shipped("paper-cosine-optimum")
    p = startup_pulse(sc.field)
    text = p.snippet() + """
[scenario]
name = "pulse"
[[swimmers]]
name = "s"
l1 = 13.7
l2 = 17.0
c1 = 6.63
c2 = 8.22
[run]
mode = "simulate"
start = "rest"
duration = 3.0
"""
    snippet = loads(text).field  # the printed text, parsed back
    assert not snippet.violations()  # within the safety limits as written
    pop = sc.population
    a = simulate(pop, snippet, 0.0, float(snippet.t[-1]), samples=2, x0=pop.rest_positions(), progress=False)
    P, n = sc.field.period, 10
    b = simulate(pop, sc.field, p.t_enter, p.t_enter + n * P, samples=n + 1, x0=a.final_x, progress=False)
    v = np.diff(b.x[:, 0].mean(axis=1)) / P
    assert v[-1] == pytest.approx(0.40828, abs=1e-4)
    # without the pulse, the same field from the same rest state and phase keeps the slow orbit
    c = simulate(pop, sc.field, p.t_enter, p.t_enter + n * P, samples=n + 1, x0=pop.rest_positions(), progress=False)
    assert np.diff(c.x[:, 0].mean(axis=1))[-1] / P == pytest.approx(0.11, abs=0.01)


def test_json_has_the_check_and_the_run_key_turns_it_off():
    sc = shipped("paper-cosine-optimum")
    on = run_scenario(sc, progress=False, write=False).to_json()
    assert on["orbit_from_rest"]["counts"] == {OTHER: 1}
    assert on["orbit_from_rest"]["pulse"]["reaches"] == 1
    off = run_scenario(load(shipped_dir() / "paper-cosine-optimum.toml", ["run.check_rest=false"]),
                       progress=False, write=False)
    assert off.orbits is None and "orbit_from_rest" not in off.to_json()
    assert "orbit from rest" not in off.text()
    with pytest.raises(ScenarioError, match="run.check_rest"):
        load(shipped_dir() / "paper-cosine-optimum.toml", ["run.check_rest=1"])


def test_cli_prints_the_check(tmp_path):
    out = subprocess.run([sys.executable, "-m", "swarm", "run", str(shipped_dir() / "paper-cosine-optimum.toml"),
                          "--json", "--no-progress", "--out", str(tmp_path)], capture_output=True, text=True,
                         check=True).stdout
    row = json.loads(out)["swimmers"][0]["orbit_from_rest"]
    assert row["verdict"] == OTHER


COSINE = {"field_class": "cosine", "vary": {"l1": [13, 14], "c1": [6, 7]},
          "fixed": {"l2": 17.0, "c2": 8.22, "hmin": 0.52, "hmax": 0.884, "dbdt": 0.59, "phi0": 1.5},
          "start": {"l1": 13.7, "c1": 6.63}}


def test_optimizer_swimmer_start_is_validated():
    assert parse_optimize(dict(COSINE)).swimmer_start == "collapsed"
    assert parse_optimize({**COSINE, "swimmer_start": "rest"}).swimmer_start == "rest"
    with pytest.raises(ScenarioError, match="optimize.swimmer_start: must be one of"):
        parse_optimize({**COSINE, "swimmer_start": "resting"})
    with pytest.raises(ScenarioError, match="optimize.start: the search's starting design"):
        parse_optimize({**COSINE, "start": "rest"})
    with pytest.raises(ScenarioError, match="optimize.swimmer_start: 'rest' scores the contrast and velocity objectives"):
        parse_optimize({**COSINE, "objective": "robust_contrast", "k": 2, "swimmer_start": "rest"})


def test_optimizer_scores_the_orbit_from_rest():
    """The paper's cosine optimum scores 0.408 from the collapsed start (the paper's result)
    and about 0.11 from rest."""
    spec = parse_optimize({**COSINE, "swimmer_start": "rest"})
    x0 = spec.space.x0[None]
    collapsed = evaluate_candidates(spec.space, x0, "velocity")
    rest = evaluate_candidates(spec.space, x0, "velocity", start=spec.swimmer_start)
    assert collapsed.score[0] == pytest.approx(0.408, abs=5e-4)
    assert rest.score[0] == pytest.approx(0.1101, abs=5e-4)


def test_optimize_from_rest_scores_and_reports_both_orbits(tmp_path):
    """swarm optimize with swimmer_start = "rest" from the paper's cosine optimum: the search
    scores about 0.11 a/tau, the written scenario reproduces it from rest, and the summary says
    that its orbit from the collapsed start (about 0.408) is another one."""
    from swarm.workflows.optimize import optimize

    text = """
[scenario]
name = "rest-search"
[optimize]
field_class = "cosine"
swimmer_start = "rest"
vary = { l1 = [13, 14], c1 = [6, 7] }
fixed = { l2 = 17.0, c2 = 8.22, hmin = 0.52, hmax = 0.884, dbdt = 0.59, phi0 = 1.5 }
start = { l1 = 13.7, c1 = 6.63 }
population = 4
generations = 1
sigma = 0.01
"""
    res = optimize(loads(text), progress=False)
    assert res.search.start_fitness == pytest.approx(0.1101, abs=5e-4)  # the paper's design, from rest
    assert res.best.score == pytest.approx(0.11, abs=0.01)
    res.write(tmp_path, recording=False)
    out = res.to_json()
    assert out["swimmer_start"] == "rest"
    assert out["best"]["velocity"] == pytest.approx(res.best.score, abs=1e-9)  # reproduced from rest
    (o,) = out["best"]["orbit_from_rest"]
    assert o["verdict"] == OTHER and o["velocity_collapsed"] == pytest.approx(0.408, abs=0.005)
    assert "scored the orbit reached from rest" in res.text() and "note: from rest" in res.text()
