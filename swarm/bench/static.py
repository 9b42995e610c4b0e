"""The static GPU report: what the CUDA code of the run kernels costs, measured without a GPU.

Warp generates the CUDA code of a kernel module on any machine and compiles it to PTX for a
chosen architecture (`warp.compile_aot_module(..., use_ptx=True)`, NVRTC, no driver needed);
NVIDIA's assembler `ptxas -v` then reports per kernel the registers per thread, the stack
frame and the bytes of register spills. From the registers follows the occupancy they
allow (a sketch of the CUDA occupancy calculator, the register limit alone):

    registers per warp  = ceil(32 * registers per thread / 256) * 256
    warps per SM        = min(64, floor(65536 / registers per warp))
    occupancy           = warps per SM / 64
    at a block of b threads (w = b / 32 warps): floor(warps per SM / w) * w / 64

for A100 (sm_80) and H100 (sm_90) alike: 65,536 32-bit registers per SM, at most 2048
threads (64 warps) per SM, registers allocated per warp in units of 256. Warp launches
blocks of 256 threads unless told otherwise.

ptxas ships in the `nvidia-cuda-nvcc` wheel (`pip install "swarm-swimmers[gpu-check]"`);
$SWARM_PTXAS names another one. It runs under swarm.bench.tool's deadline ($SWARM_TOOL_TIMEOUT
seconds per call, default 600), and what it prints is checked before it is reported: a
version line like ptxas's, and a register count of every kernel the PTX defines. The report is that of the kernels as a GPU run compiles them: under
the run kernels' own register cap (128, kernels/runs.py), or under $SWARM_CUDA_MAX_REGISTERS where
it is set (swarm.engine.startup.register_cap). `static_report()` returns a
JSON-ready dict, `format_static_report()` the table (`swarm bench --device cuda --static`).
"""

from __future__ import annotations

import concurrent.futures
import glob
import json
import os
import re
import shutil
import tempfile
import time
from pathlib import Path

from ..engine.aot import compile_ptx, warp_version
from ..engine.startup import MAX_REGISTERS, register_cap, register_cap_source
from ..errors import DeviceError
from .tool import run_tool, tool_timeout

#: the architectures of the report and the GPU each stands for
ARCHS = {80: "A100", 90: "H100"}
#: the kernel modules (every module of kernels/ that defines a kernel)
KERNEL_MODULES = ("swarm.kernels.langevin", "swarm.kernels.runs")
#: the per-thread budget of the run kernels on sm_90 (docs/pages/explanation/gpu.md): registers, spill stores in bytes
#: (the kernel's own and those of the functions it calls); met under their own register cap (ptxas 13.5)
BUDGET = {"steady_kernel": (128, 0), "simulate_kernel": (128, 0)}
#: what the model by itself (evaluate_kernel: 96 registers, ptxas 13.5) may not exceed
CEILING = {"evaluate_kernel": (128, 0)}

REGS_PER_SM = 65536
MAX_WARPS_PER_SM = 64
REG_GRANULARITY = 256  # registers per warp are allocated in units of this many
WARP_SIZE = 32
BLOCK_DIM = 256  # Warp's default CUDA block size


