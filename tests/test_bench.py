"""The benchmark (swarm.bench): its LSODA baseline is the same model and algorithm as the
engine, and a tiny run has the documented structure with velocities that agree within 1e-4;
the device table, the method table and benchmarks/gpu.sh (dry-run on the CPU) produce what
they document. No timing is asserted: speed is what the benchmark prints, not what the
tests check."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import swarm
from swarm import model
import warp as wp

from swarm.bench import (anchor, baseline, format_device_report, format_method_report, format_report,
                         make_box_population, make_population, optimum_field, run_benchmark, run_device_benchmark,
                         run_method_benchmark)
from swarm.engine.memory import peak_from_report as _peak_from_report
from swarm.kernels import runs
from swarm.cli import main
from swarm.solve import METHODS

ROOT = Path(__file__).resolve().parents[1]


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


def test_tiny_run_compares_at_equal_accuracy(tiny):
    eq, tol = tiny["equal_accuracy"], tiny["config"]["tol"]
    tried = [t["tol"] for t in eq["tried"]]
    assert tried[0] == tol and tried == sorted(tried, reverse=True) and eq["lsoda_tol"] in tried
    chosen = tried.index(eq["lsoda_tol"])
    # LSODA is tightened only until it is as accurate as the engine, and no further
    assert all(not (t["all_ok"] and t["max_error"] <= eq["engine_max_error"]) for t in eq["tried"][:chosen])
    if eq["reached"]:
        assert eq["lsoda_max_error"] <= eq["engine_max_error"] and chosen == len(tried) - 1
    assert eq["lsoda"]["swimmers"] == 4 and sum(eq["lsoda"]["status"].values()) == 4
    assert eq["speedup_per_swimmer"] == pytest.approx(eq["lsoda"]["per_swimmer_s"] / tiny["engine"]["per_swimmer_s"])


def test_tiny_run_velocities_agree(tiny):
    ag = tiny["agreement"]
    assert ag["compared"] == 4 and ag["status_mismatches"] == 0
    assert ag["max_abs_velocity_diff"] < 1e-4 and ag["ok"]
    assert ag["engine_max_error"] < 1e-4 and ag["lsoda_max_error"] < 1e-4


def test_tiny_run_table(tiny):
    text = format_report(tiny)
    for needle in ("engine, all cores", "engine, one core", "LSODA, Python loop", "speedup per swimmer",
                   "max |v_engine - v_LSODA|", "scaling with N", "excluded", "at equal accuracy"):
        assert needle in text
    _plain_wording(text)


def _plain_wording(text: str):
    """Reports state measurements; they do not grade them."""
    for word in ("target", "MISSES", "meets", "acceptance", "issue"):
        assert word not in text, word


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


def test_box_population_is_seeded_prefix_stable_and_inside_the_box():
    a, b = make_box_population(300, seed=1), make_box_population(40, seed=1)
    np.testing.assert_array_equal(a.c1[:40], b.c1)
    assert a.l1.min() >= 5 and a.l2.max() <= 50 and a.c2.min() >= 1 and a.c1.max() <= 20
    np.testing.assert_allclose(a.lmax1, a.l1 - 4)


def test_peak_parsed_from_the_tracker_report():
    text = ("Allocation Tracking Report\n  Total allocations:\n    cpu              126 (110.55 KB)\n"
            "  Peak usage:\n    cpu              28.52 KB\n    cuda:0           1.50 MB\n  Live allocations:\n"
            "    (none)\n")
    assert _peak_from_report(text, "cpu") == int(28.52 * 1024)
    assert _peak_from_report(text, "cuda:0") == int(1.5 * 1024**2)
    assert _peak_from_report(text, "cuda:1") is None and _peak_from_report("", "cpu") is None


@pytest.fixture(scope="module")
def device_cpu():
    return run_device_benchmark("cpu", sizes=(12, 30), compare=12, log=None)


def test_device_table_on_the_cpu(device_cpu):
    rep = device_cpu
    assert rep["config"]["device"] == "cpu" and rep["block"]["block_dim"] is None
    assert [r["swimmers"] for r in rep["sizes"]] == [12, 30]
    for r in rep["sizes"]:
        assert r["per_swimmer_s"] == pytest.approx(r["seconds"] / r["swimmers"])
        assert r["swimmer_cycles_per_s"] == pytest.approx(r["swimmer_cycles"] / r["seconds"])
        assert r["steps_per_cycle"] > 10 and sum(r["status"].values()) == r["swimmers"]
        assert r["bytes_per_swimmer"] is None  # n/a on the CPU
        # on the CPU Warp's arrays reference numpy memory: Warp allocates only the run kernels' work memory
        # (kernels/runs.work), at most that of every swimmer at once (None: a Warp release without the tracker)
        peak = r["tracked_peak_bytes"]
        assert peak is None or 0 < peak <= runs.work_bytes("steady") * r["swimmers"], peak
    s = rep["side_by_side"]
    # the other run is the CPU on one thread: results never depend on the thread count
    assert s["swimmers"] == 12 and s["other"].startswith("cpu, 1 thread")
    assert s["max_abs_velocity_diff"] == 0.0 and s["status_mismatches"] == 0 and s["cycle_mismatches"] == 0
    text = format_device_report(rep)
    for needle in ("us/swimmer", "swimmer-cycles/s", "memory/swimmer", "side by side", "n/a"):
        assert needle in text
    assert rep["config"]["max_registers"] is None and "registers at most" not in text  # the cap is CUDA's
    capped = {**rep, "config": {**rep["config"], "max_registers": 128}}
    assert "registers at most 128 per thread (SWARM_CUDA_MAX_REGISTERS)" in format_device_report(capped)
    _plain_wording(text)
    json.dumps(rep, allow_nan=False)


def test_method_table():
    rep = run_method_benchmark(n=8, subset=3, repeat=1, log=None)
    rows = {r["method"]: r for r in rep["rows"]}
    assert set(METHODS) | {"LSODA"} <= set(rows)
    for name in METHODS:
        r = rows[name]
        assert r["swimmers"] == 8 and r["steps_per_cycle"] > 10
        assert r["max_error"] is not None and r["max_error"] < 1e-5  # against the engine at tol 1e-10
    ls = rows["LSODA"]
    assert ls["swimmers"] == 3 and ls["rhs_evals_per_cycle"] > ls["steps_per_cycle"] > 10
    assert ls["jac_evals_per_cycle"] > 0 and ls["vs_lsoda"] == 1.0 and ls["max_error"] < 1e-5
    if not anchor.available():
        assert any("diffrax" in n for n in rep["notes"])
    text = format_method_report(rep)
    assert "RHS/cycle" in text and "max error" in text
    _plain_wording(text)
    json.dumps(rep, allow_nan=False)


@pytest.mark.skipif(not anchor.available(), reason="diffrax is not installed (an optional baseline)")
def test_diffrax_anchor_agrees_with_lsoda():
    pop, field = make_population(3), optimum_field()
    a = anchor.Kvaerno5Anchor(pop, field)
    r, b = a.run(), baseline.steady_state(pop, field)
    assert r.status == b.status == ["ok"] * 3
    assert np.max(np.abs(r.velocity - b.velocity)) < 1e-4


def test_radau_reference_agrees_with_the_engine():
    pop, field = make_population(2), optimum_field()
    r = baseline.steady_state(pop, field, tol=1e-9, method="Radau")
    e = swarm.steady_state(pop, field, tol=1e-9, cycle_tol=1e-9, max_cycles=100, progress=False)
    assert r.status == ["ok", "ok"] and np.all(e.ok)
    assert np.max(np.abs(r.velocity - e.velocity)) < 1e-7


def test_cli_device_and_method_tables(capsys):
    assert main(["bench", "--device", "cpu", "--sizes", "10", "--compare", "10", "--json", "--quiet"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["side_by_side"]["status_mismatches"] == 0 and rep["sizes"][0]["swimmers"] == 10
    assert main(["bench", "--method", "kvaerno5", "--n", "6", "--subset", "2", "--repeat", "1", "--no-lsoda",
                 "--quiet"]) == 0
    out = capsys.readouterr().out
    rows = [line.split()[0] for line in out.splitlines() if line[:1].isalpha()]
    assert "kvaerno5" in rows and "LSODA" not in rows


def test_cli_device_and_method_errors(capsys):
    assert main(["bench", "--device", "cpu", "--sizes", "10", "--compare", "11", "--quiet"]) == 2
    assert "--compare" in capsys.readouterr().err
    assert main(["bench", "--device", "cpu", "--method", "kvaerno5"]) == 2
    with pytest.raises(SystemExit) as e:
        main(["bench", "--method", "no-such-method"])
    assert e.value.code == 2
    assert "no-such-method" in capsys.readouterr().err
    if not wp.is_cuda_available():
        assert main(["bench", "--device", "cuda", "--quiet"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "no CUDA device" in err[0]


def test_gpu_script_dry_run_on_the_cpu(tmp_path):
    env = {**os.environ, "OUT": str(tmp_path), "PYTHONPATH": str(ROOT), "PYTHON": sys.executable}
    p = subprocess.run(["bash", str(ROOT / "benchmarks" / "gpu.sh"), "--device", "cpu", "--sizes", "16,32",
                        "--compare", "16", "--box-sizes", "8", "--caps", "96", "--cap-size", "32", "--no-install"],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr + p.stdout
    rep = json.loads((tmp_path / "gpu-report.json").read_text())
    assert rep["complete"] and rep["device"] == "cpu"
    assert [s["step"] for s in rep["steps"]] == ["import", "test_cuda", "bench-16", "bench-32", "compare-16", "box-8",
                                                 "cap-96"]
    # the capped run beside the uncapped one of its size (on the CPU the cap changes nothing but the build)
    capped = {c["max_registers"]: c["sizes"] for c in rep["register_caps"]}
    assert sorted(capped, key=str) == [96, None] and capped[None][0]["swimmers"] == capped[96][0]["swimmers"] == 32
    assert all(s["exit_code"] == 0 for s in rep["steps"])
    assert [r["swimmers"] for r in rep["sizes"]] == [16, 32] and rep["box"][0]["swimmers"] == 8
    assert rep["largest"]["swimmers"] == 32
    s = rep["side_by_side"]
    assert s["velocities_within_1e-9"] and s["statuses_equal"] and s["swimmers"] == 16
    assert rep["test_cuda"]["exit_code"] == 0  # skipped here: no CUDA device
    assert "gpu.sh: bench-16" in p.stderr


def test_gpu_script_refuses_a_cap_that_is_not_a_number(tmp_path):
    env = {**os.environ, "OUT": str(tmp_path)}
    for args in (["--caps", "128,12x"], ["--cap-size", "1e5"]):
        p = subprocess.run(["bash", str(ROOT / "benchmarks" / "gpu.sh"), "--device", "cpu", *args], cwd=ROOT, env=env,
                           capture_output=True, text=True, timeout=60)
        assert p.returncode == 2 and "take whole numbers" in p.stderr, args
        assert not any(tmp_path.iterdir())  # stopped before any step
