"""swarm control: the closed-loop controller, its line protocol and the simulated loop.

Small and fast: two families of identical members (no spread), K = 2 waveforms of
design-robust-2, rounds of 6 periods, no thermal noise unless a test says otherwise."""

import copy
import json
import subprocess
import sys

import numpy as np
import pytest

import swarm.scenario as S
from swarm.addressing.stress import Case
from swarm.control.controller import Controller
from swarm.control.loop import Truth, run_loop, scaled_magnetic
from swarm.control.protocol import ProtocolError, parse
from swarm.control.rounds import commanded, play, turning_points
from swarm.control.setup import build_setup
from swarm.errors import ScenarioError
from swarm.fields import Schedule

SCENARIO = """
[scenario]
name = "control-test"

[solver]
tol = 1e-06
order = 6
device = "cpu"

[[swimmers]]
name = "S1"
l1 = 13.396478965878487
l2 = 17.776268124580383
c1 = 7.74735027551651
c2 = 7.087171912193298
count = 2

[[swimmers]]
name = "S2"
l1 = 13.276729732751846
l2 = 18.167803585529327
c1 = 3.5654712170362473
c2 = 3.678315743803978
count = 2

[design]
waveforms = [
    { kind = "triangle", hi = 1.0365919589996337, lo = 0.3953994810581207, dbdt = 0.59 },
    { kind = "triangle", hi = 0.8580429911613463, lo = 0.2169647067785263, dbdt = 0.59 },
]
targets = { S1 = 10.0, S2 = 20.0 }
tolerance = 0.03
criterion = "fraction"
fraction = 0.95
validate = false
bound = false

[uncertainty]
field = { amplitude = 0.03 }

[control]
round_periods = 6
tracking_error = 0.0
missing = 0.0
members = 2
"""


# the same pair 2 a above a no-slip floor, the floor's height known to +-0.2 a, each family's
# magnetic factor (a fabrication batch) to +-3 %
WALL = SCENARIO.replace("[uncertainty]\nfield = { amplitude = 0.03 }", """[uncertainty]
field = { amplitude = 0.03 }
environment = { height = 0.2 }
batch = { m = 0.03 }

[environment]
wall = { height = 2.0 }""")


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    path = tmp_path_factory.mktemp("control") / "control-test.toml"
    path.write_text(SCENARIO)
    return path


@pytest.fixture(scope="module")
def setup(scenario):
    sc = S.load(scenario)
    return sc, build_setup(sc)


def _loop(setup, gain, closed, pop=None):
    sc, st = setup
    truth = Truth("t", "", sc.population if pop is None else pop, st.member_family, gain=gain)
    return run_loop(st, truth, closed, track_sd=0.0, missing=0.0, seed=1)


def _setup(text, unknowns):
    sc = S.loads(text, [f"control.unknowns={json.dumps(unknowns)}"])
    return sc, build_setup(sc)


def _fields(run):
    return [(m["turning_points"], m["dbdt"], m["clip"]) for m in run.messages if m["type"] == "play"]


@pytest.mark.parametrize("unknowns", [None, ["gain", "height", "magnetic"]])
def test_without_any_error_the_closed_loop_plays_the_open_loop_schedule_exactly(setup, unknowns):
    """No noise, no spread, exact tracking, every unknown at its nominal value: every round
    holds, and the fields sent are the open loop's to the last turning point; with the gain,
    the floor's height and the families' magnetic factors all learned (on the floor) too, each
    estimate's interval holding its nominal value."""
    setup = setup if unknowns is None else _setup(WALL, unknowns)
    open_, closed = _loop(setup, 1.0, False), _loop(setup, 1.0, True)
    assert _fields(closed) == _fields(open_)
    assert len(_fields(closed)) >= 5
    decisions = [m.get("decision") for m in closed.messages[1:] if m["type"] == "play"]
    assert decisions and set(decisions) == {"hold"}
    np.testing.assert_array_equal(closed.displacement, open_.displacement)
    last = closed.messages[-1]["estimate"]
    assert set(last) == {"gain", *(unknowns or [])}
    for e, nominal in [(last["gain"], 1.0)] + ([(last["height"], 0.0)] + [(e, 1.0) for e in last["magnetic"].values()]
                                               if unknowns else []):
        assert e["ci95"][0] <= nominal <= e["ci95"][1], (e, nominal)


