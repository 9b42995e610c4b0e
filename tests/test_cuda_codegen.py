"""The CUDA code of the kernels, checked on any machine (no GPU needed): every kernel module
compiles to PTX for sm_80 (A100) and sm_90 (H100), so a CUDA code-generation error fails
here; where ptxas is installed (the gpu-check extra) the PTX is also assembled and the run
kernels are held to their register and spill budget (swarm.bench.static.BUDGET).

The PTX and ptxas's findings are kept in Warp's kernel cache under the module's content
hash: only a changed kernel is compiled again (about 30 s per architecture on one core)."""

import importlib
import inspect
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import warp as wp

from swarm.bench import static
from swarm.engine.startup import CAP_SUPPORTED

ROOT = Path(__file__).resolve().parents[1]
ARCHS = (80, 90)


def kernel_modules() -> list[str]:
    """Every swarm.kernels module that defines a Warp kernel."""
    out = []
    for p in sorted((ROOT / "kernels").glob("*.py")):
        mod = importlib.import_module(f"swarm.kernels.{p.stem}") if p.stem != "__init__" else None
        if mod and any(isinstance(v, wp.Kernel) and v.module.name == mod.__name__ for _, v in inspect.getmembers(mod)):
            out.append(mod.__name__)
    return out


def test_the_report_covers_every_kernel_module():
    assert kernel_modules() == list(static.KERNEL_MODULES)


@pytest.fixture(scope="module")
def ptx():
    return {m: static.compile_ptx(m, ARCHS) for m in static.KERNEL_MODULES}


def test_every_kernel_module_compiles_to_ptx_for_a100_and_h100(ptx):
    for module, paths in ptx.items():
        assert sorted(paths) == list(ARCHS), module
        for arch, path in paths.items():
            text = path.read_text()
            assert f".target sm_{arch}" in text, (module, arch)
            mod = importlib.import_module(module)
            names = [n for n, v in inspect.getmembers(mod) if isinstance(v, wp.Kernel) and v.module.name == module]
            assert names, module
            for name in names:
                assert f".entry {name}_" in text, (module, arch, name)


def test_occupancy_from_registers():
    # 255 registers: 8192 per warp, 8 warps of 64; 128: 16 warps; 96: 3072 per warp, 21 warps
    assert static.occupancy(255) == 8 / 64 and static.occupancy(128) == 16 / 64
    assert static.occupancy(96) == 21 / 64 and static.occupancy(96, 256) == 16 / 64
    # 36 registers: 1152 per warp, rounded up to 1280: 51 warps; whole blocks of 8 warps: 48
    assert static.occupancy(32) == 1.0 and static.occupancy(36) == 51 / 64 and static.occupancy(36, 256) == 48 / 64


def test_ptxas_output_is_parsed_per_kernel():
    text = """ptxas info    : Compiling entry function 'steady_kernel_2a505446_cuda_kernel_forward' for 'sm_90'
ptxas info    : Function properties for steady_kernel_2a505446_cuda_kernel_forward
    3896 bytes stack frame, 4396 bytes spill stores, 4540 bytes spill loads
ptxas info    : Used 255 registers, used 0 barriers, 3896 bytes cumulative stack size
ptxas info    : Function properties for _ZN63_INTERNAL_wp_swarm_kernels_runs_8cb0f9fb15rate_jacobian_0Eddd15Design
    0 bytes stack frame, 280 bytes spill stores, 288 bytes spill loads
ptxas info    : Function properties for __internal_accurate_pow
    0 bytes stack frame, 0 bytes spill stores, 0 bytes spill loads
ptxas info    : Function properties for _ZN63_INTERNAL_wp_swarm_kernels_runs_8cb0f9fb12shape_rate_0Eddd15Design
    0 bytes stack frame, 40 bytes spill stores, 48 bytes spill loads
ptxas info    : Compiling entry function 'field_kernel_07c74c00_cuda_kernel_forward' for 'sm_90'
ptxas info    : Function properties for field_kernel_07c74c00_cuda_kernel_forward
    40 bytes stack frame, 0 bytes spill stores, 0 bytes spill loads
ptxas info    : Used 36 registers, used 0 barriers, 40 bytes cumulative stack size
"""
    assert static.parse_ptxas(text) == {
        "steady_kernel": {"arch": 90, "stack": 3896, "spill_stores": 4396, "spill_loads": 4540, "registers": 255,
                          "call_spill_stores": 320, "call_spill_loads": 336},  # its callees' spills, summed
        "field_kernel": {"arch": 90, "stack": 40, "spill_stores": 0, "spill_loads": 0, "registers": 36,
                         "call_spill_stores": 0, "call_spill_loads": 0}}


needs_ptxas = pytest.mark.skipif(static.find_ptxas() is None, reason="ptxas not installed (pip install "
                                 "'swarm-swimmers[gpu-check]'): the PTX is compiled but not assembled")


@pytest.fixture(scope="module")
def report(ptx):
    try:
        return static.static_report(archs=ARCHS)
    except static.PtxasTooOld as e:  # a ptxas older than the PTX (a machine's own CUDA toolkit)
        pytest.skip(str(e))


def _check(report, kernel, limits, what):
    """The kernel's sm_90 row within (registers, spill store bytes) `limits`, the spills of the
    functions it calls included."""
    rows = {(r["kernel"], r["arch"]): r for r in report["kernels"]}
    assert {k for k, _ in rows} >= {"steady_kernel", "simulate_kernel", "evaluate_kernel", "field_kernel"}
    assert all(r["registers"] > 0 for r in rows.values())
    r, (regs, spills) = rows[(kernel, "sm_90")], limits[kernel]
    assert r["registers"] <= regs and static.spill_stores(r) <= spills, \
        f"{kernel} on sm_90: {r['registers']} registers, {static.spill_stores(r)} B spill stores ({what} {regs}, {spills})"


