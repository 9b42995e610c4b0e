"""The design loop: plan (MILP on the addressing matrix), verify by full simulation,
re-plan from the achieved state, up to max_rounds verification rounds.

Round 1 plays the minimum-time plan; with order "auto" every order of its segments is
simulated (on a few swimmers per group) and the most accurate one kept, since transients
make the order matter. A round that misses its band is followed by candidates simulated
together in one batch, the best kept (within tolerance and shortest, else closest):

- "adjust": the same segments in the same order with new counts, planned on what the
  simulation measured (the achieved displacement and each segment's rate over a settled
  cycle in context, which includes the swimmer's actual, possibly hysteretic, state);
- "replan": the whole library again, targets corrected by the measured transient offsets
  (achieved minus the steady-state model's prediction);
- "append" (only when neither exists): the schedule continued from the state it reached
  with a correction planned for the remaining displacement.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..engine import simulate
from ..fields import Schedule
from ..population import Population
from ..status import Status, warn_failed
from .library import Library
from .matrix import AddressingMatrix
from .fraction import family_index, fractions_of, plan_fraction, solve_fraction
from .planner import Plan, adjust, plan, scale
from .spec import DesignSpec
from ..groups import group_means, per_group
from .verify import Outcome, Segment, build_schedule, evaluate, merge, nominal_coils, orderings

ORDER_SUBSET = 8  # swimmers per group simulated when searching segment orders


class Rows:
    """The constrained rows of the MILP: one per targeted group ("mean") or one per swimmer
    of a targeted group ("every", "fraction"), with targets, bands, labels and weights."""

    def __init__(self, matrix: AddressingMatrix, spec: DesignSpec, slices: list[slice] | None = None):
        self.spec = spec
        self.slices = slices or matrix.slices
        self.targeted = [g for g, name in enumerate(matrix.groups) if name in spec.targets]
        self.names = [matrix.groups[g] for g in self.targeted]
        if spec.criterion == "mean":
            self.members = [[g] for g in self.targeted]
        else:
            self.members = [list(range(self.slices[g].start, self.slices[g].stop)) for g in self.targeted]
        self.labels = [n for n, m in zip(self.names, self.members) for _ in m]
        self.T = np.array([spec.targets[lab] for lab in self.labels])
        self.b = np.array([spec.band(lab) for lab in self.labels])
        self.weight = np.array([len(m) for m in self.members for _ in m], float)
        self.scale = scale(self.T, self.b)
        self.family = family_index(self.labels)[1]

    def fractions(self, a: np.ndarray) -> dict[str, float]:
        """Share of each targeted family's rows inside the band (criterion "fraction")."""
        return dict(zip(self.names, map(float, fractions_of(a, self.T, self.b, self.family, len(self.names)))))

    def of(self, values: np.ndarray, status: np.ndarray) -> np.ndarray:
        """Row values from per-swimmer values: group means over OK swimmers, or the swimmers."""
        if self.spec.criterion == "mean":
            return group_means(values, status, [self.slices[g] for g in self.targeted])
        idx = np.concatenate(self.members)
        return np.where(status[idx] == Status.OK, values[idx], np.nan)

    def excess(self, a: np.ndarray) -> float:
        """Largest miss beyond the band, as a fraction of the target scale (<= 0: within);
        for "fraction": the requested share minus the smallest family share inside."""
        if self.spec.criterion == "fraction":
            return float(self.spec.fraction - min(self.fractions(a).values()))
        e = (np.abs(a - self.T) - self.b) / self.scale
        return float(np.max(np.where(np.isfinite(e), e, np.inf)))


@dataclass
class Round:
    """One verification round: the schedule simulated and what it achieved (group means)."""

    index: int
    kind: str  # "plan", "adjust", "replan" or "append"
    segments: list[Segment]
    duration: float
    predicted: dict[str, float]  # steady-state model: sum of periods x displacement per cycle
    achieved: dict[str, float]
    error: dict[str, float]  # (achieved - target) / scale, per targeted group
    within: bool
    candidates: int
    failed: int = 0  # swimmers whose simulation did not finish OK
    fractions: dict | None = None  # criterion "fraction": share of each family inside its band

    def to_json(self) -> dict:
        return {"round": self.index, "kind": self.kind, "schedule": [s.to_json() for s in self.segments],
                "duration": self.duration, "predicted": self.predicted, "achieved": self.achieved,
                "error": self.error, "within": self.within, "candidates": self.candidates, "failed": self.failed,
                **({"fractions": self.fractions} if self.fractions is not None else {})}


