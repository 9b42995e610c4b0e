"""Designs start from rest (the ramp up is part of the schedule and its displacement counts),
the stress certificate of every fraction design (its cases, JSON, replay by `swarm run`), exit 3
when a case fails, the collapsed start on request."""

import json
import subprocess
import sys

import numpy as np
import pytest

from swarm import simulate
from swarm.addressing.library import library, triangle
from swarm.addressing.stress import default_cases
from swarm.addressing.verify import Segment, build_schedule, evaluate
from swarm.errors import ScenarioError
from swarm.population import Population
from swarm.scenario import loads
from swarm.scenario.uncertainty import Uncertainty
from swarm.workflows.design import run_design

from test_robust_design import PAIR, designed

SMALL = PAIR.replace("validation_count = 60", "validation_count = 16").replace("bound_members = 6",
                                                                                "bound = false")
LIB = library([triangle(1.0, 0.45, 0.59), triangle(0.75, 0.10, 0.59)])
SEGS = [Segment(0, 3), Segment(1, 2)]


def test_schedule_from_rest_ramps_up_from_zero_field_and_down_again():
    rest, col = build_schedule(LIB, SEGS, "rest"), build_schedule(LIB, SEGS, "collapsed")
    assert rest.turning_points[0] == 0.0 and rest(0.0) == 0.0
    assert rest(1.0 / 0.59) == pytest.approx(1.0)  # at the slew limit up to the first hi
    assert rest(rest.duration - 1e-9) == pytest.approx(0.0, abs=1e-8)  # the closing ramp brings h back to 0
    # collapsed: closing ramp lo 0.10 -> hi 1.0; rest: up 1.0 and down 0.10 instead
    assert rest.duration == pytest.approx(col.duration - 0.9 / 0.59 + 1.0 / 0.59 + 0.10 / 0.59)
    assert np.allclose(rest.turning_points[1:], col.turning_points)


def test_displacement_from_rest_counts_the_ramp():
    pop = Population([13.2, 13.0], [17.0, 17.0], [6.48, 2.4], [7.84, 2.76])
    o = evaluate(pop, LIB, [SEGS], start="rest", plays=2)[0]
    sched = build_schedule(LIB, SEGS, "rest")
    x0 = pop.rest_positions()
    assert np.allclose(x0[:, 1] - x0[:, 0], pop.l1) and np.allclose(x0[:, 2] - x0[:, 1], pop.l2)
    tr = simulate(pop, sched, 0.0, 2 * sched.duration, samples=[0.0, sched.duration, 2 * sched.duration], x0=x0)
    xm = tr.x.mean(axis=2)
    assert np.allclose(o.displacement, xm[1] - xm[0], atol=1e-9)
    assert np.allclose(o.second, xm[2] - xm[1], atol=1e-9)
    assert np.allclose(o.segment_displacement.sum(axis=0), o.displacement, atol=1e-9)  # the ramp is in segment 0
    col = evaluate(pop, LIB, [SEGS], start="collapsed")[0]
    assert not np.allclose(col.displacement, o.displacement, atol=0.05)


def test_field_error_scales_h_and_its_slew():
    nominal = build_schedule(LIB, SEGS, "rest")
    up = build_schedule(LIB, SEGS, "rest", gain=1.02)
    fast = build_schedule(LIB, SEGS, "rest", slew=1.01)
    t = np.linspace(0, nominal.duration, 997)
    assert np.allclose(up(t), 1.02 * nominal(t), atol=1e-12) and up.duration == pytest.approx(nominal.duration)
    assert fast.duration == pytest.approx(nominal.duration / 1.01)
    assert np.allclose(fast(t / 1.01), nominal(t), atol=1e-12)


def test_default_cases():
    names = [c.name for c in default_cases(None)]
    assert names == ["as designed", "1.5 x spread", "correlated", "bead gap", "field +2 %", "field -2 %",
                     "second play"]
    u = Uncertainty({"g1": 0.01, "g2": 0.01}, amplitude=0.05, slew=0.01, scale=(1.0, 1.3, 2.0))
    names = [c.name for c in default_cases(u)]
    assert names == ["as designed", "1.3 x spread", "2 x spread", "correlated", "field +5 %", "field -5 %",
                     "slew +1 %", "slew -1 %", "second play"]


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    return designed(tmp_path_factory, "stress", SMALL)


def test_certificate_of_a_fraction_design(small):
    d, out = small
    c = d.certificate
    assert c.start == "rest" and c.calls == 2  # one engine call per play count
    assert [x.name for x in c.cases] == [x.name for x in default_cases(None)]
    js = json.loads(open(d.written["report"]).read())
    assert js["stress"] == json.loads(json.dumps(c.to_json()))
    for case, groups in js["stress"].items():
        assert set(groups) == {"A", "B"}
        for g in groups.values():
            assert g["ci95"][0] <= g["share"] <= g["ci95"][1]
    assert js["certificate"]["passed"] == c.passed
    assert d.validation is c.results[0]  # "as designed" is the validation
    text = d.text()
    assert "stress certificate" in text and "second play" in text
    # the second play shares the first play's run; the 1.5 x members are others
    v = {x.name: r for x, r in zip(c.cases, c.results)}
    assert not np.array_equal(v["second play"].displacement, v["as designed"].displacement)
    assert not np.array_equal(v["1.5 x spread"].displacement, v["as designed"].displacement)
    assert d.outcome == ("ok" if c.passed else "infeasible")
    # the recording's Fraction tab: the histogram and the certificate table; the shares per case
    from swarm.outputs.recording import read_recording

    rec = read_recording(d.written["recording"])
    assert {"/design/fraction/histogram", "/design/fraction/stress"} <= {v.get("origin") for v in rec.views}
    assert "/design/fraction/stress/A/case0" in rec.entities and "/design/fraction/stress/B/case6" in rec.entities
    # the designed scenario starts from rest with the ramp up in its turning points
    assert d.designed["run"]["start"] == "rest" and d.designed["field"]["turning_points"][0] == 0.0


