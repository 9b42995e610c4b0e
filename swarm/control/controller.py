"""The closed-loop controller: plays a designed schedule in rounds and, after each round,
re-plans the rest from the tracked positions with the unknowns it has learned (the field gain,
the wall height, the families' magnetic factors: swarm.control.estimate).

State between rounds: every tracked member's centre position, its start position (the
observation before the first round) and so its displacement so far o_r; the plan left (whole
periods per waveform, in play order); the field's last turning point. Decision after a round:

1. the posterior takes the round (swarm.control.estimate). Once the shared gain's 95 %
   interval lies above 1, every later field is commanded weaker by 1 / its estimate (h, dh/dt
   and clip, so the swimmers hear the designed field; never stronger, so every command stays
   inside the safety limits of the design's waveforms); the planning matrix is the addressing
   matrix of the design members at their family's estimated effective gain (g s_f) times that
   factor and at the estimated height offset (bilinear between the matrices at the reference
   points);
2. rows: up to plan_members tracked members per family (evenly spaced quantiles of o_r), row
   i of family f with the rates D_i of the family's design member i mod n_f (the design's
   uncertainty envelope) and the remaining target T_f - o_r;
3. hold: the plan left is kept when its predicted share (every family: |o_r + D_i n - T_f| <=
   b_f) reaches the requested share; otherwise the fraction MILP (swarm.addressing.fraction)
   plans the rest from where the members are, and its plan is taken when it predicts a larger
   smallest share than holding (or stopping now); the waveform in play stays first. A plan
   played to its end is extended the same way (holding it is stopping); after
   Setup.max_rounds rounds in all the experiment stops, whatever is left of its plan.

With no error anywhere the open-loop plan meets its prediction, every round holds and the
closed loop plays the open-loop schedule exactly. Every decision is a JSON-ready dict."""

from __future__ import annotations

import contextvars
import copy
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ..addressing.fraction import plan_fraction
from ..addressing.verify import Segment, merge
from .estimate import Axes, Estimates, Posterior
from ..fields import Schedule
from .rounds import split, turning_points


