"""The benchmark (swarm.bench): its LSODA baseline is the same model and algorithm as the
engine, and a tiny run has the documented structure with velocities that agree within 1e-4.
No timing is asserted: speed is what the benchmark prints, not what the tests check."""

import json
import re

import numpy as np
import pytest

import swarm
from swarm import model
from swarm.bench import baseline, format_report, make_population, optimum_field, run_benchmark
from swarm.cli import main


@pytest.mark.parametrize("order", [0, 1, 3, 4, 6])
def test_scalar_rhs_is_the_model(order):
    rng = np.random.default_rng(order)
    pop = make_population(5, spread=0.05, seed=order)
    for i in range(pop.size):
        d = model.design_of(pop, i)
        for _ in range(4):
            x12 = d["l1"] + d["lmax1"] * rng.uniform(-0.95, 0.95)
            x23 = d["l2"] + d["lmax2"] * rng.uniform(-0.95, 0.95)
            h = rng.uniform(0.0, 1.0)
            got = make_rhs_value(d, order, h, x12, x23)
            want = np.array(model.shape_rate(np.array(x12), np.array(x23), h, d, order), dtype=float)
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9 * np.abs(want).max())


def make_rhs_value(design, order, h, x12, x23):
    return np.array(baseline.make_rhs(design, order, lambda t: h)(0.0, [x12, x23, 0.0]))


def test_field_pieces_cover_the_period_and_reproduce_the_field():
    field = optimum_field()
    P = field.period
    for t0, t1 in [(-0.3 * P, 0.0), (0.0, P), (3 * P, 4 * P)]:
        pieces = baseline.field_pieces(field, t0, t1)
        assert pieces[0][0] == t0 and pieces[-1][1] == t1
        assert all(a[1] == b[0] for a, b in zip(pieces[:-1], pieces[1:]))
        inner = [p[0] for p in pieces[1:]]
        np.testing.assert_allclose(inner, [k for k in field.kinks(t0, t1) if t0 < k < t1])
        for ta, tb, coef in pieces:
            assert coef is not None  # every piece of a triangle is linear
            ts = np.linspace(ta, tb, 7)
            h = baseline._field_function(field, coef, 0.0)
            np.testing.assert_allclose([h(t) for t in ts], field(ts), atol=1e-12)


def test_baseline_reproduces_the_published_optimum():
    pop = swarm.Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8)
    r = baseline.steady_state(pop, optimum_field())
    assert r.status == ["ok"]
    assert abs(r.velocity[0] - 0.48274) < 1e-4
    assert abs(r.displacement[0] - r.velocity[0] * r.period) < 1e-12


def test_population_is_seeded_prefix_stable_and_within_the_spread():
    a, b = make_population(50, 0.03, seed=4), make_population(20, 0.03, seed=4)
    for k in ("l1", "l2", "c1", "c2"):
        np.testing.assert_array_equal(getattr(a, k)[:20], getattr(b, k))
    assert np.all(np.abs(a.l1 / 13.2 - 1) <= 0.03) and np.all(np.abs(a.c2 / 9.8 - 1) <= 0.03)
    assert not np.array_equal(make_population(20, 0.03, seed=5).l1, b.l1)


@pytest.fixture(scope="module")
def tiny():
    return run_benchmark(n=24, subset=4, sizes=(8,), repeat=1, log=None)


def test_tiny_run_structure(tiny):
    assert {"config", "machine", "warmup_s", "engine", "engine_one_core", "lsoda", "scaling", "speedup",
            "agreement", "parallel_speedup"} <= set(tiny)
    assert [r["swimmers"] for r in tiny["scaling"]] == [8, 24]
    assert tiny["engine"]["swimmers"] == 24 and tiny["engine_one_core"]["threads"] == 1
    assert tiny["lsoda"]["swimmers"] == 4
    for row in [*tiny["scaling"], tiny["engine_one_core"], tiny["lsoda"]]:
        assert row["seconds"] > 0 and row["per_swimmer_s"] == pytest.approx(row["seconds"] / row["swimmers"])
        assert row["cpu_seconds"] >= 0 and row["cores_used"] == pytest.approx(row["cpu_seconds"] / row["seconds"])
        # swimmer-cycles count the headstart too
        assert row["swimmer_cycles"] == pytest.approx(row["swimmers"] * (0.3 + row["mean_cycles"]))
        assert row["swimmer_cycles_per_s"] == pytest.approx(row["swimmer_cycles"] / row["seconds"])
    sp = tiny["speedup"]
    assert sp["per_swimmer"] == pytest.approx(tiny["lsoda"]["per_swimmer_s"] / tiny["engine"]["per_swimmer_s"])
    json.dumps(tiny, allow_nan=False)  # plain JSON, no numpy types


def test_tiny_run_velocities_agree(tiny):
    ag = tiny["agreement"]
    assert ag["compared"] == 4 and ag["status_mismatches"] == 0
    assert ag["max_abs_velocity_diff"] < 1e-4 and ag["ok"]
    assert ag["engine_max_error"] < 1e-4 and ag["lsoda_max_error"] < 1e-4


def test_tiny_run_table(tiny):
    text = format_report(tiny)
    for needle in ("engine, all cores", "engine, one core", "LSODA, Python loop", "speedup per swimmer",
                   "max |v_engine - v_LSODA|", "scaling with N", "excluded"):
        assert needle in text
    # the report speaks to a user: no acceptance wording
    assert not re.search(r"\btarget\b|MISSES|acceptance", text), text


def test_cli_json_and_save(capsys, tmp_path):
    out = tmp_path / "bench.json"
    rc = main(["bench", "--n", "6", "--subset", "2", "--sizes", "6", "--repeat", "1", "--json", "--quiet",
               "--save", str(out)])
    captured = capsys.readouterr()
    assert rc == 0
    rep = json.loads(captured.out)
    assert rep["agreement"]["ok"] and rep["config"]["sizes"] == [6]
    assert json.loads(out.read_text())["config"] == rep["config"]
    assert "swarm bench:" not in captured.err  # --quiet


def test_cli_rejects_bad_arguments(capsys):
    assert main(["bench", "--n", "4", "--subset", "5", "--quiet"]) == 2
    with pytest.raises(SystemExit) as e:
        main(["bench", "--n", "0"])
    assert e.value.code == 2