@needs_ptxas
@pytest.mark.parametrize("kernel", sorted(static.CEILING))
def test_the_run_kernels_stay_under_their_ceiling(report, kernel):
    _check(report, kernel, static.CEILING, "ceiling")


@needs_ptxas
@pytest.mark.skipif(not CAP_SUPPORTED, reason=f"Warp {wp.config.version} cannot cap the registers of a kernel (1.20 can)")
@pytest.mark.parametrize("kernel", sorted(static.BUDGET))
def test_the_run_kernels_keep_their_register_and_spill_budget(report, kernel):
    """At most 128 registers per thread and no spill at all on sm_90, under the kernels' own
    register cap (kernels/runs.py: CUDA_REGISTERS)."""
    assert report["max_registers"] == static.BUDGET[kernel][0], "the report of the kernels' own cap (unset " \
        f"SWARM_CUDA_MAX_REGISTERS, here {report['max_registers']})"
    _check(report, kernel, static.BUDGET, "budget")
    assert next(b for b in report["budget"] if b["kernel"] == kernel)["ok"]


@needs_ptxas
def test_swarm_bench_static_json():
    p = subprocess.run([sys.executable, "-m", "swarm", "bench", "--device", "cuda", "--static", "--json", "--quiet"],
                       capture_output=True, text=True, cwd=ROOT, timeout=900)
    if p.returncode == 2 and "cannot read PTX" in p.stderr:
        pytest.skip(p.stderr.strip()[-300:])  # a ptxas older than the PTX: one line, exit 2 (as it should)
    assert p.returncode == 0, p.stderr[-3000:]
    rep = json.loads(p.stdout)
    assert {(r["kernel"], r["arch"], r["gpu"]) for r in rep["kernels"]} >= {("steady_kernel", "sm_80", "A100"),
                                                                          ("steady_kernel", "sm_90", "H100")}
    for r in rep["kernels"]:
        assert r["occupancy"] == static.occupancy(r["registers"]) and 0 < r["occupancy"] <= 1


@needs_ptxas
def test_a_register_cap_from_the_environment_holds_every_kernel_to_it():
    env = {**os.environ, "SWARM_CUDA_MAX_REGISTERS": "96"}  # below the kernels' own cap of 128
    p = subprocess.run([sys.executable, "-m", "swarm", "bench", "--device", "cuda", "--static", "--json", "--quiet"],
                       capture_output=True, text=True, cwd=ROOT, timeout=900, env=env)
    if p.returncode == 2 and "cannot read PTX" in p.stderr:
        pytest.skip(p.stderr.strip()[-300:])
    assert p.returncode == 0, p.stderr[-3000:]
    rep = json.loads(p.stdout)
    rows = {(r["kernel"], r["arch"]): r for r in rep["kernels"]}
    assert {k for k, _ in rows} >= {"steady_kernel", "simulate_kernel", "evaluate_kernel", "field_kernel"}
    if CAP_SUPPORTED:
        assert rep["max_registers"] == 96 and rep["max_registers_source"] == "SWARM_CUDA_MAX_REGISTERS"
        assert "ignored" not in p.stderr
        assert all(r["registers"] <= 96 for r in rows.values()), rows
        assert rows[("steady_kernel", "sm_90")]["registers"] == 96  # it needs more: the cap is what holds
    else:  # a Warp release that cannot cap: said once, and the report is that of the free kernels
        assert rep["max_registers"] is None and p.stderr.count("SWARM_CUDA_MAX_REGISTERS is ignored") == 1


@pytest.mark.parametrize("value", ["abc", "12.5", "0", "23", "256", "-128"])
def test_a_register_cap_that_is_not_one_is_refused_naming_the_variable(value):
    from swarm.engine import register_cap
    from swarm.errors import DeviceError
    from swarm.kernels import runs

    with pytest.raises(DeviceError, match=f"SWARM_CUDA_MAX_REGISTERS='{re.escape(value)}': expected a whole number"):
        register_cap({"SWARM_CUDA_MAX_REGISTERS": value})
    own = runs.CUDA_REGISTERS if CAP_SUPPORTED else None  # unset: the kernels' own cap
    assert register_cap({}) == own and register_cap({"SWARM_CUDA_MAX_REGISTERS": " "}) == own
    assert register_cap({"SWARM_CUDA_MAX_REGISTERS": " 96 "}) == (96 if CAP_SUPPORTED else None)


def test_a_wrong_register_cap_stops_a_run_before_anything_is_written(tmp_path):
    env = {**os.environ, "SWARM_CUDA_MAX_REGISTERS": "300"}
    p = subprocess.run([sys.executable, "-m", "swarm", "run", str(ROOT / "scenarios" / "paper-triangle-optimum.toml"),
                        "--out", str(tmp_path / "out")], capture_output=True, text=True, cwd=tmp_path, timeout=300,
                       env=env)
    assert p.returncode == 2 and "SWARM_CUDA_MAX_REGISTERS='300'" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "out").exists() and p.stdout == ""


def test_swarm_bench_static_refuses_the_cpu():
    p = subprocess.run([sys.executable, "-m", "swarm", "bench", "--device", "cpu", "--static"], capture_output=True,
                       text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 2 and "--static reports the CUDA code" in p.stderr
