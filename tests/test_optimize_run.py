"""Short optimization runs: improvement from the issue's start, reproducibility with a
fixed seed, one engine launch per generation, early stopping, the outputs of `swarm
optimize` (scenario file that `swarm run` reproduces, history, recording). The full
acceptance runs are marked slow."""

import json

import numpy as np
import pytest

import swarm.optimize.evaluation as evaluation
from swarm.cli import main
from swarm.optimize import evaluate_candidates, search
from swarm.workflows.optimize import optimize, write_outputs
from swarm.optimize.record import read_history
from swarm.scenario import load, shipped_dir

SC = shipped_dir()
SHORT = dict(generations=6, population=10)


@pytest.fixture(scope="module")
def triangle():
    return load(SC / "optimize-triangle.toml")


@pytest.fixture(scope="module")
def short_run(triangle):
    return optimize(triangle, seed=0, progress=False, **SHORT)


def test_short_run_improves_on_the_start(triangle, short_run):
    space = triangle.sections["optimize"].space
    start = evaluate_candidates(space, space.x0[None]).score[0]
    r = short_run
    assert r.generations == 6 and r.evaluations == 60 and r.search.stop == "generations"
    assert r.best.score > start + 0.05, (start, r.best.score)
    best = [rec.best for rec in r.records]
    assert np.all(np.diff(best) >= 0) and best[-1] == r.best.score
    assert all(rec.feasible > 0 for rec in r.records)


def test_the_repr_is_one_line_of_the_search_and_its_best(short_run):
    text = repr(short_run)
    assert "\n" not in text and len(text) < 600 and "array(" not in text and "Tableau" not in text
    assert text.startswith(f"OptimizeResult(velocity over triangle fields, K = 1: best score {short_run.best.score:.6g} "
                           f"in generation {short_run.best.generation} of 6 (60 evaluations, stop 'generations'")
    assert f"l1 = {short_run.best.pairs[0]['swimmer']['l1']:.6g}" in text and "records: 6 generations" in text


def test_same_seed_repeats_exactly_other_seed_differs(triangle, short_run):
    again = optimize(triangle, seed=0, progress=False, **SHORT)
    assert again.best.score == short_run.best.score
    assert [r.best for r in again.records] == [r.best for r in short_run.records]
    assert np.array_equal(again.records[-1].u, short_run.records[-1].u)
    other = optimize(triangle, seed=1, generations=2, population=10, progress=False)
    assert not np.array_equal(other.records[0].u, short_run.records[0].u)
    from swarm.x64 import enable_x64

    with enable_x64(True):  # another module may turn 64-bit jax on: the search does not change
        wide = optimize(triangle, seed=1, generations=2, population=10, progress=False)
    assert np.array_equal(wide.records[-1].u, other.records[-1].u)


def test_each_generation_is_one_engine_launch(monkeypatch):
    sc = load(SC / "optimize-contrast-2.toml")
    sizes = []
    real = evaluation.steady_state

    def counting(pop, fields, **kw):
        sizes.append((pop.size, len(fields)))
        return real(pop, fields, **kw)

    monkeypatch.setattr(evaluation, "steady_state", counting)
    r = optimize(sc, generations=3, population=8, progress=False)
    assert len(sizes) == 4  # the start (the incumbent), then one call per generation, K x K runs of every candidate
    assert sizes[0] == (4, 2)
    assert all(n == 8 * 4 and f == 8 * 2 for n, f in sizes[1:])
    assert r.best.score > 0.4  # starts from the paper's pair


@pytest.mark.parametrize("strategy", ["CMA_ES", "PSO"])
def test_search_never_returns_worse_than_its_start(strategy):
    # the start is the optimum of a sharp peak that a wide first step cannot find again
    def peak(u):
        return -np.sum(np.abs(u - 0.5), axis=1) * 1000.0, None

    r = search(peak, np.full(4, 0.5), population=8, generations=5, sigma=0.4, strategy=strategy, patience=50)
    assert r.start_fitness == 0.0 and r.best_fitness == 0.0 and np.array_equal(r.best_u, np.full(4, 0.5))
    if strategy == "CMA_ES":
        assert all(g.fitness.max() < 0 for g in r.history)  # no generation found it again
    assert r.evaluations == 8 * r.generations + (8 if strategy == "PSO" else 0)


def test_optimize_keeps_its_start_when_nothing_beats_it():
    sc = load(SC / "optimize-contrast-2.toml", ["optimize.sigma=0.5"])  # a wide first step: worse candidates
    r = optimize(sc, generations=1, population=4, progress=False)
    assert r.search.start_fitness > 0.46  # the paper's pair
    assert r.best.score >= r.search.start_fitness
    if r.best.generation == -1:
        assert "best in generation -1 (-1: the start)" in r.text()


