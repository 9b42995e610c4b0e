"""Ahead-of-time compilation of the kernel modules for a CUDA architecture, on any machine
(Warp's NVRTC path; no GPU, no driver): the engine's one use of Warp's AOT host API."""

from __future__ import annotations

import concurrent.futures
import importlib
import os
from pathlib import Path

import warp as wp

from .startup import init


def warp_version() -> str:
    return wp.config.version


def ptx_cache_dir() -> Path:
    """Where compiled PTX is kept (in Warp's kernel cache; the file names hold the module's
    content hash)."""
    return Path(wp.config.kernel_cache_dir) / "swarm-ptx"


def compile_ptx(module: str, archs, out_dir: str | os.PathLike | None = None) -> dict[int, Path]:
    """PTX of kernel module `module` (e.g. 'swarm.kernels.runs') for every architecture of
    `archs`, compiled on this machine (no GPU needed); reused from `out_dir` (default: the
    cache) when the module is unchanged. A CUDA code-generation error raises here."""
    init()
    mod = importlib.import_module(module)
    out_dir = Path(out_dir) if out_dir is not None else ptx_cache_dir()
    out_dir.mkdir(parents=True, exist_ok=True)

    def one(arch):  # a folder per architecture: the two compilations share no file
        folder = out_dir / f"sm_{arch}"
        paths = wp.compile_aot_module(mod, arch=arch, use_ptx=True, module_dir=folder)
        if not paths:  # a Warp release that returns nothing: the PTX file it wrote last
            paths = sorted(folder.glob("*.ptx"), key=os.path.getmtime, reverse=True)
        return arch, Path(paths[0])

    archs = [int(a) for a in archs]
    workers = len(archs) if _parallel_codegen() else 1
    with concurrent.futures.ThreadPoolExecutor(max_workers=workers) as pool:  # NVRTC runs outside the GIL
        return dict(pool.map(one, archs))


def _parallel_codegen() -> bool:
    """Whether this Warp release generates a module's code in two threads at once safely: Warp 1.20
    serializes its code generation (a lock in warp._src.codegen). In a release without the lock two
    architectures compiled at once from a cold cache can get garbled CUDA code, so there they
    compile one after the other."""
    try:
        from warp._src import codegen
    except ImportError:
        return False
    return hasattr(codegen, "_codegen_lock")
