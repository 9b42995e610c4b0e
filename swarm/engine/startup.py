"""Warp's start-up in this process: `init` (once, with the register cap of the run kernels and
Warp's driver warning captured from stderr), the compile notice of a first launch and the
one-thread-at-a-time load of a kernel module.

The register cap per thread of the CUDA run kernels comes from the environment variable
SWARM_CUDA_MAX_REGISTERS (`register_cap`); docs/pages/explanation/gpu.md explains the budget."""

from __future__ import annotations

import inspect
import os
import sys
import threading

import warp as wp

from ..errors import DeviceError, shown
from ..kernels.runs import CUDA_REGISTERS

wp.config.log_level = wp.LOG_WARNING
_initialized = False
_announced: set = set()
_NO_DRIVER = "Could not find or load the NVIDIA CUDA driver"
MAX_REGISTERS = "SWARM_CUDA_MAX_REGISTERS"  # environment: the CUDA register cap per thread of the run kernels
_REGISTER_RANGE = (24, 255)  # a thread has at most 255; below 24 not even the field kernel fits
CAP_SUPPORTED = "cuda_max_registers" in inspect.signature(wp.kernel).parameters  # a keyword of wp.kernel


def register_cap(environ=None) -> int | None:
    """The register cap per thread of the CUDA run kernels: SWARM_CUDA_MAX_REGISTERS, a whole
    number from 24 to 255, or where it is unset or empty the kernels' own (CUDA_REGISTERS of
    kernels/runs.py, 128: within it they spill nothing on sm_90). The compiler keeps to the cap
    and spills what does not fit to local memory (docs/pages/explanation/gpu.md); at 255 it uses
    as many as it likes. The CPU code is the same whatever the cap. None with a Warp release that
    cannot cap registers (init says so once when the variable is set)."""
    text = _requested(environ)
    if not text:
        return CUDA_REGISTERS if CAP_SUPPORTED else None
    lo, hi = _REGISTER_RANGE
    try:
        cap = int(text)
    except ValueError:
        cap = None
    if cap is None or not lo <= cap <= hi:
        raise DeviceError(f"{MAX_REGISTERS}={shown(text)}: expected a whole number of registers per thread "
                          f"from {lo} to {hi} (or unset: the kernels' own, {CUDA_REGISTERS})")
    return cap if CAP_SUPPORTED else None


def register_cap_source(environ=None) -> str:
    """Where the register cap comes from, as reports name it."""
    if _requested(environ):
        return MAX_REGISTERS
    return f"the run kernels' own; {MAX_REGISTERS} sets another"


def _requested(environ=None) -> str:
    return (os.environ if environ is None else environ).get(MAX_REGISTERS, "").strip()


_CAPPED: set = set()  # the kernel packages (bulk, laboratory) whose modules carry SWARM_CUDA_MAX_REGISTERS's cap


def cap_kernels(laboratory: bool):
    """The cap of SWARM_CUDA_MAX_REGISTERS on the kernel modules of a package (the bulk one, or the
    laboratory's, swarm.kernels.laboratory), once; nothing where the variable asks for none or the
    modules' own cap."""
    cap = register_cap()
    if laboratory in _CAPPED or cap is None or cap == CUDA_REGISTERS:
        return
    from ..kernels.laboratory import module

    for name in ("runs", "langevin"):
        wp.set_module_options({"cuda_max_registers": cap}, module=module(name, laboratory))
    _CAPPED.add(laboratory)


def init():
    """Initialize Warp once, with the register cap of SWARM_CUDA_MAX_REGISTERS on the run
    kernels' module where it is set (register_cap; DeviceError when it is not a valid cap). On
    machines without a CUDA driver Warp's native library prints a warning on stderr; that one line is
    dropped (CPU is the default device), every other line is passed through."""
    global _initialized
    if _initialized:
        return
    cap = register_cap()
    if cap is not None and cap != CUDA_REGISTERS:  # the module's own cap is set where the module is defined
        cap_kernels(False)
    elif cap is None and _requested():
        print(f"{MAX_REGISTERS} is ignored: Warp {wp.config.version} cannot cap the registers of a kernel "
              "(Warp 1.20 can)", file=sys.stderr, flush=True)
    for line in _stderr_of(wp.init).splitlines():
        if _NO_DRIVER not in line:
            print(line, file=sys.stderr)
    _initialized = True


def _stderr_of(fn) -> str:
    """What fn() writes on file descriptor 2 (native code included), captured in a temporary file."""
    import tempfile

    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            fn()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        tmp.seek(0)
        return tmp.read().decode(errors="replace")


def announce_compile(kernel, device: str = "cpu") -> bool:
    """Say once, on stderr, why the first launch waits: Warp compiles a kernel module whose
    binary is not in its cache yet (after installing or changing swarm). True if it said so."""
    try:
        ident = kernel.module.get_module_identifier(_block_dim(kernel, device))
    except Exception:  # an unknown Warp version: say nothing rather than fail
        return False
    if ident in _announced:
        return False
    _announced.add(ident)
    if os.path.isdir(os.path.join(wp.config.kernel_cache_dir, ident)):
        return False
    print("compiling kernels (first run only; later runs load them from Warp's cache)", file=sys.stderr, flush=True)
    return True


def _block_dim(kernel, device) -> int:
    """The block size wp.launch builds the module for: 1 on the CPU, the module's own on CUDA."""
    return 1 if str(device).startswith("cpu") else kernel.module.options.get("block_dim")


_LOAD = threading.Lock()


def preload(kernel, device: str = "cpu"):
    """Load (compile or read from the cache) the module of `kernel` for `device`, one thread at
    a time: shards launch it from several threads, and a first load in two threads at once is
    not safe in every Warp release (docs/pages/reference/versions.md)."""
    with _LOAD:
        kernel.module.load(wp.get_device(device), _block_dim(kernel, device))
