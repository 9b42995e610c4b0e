"""Which periodic orbit a swimmer is on. The collapse is hysteretic, so one design under one
field can have two periodic orbits: a steady state (SPEC section 3) finds the one reached from
the collapsed start, a swimmer started from rest (x12 = l1, x23 = l2) may settle on another.

`follow` simulates swimmers cycle by cycle until each has settled (or the cycle limit);
`rest_check` compares the orbit reached from rest with a steady state's; `startup_pulse` is
a field played before the periodic one that brings a swimmer from rest onto the collapsed
orbit, and `check_pulse` verifies that it does.

The criterion. Two orbits are one when their shapes (x12, x23) at the same phase (t a whole
number of periods) agree within ORBIT_TOL. A swimmer from rest has settled when its shape
changes by less than SETTLE_TOL (1 - m) over one cycle, m the reported orbit's Floquet
multiplier: near that orbit the change per cycle is (1 - m) times the distance to it, so a
swimmer still approaching it from farther than ORBIT_TOL (= 10 SETTLE_TOL) is not taken for
settled elsewhere. One that has neither met the orbit nor settled within REST_CYCLES cycles
is reported as not settled.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .engine import simulate
from .fields import H_LIMIT, SLEW_LIMIT, Samples
from .kernels.runs import MIN_CYCLE
from .model import shape
from .progress import Progress
from .status import Status

ORBIT_TOL = 1e-3  # a: shapes at the same phase closer than this are one orbit
SETTLE_TOL = 1e-4  # a: a swimmer changing its shape by less than this over a cycle has settled
STAGE_CYCLES = 2  # cycles simulated between two looks at the unsettled swimmers
REST_CYCLES = 40  # cycles a swimmer from rest is followed at most
PULSE_HOLD = 1.0  # tau the start-up pulse holds h at its top
PULSE_DIGITS = 4  # decimals of the pulse's times and values (ramps rounded up: slower than the limit)
ENTRY_SAMPLES = 4096  # samples of one period searched for the field's highest value

SAME, OTHER, UNSETTLED, FAILED, UNCHECKED = "same", "other orbit", "not settled", "failed", "not checked"


@dataclass
class Followed:
    """Where `follow` left each swimmer, at a whole number of periods: bead positions x (N, 3),
    velocity over the last cycle (a/tau), the shape's change over it (a), the cycles run,
    the engine status (NOT_PERIODIC where it had not settled) and, with a reference orbit,
    the distance of the shape from it (a) and whether it met it (`same`)."""

    x: np.ndarray
    velocity: np.ndarray
    change: np.ndarray
    cycles: np.ndarray
    status: np.ndarray
    distance: np.ndarray
    same: np.ndarray

    @classmethod
    def start(cls, x0) -> "Followed":
        """Swimmers at x0 (N, 3), not yet followed."""
        n = len(x0)
        return cls(np.array(x0, float, copy=True), np.full(n, np.nan), np.full(n, np.inf), np.zeros(n, int),
                   np.full(n, int(Status.NOT_PERIODIC), np.int32), np.full(n, np.inf), np.zeros(n, bool))

    def put(self, index, other: "Followed"):
        """Set the swimmers `index` to those of `other`."""
        for name in self.__dataclass_fields__:
            getattr(self, name)[index] = getattr(other, name)


def _shape(x) -> np.ndarray:
    return np.stack(shape(x), axis=-1)


def follow(pop, field, t0: float, x0, settings, *, reference=None, multiplier=None, progress=None,
           desc: str = "orbit from rest", allow_unsafe: bool = False) -> Followed:
    """Simulate every swimmer of `pop` under the periodic `field` from (t0, x0) in stages of
    STAGE_CYCLES cycles, each ending at a whole number of cycles, until it has settled (see
    the module docstring), met the `reference` orbit (its bead positions at a whole number of
    periods, (N, 3)) or failed, at most REST_CYCLES cycles after the first whole cycle. A
    cycle is the field period or, for a period under MIN_CYCLE (1 tau), the smallest whole
    number of periods lasting that long, as in a steady state. `multiplier`: the reference
    orbit's Floquet multipliers. `cycles` of the result counts field periods. Progress (True /
    False / None: swarm.progress.shown) counts the swimmers decided."""
    n, P = pop.size, float(field.period)
    per = 1 if P >= float(MIN_CYCLE) else int(np.ceil(float(MIN_CYCLE) / P))  # periods per cycle (kernels/runs.py)
    C = per * P
    ref = None if reference is None else _shape(np.asarray(reference, float))
    factor = np.ones(n)
    if multiplier is not None:
        m = np.asarray(multiplier, float)
        factor = np.where(np.isfinite(m) & (m < 1), 1 - np.clip(m, 0, 1), 1.0)
    out = Followed.start(x0)
    todo = np.arange(n)
    first = np.ceil(t0 / C - 1e-9)  # the first whole cycle at or after t0
    start, end, cycles = float(t0), (first + STAGE_CYCLES) * C, STAGE_CYCLES
    bar = Progress(n, desc, None if callable(progress) else progress)  # a callable counts an engine run's chunks
    try:
        while todo.size and cycles <= REST_CYCLES:
            tr = simulate(pop[todo], field, start, end, samples=np.array([end - C, end]), x0=out.x[todo],
                          settings=settings, progress=False, allow_unsafe=allow_unsafe)
            s = _shape(tr.x)
            out.x[todo] = tr.final_x
            out.cycles[todo] = cycles * per
            out.velocity[todo] = (tr.x[1].mean(axis=1) - tr.x[0].mean(axis=1)) / C
            out.change[todo] = np.abs(s[1] - s[0]).max(axis=1)
            failed = tr.status != Status.OK
            done = failed | (out.change[todo] <= SETTLE_TOL * factor[todo])
            if ref is not None:
                out.distance[todo] = np.abs(s[1] - ref[todo]).max(axis=1)
                out.same[todo] = ~failed & (out.distance[todo] <= ORBIT_TOL)
                done |= out.same[todo]
            out.status[todo[done]] = np.where(failed[done], tr.status[done], int(Status.OK))
            bar.update(int(done.sum()))
            todo = todo[~done]
            start, end, cycles = end, end + STAGE_CYCLES * C, cycles + STAGE_CYCLES
    finally:
        bar.close(stopped_early=True)
    return out


@dataclass
class OrbitCheck:
    """Per swimmer: the orbit reached from rest beside a steady state's. verdict (SAME, OTHER,
    UNSETTLED, FAILED, or UNCHECKED where the steady state was not ok), velocity from rest
    (a/tau, over its last cycle), cycles followed, distance of its shape from the steady
    orbit's (a); `pulse` the start-up pulse (None when no swimmer needed one) and
    `pulse_tried` the swimmers it was tried on (the flagged ones whose steady orbit is not the
    slower), `pulse_reaches` whether it brought each onto the steady orbit; elapsed_s the time
    the check took."""

    verdict: np.ndarray
    velocity: np.ndarray
    cycles: np.ndarray
    distance: np.ndarray
    pulse: "Pulse | None"
    pulse_tried: np.ndarray
    pulse_reaches: np.ndarray
    elapsed_s: float = 0.0

    @property
    def flagged(self) -> np.ndarray:
        """Swimmers whose orbit from rest is not the one reported (other orbit or not settled)."""
        return np.isin(self.verdict, (OTHER, UNSETTLED))


def rest_check(pop, field, steady, settings, *, progress=None, allow_unsafe: bool = False) -> OrbitCheck:
    """Follow every swimmer whose steady state is ok from rest and compare (module docstring);
    where the steady orbit is the faster one and not reached from rest, try the start-up pulse."""
    t_start = time.perf_counter()
    n = pop.size
    verdict = np.full(n, UNCHECKED, dtype=object)
    velocity, distance = np.full(n, np.nan), np.full(n, np.nan)
    cycles = np.zeros(n, int)
    tried, reaches = np.zeros(n, bool), np.zeros(n, bool)
    idx = np.flatnonzero(steady.status == Status.OK)
    pulse = None
    if idx.size:
        sub = pop[idx]
        f = follow(sub, field, 0.0, sub.rest_positions(), settings, reference=steady.final_x[idx],
                   multiplier=steady.multiplier[idx], progress=progress, allow_unsafe=allow_unsafe)
        v = np.where(f.same, SAME, np.where(f.status == Status.NOT_PERIODIC, UNSETTLED,
                                            np.where(f.status == Status.OK, OTHER, FAILED)))
        verdict[idx], velocity[idx], cycles[idx], distance[idx] = v, f.velocity, f.cycles, f.distance
        want = idx[((v == OTHER) & (np.abs(steady.velocity[idx]) > np.abs(f.velocity))) | (v == UNSETTLED)]
        if want.size:
            pulse = startup_pulse(field)
            tried[want] = True
            reaches[want] = check_pulse(pop[want], field, pulse, steady.final_x[want], steady.multiplier[want],
                                        settings, progress=progress, allow_unsafe=allow_unsafe)
    return OrbitCheck(verdict.astype(str), velocity, cycles, distance, pulse, tried, reaches,
                      time.perf_counter() - t_start)


@dataclass(frozen=True)
class Pulse:
    """A start-up pulse: the field h(t) at times t (linear in between, from h = 0 with the
    swimmer at rest), after which the periodic field is played from its time t_enter (where
    it is highest, h = h_enter)."""

    t: tuple
    h: tuple
    t_enter: float
    h_enter: float

    @property
    def field(self) -> Samples:
        return Samples(self.t, self.h)

    @property
    def duration(self) -> float:
        return self.t[-1]

    def snippet(self) -> str:
        """The pulse as a scenario's [field] table (TOML lines)."""
        nums = lambda a: "[" + ", ".join(f"{x:g}" for x in a) + "]"
        return f'[field]\nkind = "samples"\nt = {nums(self.t)}\nh = {nums(self.h)}'

    def to_json(self) -> dict:
        return {"t": list(self.t), "h": list(self.h), "t_enter": self.t_enter, "h_enter": self.h_enter}


