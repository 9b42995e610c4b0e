"""How much a request may ask of this machine: arrays that would not fit in memory are
refused before they are made, with the size they would need."""

from __future__ import annotations

import os

INT32_MAX = 2**31 - 1  # counts that reach the kernels are 32-bit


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