@dataclass
class DesignResult:
    """The outcome: every round, the chosen one, and for infeasible targets the reasons and
    the closest reachable point of the linear model."""

    targets: dict[str, float]
    bands: dict[str, float]
    rounds: list[Round]
    best: int
    feasible: bool  # the linear model found a plan meeting every band
    reasons: list[str] = field(default_factory=list)
    closest: dict[str, float] | None = None
    closest_fractions: dict[str, float] | None = None  # criterion "fraction": the model's best shares
    displacement: np.ndarray | None = None  # (N,) per swimmer in the chosen round (NaN: its status is not ok)
    status: np.ndarray | None = None
    stopped: str = ""  # why re-planning ended early, if it did
    criterion: str = "mean"  # what "within tolerance" was judged on: group means, or every swimmer
    # what replays the chosen round: the library, the start ("rest" or "collapsed", DesignSpec.start),
    # the swimmers simulated and the settings the rounds ran with (None: a result built by hand)
    library: Library | None = None
    start: str | None = None
    population: Population | None = None
    run: dict = field(default_factory=dict)

    def __repr__(self) -> str:
        f = self.final
        plan = " + ".join(f"{s.periods} x #{s.waveform}" for s in f.segments)
        achieved = ", ".join(f"{k} {v:.4g}" for k, v in f.achieved.items())
        return (f"DesignResult({self.outcome}: {plan}, {f.duration:.5g} tau from {self.start or '?'}; achieved "
                f"{achieved}; targets {self.targets}; round {self.best + 1} of {len(self.rounds)})")

    @property
    def field(self) -> Schedule:
        """The chosen schedule as it was played: its turning points from the design's start
        (from rest, h ramps up from 0 first; collapsed, it starts on the first waveform's hi)."""
        if self.library is None or self.start is None:
            raise ValueError("field: this DesignResult holds no library and start (it was built by hand)")
        return build_schedule(self.library, self.final.segments, self.start)

    def replay(self, samples=2, **overrides):
        """The chosen schedule (`field`) simulated again for one period of it, from the
        design's start (from rest: x0 = the rest positions; collapsed: collapsed at t = 0),
        for the swimmers the design simulated, with the settings its rounds ran with (keyword
        overrides change them, e.g. tol=1e-8): a swarm.Trajectory whose `displacement` is the
        design's `displacement` and whose status its `status`. The coils play the schedule as
        designed (a stress case's field errors are left out)."""
        if self.population is None:
            raise ValueError("replay: this DesignResult holds no population (it was built by hand)")
        f, pop = self.field, self.population
        x0 = pop.rest_positions() if self.start == "rest" else None
        tr = simulate(pop, f, 0.0, f.duration, samples=samples, x0=x0, **{"progress": False, **self.run, **overrides})
        warn_failed(tr.status, "displacements are")
        return tr

    @property
    def final(self) -> Round:
        return self.rounds[self.best]

    @property
    def within(self) -> bool:
        return self.final.within

    @property
    def outcome(self) -> str:
        """"ok" (verified within tolerance), "missed" (the model found a plan but the
        simulation missed after every round) or "infeasible" (no plan: see reasons)."""
        if self.final.within:
            return "ok"
        return "missed" if self.feasible else "infeasible"


def totals(segments: list[Segment], w: int) -> np.ndarray:
    n = np.zeros(w, int)
    for s in segments:
        n[s.waveform] += s.periods
    return n