def test_a_family_magnetic_factor_is_the_field_gain_played_on_that_family(setup):
    """The dipole forces go as h^2 m_i m_j: every bead of S1 scaled by s under gain 1 moves S1
    as gain s moves S1 as designed (the premise of learning a family's factor as its effective
    gain), and leaves S2 alone."""
    sc, st = setup
    pop, fam = sc.population, st.member_family
    pts = turning_points(st.lib, st.plan0, 0.0)[:31]
    w = st.lib[0].params
    s = 1.037
    x0 = pop.rest_positions()
    scaled = play(scaled_magnetic(pop, fam, 0, s), Schedule(pts, w["dbdt"], w["clip"], periodic=False), x0)[0]
    gained = play(pop, Schedule(pts, w["dbdt"], w["clip"], periodic=False, gain=s), x0)[0]
    nominal = play(pop, Schedule(pts, w["dbdt"], w["clip"], periodic=False), x0)[0]
    np.testing.assert_allclose(scaled[fam == 0], gained[fam == 0], atol=1e-5)
    np.testing.assert_array_equal(scaled[fam == 1], nominal[fam == 1])
    assert np.abs(gained[fam == 0] - nominal[fam == 0]).max() > 1e-2  # the factor matters


def test_a_known_floor_height_offset_is_learned_within_its_interval():
    """The floor 0.13 a lower than the nominal 2 a under every member (between two reference
    heights), noise-free tracking, only the height learned: every 95 % interval holds the
    offset, the last one within +-0.005 a after the 8 rounds; the open loop misses both bands,
    the closed loop, planning at the learned height, holds both."""
    setup = _setup(WALL, ["height"])
    sc, st = setup
    dh = 0.13
    pop = Case("t", height=dh).placed(sc.population)
    closed, open_ = _loop(setup, 1.0, True, pop), _loop(setup, 1.0, False, pop)
    est = [m["estimate"]["height"] for m in closed.messages[1:] if "estimate" in m]
    assert len(est) >= 8
    assert all(e["ci95"][0] <= dh <= e["ci95"][1] for e in est), est
    assert est[-1]["ci95"][1] - est[-1]["ci95"][0] < 0.01 and abs(est[-1]["value"] - dh) < 0.003
    assert est[-1]["value_um"] == pytest.approx(est[-1]["value"] * sc.units.length_um(1.0))
    assert all(s["share"] < st.fraction for s in open_.shares(st, st.member_family))
    assert all(s["share"] >= st.fraction for s in closed.shares(st, st.member_family))


def test_a_known_family_magnetic_factor_is_learned_within_its_interval(setup):
    """S2's beads 2.2 % stronger (between two reference gains), S1's as designed, noise-free
    tracking, the factors learned (prior sd 3 %): every 95 % interval holds each family's
    factor, S2's last one within +-0.01 after the 6 rounds; the closed loop plans S2 at its
    learned effective gain."""
    text = SCENARIO.replace("field = { amplitude = 0.03 }", "field = { amplitude = 0.03 }\nbatch = { m = 0.03 }")
    setup = _setup(text, ["magnetic"])
    sc, st = setup
    truth = {"S1": 1.0, "S2": 1.022}
    closed = _loop(setup, 1.0, True, scaled_magnetic(sc.population, st.member_family, 1, truth["S2"]))
    est = [m["estimate"]["magnetic"] for m in closed.messages[1:] if "estimate" in m]
    assert len(est) >= 6
    for e in est:
        assert all(e[f]["ci95"][0] <= truth[f] <= e[f]["ci95"][1] for f in truth), e
    lo, hi = est[-1]["S2"]["ci95"]
    assert hi - lo < 0.02 and abs(est[-1]["S2"]["value"] - truth["S2"]) < 0.003
    planned = closed.messages[-1]["planned_at"]["gain"]["S2"]
    assert planned == pytest.approx(truth["S2"], abs=0.003)
    assert closed.messages[-1]["estimate"]["gain"] == {"value": 1.0, "ci95": [1.0, 1.0],
                                                        "prior": {"mean": 1.0, "sd": 0.0}, "members": 0}


