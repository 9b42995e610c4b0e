"""The laboratory's parameters among the uncertainty's: the beads' magnetic factors m1, m2, m3
(relative spreads, shorthand m) and the wall height (an absolute spread in a), drawn with the
kinds and correlations of the others, carried into the members that `swarm run`, `swarm design`
and the robust optimizer play, and refused with their key where they cannot hold."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from swarm import steady_state
from swarm.addressing.stress import Case, default_cases, parse_case
from swarm.errors import ScenarioError
from swarm.fields import Triangle
from swarm.population import Population
from swarm.scenario import loads
from swarm.scenario.uncertainty import Uncertainty

from test_robust_design import SHARE
from test_uncertainty import FIELD, group, members


@pytest.mark.parametrize("kind", ["normal", "uniform", "t"])
def test_magnetic_factors_have_the_requested_relative_spread_and_correlation(kind):
    dof = ", dof = 5" if kind == "t" else ""
    p = members(group(f"m1 = 1.1\nuncertainty = {{ spread = {{ m1 = 0.05, m2 = 0.05, m3 = 0.02 }}, "
                      f"kind = \"{kind}\"{dof}, "
                      "correlation = { m1-m2 = 0.6, m2-c1 = -0.4 }, shared = [[\"l1\", \"l2\"]] }", count=40000))
    n = p.size
    se = 0.05 / np.sqrt(n) * 6  # six standard errors of a mean (and, roughly, of a relative sd)
    for k, nominal, sd in (("m1", 1.1, 0.05), ("m2", 1.0, 0.05), ("m3", 1.0, 0.02)):
        rel = getattr(p, k) / nominal - 1.0
        assert abs(rel.mean()) < se and rel.std() == pytest.approx(sd, rel=0.03), (kind, k)
    assert np.all(p.l1 == 13.2) and np.all(p.c2 == 9.8)  # no spread there: nominal
    assert np.corrcoef(p.m1, p.m2)[0, 1] == pytest.approx(0.6, abs=0.02)
    assert abs(np.corrcoef(p.m1, p.m3)[0, 1]) < 0.02 and abs(np.corrcoef(p.m2, p.m3)[0, 1]) < 0.02  # m: per bead


def test_shared_and_correlated_with_the_design_parameters():
    p = members(group("uncertainty = { spread = { m = 0.05, c = 0.03 }, shared = [[\"m\"]], "
                      "correlation = { m1-c1 = -0.5, m2-c1 = -0.5, m3-c1 = -0.5 } }"))
    assert np.allclose(p.m1, p.m2, atol=1e-12) and np.allclose(p.m2, p.m3, atol=1e-12)  # one draw for the three beads
    assert np.corrcoef(p.m1, p.c1)[0, 1] == pytest.approx(-0.5, abs=0.02)


def test_a_magnetic_spread_leaves_the_other_draws_as_they_were():
    # the laboratory's parameters are drawn after l1..g2: the members of a scenario gain m, keep l and c
    before = members(group("uncertainty = { spread = { l = 0.01, c = 0.03 }, correlation = { l1-c2 = 0.3 } }",
                           count=500))
    after = members(group("uncertainty = { spread = { l = 0.01, c = 0.03, m = 0.05 }, "
                          "correlation = { l1-c2 = 0.3 } }", count=500))
    for k in ("l1", "l2", "c1", "c2", "lmax1", "lmax2"):
        assert np.array_equal(getattr(before, k), getattr(after, k)), k
    assert np.all(before.m1 == 1.0) and np.std(after.m1) > 0.04


@pytest.mark.parametrize("where", ["group", "environment"])
def test_height_spread_is_an_absolute_sd_and_stays_above_one(where):
    body = (group("height = 3.0\nuncertainty = { spread = { height = 0.25 } }") if where == "group"
            else "[environment]\nwall = { height = 3.0 }\n[uncertainty]\nspread = { height = 0.25 }\n"
                 "kind = \"uniform\"\n" + group(""))
    p = members(body)
    assert p.height.mean() == pytest.approx(3.0, abs=0.01) and p.height.std() == pytest.approx(0.25, rel=0.05)
    assert p.height.min() > 1.0 and np.all(p.m1 == 1.0)
    if where == "environment":  # uniform on 3 +- sqrt(3) 0.25
        assert p.height.min() > 3.0 - 0.434 and p.height.max() < 3.0 + 0.434


@pytest.mark.parametrize("body, msg", [
    (group("uncertainty = { spread = { m = 0.6 } }"), "swimmers[0].uncertainty.spread.m: must be a relative"),
    (group("spread = { m2 = -0.1 }"), "swimmers[0].spread.m2: must be a relative"),
    (group("uncertainty = { spread = { m4 = 0.1 } }"),
     "swimmers[0].uncertainty.spread.m4: unknown key or parameter 'm4' "
     "(use l1, l2, c1, c2, g1, g2, m1, m2, m3, height or the shorthands l, c, g, m)"),
    (group("height = 3.0\nspread = { height = 12.0 }"), "swimmers[0].spread.height: must be a standard deviation in"),
    (group("height = 3.0\nspread = { height = -0.1 }"), "swimmers[0].spread.height: must be a standard deviation in"),
    (group("uncertainty = { spread = { m = 0.05 }, correlation = { m-l1 = 0.5 } }"),
     "swimmers[0].uncertainty.correlation.m-l1: a pair of two different parameters"),
    (group("uncertainty = { correlation = { m1-height = 1.5 } }"),
     "swimmers[0].uncertainty.correlation.m1-height: a correlation coefficient in [-1, 1]"),
    (group("uncertainty = { correlation = { m1-m2 = 0.9, m1-m3 = 0.9, m2-m3 = -0.9 } }"),
     "swimmers[0].uncertainty.correlation: these coefficients are no correlation matrix (not positive semi-definite): "
     "m1-m2 = 0.9, m1-m3 = 0.9, m2-m3 = -0.9"),
    (group("uncertainty = { shared = [[\"m\"]], correlation = { m1-c1 = -0.5 } }"),
     "swimmers[0].uncertainty.correlation: these coefficients are no correlation matrix (not positive semi-definite): "
     "m1-m2 = 1, c1-m1 = -0.5"),
    (group("uncertainty = { spread = { height = 0.2 } }"),
     "swimmers[0].uncertainty.spread.height: a spread of the height needs a wall, and swimmers[0] (A) has none"),
    ("[uncertainty]\nspread = { height = 0.2 }\n" + group("height = 2.0") + group("", name="B"),
     "uncertainty.spread.height: a spread of the height needs a wall, and swimmers[1] (B) has none"),
    (group("height = 1.4\nspread = { height = 0.2 }"),
     "swimmers[0].spread.height: swimmers[0] (A) swimmer "),
])
def test_laboratory_spread_errors_name_the_key(body, msg):
    with pytest.raises(ScenarioError, match=re.escape(msg)):
        members(body)


def test_a_run_feels_the_magnetic_spread(tmp_path):
    # the members' pair forces scale by m_i m_j: the run's velocities differ from the nominal design's,
    # and equal those of the same factors given by hand
    text = ("[scenario]\nname = \"m\"\n" + group("uncertainty = { spread = { m = 0.05 } }", count=3, seed=2)
            + "[field]\nkind = \"triangle\"\nhi = 1.02\nlo = 0.55\ndbdt = 0.59\n")
    path = tmp_path / "m.toml"
    path.write_text(text)
    cmd = [sys.executable, "-m", "swarm", "run", str(path), "--json", "--no-progress", "--set", "output={}"]
    r = subprocess.run(cmd, capture_output=True, text=True, check=True)
    v = np.array([s["velocity"] for s in json.loads(r.stdout)["swimmers"]])
    field = Triangle(1.02, 0.55, 0.59)
    nominal = steady_state(Population([13.2], [17.0], [8.1], [9.8]), field).velocity[0]
    assert nominal == pytest.approx(0.48274, abs=1e-4) and np.all(np.abs(v - nominal) > 1e-3)
    p = loads(text).population
    by_hand = steady_state(Population(p.l1, p.l2, p.c1, p.c2, m1=p.m1.copy(), m2=p.m2.copy(), m3=p.m3.copy()), field)
    assert np.allclose(v, by_hand.velocity, atol=1e-12)


def test_validate_refuses_what_run_refuses(tmp_path):
    path = tmp_path / "low.toml"
    low = group("height = 1.3\nspread = { height = 0.2 }", count=200)
    path.write_text("[scenario]\nname = \"low\"\n" + low + FIELD)
    out = []
    for cmd in (["validate"], ["run", "--no-progress"]):
        r = subprocess.run([sys.executable, "-m", "swarm", cmd[0], str(path), *cmd[1:]], capture_output=True, text=True,
                           cwd=tmp_path)
        assert r.returncode == 2, (cmd, r.stdout, r.stderr)
        out.append(next(x for x in r.stderr.splitlines() if "spread.height" in x).split("spread.height", 1)[1])
    assert out[0] == out[1] and "is drawn at a height of" in out[0]


def test_the_stress_set_doubles_the_magnetic_spread():
    assert "2 x magnetic" not in [c.name for c in default_cases(None)]  # no m spread: the set as it was
    u = Uncertainty({"c1": 0.03, "c2": 0.03, "m1": 0.05, "m2": 0.05, "m3": 0.02}, path="uncertainty")
    cases = {c.name: c for c in default_cases(u)}
    m = cases["2 x magnetic"]
    assert m.magnetic == (0.1, 0.1, 0.04) and m.describe() == "m sd 10/4 %"
    assert m.adjust(u).spread == {"c1": 0.03, "c2": 0.03, "m1": 0.1, "m2": 0.1, "m3": 0.04}
    assert m.replay_sets([0]) == ["--set swimmers[0].uncertainty.spread.m1=0.1",
                                  "--set swimmers[0].uncertainty.spread.m2=0.1",
                                  "--set swimmers[0].uncertainty.spread.m3=0.04"]
    own = parse_case({"name": "weak beads", "magnetic": 0.08}, "design.stress[0]")
    assert own == Case("weak beads", magnetic=(0.08, 0.08, 0.08)) and own.members_key != Case("x").members_key
    with pytest.raises(ScenarioError, match=r"design.stress\[0\].magnetic: must be a relative sd"):
        parse_case({"name": "x", "magnetic": 0.7}, "design.stress[0]")


def test_the_robust_optimizer_draws_the_magnetic_spread():
    from swarm.optimize.objective import evaluate_candidates
    from swarm.optimize.robust import member_params
    from swarm.optimize.share import case_factors

    sc = loads(SHARE.replace("spread = { l = 0.01, c = 0.03 }", "spread = { c = 0.03, m = 0.05 }"))
    sp = sc.sections["optimize"]
    cases, set_of, sets = case_factors(sp.spread, 2)
    assert "2 x magnetic" in [c.name for c in cases]
    base, doubled = sets[set_of[0]], sets[set_of[[c.name for c in cases].index("2 x magnetic")]]
    assert base["m1"].shape == (2, 8) and np.allclose(doubled["m2"] - 1, 2 * (base["m2"] - 1))
    p = {k: np.full((1, 2), v) for k, v in (("l1", 13.0), ("l2", 17.0), ("c1", 6.5), ("c2", 7.8), ("lmax1", 9.0),
                                            ("lmax2", 13.0))}
    mp = member_params(p, base)
    assert np.array_equal(mp["m3"][0], base["m3"]) and np.all(np.isinf(mp["height"]))
    ev = evaluate_candidates(sp.space, sp.space.x0[None], sp.objective, sc.settings, spread=sp.spread)
    plain = loads(SHARE.replace("spread = { l = 0.01, c = 0.03 }", "spread = { c = 0.03 }")).sections["optimize"]
    ev0 = evaluate_candidates(plain.space, plain.space.x0[None], plain.objective, sc.settings, spread=plain.spread)
    assert ev.feasible[0] and ev.cases[-1] == "field -2 %" and len(ev.cases) == len(ev0.cases) + 1
    assert not np.array_equal(ev.matrix, ev0.matrix)  # the members' velocities feel m


def test_the_optimizer_refuses_a_height_spread():
    with pytest.raises(ScenarioError, match=r"uncertainty.spread.height: a spread of the height needs a wall, and an "
                                            r"optimizer's candidate has none"):
        loads(SHARE.replace("spread = { l = 0.01, c = 0.03 }", "spread = { height = 0.1 }"))


def test_a_design_certifies_the_magnetic_spread_and_run_replays_its_case(tmp_path):
    # swarm design draws its members with m and certifies twice the m spread; swarm run of the
    # written scenario with the case's replay options gives the certificate's displacements
    from swarm.scenario import load
    from swarm.workflows.design import run_design
    from test_stress_certificate import SMALL

    text = SMALL.replace("spread = { l = 0.01, c = 0.03 }", "spread = { l = 0.01, c = 0.03, m = 0.01 }").replace(
        "[design]", "[design]\nstress_defaults = false\nstress = [ { name = \"weak beads\", magnetic = 0.03 } ]")
    path = tmp_path / "robust-pair.toml"
    path.write_text(text)
    d = run_design(load(path), out_dir=str(tmp_path), progress=False)
    c = d.certificate
    assert [x.name for x in c.cases] == ["as designed", "weak beads"]
    designed = loads((tmp_path / "robust-pair-designed.toml").read_text())
    assert designed.population.m1.std() > 0.005  # the written scenario's members carry m
    v = {x.name: r for x, r in zip(c.cases, c.results)}
    assert not np.allclose(v["weak beads"].displacement, v["as designed"].displacement, atol=1e-6)
    line = next(x for x in d.text().splitlines() if x.startswith("  replay 'weak beads'"))
    assert "spread.m1=0.03" in line
    args = line.split("swarm run ", 1)[1].split(" (")[0].split()
    cmd = [sys.executable, "-m", "swarm", "run", *args, "--json", "--no-progress", "--set", "output={}"]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, check=True)
    disp = np.array([s["displacement"] for s in json.loads(r.stdout)["swimmers"]])
    assert np.allclose(disp, v["weak beads"].displacement, atol=1e-8)


def test_a_design_refuses_at_load_a_stress_case_that_draws_below_the_wall():
    # the members as designed stay above 1, the 1.5 x spread case's fresh members do not: refused
    # when the scenario is loaded (swarm validate), naming the key and the case
    from test_stress_certificate import SMALL

    text = SMALL.replace("spread = { l = 0.01, c = 0.03 }", "spread = { l = 0.01, c = 0.03, height = 0.15 }\n"
                         "height = 1.8").replace("validation_count = 16", "validation_count = 2000")
    assert loads(text.replace("[design]", "[design]\nstress_defaults = false")).population.height.min() > 1.0
    with pytest.raises(ScenarioError, match=r"swimmers\[1\].spread.height: swimmers\[1\] \(B\) swimmer \d+ is drawn at "
                                            r"a height of 0.9\d* a .*case '1.5 x spread'"):
        loads(text)
