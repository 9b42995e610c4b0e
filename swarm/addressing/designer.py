"""The design loop: plan (MILP on the addressing matrix), verify by full simulation,
re-plan from the achieved state, up to max_rounds verification rounds.

Round 1 plays the minimum-time plan; with order "auto" every order of its segments is
simulated (on a few swimmers per group) and the most accurate one kept, since transients
make the order matter. A round that misses its band is followed by two kinds of
candidates, simulated together, the best kept:

- "replan": the whole plan again with targets corrected by the transient offsets that the
  round measured (achieved minus the linear model's prediction), same segment order;
- "append": the round's schedule continued, from the state it reached, with a correction
  planned for the remaining displacement (every order of the correction tried).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..status import Status
from .matrix import AddressingMatrix
from .planner import Plan, plan, scale
from .spec import DesignSpec
from .verify import Segment, build_schedule, evaluate, group_means, merge, orderings, subset

ORDER_SUBSET = 8  # swimmers per group simulated when searching segment orders


class Rows:
    """The constrained rows of the MILP: one per targeted group ("mean") or one per swimmer
    of a targeted group ("every"), with targets, bands, labels and weights."""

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

    def achieved(self, disp: np.ndarray, status: np.ndarray) -> np.ndarray:
        if self.spec.criterion == "mean":
            return group_means(disp, status, [self.slices[g] for g in self.targeted])
        idx = np.concatenate(self.members)
        return np.where(status[idx] == Status.OK, disp[idx], np.nan)

    def excess(self, a: np.ndarray) -> float:
        """Largest miss beyond the band, as a fraction of the target scale (<= 0: within)."""
        e = (np.abs(a - self.T) - self.b) / self.scale
        return float(np.max(np.where(np.isfinite(e), e, np.inf)))


@dataclass
class Round:
    """One verification round: the schedule simulated and what it achieved (group means)."""

    index: int
    kind: str  # "plan", "replan" or "append"
    segments: list[Segment]
    duration: float
    predicted: dict[str, float]
    achieved: dict[str, float]
    error: dict[str, float]  # (achieved - target) / scale, per targeted group
    within: bool
    candidates: int
    failed: int = 0  # swimmers whose simulation did not finish OK

    def to_json(self) -> dict:
        return {"round": self.index, "kind": self.kind, "schedule": [s.to_json() for s in self.segments],
                "duration": self.duration, "predicted": self.predicted, "achieved": self.achieved,
                "error": self.error, "within": self.within, "candidates": self.candidates, "failed": self.failed}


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
    displacement: np.ndarray | None = None  # (N,) per swimmer in the chosen round
    status: np.ndarray | None = None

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


def design(population, matrix: AddressingMatrix, spec: DesignSpec, **run) -> DesignResult:
    """Plan, verify and re-plan (module docstring). `run`: solver, device, threads, ...
    passed to the simulations."""
    lib = matrix.library
    rows = Rows(matrix, spec)
    keys = [(w.params["dbdt"], w.params["clip"]) if w.schedulable else None for w in lib]
    gD = matrix.group_displacement()
    D = gD[rows.targeted] if spec.criterion == "mean" else np.where(matrix.ok, matrix.displacement, np.nan)[
        np.concatenate(rows.members)]
    opts = dict(max_periods=spec.max_periods, max_segments=spec.max_segments, switch_cost=spec.switch_cost,
                margin=spec.margin, row_weight=rows.weight)

    def make_plan(T, allowed=keys) -> Plan:
        return plan(D, T, rows.b, lib.periods, allowed, rows.labels, **opts)

    run = {"progress": False, **run}
    p0 = make_plan(rows.T)
    sub = subset(matrix.slices, ORDER_SUBSET)
    rounds, results = [], []

    def simulate_round(kinds: list[str], cands: list[list[Segment]], search: bool) -> None:
        if search and len(cands) > 1 and sub.size < population.size:  # choose the order on a subset
            srows = Rows(matrix, spec, _sub_slices(matrix.slices, sub))
            d, st = evaluate(population[sub], lib, cands, **run)
            k = int(np.argmin([srows.excess(srows.achieved(d[j], st[j])) for j in range(len(cands))]))
            cands, kinds = [cands[k]], [kinds[k]]
        d, st = evaluate(population, lib, cands, **run)
        scores = [rows.excess(rows.achieved(d[j], st[j])) for j in range(len(cands))]
        durs = [build_schedule(lib, c).duration for c in cands]
        within = [j for j in range(len(cands)) if scores[j] <= 0]
        k = min(within, key=lambda j: durs[j]) if within else int(np.argmin(scores))
        n = totals(cands[k], len(lib))
        ach = group_means(d[k], st[k], matrix.slices)
        pred = gD0 @ n
        err = {name: float((ach[g] - spec.targets[name]) / rows.scale[rows.labels.index(name)])
               for g, name in zip(rows.targeted, rows.names)}
        rounds.append(Round(len(rounds) + 1, kinds[k], cands[k], durs[k],
                            {name: float(pred[g]) for g, name in enumerate(matrix.groups)},
                            {name: float(ach[g]) for g, name in enumerate(matrix.groups)}, err,
                            bool(scores[k] <= 0), len(cands), int(np.sum(st[k] != Status.OK))))
        results.append((d[k], st[k], scores[k]))

    gD0, D0 = np.nan_to_num(gD), np.nan_to_num(D)
    first = orderings(p0.counts, spec.order)
    simulate_round(["plan"] * len(first), first, search=True)
    while not rounds[-1].within and len(rounds) < spec.max_rounds:
        last = rounds[-1]
        a = rows.achieved(*results[-1][:2])
        cands, kinds = [], []
        p1 = make_plan(rows.T - (a - D0 @ totals(last.segments, len(lib))))  # offsets measured by the last round
        if p1.feasible:
            order = [s.waveform for s in last.segments if p1.counts[s.waveform] > 0]
            order += [int(j) for j in p1.used if j not in order]
            cands.append(merge([Segment(j, int(p1.counts[j])) for j in dict.fromkeys(order)]))
            kinds.append("replan")
        key = keys[last.segments[0].waveform]
        p2 = make_plan(rows.T - a, [k if k == key else None for k in keys])  # correction from the achieved state
        if p2.feasible:
            for c in orderings(p2.counts, spec.order, prefix=last.segments):
                if c not in cands:
                    cands.append(c)
                    kinds.append("append")
        keep = [j for j, c in enumerate(cands) if c != last.segments]
        if not keep:
            break
        simulate_round([kinds[j] for j in keep], [cands[j] for j in keep], search=False)
    best = next((i for i, r in enumerate(rounds) if r.within), None)
    if best is None:
        best = int(np.argmin([res[2] for res in results]))
    out = DesignResult(dict(spec.targets), {k: spec.band(k) for k in spec.targets}, rounds, best, p0.feasible,
                       displacement=results[best][0], status=results[best][1])
    if not p0.feasible:
        out.reasons = p0.reasons
        pred = gD0 @ p0.counts
        out.closest = {name: float(pred[g]) for g, name in enumerate(matrix.groups)}
    return out


def _sub_slices(slices: list[slice], idx: np.ndarray) -> list[slice]:
    out, start = [], 0
    for sl in slices:
        m = int(np.sum((idx >= sl.start) & (idx < sl.stop)))
        out.append(slice(start, start + m))
        start += m
    return out