def startup_pulse(field) -> Pulse:
    """From rest with no field: ramp h up to the safety limit (1, or the field's top if
    higher) at the slew limit, hold it PULSE_HOLD tau (both springs collapse), ramp down at
    the slew limit to the periodic field's highest value, and enter the field there."""
    P = float(field.period)
    ts = np.linspace(0.0, P, ENTRY_SAMPLES, endpoint=False)
    hs = np.asarray(field(ts), float)
    k = int(np.argmax(hs))
    t_enter, h_enter = float(ts[k]), float(hs[k])
    h_enter = float(np.round(h_enter, PULSE_DIGITS))  # the field's top to the digits the pulse is written with
    top = max(H_LIMIT, h_enter)
    ramp = lambda dh: float(np.ceil(dh / SLEW_LIMIT * 10**PULSE_DIGITS) / 10**PULSE_DIGITS)  # never above the limit
    t, h = [0.0, ramp(top), ramp(top) + PULSE_HOLD], [0.0, top, top]
    if top > h_enter:
        t.append(t[-1] + ramp(top - h_enter))
        h.append(h_enter)
    return Pulse(tuple(float(np.round(x, PULSE_DIGITS)) for x in t), tuple(h), t_enter, h_enter)


def check_pulse(pop, field, pulse: Pulse, reference, multiplier, settings, *, progress=None,
                allow_unsafe: bool = False) -> np.ndarray:
    """Whether the pulse, played from rest and followed by the periodic field from t_enter,
    brings each swimmer onto the reference orbit (its bead positions at a whole period)."""
    tr = simulate(pop, pulse.field, 0.0, pulse.duration, samples=2, x0=pop.rest_positions(), settings=settings,
                  progress=False, allow_unsafe=allow_unsafe)
    ok = tr.status == Status.OK
    reaches = np.zeros(pop.size, bool)
    if ok.any():
        i = np.flatnonzero(ok)
        f = follow(pop[i], field, pulse.t_enter, tr.final_x[i], settings, reference=np.asarray(reference)[i],
                   multiplier=np.asarray(multiplier)[i], progress=progress, desc="start-up pulse",
                   allow_unsafe=allow_unsafe)
        reaches[i] = f.same
    return reaches
