"""Robust selective addressing: manufacturing spread as data, the fraction criterion (MILP
over the members), the feasibility bound, validation on fresh members (Wilson intervals),
the written scenario replaying the validation members, and the robust_contrast objective."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from swarm.addressing.bound import feasibility_bound
from swarm.addressing.fraction import plan_fraction, solve_fraction
from swarm.addressing.library import library, triangle
from swarm.addressing.validate import fresh_members, wilson
from swarm.errors import ScenarioError
from swarm.optimize.objective import evaluate_candidates
from swarm.optimize.robust import robust_scores
from swarm.scenario import load, loads
from swarm.workflows.design import run_design

ROOT = Path(__file__).resolve().parents[1]

GROUP = """
[[swimmers]]
name = "{name}"
l1 = {l1}
l2 = {l2}
c1 = {c1}
c2 = {c2}
spread = {{ l = 0.01, c = 0.03 }}
count = {count}
seed = {seed}
"""

# the robust pair: the paper's A with c x 0.8 and the paper's B with c x 0.4
PAIR = ("[scenario]\nname = \"robust-pair\"\n"
        + GROUP.format(name="A", l1=13.2, l2=17.0, c1=6.48, c2=7.84, count=24, seed=1)
        + GROUP.format(name="B", l1=13.0, l2=17.0, c1=2.4, c2=2.76, count=24, seed=2) + """
[design]
waveforms = [ {kind = "triangle", hi = 1.0, lo = 0.45, dbdt = 0.59},
              {kind = "triangle", hi = 0.75, lo = 0.10, dbdt = 0.59} ]