@dataclass
class Setup:
    """What the controller plans with (swarm.workflows.control builds it from a scenario)."""

    lib: object  # swarm.addressing.Library
    names: list  # the targeted families, in order
    targets: np.ndarray  # (K,) units of a
    bands: np.ndarray  # (K,)
    fraction: float
    design: object  # swarm.addressing.DesignSpec
    control: object  # swarm.control.ControlSpec
    axes: Axes  # the reference points: effective gains x height offsets
    rates: np.ndarray  # (G, D, N, W) displacement per cycle of the design members at each reference point
    member_family: np.ndarray  # (N,) family index of each design member
    posterior: Posterior  # the priors and the reference members (each Controller plays a copy)
    plan0: list = field(default_factory=list)  # the open-loop plan (segments)

    @property
    def keys(self) -> list:
        return [(w.params["dbdt"], w.params["clip"]) if w.schedulable else None for w in self.lib]

    def rates_at(self, gains, height: float = 0.0) -> np.ndarray:
        """(N, W) design members' rates, each at its family's effective gain (gains: (K,), or
        one for every family) and the height offset (bilinear between the reference points)."""
        e = np.broadcast_to(np.asarray(gains, float), (len(self.names),))
        return self.axes.at(self.rates, e, height)[self.member_family, np.arange(self.member_family.size)]

    def rows(self, offsets: np.ndarray, family: np.ndarray, gains, height: float = 0.0):
        """(D, T, b, labels, row family) of the re-plan (module docstring, step 2)."""
        D_all = self.rates_at(gains, height)
        Ds, Ts, bs, labels, fams = [], [], [], [], []
        for f, name in enumerate(self.names):
            o = np.sort(offsets[(family == f) & np.isfinite(offsets)])
            if not o.size:
                continue
            pick = o[np.unique(np.round(np.linspace(0, o.size - 1, min(o.size, self.control.plan_members))).astype(int))]
            mine = D_all[self.member_family == f]
            Ds.append(mine[np.arange(pick.size) % mine.shape[0]])
            Ts.append(self.targets[f] - pick)
            bs.append(np.full(pick.size, self.bands[f]))
            labels += [name] * pick.size
            fams.append(np.full(pick.size, f))
        if not Ds:
            return None
        return np.vstack(Ds), np.concatenate(Ts), np.concatenate(bs), labels, np.concatenate(fams)

    def initial_plan(self) -> list[Segment]:
        """The open-loop plan: the fraction MILP on the design members from rest at gain 1."""
        n = self.member_family.size
        rows = self.rows(np.zeros(n), self.member_family, 1.0)
        p = plan_fraction(*rows[:3], labels=rows[3], fraction=self.fraction, **self.opts())
        return merge([Segment(int(j), int(p.counts[j])) for j in np.flatnonzero(p.counts)])

    @property
    def max_rounds(self) -> int:
        """The closed loop's limit: twice the open-loop plan's rounds, every round counted (a plan
        may be re-planned or extended while that helps, not for ever: the experiment stops there
        whatever is left of its plan)."""
        periods = sum(x.periods for x in self.plan0)
        return 2 * -(-periods // self.control.round_periods)

    def opts(self) -> dict:
        """The planner's options: the [design] section's."""
        d = self.design
        return dict(periods=self.lib.periods, keys=self.keys, max_periods=d.max_periods,
                    max_segments=d.max_segments, switch_cost=d.switch_cost, margin=d.margin)


def shares(pred, T, b, fam, k) -> list[float]:
    inside = np.abs(pred - T) <= b
    return [float(inside[fam == f].mean()) if np.any(fam == f) else 1.0 for f in range(k)]


class Controller:
    """One experiment: `start(positions)` then `observe(positions)` after every round; each
    returns the decision (`play`: the next round, or `done`). Positions: {id: (family, x)}
    in units of a. `closed=False` plays the open-loop plan whatever it sees (the comparison)."""

    def __init__(self, setup: Setup, closed: bool = True):
        self.s, self.closed = setup, closed
        self.posterior = copy.copy(setup.posterior).reset()  # reset() gives the copy its own state
        self.plan = list(setup.plan0)
        self.h = 0.0  # the field's last turning point as commanded (rest: 0)
        self.scale = 1.0  # the factor on every commanded h and dh/dt (1 / the learned gain once it is above 1)
        self.round = 0
        self.start_x: dict = {}
        self.history: list[dict] = []  # every observation's positions, the start first
        self.playing: list[Segment] = []
        self.ahead: list = []  # the reference members' runs through the fields commanded since the last observation
        self.pool: ThreadPoolExecutor | None = None  # where they run, one after the other, while the laboratory plays
        self.reference_s = self.wait_s = 0.0  # of the last decision: the reference's run time, the time waited for it
        self.log: list[dict] = []

    def start(self, positions: dict) -> dict:
        self.start_x = {i: (f, x) for i, (f, x) in positions.items()}
        self.history = [positions]
        return self._next({"decision": "open-loop plan", "plan": [s.to_json() for s in self.plan], "scale": 1.0})

    def displacement(self, positions: dict) -> tuple[np.ndarray, np.ndarray]:
        """(cumulative displacement, family) of the members seen now and at the start."""
        ids = [i for i in positions if i in self.start_x]
        d = np.array([positions[i][1] - self.start_x[i][1] for i in ids], float)
        return d, np.array([self.start_x[i][0] for i in ids], int)

    def observe(self, positions: dict) -> dict:
        """The decision after a round (module docstring), with the seconds it took (`decide_s`)."""
        t0 = time.perf_counter()
        out = self._observe(positions)
        out["decide_s"] = time.perf_counter() - t0
        if self.learns:
            out["reference_s"], out["wait_s"] = self.reference_s, self.wait_s
        return out

    def _observe(self, positions: dict) -> dict:
        s = self.s
        if self.learns:  # the open loop learns nothing: it plays its plan whatever it sees
            self.caught_up()
        self.history.append(positions)
        d, fam = self.displacement(positions)
        ids = list(self.start_x)
        X = np.array([[h[i][1] if i in h else np.nan for h in self.history] for i in ids], float).reshape(len(ids), -1)
        fam_all = np.array([self.start_x[i][0] for i in ids], int)
        learn = self.learns
        est: Estimates = self.posterior.update(X, fam_all) if learn else self.posterior.current
        info = {"estimate": est.to_json(), "tracked": {n: int(np.sum(fam == f)) for f, n in enumerate(s.names)},
                "scale": self.scale}
        if not self.closed:
            return self._next({**info, "decision": "open loop"})
        if self.round >= s.max_rounds:  # however the plans went: an experiment ends
            self.plan = []
            return self._done({**info, "decision": f"stop: {s.max_rounds} rounds played"})
        if est.gain.ci95[0] > 1.0:  # the coils play too strong a field: command it weaker (never stronger: safe)
            self.scale = info["scale"] = 1.0 / est.gain.value
        info["planned_at"] = {"gain": dict(zip(s.names, map(float, est.effective * self.scale))),
                              "height": est.height}
        rows = s.rows(d, fam, est.effective * self.scale, est.height)
        if rows is None:
            return self._next({**info, "decision": "hold (no family tracked)"})
        D, T, b, labels, rf = rows
        k = len(s.names)
        n_hold = np.bincount([x.waveform for x in self.plan], [x.periods for x in self.plan], len(s.lib))
        hold = shares(D @ n_hold, T, b, rf, k)
        info["predicted"] = {"hold": dict(zip(s.names, hold))}
        if min(hold) >= s.fraction:
            return self._next({**info, "decision": "hold" if self.plan else "done"})
        stop = shares(np.zeros(T.size), T, b, rf, k)
        p = plan_fraction(D, T, b, labels=labels, fraction=s.fraction, **s.opts())
        new = shares(D @ p.counts, T, b, rf, k)
        info["predicted"].update(replan=dict(zip(s.names, new)), stop=dict(zip(s.names, stop)))
        if min(stop) > max(min(hold), min(new)):
            self.plan = []
            return self._done({**info, "decision": "stop"})
        if min(new) <= min(hold):
            return self._next({**info, "decision": "hold (no better plan)" if self.plan else "done (no better plan)"})
        now = self.playing[-1].waveform if self.playing else None
        order = sorted(np.flatnonzero(p.counts), key=lambda j: (j != now, j))
        self.plan = merge([Segment(int(j), int(p.counts[j])) for j in order])
        return self._next({**info, "decision": "re-plan", "plan": [x.to_json() for x in self.plan]})

    def _next(self, info: dict) -> dict:
        if not self.plan:
            return self._done(info)
        self.round += 1
        self.playing, self.plan = split(self.plan, self.s.control.round_periods)
        c = self.scale
        pts = [self.h] + [c * x for x in turning_points(self.s.lib, self.playing, self.h)[1:]]
        self.h = pts[-1]
        w = self.s.lib[self.playing[0].waveform].params
        dbdt, clip = c * w["dbdt"], c * w["clip"]
        self.command(pts, dbdt, clip)
        field = Schedule(pts, dbdt, clip, periodic=False)
        out = {"type": "play", "round": self.round, "turning_points": pts, "dbdt": dbdt, "clip": clip,
               "duration": float(field.duration), "segments": [x.to_json() for x in self.playing],
               "left": [x.to_json() for x in self.plan], **info}
        self.log.append(out)
        return out

    def safe(self, why: str) -> dict:
        """The safe step after a missing observation: the field ramped to 0 at the slew rate
        (the swimmers then rest; the next round ramps up from 0)."""
        dbdt = float(self.s.lib[0].params["dbdt"]) * self.scale
        pts = [self.h, 0.0] if self.h != 0 else [0.0]
        if self.h != 0:
            self.command(pts, dbdt, None)
        out = {"type": "safe", "turning_points": pts, "dbdt": dbdt, "clip": None, "duration": abs(self.h) / dbdt,
               "why": why}
        self.h = 0.0
        self.log.append(out)
        return out

    def command(self, pts: list, dbdt: float, clip) -> None:
        """A field is commanded: the reference members start playing it now, on a thread of their
        own (the engine releases the GIL), while the laboratory plays it; the fields in the order
        commanded. The decision after the round then waits only for what is left of them."""
        if not self.learns:
            return
        if self.pool is None:
            self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="swarm-control-reference")
        run = contextvars.copy_context().run  # the engine's executor (a cluster) goes with them
        self.ahead.append(self.pool.submit(run, self._play, pts, dbdt, clip))

    def _play(self, pts: list, dbdt: float, clip) -> float:
        t0 = time.perf_counter()
        self.posterior.play(pts, dbdt, clip)
        return time.perf_counter() - t0

    @property
    def learns(self) -> bool:
        """Whether this loop learns the chamber (closed, with unknowns declared)."""
        return self.closed and bool(self.s.control.unknowns)

    def caught_up(self) -> None:
        """Wait for the reference members' runs through every field commanded since the last
        observation (their errors raised here) and close the observation interval; reference_s:
        the seconds those runs took, wait_s: how long this waited for them."""
        t0 = time.perf_counter()
        ahead, self.ahead = self.ahead, []
        self.reference_s = sum(run.result() for run in ahead)  # the seconds their runs took, on their thread
        self.wait_s = time.perf_counter() - t0  # of which the decision waited for
        self.posterior.close()

    def close(self) -> None:
        """No more fields: the reference thread ends once its runs are done."""
        if self.pool is not None:
            self.pool.shutdown(wait=False, cancel_futures=True)
            self.pool = None

    def _done(self, info: dict) -> dict:
        out = {"type": "done", "rounds": self.round, **info}
        self.log.append(out)
        self.close()
        return out
