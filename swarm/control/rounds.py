"""Rounds of a schedule: the field one round plays and the swimmers' motion under it.

A plan is a list of segments (swarm.addressing.verify.Segment: whole periods of one library
triangle). A round takes its next `round_periods` periods (across segment ends) and plays
them as one continuous turning-point field (SPEC section 2) that starts where the previous
round ended: turning points [h_last, hi, lo, hi, lo, ...], every ramp at the slew rate, so
h never jumps between rounds; a round ends on its last lo. Played back to back, the rounds
are exactly the turning-point schedule of the whole plan from rest (h_last = 0 first)."""

from __future__ import annotations

import numpy as np

from ..addressing.library import Library
from ..addressing.verify import Segment, merge
from ..engine import simulate
from ..fields import Schedule


def split(plan: list[Segment], periods: int) -> tuple[list[Segment], list[Segment]]:
    """(the first `periods` periods of `plan`, the rest)."""
    now, rest, left = [], [], periods
    for s in plan:
        take = min(left, s.periods)
        if take:
            now.append(Segment(s.waveform, take))
        if s.periods > take:
            rest.append(Segment(s.waveform, s.periods - take))
        left -= take
    return merge(now), merge(rest)


def turning_points(lib: Library, segments: list[Segment], h_start: float) -> list[float]:
    """[h_start, hi, lo, ...] of the segments' periods (h_start: where the field is now)."""
    return [float(h_start)] + [float(x) for s in segments for x in (lib[s.waveform].params["hi"],
                                                                     lib[s.waveform].params["lo"]) * s.periods]


def commanded(message: dict, gain: float = 1.0, slew: float = 1.0) -> Schedule | None:
    """The field of a `play` or `safe` message as coils with field gain `gain` and slew error
    `slew` play it (1, 1: as commanded; swarm.addressing.verify.build_schedule); None for a
    step that plays nothing (the field already off)."""
    pts = message["turning_points"]
    if len(pts) < 2:
        return None
    return Schedule(pts, message["dbdt"], message["clip"], periodic=False, gain=gain, slew=slew)


def play(pop, field, x0: np.ndarray, *, kT: float = 0.0, seed: int = 0, streams=None, settings=None,
         steps_per_period: int | None = None, max_motion: float = 0.0,
         units=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every swimmer of `pop` from bead positions x0 (N, 3) through one round's field:
    (final positions (N, 3), centre displacement (N,), status), with thermal noise at kT
    (keyed by `seed` and `streams`) or without."""
    t1 = float(field.duration)  # allow_unsafe: coils with a gain error play beyond the limits (the commands do not)
    if kT > 0:
        from ..engine.noise import STEPS_PER_PERIOD, noisy_simulate

        kw = {} if units is None else {"units": units}
        tr = noisy_simulate(pop, field, 0.0, t1, kT, seed=seed, samples=np.array([0.0, t1]), x0=x0, streams=streams,
                            settings=settings, steps_per_period=steps_per_period or STEPS_PER_PERIOD,
                            max_motion=max_motion, progress=False, allow_unsafe=True, **kw)
    else:
        tr = simulate(pop, field, 0.0, t1, samples=np.array([0.0, t1]), x0=x0, settings=settings, progress=False,
                      allow_unsafe=True)
    final = np.asarray(tr.final_x)
    return final, final.mean(axis=1) - np.asarray(x0).mean(axis=1), np.asarray(tr.status)