class _Loop:
    """State of one design: the rows, the model, the rounds simulated so far."""

    def __init__(self, population, matrix: AddressingMatrix, spec: DesignSpec, run: dict, coils=None, noise=None,
                 streams=None):
        self.pop, self.m, self.spec, self.run = population, matrix, spec, {"progress": False, **run}
        self.noise = noise
        self.streams = np.arange(population.size) if streams is None else np.asarray(streams)
        self.coils = coils or nominal_coils(population.size)
        self.lib = matrix.library
        self.rows = Rows(matrix, spec)
        self.keys = [(w.params["dbdt"], w.params["clip"]) if w.schedulable else None for w in self.lib]
        self.gD = np.nan_to_num(matrix.group_displacement())
        if spec.criterion == "mean":
            self.D = matrix.group_displacement()[self.rows.targeted]
        else:
            self.D = np.where(matrix.ok, matrix.displacement, np.nan)[np.concatenate(self.rows.members)]
        self.how = {"start": spec.start, "plays": 2 if spec.repeat else 1}
        self.rounds: list[Round] = []
        self.outcomes: list[Outcome] = []
        self.scores: list[float] = []

    def score(self, rows: Rows, o: Outcome) -> float:
        """The candidate's miss (rows.excess); with `repeat`, the worse of the two plays."""
        e = rows.excess(rows.of(o.displacement, o.status))
        if o.second is not None:
            e = max(e, rows.excess(rows.of(o.second, o.status)))
        return e

    def plan(self, T, allowed=None) -> Plan:
        s = self.spec
        if s.criterion == "fraction":
            return plan_fraction(self.D, T, self.rows.b, self.lib.periods, allowed or self.keys, self.rows.labels,
                                 s.fraction, max_periods=s.max_periods, max_segments=s.max_segments,
                                 switch_cost=s.switch_cost, margin=s.margin)
        return plan(self.D, T, self.rows.b, self.lib.periods, allowed or self.keys, self.rows.labels,
                    max_periods=s.max_periods, max_segments=s.max_segments, switch_cost=s.switch_cost,
                    margin=s.margin, row_weight=self.rows.weight)

    def simulate(self, kinds: list[str], cands: list[list[Segment]], search: bool) -> None:
        """Simulate the candidates (an order search on a subset first if `search`) and
        record the best as the next round."""
        sub = per_group(self.m.slices, ORDER_SUBSET)
        if search and len(cands) > 1 and sub.size < self.pop.size:
            srows = Rows(self.m, self.spec, _sub_slices(self.m.slices, sub))
            res = evaluate(self.pop[sub], self.lib, cands, coils=(self.coils[0], self.coils[1][sub]), **self.how,
                           noise=self.noise, streams=self.streams[sub], **self.run)
            k = int(np.argmin([self.score(srows, o) for o in res]))
            cands, kinds = [cands[k]], [kinds[k]]
        res = evaluate(self.pop, self.lib, cands, coils=self.coils, **self.how, noise=self.noise, streams=self.streams,
                       **self.run)
        scores = [self.score(self.rows, o) for o in res]
        within = [j for j in range(len(cands)) if scores[j] <= 0]
        k = min(within, key=lambda j: res[j].duration) if within else int(np.argmin(scores))
        o, names = res[k], self.m.groups
        ach = group_means(o.displacement, o.status, self.m.slices)
        pred = self.gD @ totals(o.segments, len(self.lib))
        err = {n: float((ach[g] - self.spec.targets[n]) / self.rows.scale[self.rows.labels.index(n)])
               for g, n in zip(self.rows.targeted, self.rows.names)}
        self.rounds.append(Round(len(self.rounds) + 1, kinds[k], o.segments, o.duration,
                                 {n: float(pred[g]) for g, n in enumerate(names)},
                                 {n: float(ach[g]) for g, n in enumerate(names)}, err, bool(scores[k] <= 0),
                                 len(cands), int(np.sum(o.status != Status.OK)),
                                 self.rows.fractions(self.rows.of(o.displacement, o.status))
                                 if self.spec.criterion == "fraction" else None))
        self.outcomes.append(o)
        self.scores.append(scores[k])

    def centred(self, i: int) -> float:
        """Smallest family share of round i's members inside margin * band (fraction)."""
        o, rows = self.outcomes[i], self.rows
        a = rows.of(o.displacement, o.status)
        return float(min(fractions_of(a, rows.T, self.spec.margin * rows.b, rows.family, len(rows.names))))

    def candidates(self) -> tuple[list[str], list[list[Segment]], list[str]]:
        """Re-planning candidates from the last round's simulated state (module docstring)."""
        o, spec, rows = self.outcomes[-1], self.spec, self.rows
        a = rows.of(o.displacement, o.status)
        cands, kinds, why = [], [], []

        def add(kind, segs):
            if segs and segs not in cands and segs != o.segments:
                cands.append(segs)
                kinds.append(kind)

        rates = np.array([rows.of(r, o.status) for r in o.segment_rate]).T  # (R, K)
        periods = np.array([self.lib[s.waveform].period for s in o.segments])
        old = [s.periods for s in o.segments]
        if spec.criterion == "fraction":
            p = solve_fraction(rates, rows.T - a + np.nan_to_num(rates) @ old, rows.b, periods,
                               np.ones(len(old), bool), rows.labels, max_periods=spec.max_periods,
                               margin=spec.margin, min_periods=1)
        else:
            p = adjust(rates, a, old, rows.T, rows.b, periods, max_periods=spec.max_periods, margin=spec.margin)
        if p is not None:
            add("adjust", merge([Segment(s.waveform, int(n)) for s, n in zip(o.segments, p.counts)]))
        else:
            why.append("adjust: no counts of the same segments meet every band in the measured model")
        p1 = self.plan(rows.T - np.nan_to_num(a - np.nan_to_num(self.D) @ totals(o.segments, len(self.lib))))
        if p1.feasible or (spec.criterion == "fraction" and p1.used.size):
            order = [s.waveform for s in o.segments if p1.counts[s.waveform] > 0]
            order += [int(j) for j in p1.used if j not in order]
            add("replan", merge([Segment(j, int(p1.counts[j])) for j in dict.fromkeys(order)]))
        else:
            why.append("replan: " + "; ".join(p1.reasons))
        if not cands:
            key = self.keys[o.segments[0].waveform]
            p2 = self.plan(rows.T - np.nan_to_num(a), [k if k == key else None for k in self.keys])
            if p2.feasible and p2.used.size:
                for c in orderings(p2.counts, spec.order, prefix=o.segments, lib=self.lib):
                    add("append", c)
            else:
                why.append("append: " + "; ".join(p2.reasons))
        return kinds, cands, why