def occupancy(registers: int, block_dim: int | None = None) -> float:
    """The fraction of an SM's 64 warps that `registers` per thread allow (A100, H100);
    with `block_dim`, counting whole blocks of that many threads only."""
    per_warp = -(-WARP_SIZE * max(int(registers), 1) // REG_GRANULARITY) * REG_GRANULARITY
    warps = min(MAX_WARPS_PER_SM, REGS_PER_SM // per_warp)
    if block_dim:
        w = -(-int(block_dim) // WARP_SIZE)
        warps = (warps // w) * w
    return warps / MAX_WARPS_PER_SM


def find_ptxas() -> str | None:
    """The ptxas to use: $SWARM_PTXAS, the one of the nvidia-cuda-nvcc wheel, or one on PATH
    or under $CUDA_HOME; None when there is none."""
    env = os.environ.get("SWARM_PTXAS")
    if env:
        return env if os.access(env, os.X_OK) else None
    try:
        import nvidia

        for root in nvidia.__path__:
            hits = sorted(glob.glob(os.path.join(root, "*", "bin", "ptxas"))) + \
                sorted(glob.glob(os.path.join(root, "cuda_nvcc", "bin", "ptxas")))
            for p in hits:
                if os.access(p, os.X_OK):
                    return p
    except ImportError:
        pass
    p = shutil.which("ptxas")
    if p:
        return p
    home = os.environ.get("CUDA_HOME") or os.environ.get("CUDA_PATH")
    if home and os.access(os.path.join(home, "bin", "ptxas"), os.X_OK):
        return os.path.join(home, "bin", "ptxas")
    return None


_ENTRY = re.compile(r"Compiling entry function '(\w+)' for 'sm_(\d+)'")
_FRAME = re.compile(r"(\d+) bytes stack frame, (\d+) bytes spill stores, (\d+) bytes spill loads")
_REGS = re.compile(r"Used (\d+) registers")


def kernel_name(entry: str) -> str:
    """'steady_kernel_2a505446_cuda_kernel_forward' -> 'steady_kernel'."""
    return re.sub(r"_[0-9a-f]{8}$", "", re.sub(r"_cuda_kernel_(forward|backward)$", "", entry))


def parse_ptxas(text: str) -> dict[str, dict]:
    """Per entry function of `ptxas -v` output: registers, stack frame and spill bytes, and
    the spill bytes of the functions it calls out of line (`call_spill_stores`,
    `call_spill_loads`: ptxas assembles those once per entry, under its register count, and
    lists them after it)."""
    out, current, props = {}, None, None
    for line in text.splitlines():
        m = _ENTRY.search(line)
        if m:
            current = kernel_name(m.group(1))
            out[current] = {"arch": int(m.group(2)), "call_spill_stores": 0, "call_spill_loads": 0}
            continue
        if current is None:
            continue
        if "Function properties for" in line:
            props = "own" if kernel_name(line.split()[-1]) == current else "call"
            continue
        m = _FRAME.search(line)
        if m and props == "own":
            out[current].update(stack=int(m.group(1)), spill_stores=int(m.group(2)), spill_loads=int(m.group(3)))
        elif m and props == "call":
            out[current]["call_spill_stores"] += int(m.group(2))
            out[current]["call_spill_loads"] += int(m.group(3))
        if m:
            props = None
            continue
        m = _REGS.search(line)
        if m:
            out[current]["registers"] = int(m.group(1))
    return out


_RELEASE = re.compile(r"Cuda compilation tools, release \d+\.\d+")


def ptxas_version(ptxas: str) -> str:
    """The last line of `ptxas --version` (its build); DeviceError when the program does not
    answer in time or does not answer as ptxas does."""
    p = run_tool([ptxas, "--version"], "asked for its version")
    lines = p.stdout.strip().splitlines()
    if p.returncode != 0 or not _RELEASE.search(p.stdout):
        said = (lines or p.stderr.strip().splitlines() or ["nothing"])[0]
        raise DeviceError(f"{ptxas}: not a ptxas (its --version printed {said[:80]!r}, exit {p.returncode}); "
                          "set SWARM_PTXAS to a ptxas binary")
    return lines[-1]


_ISA = re.compile(rb"^\s*\.version\s+(\d+\.\d+)", re.M)


def ptx_isa(ptx: Path) -> str | None:
    """The PTX ISA version a PTX file declares (`.version 9.4`)."""
    m = _ISA.search(Path(ptx).read_bytes()[:4096])
    return m.group(1).decode() if m else None


def ptxas_accepts(ptxas: str, isa: str, arch: int) -> bool:
    """Whether `ptxas` assembles PTX of ISA version `isa` for sm_`arch` (an older ptxas
    refuses a newer ISA than its own): tried on an empty module."""
    with tempfile.TemporaryDirectory() as tmp:
        probe = Path(tmp) / "probe.ptx"
        probe.write_text(f".version {isa}\n.target sm_{arch}\n.address_size 64\n")
        p = run_tool([ptxas, f"-arch=sm_{arch}", str(probe), "-o", os.path.join(tmp, "probe.cubin")],
                     f"assembling an empty PTX {isa} module for sm_{arch}")
    return p.returncode == 0


MEMO_FORMAT = 2  # what parse_ptxas keeps per kernel (2: with the spills of the functions it calls)


class PtxasTooOld(DeviceError):
    """The ptxas found cannot read the PTX this Warp release writes."""


_ENTRY_PTX = re.compile(rb"^\s*\.(?:visible\s+)?\.entry\s+(\w+)", re.M)


def ptx_kernels(data: bytes) -> set[str]:
    """The kernels (entry functions, by kernel_name) a PTX module defines."""
    return {kernel_name(m.decode()) for m in _ENTRY_PTX.findall(data)}


def report_problem(kernels, expected: set[str]) -> str | None:
    """Why `kernels` (parse_ptxas's result, or a memo's) is no report of the PTX's kernels
    `expected`: one missing, or without its register count; None when it is one."""
    if not isinstance(kernels, dict):
        return "no report per kernel"
    missing = sorted(expected - set(kernels))
    if missing:
        return f"no report of {', '.join(missing)}"
    short = sorted(k for k in expected if not isinstance(kernels[k], dict) or
                   not isinstance(kernels[k].get("registers"), int))
    return f"no register count of {', '.join(short)}" if short else None


def assemble(ptx: Path, arch: int, ptxas: str) -> dict[str, dict]:
    """ptxas -v on `ptx` for sm_`arch`: per kernel registers, stack and spills (kept beside
    the PTX, whose name holds the module's content hash, for this ptxas version). Its
    output is checked before it is reported: every kernel of the PTX with its registers,
    else DeviceError (one line)."""
    memo = ptx.with_name(f"{ptx.name}.ptxas-sm_{arch}.json")
    version = ptxas_version(ptxas)
    data = ptx.read_bytes()
    expected = ptx_kernels(data)
    try:
        hit = json.loads(memo.read_text())
        if hit.get("ptxas") == version and hit.get("format") == MEMO_FORMAT and \
                report_problem(hit.get("kernels"), expected) is None:
            return hit["kernels"]
    except (OSError, ValueError, KeyError, AttributeError):
        pass
    isa = ptx_isa(ptx)
    if isa is not None and not ptxas_accepts(ptxas, isa, arch):
        raise PtxasTooOld(f"{ptxas} ({version}) cannot read PTX {isa}, which this Warp release writes: install a "
                          f"newer one with pip install \"swarm-swimmers[gpu-check]\" or point SWARM_PTXAS at one")
    with tempfile.TemporaryDirectory() as tmp:
        source = ptx
        if data.endswith(b"\0"):  # older Warp releases end the file with the C string's NUL
            source = Path(tmp) / ptx.name
            source.write_bytes(data.rstrip(b"\0"))
        p = run_tool([ptxas, "-v", f"-arch=sm_{arch}", str(source), "-o", os.path.join(tmp, "out.cubin")],
                     f"assembling {ptx.name} for sm_{arch}")
    said = (p.stderr.strip() or p.stdout.strip() or "nothing").splitlines()
    if p.returncode != 0:
        raise DeviceError(f"{ptxas}: failed on {ptx.name} for sm_{arch} (exit {p.returncode}): {said[-1][:200]}")
    kernels = parse_ptxas(p.stderr + p.stdout)
    why = report_problem(kernels, expected)
    if why:
        raise DeviceError(f"{ptxas}: its output for {ptx.name} on sm_{arch} is not a ptxas -v report ({why}; it "
                          f"printed {said[0][:80]!r}); set SWARM_PTXAS to a ptxas binary")
    tmp_memo = memo.with_name(memo.name + f".{os.getpid()}.tmp")
    tmp_memo.write_text(json.dumps({"ptxas": version, "format": MEMO_FORMAT, "kernels": kernels}))
    os.replace(tmp_memo, memo)
    return kernels


def spill_stores(row: dict) -> int:
    """The spill stores of a report row: the kernel's own and those of the functions it calls."""
    return row["spill_store_bytes"] + row.get("call_spill_store_bytes", 0)


def static_report(archs=tuple(ARCHS), modules=KERNEL_MODULES, ptxas: str | None = None, log=None) -> dict:
    """Compile every kernel module to PTX for `archs` and assemble it: one row per kernel
    and architecture (registers, stack, spills, occupancy). Needs no GPU; needs ptxas."""

    cap = register_cap()  # DeviceError before any work when SWARM_CUDA_MAX_REGISTERS is not a cap
    tool_timeout()  # ... and when SWARM_TOOL_TIMEOUT is no number of seconds
    ptxas = ptxas or find_ptxas()
    if ptxas is None:
        raise DeviceError("ptxas not found: install it with pip install \"swarm-swimmers[gpu-check]\" (the "
                          "nvidia-cuda-nvcc wheel) or set SWARM_PTXAS to a ptxas binary")
    version = ptxas_version(ptxas)
    rows, t0 = [], time.perf_counter()
    for module in modules:
        if log:
            log(f"compiling {module} to PTX for " + ", ".join(f"sm_{a}" for a in archs))
        ptx = compile_ptx(module, archs)
        with concurrent.futures.ThreadPoolExecutor(max_workers=len(ptx)) as pool:
            done = dict(zip(ptx, pool.map(lambda a: assemble(ptx[a], a, ptxas), ptx)))
        for arch, kernels in done.items():
            for name, k in kernels.items():
                regs = k.get("registers", 0)
                rows.append({"module": module, "kernel": name, "arch": f"sm_{arch}", "gpu": ARCHS.get(arch, "?"),
                             "registers": regs, "stack_bytes": k.get("stack", 0),
                             "spill_store_bytes": k.get("spill_stores", 0), "spill_load_bytes": k.get("spill_loads", 0),
                             "call_spill_store_bytes": k.get("call_spill_stores", 0),
                             "call_spill_load_bytes": k.get("call_spill_loads", 0),
                             "occupancy": occupancy(regs), "occupancy_block": occupancy(regs, BLOCK_DIM),
                             "ptx": ptx[arch].name})
    rows.sort(key=lambda r: (r["module"], r["kernel"], r["arch"]))
    budget = [{"kernel": k, "arch": "sm_90", "max_registers": regs, "max_spill_store_bytes": spills,
               "ok": any(r["kernel"] == k and r["arch"] == "sm_90" for r in rows)
               and all(r["registers"] <= regs and spill_stores(r) <= spills for r in rows
                       if r["kernel"] == k and r["arch"] == "sm_90")} for k, (regs, spills) in BUDGET.items()]
    return {"report": "static GPU report", "warp": warp_version(), "ptxas": version,
            "max_registers": cap, "max_registers_source": register_cap_source(), "block_dim": BLOCK_DIM,
            "seconds": round(time.perf_counter() - t0, 1),
            "kernels": rows, "budget": budget}


def format_static_report(rep: dict) -> str:
    head = ["kernel", "arch", "GPU", "registers", "stack B", "spill st B", "spill ld B", "in calls st/ld B",
            "occupancy", f"at block {rep['block_dim']}"]
    body = [[r["kernel"], r["arch"], r["gpu"], str(r["registers"]), str(r["stack_bytes"]), str(r["spill_store_bytes"]),
             str(r["spill_load_bytes"]), f"{r.get('call_spill_store_bytes', 0)} / {r.get('call_spill_load_bytes', 0)}",
             f"{100 * r['occupancy']:.1f} %", f"{100 * r['occupancy_block']:.1f} %"]
            for r in rep["kernels"]]
    widths = [max(len(x) for x in col) for col in zip(head, *body)]
    lines = [f"Static GPU report (no GPU used): Warp {rep['warp']}, {rep['ptxas']}"]
    if rep.get("max_registers"):
        source = rep.get("max_registers_source") or MAX_REGISTERS
        lines.append(f"register cap: {rep['max_registers']} per thread ({source})")
    for row in [head] + body:
        lines.append("  ".join(x.ljust(w) if i < 3 else x.rjust(w) for i, (x, w) in enumerate(zip(row, widths))))
    lines.append("in calls: spills of the functions the kernel calls out of line (the orbit's next state of a "
                 "steady state), assembled under its register count")
    lines.append("occupancy: warps per SM the registers allow, of 64 (65,536 registers per SM, allocated per "
                 "warp in units of 256); at block: whole blocks only")
    for b in rep["budget"]:
        lines.append(f"budget {b['kernel']} on {b['arch']}: at most {b['max_registers']} registers, "
                     f"{b['max_spill_store_bytes']} B spill stores, its calls' included: "
                     f"{'met' if b['ok'] else 'NOT met'}")
    return "\n".join(lines) + "\n"