def test_the_reference_members_play_a_round_while_the_laboratory_does(setup):
    """A command starts the reference members' run through its field at once (on the controller's
    reference thread), before any observation comes back; the decision after the round then
    only waits for what is left of it, and learns exactly what the same runs played after the
    observation would have given."""
    sc, st = setup
    ctl = Controller(st, closed=True)
    x = sc.population.rest_positions()
    seen = {i: (int(f), float(c)) for i, (f, c) in enumerate(zip(st.member_family, x.mean(axis=1)))}
    first = ctl.start(seen)
    assert first["type"] == "play" and len(ctl.ahead) == 1
    ctl.ahead[0].result()  # done with no observation made: it ran while the round would play
    assert ctl.posterior.open is not None and ctl.posterior.steps == []
    late = copy.copy(st.posterior).reset()  # the same field played only after the observation
    late.play(first["turning_points"], first["dbdt"], first["clip"])
    second = ctl.observe(seen)
    late.close()
    np.testing.assert_array_equal(ctl.posterior.steps[0], late.steps[0])
    assert second["type"] == "play" and len(ctl.ahead) == 1  # the next round's run already under way
    ctl.close()


def test_under_thermal_noise_the_reference_members_play_under_it_too(setup):
    """At 295 K the reference members play each commanded field under thermal noise (their
    increments are not the noise-free ones), with noise of their own that every controller of the
    setup draws alike (an experiment is repeatable), keyed apart from the swimmers' noise."""
    sc, st = setup
    hot = S.loads(SCENARIO + "\n[environment]\ntemperature = 295.0\n")
    hst = build_setup(hot)
    assert hst.posterior.noise.kT == pytest.approx(hot.units.kT(295.0))
    assert hst.posterior.noise.seed != hot.environment.seed  # not the swimmers' (the environment's seed + round)
    x = sc.population.rest_positions()
    seen = {i: (int(f), float(c)) for i, (f, c) in enumerate(zip(st.member_family, x.mean(axis=1)))}
    runs = []
    for s_ in (st, hst, hst):
        ctl = Controller(s_, closed=True)
        ctl.start(seen)
        ctl.caught_up()
        runs.append(ctl.posterior.steps[0])
        ctl.close()
    cold, warm, again = runs
    np.testing.assert_array_equal(warm, again)
    assert not np.allclose(warm, cold, atol=1e-6)
    assert np.max(np.abs(warm - cold)) < 1.0  # noise on top of the same stroke, not another motion


def test_a_known_gain_error_is_learned_within_its_interval_and_the_closed_loop_beats_the_open_loop(setup):
    """True gain 1.037 (between two reference gains), noise-free tracking: from the first
    round on, every 95 % interval holds the true gain, the last one within +-0.005; the open
    loop misses S2's band; the closed loop, commanding the field weaker by the learned gain once
    its interval lies above 1, holds both families."""
    sc, st = setup
    truth = 1.037
    closed, open_ = _loop(setup, truth, True), _loop(setup, truth, False)
    intervals = [m["estimate"]["gain"]["ci95"] for m in closed.messages if "estimate" in m]
    assert len(intervals) >= 5
    assert all(lo <= truth <= hi for lo, hi in intervals), intervals
    lo, hi = intervals[-1]
    assert hi - lo < 0.01
    assert abs(closed.messages[-1]["estimate"]["gain"]["value"] - truth) < 0.005
    o, c = open_.shares(st, st.member_family), closed.shares(st, st.member_family)
    assert min(s["share"] for s in o) < st.fraction
    assert all(s["share"] >= st.fraction for s in c)
    last = [m for m in closed.messages if "scale" in m][-1]
    assert last["scale"] == pytest.approx(1 / last["estimate"]["gain"]["value"])
    played = [m for m in closed.messages if m["type"] == "play" and m.get("scale", 1.0) < 1]
    assert played and all(max(m["turning_points"]) < 1 and m["dbdt"] < 0.59 for m in played)