def design(population, matrix: AddressingMatrix, spec: DesignSpec, log=None, coils=None, noise=None, streams=None,
           **run) -> DesignResult:
    """Plan, verify and re-plan (module docstring). `run`: solver, device, threads, ...
    passed to the simulations; `log(message)` hears of every verification round; `coils`:
    the coils each member hears (swarm.addressing.verify.evaluate; the matrix's too); `noise`
    and `streams`: the members' thermal noise in the verification rounds (the same noise for a
    member under every candidate; evaluate). The plan itself is made on the matrix's noiseless
    rates; the rounds re-plan on the noisy members' simulated outcomes."""
    say = log or (lambda msg: None)
    loop = _Loop(population, matrix, spec, run, coils, noise, streams)
    p0 = loop.plan(loop.rows.T)
    first = orderings(p0.counts, spec.order, lib=loop.lib)

    def verify(kinds, cands, search):
        n = len(loop.rounds) + 1
        say(f"verification round {n} of at most {spec.max_rounds}: simulating {len(cands)} candidate "
            f"schedule(s) on {population.size} swimmer(s)")
        loop.simulate(kinds, cands, search=search)
        r = loop.rounds[-1]
        say(f"verification round {n}: {'within' if r.within else 'outside'} tolerance "
            f"({ {'mean': 'group means', 'every': 'every swimmer'}.get(spec.criterion, f'{100 * spec.fraction:.0f}% of every group') })")

    verify(["plan"] * len(first), first, True)
    stopped = ""
    fraction = spec.criterion == "fraction"
    refined = False
    while (not loop.rounds[-1].within or (fraction and not refined)) and len(loop.rounds) < spec.max_rounds:
        # fraction: one more round after the first one within, re-planned on the members'
        # simulated rates, centres the members in the band (what validation on fresh ones needs)
        refined = refined or loop.rounds[-1].within
        kinds, cands, why = loop.candidates()
        if not cands:
            stopped = "" if loop.rounds[-1].within else "re-planning found no candidate: " + " | ".join(why)
            break
        verify(kinds, cands, False)
    if fraction:
        key = [(-loop.scores[i], loop.centred(i), -r.duration) for i, r in enumerate(loop.rounds)]
        best = max(range(len(key)), key=key.__getitem__)
    else:
        best = next((i for i, r in enumerate(loop.rounds) if r.within), None)
    if best is None:
        best = int(np.argmin(loop.scores))
    o = loop.outcomes[best]
    out = DesignResult(dict(spec.targets), {k: spec.band(k) for k in spec.targets}, loop.rounds, best,
                       p0.feasible, displacement=np.where(o.status == Status.OK, o.displacement, np.nan),
                       status=o.status, stopped=stopped,
                       criterion=spec.criterion, library=loop.lib, start=spec.start, population=population,
                       run=dict(run))
    if not p0.feasible:
        out.reasons = p0.reasons
        pred = loop.gD @ p0.counts
        out.closest = {name: float(pred[g]) for g, name in enumerate(matrix.groups)}
        if spec.criterion == "fraction":
            out.closest_fractions = dict(p0.fractions)
            out.reasons = ["the steady-state model of this library puts at most " + ", ".join(
                f"{100 * v:.0f}% of {g}" for g, v in p0.fractions.items()) + f" inside the band at once "
                f"(requested {100 * spec.fraction:.0f}%)"]
    return out


def _sub_slices(slices: list[slice], idx: np.ndarray) -> list[slice]:
    out, start = [], 0
    for sl in slices:
        m = int(np.sum((idx >= sl.start) & (idx < sl.stop)))
        out.append(slice(start, start + m))
        start += m
    return out
