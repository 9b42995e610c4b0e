"""Verification of designed schedules by full simulation, and re-planning.

A plan gives whole periods per waveform; played back to back as ONE continuous
turning-point schedule (SPEC section 2: every ramp at the slew rate, joining ramps between
segments, so h never jumps) it is simulated for every swimmer from the collapsed state at
t = 0 to the schedule's end with the full dynamics: start-up transients and the transients
at every switch are included. Several candidate schedules are simulated in one engine
call (a field bank); each is read at its own end time, where the integrator lands on the
schedule's last kink, so the numbers equal a standalone `swarm run` of that schedule.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..fields import Schedule
from ..population import Population
from ..runs import simulate
from ..status import Status
from .library import Library

MAX_PERMUTED = 5  # segments beyond this are played in library order instead of searched


@dataclass(frozen=True)
class Segment:
    """`periods` whole periods of library waveform `waveform`."""

    waveform: int
    periods: int

    def to_json(self) -> dict:
        return {"waveform": int(self.waveform), "periods": int(self.periods)}


def merge(segments: list[Segment]) -> list[Segment]:
    """Adjacent segments of the same waveform as one (the turning points are the same)."""
    out: list[Segment] = []
    for s in segments:
        if s.periods <= 0:
            continue
        if out and out[-1].waveform == s.waveform:
            out[-1] = Segment(s.waveform, out[-1].periods + s.periods)
        else:
            out.append(s)
    return out


def build_schedule(lib: Library, segments: list[Segment]) -> Schedule:
    """The turning-point schedule [hi, lo] x periods per segment (not periodic: it holds
    its last value after its end). All segments must share dbdt and clip."""
    ws = [lib[s.waveform] for s in segments]
    keys = {(w.params["dbdt"], w.params["clip"]) for w in ws}
    if any(not w.schedulable for w in ws) or len(keys) != 1:
        raise ValueError("schedule: segments must be triangles sharing one dbdt and clip")
    dbdt, clip = keys.pop()
    return Schedule.from_segments([(w.params["hi"], w.params["lo"], s.periods) for w, s in zip(ws, segments)],
                                  dbdt, clip, periodic=False)


def schedule_json(lib: Library, segments: list[Segment]) -> dict:
    """The [field] table of a scenario file playing these segments."""
    sched = build_schedule(lib, segments)
    return {"kind": "schedule", "dbdt": sched.dbdt, "clip": sched.clip, "periodic": False,
            "segments": [{"hi": hi, "lo": lo, "periods": n} for hi, lo, n in sched.segments]}


def evaluate(population: Population, lib: Library, candidates: list[list[Segment]], **run) -> tuple[np.ndarray, np.ndarray]:
    """Displacement (K, N) of every swimmer over each candidate schedule, from the collapsed
    state at t = 0 to the schedule's end, and the statuses (K, N); one simulate call."""
    scheds = [build_schedule(lib, c) for c in candidates]
    n, k = population.size, len(scheds)
    ends = np.array([s.duration for s in scheds])
    times = np.unique(np.concatenate([[0.0], ends]))
    pop = Population.concat([population] * k) if k > 1 else population
    tr = simulate(pop, scheds, 0.0, float(ends.max()), samples=times,
                  field_index=np.repeat(np.arange(k, dtype=np.int32), n), **run)
    x = tr.x.mean(axis=2)  # (T, K N) mean bead position
    disp = np.empty((k, n))
    for j in range(k):
        cols = slice(j * n, (j + 1) * n)
        disp[j] = x[np.searchsorted(times, ends[j]), cols] - x[0, cols]
    return disp, tr.status.reshape(k, n)


def orderings(counts: np.ndarray, policy: str, prefix: list[Segment] = ()) -> list[list[Segment]]:
    """Candidate segment orders for the waveforms with counts > 0, after `prefix`:
    every permutation ("auto", up to MAX_PERMUTED segments) or library order."""
    used = [int(j) for j in np.flatnonzero(np.asarray(counts) > 0)]
    perms = itertools.permutations(used) if policy == "auto" and len(used) <= MAX_PERMUTED else [used]
    out = []
    for p in perms:
        segs = merge(list(prefix) + [Segment(j, int(counts[j])) for j in p])
        if segs not in out:
            out.append(segs)
    return out


def subset(groups: list[slice], per_group: int) -> np.ndarray:
    """At most `per_group` evenly spread swimmer indices per group (for order searches)."""
    idx = []
    for sl in groups:
        m = sl.stop - sl.start
        idx.append(np.unique(np.linspace(sl.start, sl.stop - 1, min(m, per_group)).round().astype(int)))
    return np.concatenate(idx)


def group_means(values: np.ndarray, status: np.ndarray, slices: list[slice]) -> np.ndarray:
    """Per group mean over swimmers that finished OK (NaN if none)."""
    out = np.full(len(slices), np.nan)
    for g, sl in enumerate(slices):
        ok = status[sl] == Status.OK
        if ok.any():
            out[g] = values[sl][ok].mean()
    return out
