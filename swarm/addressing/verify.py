"""Verification of designed schedules by full simulation, and re-planning.

A plan gives whole periods per waveform; played back to back as ONE continuous periodic
turning-point schedule (SPEC section 2: every ramp at the slew rate, joining ramps between
segments and a closing ramp back to the first point, so h never jumps) it is simulated for
every swimmer over one period of the schedule with the full dynamics: start-up transients
and the transients at every switch are included. Start "rest" (the default of a design):
the swimmers rest (x12 = l1, x23 = l2) in zero field at t = 0, the schedule's first turning
point is h = 0, so it ramps up to the first waveform at the slew rate and its closing ramp
brings h back to 0; every displacement from rest counts. Start "collapsed": the paper's
start, collapsed at t = 0 with h already at the first waveform's hi.
Several candidate schedules are simulated in one engine call (a field bank); each is read
at its own cycle boundaries and end, kinks where the integrator lands exactly, so the
numbers equal a standalone `swarm run` of that schedule.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..fields import Field, Schedule
from ..population import Population
from ..engine import simulate
from .library import Library, make

MAX_PERMUTED = 4  # up to this many segments every order is tried; beyond, MAX_ORDERS of them
MAX_ORDERS = 24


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


STARTS = ("rest", "collapsed")


def build_schedule(lib: Library, segments: list[Segment], start: str, gain: float = 1.0,
                   slew: float = 1.0) -> Schedule:
    """The periodic turning-point schedule [hi, lo] x periods per segment, closed by the ramp
    back to its first point: one period of it plays every segment's cycles in full, and
    ends where it started. Start "rest" (a design's default, DesignSpec.start) puts h = 0
    first (the ramp up from zero field; the closing ramp is then the ramp down); "collapsed"
    starts on the first waveform's hi. There is no default: the start must be the one the
    swimmers start from (swarm.addressing.DesignResult.field is the schedule a design played). All segments must share dbdt and clip. `gain` and
    `slew` play it as coils with a calibration error do: h (and its slew and clip) times
    gain, the slew rate once more times slew."""
    ws = [lib[s.waveform] for s in segments]
    keys = {(w.params["dbdt"], w.params["clip"]) for w in ws}
    if not segments or any(not w.schedulable for w in ws) or len(keys) != 1:
        raise ValueError("schedule: one or more segments, triangles sharing one dbdt and clip")
    dbdt, clip = keys.pop()
    segs = [(w.params["hi"], w.params["lo"], s.periods) for w, s in zip(ws, segments)]
    if start not in STARTS:
        raise ValueError(f"start: {start!r} is not one of {', '.join(STARTS)}")
    if start == "collapsed":
        return Schedule.from_segments(segs, dbdt, clip, periodic=True, gain=gain, slew=slew)
    pts = [0.0] + [x for hi, lo, n in segs for x in (hi, lo) * n]
    return Schedule(pts, dbdt, clip, periodic=True, gain=gain, slew=slew)


NOMINAL = (1.0, 1.0)  # coils that play a field as designed: (gain, slew)


def played(waveform: Field, gain: float = 1.0, slew: float = 1.0) -> Field:
    """One schedulable waveform played periodically by coils with a calibration error (h times
    gain, its slew rate once more times slew), as `build_schedule` plays a whole schedule; the
    waveform itself under the coils as designed."""
    if (gain, slew) == NOMINAL:
        return waveform
    lib = Library([make(waveform.kind, **waveform.library_params())])
    return build_schedule(lib, [Segment(0, 1)], "collapsed", gain, slew)


def schedule_json(lib: Library, segments: list[Segment], start: str) -> dict:
    """The [field] table of a scenario file playing these segments (start "rest": its
    turning points, the first one h = 0)."""
    sched = build_schedule(lib, segments, start)
    if start == "rest":
        return {"kind": "schedule", "dbdt": sched.dbdt, "clip": sched.clip,
                "turning_points": [float(x) for x in sched.turning_points]}
    return {"kind": "schedule", "dbdt": sched.dbdt, "clip": sched.clip,
            "segments": [{"hi": hi, "lo": lo, "periods": n} for hi, lo, n in sched.segments]}


def cycle_ends(sched: Schedule, start: str = "collapsed") -> np.ndarray:
    """Start and end times of every cycle of the schedule: its turning points hi and the end
    of its period (start "rest": t = 0, then the his; the ramp up is part of the first cycle)."""
    if start == "rest":
        return np.concatenate([[0.0], sched.turn_times[3::2], [sched.duration]])
    return np.append(sched.turn_times[::2], sched.duration)


@dataclass
class Outcome:
    """What one schedule did to every swimmer: total displacement over one period of the
    schedule, statuses, and per segment the displacement and the in-context rate (the
    displacement over a settled cycle: the second-to-last of the segment, which does not
    contain the joining ramp; the only one for a one-period segment)."""

    segments: list[Segment]
    duration: float
    displacement: np.ndarray  # (N,)
    status: np.ndarray  # (N,)
    segment_displacement: np.ndarray  # (K, N)
    segment_rate: np.ndarray  # (K, N)
    second: np.ndarray | None = None  # (N,) a second play from where the first ended (plays = 2)


def nominal_coils(n: int) -> tuple[list[tuple[float, float]], np.ndarray]:
    """Every one of n swimmers under the schedule as designed."""
    return [NOMINAL], np.zeros(n, np.int32)


def evaluate(population: Population, lib: Library, candidates: list[list[Segment]], start: str = "collapsed",
             plays: int = 1, coils=None, noise=None, streams=None, **run) -> list[Outcome]:
    """Simulate every candidate schedule for every swimmer over one period of the schedule
    (`plays` = 2: two, the state carried over; the second play's displacement as well),
    from `start` ("collapsed" at t = 0, or "rest"), in one simulate call; states are read at
    every cycle boundary (kinks, where the integrator lands exactly). `coils`: (keys, index):
    swimmer m hears the schedule played by coils keys[index[m]] = (gain, slew) (the field
    error of a stress case; build_schedule), keys[0] = (1, 1); default: every swimmer as designed.
    `noise` (swarm.engine.noise.Noise): the swimmers under thermal noise, swimmer m's keyed by
    streams[m] (default m) under every candidate: common random numbers, so candidates differ by
    their schedules only; one noisy run per candidate and coils, each with the step its field's
    replay by `swarm run` takes (swarm.engine.noise.noise_step), the states at the steps nearest
    the cycle ends."""
    n, k = population.size, len(candidates)
    keys, play = coils if coils is not None else nominal_coils(n)
    if tuple(keys[0]) != NOMINAL:
        raise ValueError("coils: the first key must be the schedule as designed, (1, 1)")
    g = len(keys)
    scheds = [[build_schedule(lib, c, start, gain=a, slew=s) for a, s in keys] for c in candidates]
    ends = [[cycle_ends(s, start) for s in row] for row in scheds]
    times = np.unique(np.concatenate([[0.0]] + [e for row in ends for e in row]
                                     + [[plays * s.duration] for row in scheds for s in row]))
    pop = Population.concat([population] * k) if k > 1 else population
    x0 = pop.rest_positions() if start == "rest" else None
    fidx = (np.repeat(np.arange(k), n) * g + np.tile(np.asarray(play), k)).astype(np.int32)
    unsafe = run.pop("allow_unsafe", False) or g > 1  # coils with an error may play beyond the limits
    if noise is not None and noise.kT > 0:
        xm, status = _noisy(population, scheds, ends, times, plays, play, start, noise, streams, unsafe, run)
    else:
        tr = simulate(pop, [s for row in scheds for s in row], 0.0, float(max(plays * s.duration for row in scheds
                                                                              for s in row)),
                      samples=times, x0=x0, field_index=fidx, allow_unsafe=unsafe, **run)
        xm, status = tr.x.mean(axis=2), tr.status  # (T, K N) mean bead position
    out = []
    for j, c in enumerate(candidates):
        cols = xm[:, j * n:(j + 1) * n]
        x = np.empty((ends[j][0].size, n))  # (cycles + 1, N), each swimmer at its own coils' cycle ends
        second = np.empty(n) if plays >= 2 else None
        for q in range(g):
            who = np.flatnonzero(play == q)
            if who.size:
                x[:, who] = cols[np.searchsorted(times, ends[j][q])][:, who]
                if second is not None:
                    second[who] = cols[np.searchsorted(times, 2 * scheds[j][q].duration), who] - x[-1, who]
        cyc = np.diff(x, axis=0)
        bounds = np.concatenate([[0], np.cumsum([s.periods for s in c])])
        seg_d = np.array([cyc[a:b].sum(axis=0) for a, b in zip(bounds[:-1], bounds[1:])])
        seg_r = np.array([cyc[b - 2] if b - a >= 2 else cyc[a] for a, b in zip(bounds[:-1], bounds[1:])])
        out.append(Outcome(c, float(scheds[j][0].duration), x[-1] - x[0], status[j * n:(j + 1) * n], seg_d,
                           seg_r, second))
    return out


def _noisy(population, scheds, ends, times, plays, play, start, noise, streams, unsafe, run):
    """evaluate's noisy runs: (T, K N) mean bead positions at `times` (NaN where a run has no such
    time) and the (K N) statuses."""
    from ..engine.noise import noisy_simulate

    n = population.size
    streams = np.arange(n) if streams is None else np.asarray(streams)
    xm, status = np.full((times.size, len(scheds) * n), np.nan), np.zeros(len(scheds) * n, np.int32)
    for j, row in enumerate(scheds):
        for q, s in enumerate(row):
            who = np.flatnonzero(np.asarray(play) == q)
            if not who.size:
                continue
            pop = population[who]
            ts = np.unique(np.concatenate([[0.0], ends[j][q], s.duration * np.arange(1, plays + 1)]))
            tr = noisy_simulate(pop, s, 0.0, plays * s.duration, noise.kT, seed=noise.seed, samples=ts,
                                x0=pop.rest_positions() if start == "rest" else None, streams=streams[who],
                                steps_per_period=noise.steps_per_period, max_motion=noise.max_motion, allow_unsafe=unsafe,
                                **run)
            cols = j * n + who
            xm[np.ix_(np.searchsorted(times, ts), cols)] = tr.x.mean(axis=2)
            status[cols] = tr.status
    return xm, status


def orderings(counts: np.ndarray, policy: str, prefix: list[Segment] = (), lib: Library | None = None
              ) -> list[list[Segment]]:
    """Candidate segment orders for the waveforms with counts > 0, after `prefix`: with
    "auto" every permutation up to MAX_PERMUTED segments, beyond that the order from the
    highest field down and random others (seeded), MAX_ORDERS in all; "library": library
    order."""
    used = [int(j) for j in np.flatnonzero(np.asarray(counts) > 0)]
    if policy == "auto" and len(used) <= MAX_PERMUTED:
        perms = list(itertools.permutations(used))
    elif policy == "auto":
        rng = np.random.default_rng(0)
        first = sorted(used, key=lambda j: (-lib[j].params["hi"], -lib[j].params["lo"])) if lib is not None else used
        perms = [first] + [list(rng.permutation(used)) for _ in range(MAX_ORDERS - 1)]
    else:
        perms = [used]
    out = []
    for p in perms:
        segs = merge(list(prefix) + [Segment(j, int(counts[j])) for j in p])
        if segs not in out:
            out.append(segs)
    return out
