"""The two timelines of a recording, both durations (the viewer prints them as times, never
as ticks):

- `t [tau]`: dimensionless time t in units of tau, stored as a duration of t seconds. The
  viewer can only print a duration in seconds, so it shows `+1.593s` at t = 1.593 tau: on this
  timeline read s as tau (the name says so). Resolution 1e-9 tau (durations are whole
  nanoseconds); the exact sample times are stored too (/run/time).
- `physical_time`: seconds (t x tau).

Recordings written before held dimensionless time as a sequence of ticks (`t [tau/N]`, tick
1593 on `t [tau/1000]` at t = 1.593 tau); the reader reads both. When reading back, the
dimensionless timeline is returned as `sim_time` (floats, units of tau)."""

from __future__ import annotations

import re

import numpy as np
import rerun as rr

TAU = "t [tau]"
PHYSICAL = "physical_time"
SIM = "sim_time"  # what the reader calls dimensionless time
RESOLUTION = 1e-9  # tau: a duration's nanosecond
_NAME = re.compile(r"^t \[tau(?:/(\d+))?\]$")


def tau_scale(name: str) -> int | None:
    """The scale of a dimensionless timeline's name (1 for `t [tau]`, N for an older
    recording's `t [tau/N]` ticks), or None for another timeline."""
    m = _NAME.match(name)
    return None if m is None else int(m.group(1) or 1)


class Timelines:
    """Time columns of one recording: every entity is logged on both timelines."""

    name = TAU

    def __init__(self, units):
        self.units = units

    def columns(self, t) -> list:
        t = np.asarray(t, dtype=float)
        return [rr.TimeColumn(TAU, duration=duration(t)), rr.TimeColumn(PHYSICAL, duration=duration(self.units.time_s(t)))]


def duration(seconds) -> np.ndarray:
    """Seconds as whole nanoseconds, rounded to the nearest (rerun releases differ in how they
    convert floats: some truncate)."""
    return np.round(np.asarray(seconds, dtype=float) * 1e9).astype(np.int64).astype("timedelta64[ns]")