targets = { A = 10.0, B = 20.0 }
tolerance = 0.1
criterion = "fraction"
fraction = 0.9
validation_count = 60
validation_seed = 500
bound_members = 6
""")


# --- spread as data ------------------------------------------------------------------


def test_spread_draws_relative_normal_members_around_the_nominal_design():
    sc = loads("[scenario]\nname = \"s\"\n" + GROUP.format(name="A", l1=13.2, l2=17.0, c1=8.1, c2=9.8,
                                                           count=4000, seed=3)
               + "[field]\nkind = \"triangle\"\nhi = 1.0\nlo = 0.5\ndbdt = 0.59\n")
    p = sc.population
    for k, nominal, sd in (("l1", 13.2, 0.01), ("l2", 17.0, 0.01), ("c1", 8.1, 0.03), ("c2", 9.8, 0.03)):
        x = getattr(p, k) / nominal - 1.0
        assert abs(x.mean()) < 4 * sd / np.sqrt(x.size)
        assert x.std() == pytest.approx(sd, rel=0.05)
    assert np.allclose(p.l1 - p.lmax1, 4.0)  # lmax follows l - lmin
    # the four parameters are drawn independently
    assert abs(np.corrcoef(p.c1, p.c2)[0, 1]) < 0.1
    again = loads(sc.text).population
    assert np.array_equal(again.c1, p.c1)
    other = loads(sc.text, ["swimmers[0].seed=4"]).population
    assert not np.allclose(other.c1, p.c1)


@pytest.mark.parametrize("spread, msg", [("{ q = 0.1 }", "swimmers[0].spread.q: unknown key"),
                                         ("{ c = 0.7 }", "swimmers[0].spread.c: must be a relative"),
                                         ("{ l = 0.01, l1 = 0.02 }", "swimmers[0].spread.l1: l1 is already"),
                                         ("0.03", "swimmers[0].spread: expected a table")])
def test_spread_errors_name_the_key(spread, msg):
    text = ("[scenario]\nname = \"s\"\n[[swimmers]]\nname = \"A\"\nl1 = 13.0\nl2 = 17.0\nc1 = 6.0\nc2 = 6.9\n"
            f"spread = {spread}\n[field]\nkind = \"triangle\"\nhi = 1.0\nlo = 0.5\ndbdt = 0.59\n")
    with pytest.raises(ScenarioError, match=msg.replace("[", r"\[").replace("]", r"\]")):
        loads(text)


# --- the fraction MILP ------------------------------------------------------------------


def test_fraction_milp_hand_checkable_optimum():
    # one family, four members moving 1.0, 1.0, 1.1 and 2.0 per period, target 10 +/- 0.5:
    # n = 10 puts the two slow ones at 10 (the 1.1 one at 11, outside), n = 9 only the 1.1
    # one (9.9), n = 5 only the fast one: the optimum is 2 of 4 at n = 10
    p = solve_fraction([[1.0], [1.0], [1.1], [2.0]], [10.0] * 4, [0.5] * 4, [1.0], [True], ["A"] * 4)
    assert p.counts.tolist() == [10] and p.fractions == {"A": 0.5}


def test_fraction_milp_maximizes_the_smallest_family_then_minimizes_time():
    # waveform 0 moves A (members 1.0 and 1.04 per period), waveform 1 moves B (2.0, 2.01)
    D = [[1.0, 0.0], [1.04, 0.0], [0.0, 2.0], [0.0, 2.01]]
    T, labels = [10.0, 10.0, 20.0, 20.0], ["A", "A", "B", "B"]
    p = solve_fraction(D, T, [0.5, 0.5, 1.0, 1.0], [1.0, 1.0], [True, True], labels)
    assert p.counts.tolist() == [10, 10] and p.fractions == {"A": 1.0, "B": 1.0}
    # a wider band admits 9, 10 and 11 periods for A (9: 9.0 and 9.36 inside 10 +/- 1.5) and
    # only 10 for B (9: 18.0 and 18.09, outside 20 +/- 1.5): the shortest plan wins
    p = solve_fraction(D, T, [1.5, 1.5, 1.5, 1.5], [1.0, 1.0], [True, True], labels)
    assert p.counts.tolist() == [9, 10] and p.fractions == {"A": 1.0, "B": 1.0}
    # the plan at margin 0.5 centres the members, and meets the requested share of the full band
    q = plan_fraction(D, T, [1.5, 1.5, 1.5, 1.5], [1.0, 1.0], [(0.59, 1.0)] * 2, labels, 0.9, margin=0.5,
                      switch_cost=0.0)
    assert q.feasible and q.counts.tolist() == [10, 10]


def test_a_member_without_periodic_state_costs_itself_not_the_waveform():
    # A's second member has no periodic state under waveform 1 (NaN): it cannot count once
    # waveform 1 is used, but B still needs waveform 1, so the optimum keeps it
    D = [[1.01, 0.0], [0.99, np.nan], [0.0, 2.01]]
    p = solve_fraction(D, [10.0, 10.0, 20.0], [0.5, 0.5, 1.0], [1.0, 1.0], [True, True], ["A", "A", "B"])
    assert p.counts.tolist() == [10, 10] and p.fractions == {"A": 0.5, "B": 1.0}


def test_fraction_plan_reports_an_unreachable_share():
    # members moving 1.0 and 1.5 per period can never share a 10 +/- 0.5 band
    p = plan_fraction([[1.0], [1.5]], [10.0, 10.0], [0.5, 0.5], [1.0], [(0.59, 1.0)], ["A", "A"], 0.9)
    assert not p.feasible and p.fractions == {"A": 0.5}


# --- Wilson interval -----------------------------------------------------------------------


def test_wilson_interval_known_values():
    lo, hi = wilson(81, 263)  # Newcombe (1998), Stat. Med. 17, 857, example 81/263, method 3
    assert lo == pytest.approx(0.2553, abs=5e-5) and hi == pytest.approx(0.3662, abs=5e-5)
    lo, hi = wilson(0, 100)  # upper bound z^2 / (n + z^2)
    assert lo == 0.0 and hi == pytest.approx(1.959964 ** 2 / (100 + 1.959964 ** 2), rel=1e-6)
    assert wilson(1000, 1000)[1] == 1.0


# --- feasibility bound ------------------------------------------------------------------


def test_bound_of_a_family_whose_thresholds_lie_beyond_the_field_limit():
    # c = 20: the collapse field ~0.3 sqrt(c) = 1.3 lies beyond |h| = 1, so no allowed field
    # moves any member; the paper's A (c = 8.1) next to it is moved by some waveform
    sc = loads("[scenario]\nname = \"b\"\n" + GROUP.format(name="S", l1=13.0, l2=17.0, c1=20.0, c2=20.0,
                                                           count=6, seed=1)
               + GROUP.format(name="A", l1=13.2, l2=17.0, c1=8.1, c2=9.8, count=6, seed=2)
               + "[field]\nkind = \"triangle\"\nhi = 1.0\nlo = 0.5\ndbdt = 0.59\n")
    lib = library([triangle(1.0, 0.5, 0.59)])
    b = feasibility_bound(sc.population, [(g.name, g.slice) for g in sc.groups], {"S": 10.0, "A": 10.0},
                          {"S": 1.0, "A": 1.0}, lib, sc.settings, members=6)
    assert b.moved["S"] == 0.0 and b.reach["S"] == 0.0 and b.upper < 0.5 / 6
    assert b.moved["A"] == 1.0
    assert b.short(0.9) == ["S"]
    text = "\n".join(b.text(0.9))
    assert "at most 0% of S move under any allowed field: 90% is out of reach" in text
    assert "robust_contrast" in text


# --- design with the fraction criterion, validation, replay -------------------------------


def designed(tmp_path_factory, folder: str, text: str):
    """(the design of scenario `text` written to a file, its output folder)."""
    out = tmp_path_factory.mktemp(folder)
    path = out / "robust-pair.toml"
    path.write_text(text)
    return run_design(load(path), out_dir=str(out), progress=False), out


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    return designed(tmp_path_factory, "robust", PAIR)


def test_fraction_design_validates_on_fresh_members(pair):
    d, out = pair
    assert d.result.outcome == "ok"  # the plan meets the request on the design members
    assert d.outcome == ("ok" if d.certificate.passed else "infeasible")  # and the stress certificate decides
    js = json.loads(json.dumps(d.to_json()))
    assert set(js["fraction"]) == {"A", "B"}
    for g, f in js["fraction"].items():
        assert set(f) == {"in_sample", "validated", "ci95"}
        lo, hi = f["ci95"]
        assert lo <= f["validated"] <= hi
        assert f["in_sample"] >= 0.9 and f["validated"] >= 0.9
    v = d.validation
    assert [g.members for g in v.groups] == [60, 60]
    # the validation members are fresh: drawn with seeds 500 and 501, not the design's 1 and 2
    pop, _ = fresh_members(d.scenario.group_specs, 60, 500)
    assert not np.isin(pop.c1, d.scenario.population.c1).any()
    assert (out / "robust-pair-fraction.png").stat().st_size > 0
    assert d.bound is not None and min(d.bound.reach.values()) >= 0.9 and d.bound.upper >= 0.9


def test_fraction_design_is_reproducible(pair, tmp_path):
    d, out = pair
    again = run_design(load(out / "robust-pair.toml"), write=False, progress=False)
    assert again.result.final.segments == d.result.final.segments
    assert np.array_equal(again.validation.displacement, d.validation.displacement)


def test_written_scenario_replays_the_validation_members(pair, tmp_path):
    d, out = pair
    v = d.validation
    cmd = [sys.executable, "-m", "swarm", "run", d.scenario_file, "--json", "--no-progress", "--set", "output={}"]
    for i in range(2):
        cmd += ["--set", f"swimmers[{i}].seed={v.seed + i}", "--set", f"swimmers[{i}].count={v.count}"]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, check=True)
    sw = json.loads(r.stdout)["swimmers"]
    for g in v.groups:
        disp = np.array([s["displacement"] for s in sw if s["group"] == g.name])
        assert np.allclose(disp, v.displacement[[i for i, s in enumerate(sw) if s["group"] == g.name]], atol=1e-9)
        assert np.sum(np.abs(disp - g.target) <= g.band) == g.inside


def test_unreachable_fraction_exits_3_with_the_bound(tmp_path):
    text = PAIR.replace("c1 = 6.48", "c1 = 20.0").replace("c2 = 7.84", "c2 = 20.0").replace(
        "validation_count = 60", "validation_count = 10")
    path = tmp_path / "stiff.toml"
    path.write_text(text)
    # the bound is under test, not the envelope: without envelope members the infeasible MILP is quick
    r = subprocess.run([sys.executable, "-m", "swarm", "design", str(path), "--out", str(tmp_path), "--no-progress",
                        "--set", "design.envelope_members=0"], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 3, r.stderr
    assert "at most 0% of A move under any allowed field: 90% is out of reach" in r.stdout
    assert "INFEASIBLE" in r.stdout


# --- robust_contrast ----------------------------------------------------------------------

OPT = """[scenario]
name = "rc"
[optimize]
field_class = "triangle"
objective = "robust_contrast"
vary = { c1 = [1, 20], c2 = [1, 20], hi = [0.3, 1.5], lo = [0.0, 1.0] }
fixed = { dbdt = 0.59, l1 = 13.0, l2 = 17.0 }
start = [ { c1 = 6.48, c2 = 7.84, hi = 1.0, lo = 0.45 }, { c1 = 2.4, c2 = 2.76, hi = 0.75, lo = 0.10 } ]
population = 4
generations = 1
[optimize.spread]
members = 8
targets = [10.0, 20.0]
"""


def test_robust_scores_by_hand():
    # two families, four members: V[i, j, m]
    V = np.zeros((1, 2, 2, 4))
    V[0, 0, 0] = [0.40, 0.42, 0.44, 0.46]
    V[0, 0, 1] = [0.01, -0.02, 0.0, 0.0]
    V[0, 1, 1] = [0.30, 0.31, 0.32, 0.33]
    V[0, 1, 0] = [0.0, 0.0, 0.0, 0.05]
    s, c = robust_scores(V, np.ones_like(V, bool), 0.0)  # q = 0: slowest member, largest leak
    assert c[0].tolist() == pytest.approx([0.40 - 0.02, 0.30 - 0.05]) and s[0] == pytest.approx(0.25)
    ok = np.ones_like(V, bool)
    ok[0, 1, 1, 0] = False  # a failed own run counts as a member that does not move
    assert robust_scores(V, ok, 0.0)[0][0] == pytest.approx(-0.05)


def test_robust_contrast_uses_common_random_numbers(tmp_path):
    sc = loads(OPT)
    sp = sc.sections["optimize"]
    x0 = sp.space.x0
    one = evaluate_candidates(sp.space, x0[None], sp.objective, sc.settings, spread=sp.spread)
    two = evaluate_candidates(sp.space, np.stack([x0 + 0.01, x0]), sp.objective, sc.settings, spread=sp.spread)
    assert one.score[0] == two.score[1]  # same members for every candidate, whatever shares the launch
    assert one.score[0] > 0.3 and np.all(one.fractions[0] >= 0.75)
    assert one.runs == 2 * 2 * 8


def test_robust_contrast_writes_a_design_scenario(tmp_path):
    from swarm.workflows.optimize import optimize, write_outputs

    sc = loads(OPT)
    res = optimize(sc, progress=False)
    write_outputs(res, tmp_path, recording=False)
    js = res.to_json()
    assert {"robust_score", "fractions", "params", "matrix", "score"} <= set(js["best"])
    assert len(js["best"]["params"]) == 2 and {"l1", "c1", "hi", "lo", "dbdt"} <= set(js["best"]["params"][0])
    d = load(js["scenario_file"])
    assert [g["spread"] for g in d.raw["swimmers"]] == [{"l": 0.01, "c": 0.03}] * 2
    spec = d.sections["design"]
    assert spec.criterion == "fraction" and spec.targets == {"S1": 10.0, "S2": 20.0}
    assert d.population.size == 200 and d.field is not None


def test_robust_spec_errors():
    with pytest.raises(ScenarioError, match=r"optimize.spread: only for objective = 'robust_contrast'"):
        loads(OPT.replace("robust_contrast", "contrast"))
    with pytest.raises(ScenarioError, match=r"optimize.spread.targets: 1 targets for 2 pairs"):
        loads(OPT.replace("targets = [10.0, 20.0]", "targets = [10.0]"))
    with pytest.raises(ScenarioError, match=r"optimize.spread.quantile: must lie in"):
        loads(OPT.replace("members = 8", "members = 8\nquantile = 0.7"))



# --- robust_share: the smallest share inside the band over the envelope ----------------------

SHARE = OPT.replace('name = "rc"', 'name = "rs"').replace("robust_contrast", "robust_share").replace(
    "[optimize]", "[uncertainty]\nspread = { l = 0.01, c = 0.03 }\n\n[optimize]").replace(
    "members = 8", "members = 8\nrecheck = 12")


def test_share_scores_by_hand():
    from swarm.optimize.share import share_scores

    # one candidate, one case, two families of four members: V[n, case, i, j, m]
    V = np.zeros((1, 1, 2, 2, 4))
    V[0, 0, 0, 0] = [0.5, 0.5, 0.5, 0.6]  # family 1 under waveform 1: 20 % fast for member 4
    V[0, 0, 1, 1] = [0.25, 0.25, 0.26, 0.25]  # family 2 under waveform 2
    V[0, 0, 1, 0] = [0.0, 0.0, 0.0, 0.0]
    V[0, 0, 0, 1] = [0.0, 0.0, 0.0, 0.05]  # family 2 member 4 leaks under waveform 1
    ok = np.ones_like(V, bool)
    s = share_scores(V, ok, [10.0, 20.0], 0.1)
    # medians 0.5 and 0.25: T = (20, 80); member 4 of family 1 moves 12 (20 % off), member 4 of
    # family 2 moves 0.05 * 20 + 0.25 * 80 = 21 (5 % off, inside)
    assert s["durations"][0] == pytest.approx([20.0, 80.0])
    assert s["shares"][0, 0].tolist() == [0.75, 1.0] and s["score"][0] == 0.75
    assert 0.75 < s["fitness"][0] < 0.75 + 0.5 / 4  # the smooth share orders ties, never a whole step
    # whole periods: 20 / 3 -> 7 periods (21), 80 / 30 -> 3 periods (90); family 2 then moves 22.5
    q = share_scores(V, ok, [10.0, 20.0], 0.1, periods=np.array([[3.0, 30.0]]))
    assert q["durations"][0].tolist() == [21.0, 90.0] and q["shares"][0, 0].tolist() == [0.75, 0.0]
    ok[0, 0, 1, 0, 1] = False  # family 1's member 2 fails under waveform 2: outside
    assert share_scores(V, ok, [10.0, 20.0], 0.1)["shares"][0, 0, 0] == 0.5
    V[0, 0, 0, 1] = 1.0  # family 2 now runs faster under waveform 1 than family 1: no positive plan
    assert share_scores(V, np.ones_like(V, bool), [10.0, 20.0], 0.1)["score"][0] == 0.0


def test_played_scales_h_and_its_slew():
    from swarm.addressing.verify import played
    from swarm.fields import Triangle

    f = Triangle(0.9, 0.3, 0.5)
    g = played(f, 1.02, 0.99)
    t = np.linspace(0.0, 2 * g.period, 2001)
    assert np.max(g(t)) == pytest.approx(0.9 * 1.02) and np.min(g(t)) == pytest.approx(0.3 * 1.02)
    assert np.max(np.abs(g.slope(t))) == pytest.approx(0.5 * 1.02 * 0.99)


def test_robust_share_draws_from_the_uncertainty_with_common_random_numbers():
    from swarm.optimize.share import case_factors

    sc = loads(SHARE.replace("spread = { l = 0.01, c = 0.03 }",
                             "spread = { l = 0.01, c = 0.03 }\nshared = [[\"l1\", \"l2\"]]\nfield = { amplitude = 0.03 }"))
    sp = sc.sections["optimize"]
    assert sp.spread.given is sc.uncertainty
    cases, set_of, sets = case_factors(sp.spread, 2)
    names = [c.name for c in cases]
    assert names == ["as designed", "1.5 x spread", "correlated", "bead gap", "field +3 %", "field -3 %"]
    assert "second play" not in names  # left to the design's certificate
    base = sets[set_of[0]]
    assert np.array_equal(base["l1"], base["l2"])  # shared draw
    assert base["l1"].shape == (2, 8) and "g1" not in base
    assert np.allclose(sets[set_of[1]]["c1"] - 1, 1.5 * (base["c1"] - 1))  # the envelope's scale, same draws
    assert "g1" in sets[set_of[3]] and set_of[4] == set_of[5] == set_of[0]  # field cases: the designed members
    x0 = sp.space.x0
    one = evaluate_candidates(sp.space, x0[None], sp.objective, sc.settings, spread=sp.spread)
    two = evaluate_candidates(sp.space, np.stack([x0 + 0.01, x0]), sp.objective, sc.settings, spread=sp.spread)
    assert one.score[0] == two.score[1] and one.fitness[0] == two.fitness[1]
    assert one.runs == 6 * 2 * 2 * 8 and one.shares.shape == (1, 6, 2)
    assert one.score[0] == one.shares[0].min() and 0.5 <= one.score[0] <= 1.0


def test_robust_share_spread_comes_from_one_place():
    with pytest.raises(ScenarioError, match=r"optimize.spread.l: the spread comes from \[uncertainty\]"):
        loads(SHARE.replace("members = 8", "members = 8\nl = 0.02"))
    sc = loads(SHARE.replace("[uncertainty]\nspread = { l = 0.01, c = 0.03 }\n", ""))
    assert sc.sections["optimize"].spread.uncertainty.spread == {"l1": 0.01, "l2": 0.01, "c1": 0.03, "c2": 0.03}


def test_robust_share_rechecks_on_fresh_members_and_writes_the_uncertainty(tmp_path):
    from swarm.optimize.share import evaluate_share
    from swarm.workflows.optimize import optimize, write_outputs

    sc = loads(SHARE)
    res = optimize(sc, progress=False)
    r = res.recheck
    assert r["members"] == 12 and r["kept"] in ("best", "start")
    sp = sc.sections["optimize"]
    fresh = evaluate_share(sp.space, np.stack([res.best.u, sp.space.x0]), sc.settings, sp.penalty, sp.spread,
                           fresh=True)
    assert fresh.score[0] >= fresh.score[1]  # never worse than its start on fresh members
    assert fresh.score[0] == pytest.approx(r["best"] if r["kept"] == "best" else r["start"])
    text = res.text()
    assert "re-checked on 12 fresh members per family and case" in text and "bead gap" in text
    from swarm.optimize.objective import get
    from swarm.outputs.recording.optimize import _summary  # the recording's summary tab says the same

    tab = _summary(res, get("robust_share").recording_tab(res, res.to_json()))
    assert "re-checked on 12 fresh members per family and case" in tab and "| bead gap |" in tab
    write_outputs(res, tmp_path, recording=False)
    js = res.to_json()
    assert js["best"]["recheck"] == r and set(js["best"]["shares"]) == set(r["shares"])
    assert "l" not in js["best"]["spread"] and js["best"]["spread"]["uncertainty"]["spread"]["c1"] == 0.03
    d = load(js["scenario_file"])
    assert d.raw["uncertainty"] == {"spread": {"l": 0.01, "c": 0.03}}
    assert all("spread" not in g for g in d.raw["swimmers"])
    assert d.sections["design"].criterion == "fraction" and d.population.size == 200


# --- long runs (python -m pytest -m slow tests/test_robust_design.py) ------------------------


@pytest.mark.slow
@pytest.mark.parametrize("name, share, passes", [("design-robust-2", 0.95, True), ("design-robust-3", 0.9, True),
                                                 ("design-robust-4", 0.9, True)])
def test_shipped_robust_designs_hold_in_every_stress_case_or_exit_3(tmp_path, name, share, passes):
    # acceptance: every family >= share of 1,000 fresh members inside +-10 % in every stress case
    # (from rest, second play included), or exit 3 naming the failing cases and the bound
    d = run_design(load(ROOT / "scenarios" / f"{name}.toml"), out_dir=str(tmp_path), progress=False)
    c = d.certificate
    assert c.start == "rest" and "second play" in [x.name for x in c.cases]
    for v in c.results:
        assert all(g.members == 1000 for g in v.groups)
    assert d.spec.fraction == share
    assert c.passed == passes  # what the robust design page reports for the shipped file
    if c.passed:
        assert min(c.worst().values()) >= share and d.outcome in ("ok", "missed")
    else:
        assert d.outcome == "infeasible" and "STRESS:" in d.text()
        assert all(f"'{case}' ({g} {100 * s:.1f}%)" in d.text() for case, g, s in c.failures())


@pytest.mark.slow
def test_shipped_paper_pair_at_spread_is_reported_infeasible(tmp_path):
    d = run_design(load(ROOT / "scenarios" / "design-paper-spread.toml"), out_dir=str(tmp_path), progress=False)
    assert d.outcome == "infeasible"
    assert min(d.result.closest_fractions.values()) < 0.95
    assert "add these waveforms to design.waveforms" in d.text()


@pytest.mark.slow
def test_robust_search_improves_on_its_start(tmp_path):
    from swarm.workflows.optimize import optimize

    sc = load(ROOT / "scenarios" / "optimize-robust-2.toml")
    res = optimize(sc, generations=6, progress=False)
    sp = sc.sections["optimize"]
    start = evaluate_candidates(sp.space, sp.space.x0[None], sp.objective, sc.settings, spread=sp.spread)
    assert res.best.score > start.score[0] > 0.3


def test_what_the_milp_solver_prints_is_silenced():
    # HiGHS prints some diagnostics from C straight to file descriptor 1 whatever its options
    # (`HighsMipSolverData::...`): neither the results on stdout nor the errors on stderr show them
    code = ("import os, sys\nfrom swarm.addressing.milp import silenced_stdout\n"
            "with silenced_stdout():\n    os.write(1, b'solver noise\\n')\n    print('inside')\n"
            "    print('an error', file=sys.stderr)\nprint('result')\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout == "result\n"
    assert r.stderr == "an error\n"


def test_robust_share_with_only_a_field_error():
    # no spread at all: every member is the nominal design; the field cases still judge it
    sc = loads(SHARE.replace("spread = { l = 0.01, c = 0.03 }", "field = { amplitude = 0.02 }"))
    sp = sc.sections["optimize"]
    ev = evaluate_candidates(sp.space, sp.space.x0[None], sp.objective, sc.settings, spread=sp.spread)
    assert ev.cases == ["as designed", "1.5 x spread", "correlated", "bead gap", "field +2 %", "field -2 %"]
    assert ev.feasible[0] and set(np.unique(ev.shares[0, [0, 1, 2]])) <= {0.0, 1.0}  # one design: all or none


def test_the_start_is_kept_when_it_does_better_on_fresh_members():
    from swarm.optimize.objectives.robust_share import recheck
    from swarm.workflows.optimize import optimize

    sc = loads(SHARE)
    sp = sc.sections["optimize"]
    res = optimize(sc, progress=False)
    start = evaluate_candidates(sp.space, sp.space.x0[None], sp.objective, sc.settings, spread=sp.spread)
    # a best from generation 0 that does worse than the start: two equal pairs (no selective plan)
    k = sp.space.d
    assert len(sp.space.x0) == 2 * k
    bad = np.concatenate([sp.space.x0[:k], sp.space.x0[:k]])
    worse = evaluate_candidates(sp.space, bad[None], sp.objective, sc.settings, spread=sp.spread)
    assert worse.score[0] < start.score[0]
    res.best.u, res.best.generation, res.best.score = bad, 0, float(worse.score[0])
    recheck(res, start)
    assert res.recheck["kept"] == "start" and res.recheck["start"] > res.recheck["best"]
    assert res.best.generation == -1 and res.best.score == start.score[0]
    assert np.array_equal(res.best.u, sp.space.clip(sp.space.x0)[0][0])


def test_a_robust_share_generation_too_large_is_refused_at_load():
    # every case x family x waveform x member of every candidate is one swimmer of the launch
    with pytest.raises(ScenarioError, match=r"^optimize.population: one generation's swimmers .*would need"):
        loads(SHARE.replace("members = 8", "members = 4000000"))
    sc = loads(SHARE.replace("members = 8", "members = 400"))  # 4 x 2 x 400 x 6 cases x 2: fine
    assert sc.sections["optimize"].spread.members == 400


def test_robust_contrast_reports_fractions_of_fresh_members_with_their_interval():
    """The fractions reported were those of the search's own members, which chose the design
    (95.8 % reported where 84.9 % of fresh members behave): now they are measured on
    `recheck` fresh members per family, with a 95 % interval, each figure with its count."""
    from swarm.addressing.validate import wilson
    from swarm.workflows.optimize import optimize

    sc = loads(OPT.replace("members = 8", "members = 8\nrecheck = 40"))
    sp = sc.sections["optimize"]
    res = optimize(sc, progress=False)
    r = res.recheck
    assert r["members"] == 40 and r["kept"] in ("best", "start")
    fresh = evaluate_candidates(sp.space, np.stack([res.best.u, sp.space.x0]), sp.objective, sc.settings,
                                spread=sp.spread, fresh=True)
    assert fresh.members == 40 and fresh.runs == 2 * 2 * 2 * 40
    kept = fresh.fractions[0 if r["kept"] == "best" else 1]
    assert [r["fractions"][f"S{j + 1}"] for j in range(2)] == kept.tolist()
    assert r["intervals"]["S1"] == list(wilson(round(kept[0] * 40), 40))
    searched = evaluate_candidates(sp.space, res.best.u[None], sp.objective, sc.settings, spread=sp.spread)
    js = res.to_json()["best"]
    assert js["fractions"] == r["fractions"] and js["recheck"] == r
    assert js["search_fractions"] == {f"S{j + 1}": float(x) for j, x in enumerate(searched.fractions[0])}
    text = res.text()
    assert "re-checked on 40 fresh members per family" in text and "(of 40 per family, 95 % interval)" in text
    assert "on the search's 8 members per family" in text and "(of 8 per family, which chose the design)" in text