def _tracker(cmd, sc, gain, script):
    """A tracker script: it plays every command on simulated swimmers (true gain `gain`) and
    sends their positions; `script(round, line)` may replace the observation sent."""
    pop, fam = sc.population, np.repeat([0, 1], 2)
    names = ["S1", "S2"]
    x = pop.rest_positions()
    p = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    got = []

    def obs(rnd):
        c = x.mean(axis=1)
        return json.dumps({"type": "observe", "round": rnd, "units": "um",
                           "tracks": [{"id": f"m{i}", "family": names[fam[i]], "x": float(c[i])} for i in range(4)]})

    def send(line):
        if line is not None:
            p.stdin.write(line + "\n")
            p.stdin.flush()

    while True:
        msg = json.loads(p.stdout.readline())
        got.append(msg)
        if msg["type"] == "hello":
            send(script(0, obs(0)))
        elif msg["type"] == "play":
            x = play(pop, commanded(msg, gain), x)[0]
            send(script(msg["round"], obs(msg["round"])))
        elif msg["type"] == "error":
            send(script(-1, obs(got[-2]["round"] if "round" in got[-2] else 0)))
        else:
            break
    p.stdin.close()
    err = p.stderr.read()
    return got, p.wait(timeout=60), err


def _safe(msg):
    """The step an error message asks for keeps the field within the safety limits."""
    nxt = msg["next"]
    if nxt["type"] == "hold":
        return 0 <= nxt["h"] <= 1
    pts = nxt["turning_points"]
    return pts[-1] == 0 and (len(pts) < 2 or not Schedule(pts, nxt["dbdt"], None, periodic=False).violations())


def test_a_scripted_tracker_drives_swarm_control_through_a_whole_experiment(scenario, tmp_path):
    """The real command over pipes: a malformed line and a late observation get an error
    and a safe next step, and the experiment still ends with `done` and a written report."""
    sc = S.load(scenario)
    bad = {1: "this is not JSON", 2: json.dumps({"type": "observe", "round": 1, "tracks": []})}
    sent = set()

    def script(rnd, line):
        if rnd in bad and rnd not in sent:
            sent.add(rnd)
            return bad[rnd]
        return line

    cmd = [sys.executable, "-m", "swarm", "control", str(scenario), "--out", str(tmp_path)]
    got, code, err = _tracker(cmd, sc, 1.0, script)
    assert code == 0, err
    types = [m["type"] for m in got]
    assert types[0] == "hello" and types[-1] == "done"
    errors = [m for m in got if m["type"] == "error"]
    assert len(errors) == 2
    assert "not JSON" in errors[0]["error"] and "late observation of round 1" in errors[1]["error"]
    assert all(_safe(m) for m in errors)
    plays = [m for m in got if m["type"] == "play"]
    for m in plays:
        assert not Schedule(m["turning_points"], m["dbdt"], m["clip"], periodic=False).violations()
        assert m["duration_s"] == pytest.approx(m["duration"] * sc.units.time_s(1.0))
    report = json.loads((tmp_path / "control-test-control.json").read_text())
    assert report["outcome"] == "done"
    assert sum("in" in r for r in report["messages"]) == len(plays) + 1 + 2
    assert "field gain" in err
    from swarm.outputs.recording.reader import read_recording

    rec = read_recording(tmp_path / "control-test-control.rrd")
    assert rec.complete
    gains = rec.column("/experiment/gain", "Scalars:scalars").stacked().ravel()
    assert gains.size == len(plays) and gains[-1] == pytest.approx(got[-1]["estimate"]["gain"]["value"])


def test_a_missing_observation_gets_the_safe_step_and_the_end_of_input_stops(scenario, tmp_path):
    """No observation within control.timeout_s: the field is ramped to 0 at the slew rate;
    then the input ends: the safe step again, exit code 4."""
    cmd = [sys.executable, "-m", "swarm", "control", str(scenario), "--out", str(tmp_path),
           "--set", "control.timeout_s=0.5"]
    p = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert json.loads(p.stdout.readline())["type"] == "hello"
    p.stdin.write(json.dumps({"type": "observe", "round": 0, "tracks": [{"id": 1, "family": "S1", "x": 0.0}]}) + "\n")
    p.stdin.flush()
    first = json.loads(p.stdout.readline())
    assert first["type"] == "play" and first["round"] == 1
    late = json.loads(p.stdout.readline())  # nothing sent: the timeout's message
    assert late["type"] == "error" and "no observation of round 1" in late["error"]
    assert late["next"]["type"] == "safe" and late["next"]["turning_points"] == [first["turning_points"][-1], 0.0]
    assert _safe(late)
    p.stdin.close()
    end = json.loads(p.stdout.readline())
    assert end["type"] == "error" and "input ended" in end["error"] and _safe(end)
    assert p.wait(timeout=60) == 4


