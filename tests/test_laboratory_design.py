"""Design and certificates with the laboratory's physics: the wall height's and the
temperature's stress cases, noisy verification rounds and certificates with common random
numbers (one member meets the same noise under every candidate and in every case), their replay
by `swarm run`, the noise's advice, robust_share on the floor and under noise."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from swarm.addressing.library import library, triangle
from swarm.addressing.stress import Case, default_cases, parse_case
from swarm.addressing.verify import Segment, build_schedule, evaluate
from swarm.engine.noise import Noise, noise_step, noisy_simulate
from swarm.errors import ScenarioError
from swarm.physics.diffusion import centre_diffusion, noise_share, noise_spread, target_scale
from swarm.population import Population
from swarm.scenario import loads
from swarm.scenario.environment import parse_environment
from swarm.scenario.uncertainty import parse_uncertainty
from swarm.units import DEFAULT_UNITS

from test_robust_design import PAIR, designed

LIB = library([triangle(1.0, 0.45, 0.59), triangle(0.75, 0.10, 0.59)])
SEGS = [Segment(0, 3), Segment(1, 2)]
POP = Population([13.2, 13.0], [17.0, 17.0], [6.48, 2.4], [7.84, 2.76], height=2.0)
KT = DEFAULT_UNITS.kT(295.0)
FLOOR = (PAIR.replace("count=24", "count=6").replace("count = 24", "count = 6")
         .replace("validation_count = 60", "validation_count = 12").replace("bound_members = 6", "bound = false")
         + "envelope_members = 4\n\n[environment]\ntemperature = 295.0\nwall = { height = 2.0 }\nseed = 3\n"
         + "max_motion = 0.03\n")  # noisy steps refined at the collapses: every run of the design must take them


def test_a_schedule_strokes_at_its_shortest_waveform_and_the_noisy_step_follows():
    s = build_schedule(LIB, SEGS, "rest")
    assert min(LIB.periods) <= s.stroke <= max(LIB.periods)  # its typical waveform, not a short join
    assert build_schedule(LIB, [Segment(0, 5)], "collapsed").stroke == pytest.approx(LIB[0].period)
    dt = noise_step([s], 2 * s.duration, 800)
    assert s.duration / dt == pytest.approx(round(s.duration / dt))  # whole steps per period of the schedule
    assert dt <= s.stroke / 800 and dt > 0.99 * s.stroke / 800
    assert LIB[0].field.stroke == LIB[0].period


def test_noise_streams_key_each_swimmer_and_samples_land_on_steps():
    pop = Population([13.2] * 3, [17.0] * 3, [6.48] * 3, [7.84] * 3)
    f = LIB[0].field
    a = noisy_simulate(pop, f, 0.0, f.period, KT, seed=4, samples=5)
    same = noisy_simulate(pop, f, 0.0, f.period, KT, seed=4, samples=5, streams=[1, 1, 2])
    assert np.array_equal(same.x[:, 0], same.x[:, 1])  # one stream, one path
    assert np.array_equal(same.x[:, 1], a.x[:, 1]) and np.array_equal(same.x[:, 2], a.x[:, 2])  # default: the index
    assert not np.allclose(a.x[-1, 0], a.x[-1, 1])
    ts = [0.0, 0.3, 0.3, 1.01, f.period]  # any times, repeated ones too: each at its nearest step
    b = noisy_simulate(pop, f, 0.0, f.period, KT, seed=4, samples=ts)
    assert np.allclose(b.t, ts, atol=b.dt / 2 + 1e-12) and np.array_equal(b.x[1], b.x[2])
    assert np.array_equal(b.x[-1], a.x[-1])  # the same steps whatever is sampled
    with pytest.raises(ValueError, match="samples: the sample times"):
        noisy_simulate(pop, f, 0.0, f.period, KT, samples=[0.5, 0.2])
    with pytest.raises(ValueError, match="streams: must be 3 whole numbers"):
        noisy_simulate(pop, f, 0.0, f.period, KT, streams=[0, 1])


def test_noisy_verification_gives_every_candidate_the_same_noise():
    noise = Noise(KT, seed=7)
    o1, o2 = evaluate(POP, LIB, [SEGS, SEGS], start="rest", noise=noise)
    assert np.array_equal(o1.displacement, o2.displacement)  # common random numbers
    quiet = evaluate(POP, LIB, [SEGS], start="rest")[0]
    assert not np.allclose(o1.displacement, quiet.displacement, atol=1e-3)
    s = build_schedule(LIB, SEGS, "rest")  # what `swarm run` of the schedule gives, stream by stream
    tr = noisy_simulate(POP[::-1], s, 0.0, s.duration, KT, seed=7, samples=2, x0=POP[::-1].rest_positions(),
                        streams=[1, 0])
    assert np.allclose(tr.centre[-1] - tr.centre[0], o1.displacement[::-1], atol=1e-12)


def test_the_wall_and_temperature_cases_follow_the_environment_and_their_errors():
    env = parse_environment({"temperature": 300.0, "wall": {"height": 1.6}})
    names = [c.name for c in default_cases(None, env, walled=True)]
    assert {"wall +0.2 a", "wall -0.2 a", "temperature +5 K"} <= set(names)
    u = parse_uncertainty({"spread": {"l": 0.01}, "environment": {"temperature": 8.0, "height": 0.1}})
    cases = {c.name: c for c in default_cases(u, env, walled=True)}
    assert cases["wall -0.1 a"].height == -0.1 and cases["temperature +8 K"].temperature == 8.0
    assert not any("wall" in n or "temperature" in n for n in (c.name for c in default_cases(u)))
    low = cases["wall -0.1 a"].placed(POP)
    assert np.allclose(low.height, 1.9) and np.array_equal(low.l1, POP.l1)
    assert np.isinf(Case("x", height=0.5).placed(Population([13.2], [17.0], [6.48], [7.84])).height).all()
    with pytest.raises(ScenarioError, match="lowers member 0 to a height of 0.9"):
        Case("deep", height=-1.1, where="design.stress[0]").placed(POP)
    sets = cases["wall +0.1 a"].replay_sets([], env, {1: 2.5})
    assert "--set environment.wall.height=1.7" in sets and "--set swimmers[1].height=2.6" in sets
    assert cases["temperature +8 K"].replay_sets([], env) == ["--set environment.temperature=308"]
    c = parse_case({"name": "hot", "temperature": 20, "height": -0.3}, "design.stress[0]")
    assert (c.temperature, c.height) == (20.0, -0.3)
    with pytest.raises(ScenarioError, match=r"uncertainty.environment.height: must be the wall height's error"):
        parse_uncertainty({"environment": {"height": -1}})


@pytest.mark.parametrize("case, msg", [
    ('{ name = "lower", height = -0.2 }', "design.stress[0].height: the swimmers are on no wall"),
    ('{ name = "cold", temperature = -10 }', "design.stress[0].temperature: -10 K takes the environment's 0 K below 0"),
])
def test_laboratory_cases_that_cannot_be_played_are_refused_at_load(case, msg):
    text = PAIR.replace("[design]", f"[design]\nstress = [ {case} ]")
    with pytest.raises(ScenarioError, match=msg.replace("[", r"\[").replace("]", r"\]")):
        loads(text)


@pytest.fixture(scope="module")
def floor(tmp_path_factory):
    return designed(tmp_path_factory, "floor", FLOOR)


def test_a_floor_design_under_noise_reproduces_and_certifies_every_laboratory_case(floor):
    d, out = floor
    rep = d.report()
    assert rep["reproduced_max_diff"] == 0.0  # the written scenario (its [environment] kept) replays the design
    designed_text = (out / "robust-pair-designed.toml").read_text()
    assert "[environment]" in designed_text and "temperature = 295.0" in designed_text
    assert "max_motion = 0.03" in designed_text
    names = [c.name for c in d.certificate.cases]
    assert {"wall +0.2 a", "wall -0.2 a", "temperature +5 K"} <= set(names)
    assert "thermal noise at 295 K (noise seed 500" in d.certificate.text()[0] and "2 a above the floor" in \
        d.certificate.text()[0]
    assert rep["certificate"]["noise_seed"] == 500 and rep["certificate"]["temperature"] == 295.0


@pytest.mark.parametrize("case", ["as designed", "wall -0.2 a", "temperature +5 K"])
def test_swarm_run_replays_a_noisy_case_exactly(floor, tmp_path, case):
    d, out = floor
    c = d.certificate
    k = [x.name for x in c.cases].index(case)
    line = next(x for x in d.text().splitlines() if x.startswith(f"  replay '{case}'")
                or (case == "as designed" and x.startswith("  replay: ")))
    assert "--set environment.seed=500" in line
    args = line.split("swarm run ", 1)[1].split(" (")[0].split()
    cmd = [sys.executable, "-m", "swarm", "run", *args, "--json", "--no-progress", "--set", "output={}"]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, check=True)
    disp = np.array([s["displacement"] for s in json.loads(r.stdout)["swimmers"]])
    assert np.allclose(disp, c.results[k].displacement, atol=1e-9)


def test_the_noise_advice_says_how_much_farther_a_target_must_be():
    band, sd = 1.0, 0.68
    k = target_scale(band, sd, 0.95)
    assert noise_share(k * band, np.sqrt(k) * sd) == pytest.approx(0.95, abs=1e-9)  # band ~ t, noise ~ sqrt(t)
    assert target_scale(3.0, 0.5, 0.95) == 1.0
    D = centre_diffusion(15.0, 15.0, KT, order=3)  # Kirkwood's rod at spacing 15
    assert D == pytest.approx(DEFAULT_UNITS.diffusion(295.0) / 3 * (1 + 2.5 / 15 - 17 / (12 * 15**3)), rel=1e-12)
    assert centre_diffusion(15.0, 15.0, KT, height=1.5) < 0.8 * centre_diffusion(15.0, 15.0, KT)  # the floor slows it
    assert noise_spread(D, 100.0) == pytest.approx(np.sqrt(200 * D))


def test_the_noise_advice_appears_when_the_noise_fills_a_band(floor):
    d, _ = floor
    lines = d.noise_lines()
    for line in lines:
        assert line.startswith("NOISE: ") and "farther" in line
    t = d.result.final.duration
    sd = noise_spread(centre_diffusion(13.2, 17.0, KT, 2.0), t)
    expect = noise_share(d.result.bands["A"], sd) < 0.92
    assert any(x.startswith("NOISE: A:") for x in lines) == expect


def test_robust_share_scores_members_on_the_wall_and_under_noise():
    from swarm.optimize.share import share_scores, steady_cases

    from pathlib import Path

    shipped = Path(__file__).parents[1] / "scenarios" / "optimize-robust-2.toml"
    text = shipped.read_text() + "\n[environment]\ntemperature = 295.0\nwall = { height = 1.5 }\n"
    sp = loads(text).sections["optimize"].spread
    assert sp.kT == pytest.approx(KT) and sp.height == 1.5
    assert {"wall +0.2 a", "wall -0.2 a"} <= {c.name for c in steady_cases(sp)}
    assert "1.5 a above the floor, thermal noise" in sp.describe()
    V = np.zeros((1, 1, 2, 2, 50))
    V[0, 0, 0, 0], V[0, 0, 1, 1] = 0.5, 0.5
    ok = np.ones_like(V, bool)
    quiet = share_scores(V, ok, [10.0, 20.0], 0.1)
    xi = np.random.default_rng(0).standard_normal((1, 1, 2, 50))
    noisy = share_scores(V, ok, [10.0, 20.0], 0.1, noise=0.4 * xi)
    assert quiet["score"][0] == 1.0 and noisy["score"][0] < 1.0
    with pytest.raises(ScenarioError, match="environment.wall.height: the stress case 'wall -0.2 a' puts the members"):
        loads(text.replace("height = 1.5", "height = 1.1"))


def test_a_floor_co_design_writes_its_floor_and_noise_into_every_scenario(tmp_path):
    from test_robust_design import SHARE
    from swarm.workflows.optimize import optimize, write_outputs

    sc = loads(SHARE + "\n[environment]\ntemperature = 295.0\nwall = { height = 2.0 }\n")
    assert sc.sections["optimize"].spread.height == 2.0
    res = optimize(sc, progress=False, generations=1)
    write_outputs(res, tmp_path, recording=False)  # the written files replayed without noise: the scored velocities
    own = np.diag(res.reproduced)  # each family under its waveform: the nominal design near its members' median
    assert np.allclose(own, np.diag(res.best.matrix), rtol=0.01)
    for path in tmp_path.glob("*.toml"):
        d = loads(path.read_text())
        assert d.environment.temperature == 295.0 and d.environment.wall_height == 2.0, path.name


@pytest.mark.parametrize("value, msg", [(1.5, "environment.max_motion: must be 0 (fixed steps) or a share of the "
                                              "shape in (0, 1), got 1.5"),
                                        (-0.1, "environment.max_motion"), ("0.1", "a quoted number")])
def test_a_bad_max_motion_is_refused_naming_the_key(value, msg):
    with pytest.raises(ScenarioError, match=re.escape(msg)):
        parse_environment({"temperature": 295.0, "max_motion": value})
    assert parse_environment({"temperature": 295.0, "max_motion": 0.02}).noise(DEFAULT_UNITS).max_motion == 0.02
