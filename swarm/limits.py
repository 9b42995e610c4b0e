"""How much a request may ask of this machine: arrays that would not fit in memory are
refused before they are made, with the size they would need."""

from __future__ import annotations

import math
import os

INT32_MAX = 2**31 - 1  # counts that reach the kernels are 32-bit
MAX_THREADS = 4096  # CPU threads one run may shard over (solver.threads, --threads)


class TooLargeError(ValueError):
    """A request whose arrays would not fit in this machine's memory."""


def available_bytes() -> int:
    """Memory this process can still use: MemAvailable (Linux), else physical memory."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (OSError, ValueError):
        return 2**34


def size_text(n: float) -> str:
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} bytes"


def check_fits(nbytes: float, what: str, hint: str = ""):
    """Raise TooLargeError unless `nbytes` fit in the memory available now."""
    have = available_bytes()
    if nbytes > have:
        raise TooLargeError(f"{what} would need {size_text(nbytes)} of memory; {size_text(have)} are available"
                            + (f" ({hint})" if hint else ""))


BYTES_PER_SWIMMER = 1024  # design arrays, label, engine state and results of one swimmer
BYTES_PER_SAMPLE = 3 * 8 * 3  # positions of one swimmer at one sample time, and two working copies


def check_swimmers(n: float, what: str, samples: float = 0):
    """`n` swimmers (with `samples` stored sample times each) must fit in memory."""
    check_fits(n * (BYTES_PER_SWIMMER + samples * BYTES_PER_SAMPLE), what,
               "fewer swimmers" + (" or fewer samples" if samples else ""))


def check_product(sizes, what: str, nbytes_each: float, hint: str = "") -> int:
    """The product of the axis sizes `sizes` (exact, in whole numbers), checked against the
    memory available before anything of that size is made; returns it. The message names
    every factor: "design.waveforms: 100000 x 100000 = 1e+10 grid points would need ..."."""
    sizes = [int(s) for s in sizes]
    n = math.prod(sizes)
    shape = " x ".join(map(str, sizes)) + (f" = {n:.4g}" if len(sizes) > 1 else "")
    check_fits(n * nbytes_each, f"{what}: {shape}", hint)
    return n


BYTES_PER_WORKER = 256 * 2**20  # one worker process of local:N (Python, numpy, the kernels, a chunk)
MAX_OVERSUBSCRIBE = 4  # local:N may ask for up to this many worker processes per core


def cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def check_processes(n: int, what: str) -> int:
    """`n` worker processes on this machine: refused beyond MAX_OVERSUBSCRIBE per core or
    beyond the memory BYTES_PER_WORKER each would need."""
    have = cores()
    if n > MAX_OVERSUBSCRIBE * have:
        raise TooLargeError(f"{what}: {n} worker processes on {have} core(s); at most {MAX_OVERSUBSCRIBE * have} "
                            f"({MAX_OVERSUBSCRIBE} per core)")
    check_fits(n * BYTES_PER_WORKER, f"{what}: {n} worker processes", "fewer worker processes")
    return n