def test_search_stops_on_stagnation_and_runs_population_strategies():
    flat = search(lambda u: (np.zeros(len(u)), None), np.full(3, 0.5), population=8, generations=50, patience=4)
    assert flat.stop == "stagnation" and flat.generations == 5

    def sphere(u):
        return -np.sum((u - 0.3) ** 2, axis=1), None

    x0 = np.full(4, 0.7)
    for strategy in ("CMA_ES", "DifferentialEvolution"):
        r = search(sphere, x0, population=16, generations=25, seed=3, strategy=strategy, sigma=0.2)
        assert r.best_fitness > sphere(x0[None])[0][0] / 10, strategy


def test_cli_writes_a_scenario_that_swarm_run_reproduces(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["optimize", str(SC / "optimize-triangle.toml"), "--json", "--out", str(out), "--generations", "4",
                 "--population", "8", "--seed", "2", "--no-progress"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert {"best", "generations", "evaluations", "elapsed_s", "scenario_file"} <= set(info)
    assert info["generations"] == 4 and info["evaluations"] == 32 and info["elapsed_s"] > 0
    best = info["best"]
    assert set(best["params"]) >= {"l1", "l2", "c1", "c2", "lmax1", "lmax2", "hi", "lo", "dbdt"}
    assert best["params"]["dbdt"] == 0.59
    assert main(["run", info["scenario_file"], "--json", "--no-progress"]) == 0
    (sw,) = json.loads(capsys.readouterr().out)["swimmers"]
    assert sw["status"] == "ok"
    assert sw["velocity"] == pytest.approx(best["velocity"], abs=1e-12)
    assert best["velocity"] == pytest.approx(best["search_velocity"], abs=1e-9)
    for k in ("l1", "c2", "lmax2"):
        assert sw[k] == best["params"][k]
    hist = read_history(info["history_file"])
    assert hist["generation"].tolist() == [0, 1, 2, 3] and hist["evaluations"][-1] == 32
    assert np.all(np.diff(hist["best"]) >= 0) and hist["best"][-1] == pytest.approx(best["velocity"], abs=1e-9)
    assert np.all(hist["generation_best"] <= hist["best"] + 1e-15) and np.all(hist["sigma"] > 0)

    from swarm.outputs.recording import read_recording

    rec = read_recording(info["recording_file"])
    assert rec.application_id == "swarm-optimize" and rec.has_blueprint
    col = rec.column("/fitness/best", "Scalars:scalars")
    assert col.times["generation"].tolist() == [0, 1, 2, 3]
    assert np.allclose(col.values.ravel(), hist["best"])
    pts = rec.column("/population", "Points3D:positions")
    assert pts.values.shape == (32, 3) and np.all((pts.values >= 0) & (pts.values <= 1))
    assert {"/params/l1", "/params/hi", "/search/sigma", "/optimize", "/scenario"} <= set(rec.entities)


def test_contrast_writes_one_scenario_per_waveform(tmp_path):
    sc = load(SC / "optimize-contrast-2.toml")
    r = optimize(sc, generations=2, population=8, progress=False)
    written = write_outputs(r, tmp_path, recording=False)
    assert len(written["scenarios"]) == 2
    for i, path in enumerate(written["scenarios"]):
        w = load(path)
        assert [g.name for g in w.groups] == ["S1", "S2"] and w.field.kind == "triangle"
    assert np.allclose(r.reproduced, r.best.matrix, atol=1e-9)
    info = r.to_json()
    assert info["best"]["score"] == pytest.approx(r.best.score, abs=1e-9) and len(info["best"]["params"]) == 2
    assert info["best"]["score"] > 0.4
    text = r.text()
    assert "reproduced by the written scenarios" in text and "waveform 2 (velocity, a/tau): S1" in text


def test_invalid_optimize_section_exits_2_and_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text((SC / "optimize-triangle.toml").read_text().replace("c1 = [1, 20]", "c1 = [0.1, 20]"))
    out = tmp_path / "out"
    assert main(["optimize", str(bad), "--out", str(out), "--no-progress"]) == 2
    assert "optimize.vary.c1: bounds [0.1, 20] leave the allowed domain [1, 20]" in capsys.readouterr().err
    assert main(["optimize", str(SC / "paper-triangle-optimum.toml"), "--out", str(out)]) == 2
    assert "no [optimize] section" in capsys.readouterr().err
    assert main(["optimize", str(SC / "optimize-triangle.toml"), "--out", str(out), "--generations", "0"]) == 2
    assert not out.exists()


# --- acceptance (minutes on 2 cores; run with -m slow) ------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("name, target", [("optimize-triangle", 0.475), ("optimize-cosine", 0.40)])
def test_acceptance_velocity(name, target, tmp_path):
    r = optimize(load(SC / f"{name}.toml"), progress=False)
    write_outputs(r, tmp_path, recording=False)
    assert r.reproduced[0, 0] >= target and r.elapsed_s < 300


@pytest.mark.slow
@pytest.mark.parametrize("name, target", [("optimize-contrast-2", 0.467), ("optimize-contrast-3", 0.3)])
def test_acceptance_contrast(name, target):
    r = optimize(load(SC / f"{name}.toml"), progress=False)
    assert r.best.score > target and r.elapsed_s < 300