@pytest.mark.parametrize("line, why", [
    ("[1, 2]", "expected an object"),
    ('{"type": "observe", "round": 3, "tracks": []}', "round 3, but round 2"),
    ('{"type": "observe", "round": 2, "tracks": [{"id": 1, "family": "S3", "x": 1}]}', "'S3' is no family"),
    ('{"type": "observe", "round": 2, "tracks": [{"id": 1, "family": "S1", "x": NaN}]}', "finite number"),
    ('{"type": "observe", "round": 2, "tracks": [{"id": 1, "family": "S1", "x": 1}, '
     '{"id": 1, "family": "S2", "x": 2}]}', "tracked twice"),
    ('{"type": "observe", "round": 2, "units": "mm", "tracks": []}', "units"),
])
def test_malformed_observations_are_refused_with_a_clear_message(line, why):
    with pytest.raises(ProtocolError, match=why):
        parse(line, 2, ["S1", "S2"])


def test_observations_convert_micrometres_and_skip_untargeted_groups():
    line = json.dumps({"type": "observe", "round": 0, "tracks": [{"id": "a", "family": "S2", "x": 3.0},
                                                                 {"id": "b", "family": "free", "x": 1.0}]})
    assert parse(line, 0, ["S1", "S2"], others=["free"], um_per_a=1.5) == {"a": (1, 2.0)}


@pytest.mark.parametrize("override, why", [
    ('control.unknowns=["wall"]', r"control.unknowns\[0\]: must be one of 'gain', 'height', 'magnetic', got 'wall'"),
    ("uncertainty.batch.m=0.5", r"uncertainty.batch.m: must be the relative sd of a family's common magnetic factor"),
    ("uncertainty.batch.m=-0.1", r"uncertainty.batch.m: must be"),
    ("uncertainty.batch.l=0.1", r"uncertainty.batch.l: unknown key"),
    ("control.round_periods=0", "control.round_periods: must be >= 1"),
    ("control.missing=1.0", r"control.missing: must lie in \[0, 1\)"),
    ("control.rounds=3", "control.rounds: unknown key"),
])
def test_control_section_errors_name_the_key(override, why):
    with pytest.raises(ScenarioError, match=why):
        S.loads(SCENARIO, [override])


@pytest.mark.parametrize("text, unknowns, why", [
    (SCENARIO, ["height"], r"control.unknowns: 'height' is the wall height, and S1 swims without a wall"),
    (SCENARIO, ["gain", "magnetic"], r"uncertainty.batch.m: missing; control.unknowns 'magnetic' needs the prior sd"),
    (WALL.replace("height = 2.0", "height = 1.25"), ["height"], r"control.unknowns: 'height' on a floor at 1.25 a"),
])
def test_an_unknown_that_cannot_be_learned_is_refused_naming_the_key(text, unknowns, why):
    with pytest.raises(ScenarioError, match=why):
        _setup(text, unknowns)


def test_the_controller_needs_a_design_section():
    text = SCENARIO.split("[design]")[0] + "[field]\nkind = \"triangle\"\nhi = 1.0\nlo = 0.5\ndbdt = 0.59\n" \
        + "\n[control]\n"
    with pytest.raises(ScenarioError, match="design: missing"):
        build_setup(S.loads(text))


def test_the_simulated_loop_compares_open_and_closed_on_the_same_truths(scenario):
    """swarm control --simulate on two truths of the stress set: the report holds both loops'
    shares with intervals per family, and where the open loop fails (the field +4 %) the
    closed loop holds the requested share."""
    from swarm.workflows.control import run_simulated

    sc = S.load(scenario, ["control.members=3", "uncertainty.field.amplitude=0.04",
                           'control.cases=["as designed", "field +4 %"]'])
    r = run_simulated(sc, write=False)
    rows = {c["name"]: c for c in r.cases}
    assert set(rows) == {"as designed", "field +4 %"}
    for c in rows.values():
        for loop in ("open", "closed"):
            assert [s["family"] for s in c[loop]] == ["S1", "S2"]
            assert all(0 <= s["ci95"][0] <= s["share"] <= s["ci95"][1] <= 1 for s in c[loop])
    assert rows["as designed"]["schedule"]["open"] == rows["as designed"]["schedule"]["closed"]
    assert r.failed_open(rows["field +4 %"]) and r.held_closed(rows["field +4 %"])
    assert r.to_json()["closed_loop_holds_where_open_fails"]
    assert "field +4 %" in r.text()


