"""The two timelines of a recording.

- `t [tau/N]` (the name gives the scale N): dimensionless time as a *sequence* of ticks,
  t = tick / N in units of tau. A sequence, not a duration, so that the viewer does not print
  it in seconds. N is the smallest power of ten (at least 1) under which the typical (median)
  spacing of the logged samples is at least one tick: `t [tau/1000]` for a run of a few periods
  of a fast field, `t [tau/10]` for a cycle of the quasi-static field (period 2000). The exact
  times are stored too (/run/time).
- `physical_time`: seconds (t x tau), a duration; the viewer prints it as such.

When reading a recording back, the dimensionless timeline is returned as `sim_time` (floats,
units of tau)."""

from __future__ import annotations

import re

import numpy as np
import rerun as rr

PHYSICAL = "physical_time"
SIM = "sim_time"  # what the reader calls dimensionless time
DEFAULT_SCALE = 1000  # the timeline a blueprint names when it is not told the recording's
MAX_SCALE = 10 ** 9
_NAME = re.compile(r"^t \[tau(?:/(\d+))?\]$")


def tau_name(scale: int) -> str:
    return "t [tau]" if scale == 1 else f"t [tau/{scale}]"


def tau_scale(name: str) -> int | None:
    """The scale of a dimensionless timeline's name, or None for another timeline."""
    m = _NAME.match(name)
    return None if m is None else int(m.group(1) or 1)


def choose_scale(t: np.ndarray) -> int:
    """The smallest power of ten under which the median spacing of `t` is at least one tick."""
    gaps = np.diff(np.unique(np.asarray(t, dtype=float)))
    gap = float(np.median(gaps)) if gaps.size else 1.0
    scale = 1
    while scale < MAX_SCALE and gap * scale < 1.0:
        scale *= 10
    return scale


class Timelines:
    """Time columns of one recording: every entity is logged on both timelines."""

    def __init__(self, t: np.ndarray, units):
        self.scale = choose_scale(t)
        self.name = tau_name(self.scale)
        self.units = units

    def ticks(self, t) -> np.ndarray:
        return np.round(np.asarray(t, dtype=float) * self.scale).astype(np.int64)

    def columns(self, t) -> list:
        t = np.asarray(t, dtype=float)
        return [rr.TimeColumn(self.name, sequence=self.ticks(t)),
                rr.TimeColumn(PHYSICAL, duration=self.units.time_s(t))]