@pytest.mark.parametrize("case", ["as designed", "1.5 x spread", "correlated", "bead gap", "field +2 %", "field -2 %",
                                  "second play"])
def test_swarm_run_replays_each_stress_case(small, tmp_path, case):
    d, out = small
    c = d.certificate
    k = [x.name for x in c.cases].index(case)
    line = next(x for x in d.text().splitlines() if x.startswith(f"  replay '{case}'")
                or (case == "as designed" and x.startswith("  replay: ")))
    args = line.split("swarm run ", 1)[1].split(" (")[0].split()
    cmd = [sys.executable, "-m", "swarm", "run", *args, "--json", "--no-progress", "--set", "output={}"]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, check=True)
    disp = np.array([s["displacement"] for s in json.loads(r.stdout)["swimmers"]])
    if case == "second play":  # two plays: minus the first
        disp = disp - c.results[0].displacement
    assert np.allclose(disp, c.results[k].displacement, atol=1e-8)


def test_a_failing_stress_case_exits_3_naming_it(tmp_path):
    text = SMALL.replace("[design]", "[design]\nstress_defaults = false\nstress = [ { name = \"weak coils\", "
                         "amplitude = -0.3 } ]")
    path = tmp_path / "weak.toml"
    path.write_text(text)
    r = subprocess.run([sys.executable, "-m", "swarm", "design", str(path), "--out", str(tmp_path), "--no-progress"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 3, r.stdout + r.stderr
    assert "STRESS: 90% of every family inside its band fails in 'weak coils'" in r.stdout
    assert "closest reachable shares over every case" in r.stdout
    js = json.loads((tmp_path / "robust-pair-design.json").read_text())
    assert list(js["stress"]) == ["as designed", "weak coils"]
    assert min(g["share"] for g in js["stress"]["weak coils"].values()) < 0.9


def test_collapsed_start_on_request(tmp_path):
    text = SMALL.replace("[design]", "[design]\nstart = \"collapsed\"\nstress_defaults = false")
    d = run_design(loads(text), write=False, progress=False)
    assert d.designed["run"]["start"] == "collapsed" and "segments" in d.designed["field"]
    assert d.certificate.start == "collapsed" and [x.name for x in d.certificate.cases] == ["as designed"]
    assert np.allclose(d.reproduced, d.result.displacement, atol=1e-9)


@pytest.mark.parametrize("stress, msg", [
    ("[ { name = \"x\", play = 3 } ]", "design.stress[0].play: must be one of"),
    ("[ { name = \"second play\" } ]", "design.stress[0].name: 'second play' is already"),
    ("[ { name = \"x\" }, { name = \"x\" } ]", "design.stress[1].name: 'x' is already"),
    ("[ { name = \"x\", shared = [[\"l1\", \"q\"]] } ]", "design.stress[0].shared[0]: unknown key"),
    ("[ { name = \"x\", kind = \"t\" } ]", "design.stress[0].dof: missing"),
    ("[ { name = \"x\", scales = 2 } ]", "design.stress[0].scales: unknown key"),
    ("[ { name = \"x\", amplitude = 0.7 } ]", "design.stress[0].amplitude: must lie in"),
])
def test_stress_case_errors_name_the_key(stress, msg):
    with pytest.raises(ScenarioError, match=msg.replace("[", r"\[").replace("]", r"\]")):
        loads(SMALL.replace("[design]", f"[design]\nstress = {stress}"))


def test_the_plan_takes_members_under_the_field_errors_too():
    # the fraction MILP's rows: own members, members of every case that draws others, and
    # members that hear the schedule through the coils of each field-error case
    from swarm.addressing.matrix import addressing_matrix
    from swarm.addressing.verify import played
    from swarm.workflows.design import envelope_members

    sc = loads(SMALL)
    members, groups, own, (keys, play) = envelope_members(sc, list(sc.sections["design"].stress_set), 3)
    assert keys == [(1.0, 1.0), (1.02, 1.0), (0.98, 1.0)]
    # A: 24 own + 3 x (1.5 x spread, correlated, bead gap, field +2 %, field -2 %)
    assert groups[0][1] == slice(0, 24 + 15) and own[:24].tolist() == list(range(24))
    assert play[:24].tolist() == [0] * 24 and play[24 + 9:24 + 15].tolist() == [1, 1, 1, 2, 2, 2]
    m = members[24 + 9:24 + 12]  # three members heard through coils 2 % too strong
    mat = addressing_matrix(members, groups, LIB, coils=(keys, play))
    alone = addressing_matrix(m, None, type(LIB)([type(LIB[0])(w.kind, w.params, played(w.field, 1.02)) for w in LIB]),
                              allow_unsafe=True)
    assert np.array_equal(mat.velocity[24 + 9:24 + 12], alone.velocity)
    o = evaluate(members, LIB, [SEGS], start="rest", coils=(keys, play))[0]
    sched = build_schedule(LIB, SEGS, "rest", gain=0.98)
    tr = simulate(members[24 + 12:24 + 15], sched, 0.0, sched.duration, samples=np.array([0.0, sched.duration]),
                  x0=members[24 + 12:24 + 15].rest_positions(), progress=False)
    assert np.allclose(o.displacement[24 + 12:24 + 15], tr.x[-1].mean(axis=1) - tr.x[0].mean(axis=1), atol=1e-10)