def test_the_simulated_loop_plays_a_hidden_family_factor_and_reports_every_estimate_beside_its_truth(tmp_path):
    """--simulate with the families' factors declared unknown: one more truth per family (its
    beads 1 + the batch sd), the report and the summary give per unknown the truth, the
    estimate and its interval, and the recording plots each estimate with its interval."""
    from swarm.outputs.recording.reader import read_recording
    from swarm.workflows.control import run_simulated

    text = SCENARIO.replace("field = { amplitude = 0.03 }", "field = { amplitude = 0.03 }\nbatch = { m = 0.03 }")
    sc = S.loads(text, ['control.unknowns=["gain", "magnetic"]', 'control.cases=["S2 magnetic +3 %"]'])
    r = run_simulated(sc, out_dir=str(tmp_path))
    (row,) = r.cases
    assert row["truth"] == {"gain": 1.0, "magnetic": {"S1": 1.0, "S2": 1.03}}
    est = row["estimate"]
    assert set(est) == {"gain", "magnetic"} and set(est["magnetic"]) == {"S1", "S2"}
    assert "S2 magnetic 1.0300: est" in r.text() and "field gain 1.0000: est" in r.text()
    planned = row["messages"][-1]["planned_at"]["gain"]
    assert planned["S2"] > planned["S1"]  # the data tell the effective gains apart, g s_f
    rec = read_recording(tmp_path / "control-test-control-simulated.rrd")
    for entity in ("gain", "magnetic/S1", "magnetic/S2/ci95_hi"):
        col = rec.column(f"/S2_magnetic__3__/{entity}", "Scalars:scalars").stacked().ravel()
        assert col.size == sum("estimate" in m for m in row["messages"])
    last = est["magnetic"]["S2"]
    assert rec.column("/S2_magnetic__3__/magnetic/S2", "Scalars:scalars").stacked().ravel()[-1] == \
        pytest.approx(last["value"])


def test_the_laboratory_wait_counts_only_what_the_round_does_not_cover():
    """After a round the laboratory waits for what is left of the reference's runs (they start as
    the round is sent, so a round's duration covers them) plus the decision's own work after the
    observation; a safe step's observation is not a round's."""
    from swarm.workflows.control import laboratory_wait

    msgs = [{"type": "play", "duration": 10.0},  # 0.5 s in the laboratory at tau = 0.05 s
            {"type": "play", "duration": 10.0, "decide_s": 0.9, "wait_s": 0.6, "reference_s": 0.8},
            {"type": "safe", "duration": 2.0},
            {"type": "play", "duration": 10.0, "decide_s": 0.2, "wait_s": 0.0, "reference_s": 0.1}]
    w = laboratory_wait(msgs, 0.05)
    assert w["reference_s"] == [0.8] and w["plan_s"] == [pytest.approx(0.3)]
    assert w["lab_wait_s"] == [pytest.approx(0.3 + 0.3)]
    assert laboratory_wait([{"type": "play", "duration": 1.0}], 0.05) == {}


def test_an_experiment_stops_after_its_rounds_however_the_plans_go(setup):
    """Members that never move (a tracker reporting the start over and over) keep every plan
    short of its targets, so every round re-plans; the experiment still ends, after the
    setup's max_rounds rounds, with the decision saying so."""
    sc, st = setup
    ctl = Controller(st, closed=True)
    x = sc.population.rest_positions()
    seen = {i: (int(f), float(c)) for i, (f, c) in enumerate(zip(st.member_family, x.mean(axis=1)))}
    msgs = [ctl.start(seen)]
    while msgs[-1]["type"] == "play" and len(msgs) < 10 * st.max_rounds:
        msgs.append(ctl.observe(seen))
    assert msgs[-1]["type"] == "done" and msgs[-1]["rounds"] == st.max_rounds
    assert msgs[-1]["decision"] == f"stop: {st.max_rounds} rounds played"
    assert sum(m.get("decision") == "re-plan" for m in msgs) >= 1
