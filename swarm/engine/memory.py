"""Device memory and device facts from Warp, for the benchmarks: the one place outside the
engine's launches that calls Warp's host API for them."""

from __future__ import annotations

import warp as wp

_UNITS = {"B": 1, "KB": 1024, "MB": 1024**2, "GB": 1024**3, "TB": 1024**4}


def peak_from_report(text: str, device: str) -> int | None:
    """Peak bytes of ``device`` from the text of Warp's allocation tracker report
    ("  Peak usage:" followed by lines "    DEVICE   SIZE UNIT")."""
    lines = text.splitlines()
    try:
        start = next(i for i, line in enumerate(lines) if line.strip() == "Peak usage:")
    except StopIteration:
        return None
    for line in lines[start + 1:]:
        parts = line.split()
        if len(parts) != 3 or parts[2] not in _UNITS:
            break
        if parts[0] == device:
            try:
                return int(float(parts[1]) * _UNITS[parts[2]])
            except ValueError:
                return None
    return None


class MemoryProbe:
    """Device memory Warp allocates during one run: the allocation tracker's peak (every
    device) and, on CUDA with a memory pool, the rise of the pool's high-water mark."""

    def __init__(self, device: str):
        self.device = device
        self.cuda = device.startswith("cuda")
        self.pool = self.cuda and wp.get_device(device).is_mempool_supported and wp.is_mempool_enabled(device)
        self.text: list[str] = []

    def __enter__(self):
        self.current0 = wp.get_mempool_used_mem_current(self.device) if self.pool else None
        self.high0 = wp.get_mempool_used_mem_high(self.device) if self.pool else None
        self.tracker = None
        if hasattr(wp, "ScopedMemoryTracker"):  # not in older Warp releases: the pool mark alone then
            self.tracker = wp.ScopedMemoryTracker("bench", print=False, report_func=self.text.append)
            self.tracker.__enter__()
            self.tracker.clear()
        return self

    def __exit__(self, *exc):
        if self.tracker is not None:
            self.tracker.report()
            self.tracker.__exit__(*exc)
        high1 = wp.get_mempool_used_mem_high(self.device) if self.pool else None
        self.tracked_peak = peak_from_report(self.text[-1] if self.text else "", self.device)
        # the pool's mark only rises: a run below an earlier peak leaves it where it was
        self.pool_peak = int(high1 - self.current0) if self.pool and high1 > self.high0 else None
        return False

    def result(self, n: int) -> dict:
        peak = self.tracked_peak if self.tracked_peak is not None else self.pool_peak
        return {"tracked_peak_bytes": self.tracked_peak, "mempool_peak_bytes": self.pool_peak,
                "bytes_per_swimmer": float(peak / n) if self.cuda and peak is not None else None}

def device_info(device: str) -> dict:
    """Name, architecture, memory and memory-pool use of a CUDA device."""
    d = wp.get_device(device)
    return {"gpu": d.name, "gpu_arch": getattr(d, "arch", None), "gpu_memory_bytes": int(d.total_memory),
            "mempool": bool(d.is_mempool_supported and wp.is_mempool_enabled(device))}
