"""Out-of-sample validation of a fraction design: fresh members of every group, drawn with
another seed (group i gets seed validation_seed + i and validation_count members; the
group's own distributions and spread), simulated over one full period of the continuous
designed schedule from the design's start (rest, or the collapsed state), exactly as the written scenario runs them.
Reported per group: the share inside the band with its 95 % Wilson score interval, the
displacement quantiles and the in-sample share beside it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..population import Population
from ..scenario.schema import offset_seed
from ..status import Status

QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
Z95 = 1.959963984540054  # standard normal quantile 0.975


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial share k / n (95 % by default)."""
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo = 0.0 if k == 0 else max(0.0, mid - half)
    hi = 1.0 if k == n else min(1.0, mid + half)
    return float(lo), float(hi)


def fresh_members(groups, count: int, seed: int, adjust=None) -> tuple[Population, list[tuple[str, slice]]]:
    """Every group of the scenario (swarm.scenario.swimmers.GroupSpec) drawn again: group i with
    seed `seed` + i and `count` members (`adjust`: a stress case's change of its uncertainty)."""
    parts, slices, start = [], [], 0
    for i, g in enumerate(groups):
        pop = g.members(offset_seed(seed, i), count, adjust)
        parts.append(pop)
        slices.append((g.name, slice(start, start + pop.size)))
        start += pop.size
    return Population.concat(parts), slices


@dataclass
class GroupValidation:
    name: str
    members: int
    inside: int
    in_sample: float | None
    quantiles: dict
    failed: int
    target: float | None
    band: float | None

    @property
    def fraction(self) -> float:
        return self.inside / self.members if self.members else 0.0

    @property
    def ci95(self) -> tuple[float, float]:
        return wilson(self.inside, self.members)


@dataclass
class Validation:
    """Validation of one schedule on fresh members (module docstring)."""

    seed: int
    count: int
    groups: list[GroupValidation]
    displacement: np.ndarray  # (N,) fresh members, in group order
    slices: list[tuple[str, slice]]
    elapsed_s: float

    def fractions_json(self) -> dict:
        """{group: {"in_sample", "validated", "ci95": [lo, hi]}} for the targeted groups."""
        return {g.name: {"in_sample": g.in_sample, "validated": g.fraction, "ci95": list(g.ci95)}
                for g in self.groups if g.target is not None}

    def to_json(self) -> dict:
        return {"seed": self.seed, "count": self.count, "elapsed_s": self.elapsed_s,
                "groups": {g.name: {"members": g.members, "inside": g.inside, "validated": g.fraction,
                                    "ci95": list(g.ci95), "in_sample": g.in_sample, "failed": g.failed,
                                    "target": g.target, "band": g.band, "quantiles": g.quantiles}
                           for g in self.groups}}

    def text(self, lengths=None) -> list[str]:
        """The table; `lengths` (swarm.addressing.report.Lengths): the target, band and quantiles in
        the design's unit (default: a)."""
        q = ", ".join(f"q{int(100 * x)}" for x in QUANTILES)
        seeds = f"{self.seed}, {offset_seed(self.seed, 1)}"
        unit = "a" if lengths is None else lengths.shown
        val = (lambda x: x) if lengths is None else lengths.value
        out = [f"validation on fresh members ({self.count} per group, seeds {seeds}, ...; "
               f"{self.elapsed_s:.1f} s): share inside the band with its 95 % Wilson interval, in-sample share, "
               f"displacement quantiles ({q}, {'units of a' if unit == 'a' else unit})"]
        for g in self.groups:
            qs = " ".join(f"{val(v):+.3f}" for v in g.quantiles.values())
            if g.target is None:
                out.append(f"  {g.name}: free; displacement {qs}")
                continue
            lo, hi = g.ci95
            ins = "-" if g.in_sample is None else f"{100 * g.in_sample:.1f}%"
            fail = f", {g.failed} failed" if g.failed else ""
            target = f"{g.target:+.4g}" if lengths is None else lengths.text(g.target, signed=True)
            out.append(f"  {g.name} -> {target} +/- {val(g.band):.3g}{'' if unit == 'a' else ' ' + unit}: "
                       f"{100 * g.fraction:.1f}% "
                       f"[{100 * lo:.1f}%, {100 * hi:.1f}%] (in sample {ins}){fail}; displacement {qs}")
        return out

    def replay(self, path: str) -> str:
        """The `swarm run` command that replays the validation members."""
        sets = " ".join(f"--set swimmers[{i}].seed={offset_seed(self.seed, i)} --set swimmers[{i}].count={self.count}"
                        for i in range(len(self.slices)))
        return f"swarm run {path} {sets}"


def judge(displacement: np.ndarray, status: np.ndarray, groups: list[tuple[str, slice]], targets: dict,
          bands: dict, in_sample: dict) -> list[GroupValidation]:
    """Per group: who of its members (status OK) lands inside the band, and the quantiles."""
    out = []
    for name, sl in groups:
        d, ok = displacement[sl], status[sl] == Status.OK
        t, b = targets.get(name), bands.get(name)
        inside = int(np.sum(ok & (np.abs(d - t) <= b))) if t is not None else 0
        qs = {f"q{int(100 * x)}": float(np.quantile(d[ok], x)) if ok.any() else float("nan") for x in QUANTILES}
        out.append(GroupValidation(name, int(sl.stop - sl.start), inside, in_sample.get(name), qs,
                                   int(np.sum(~ok)), t, b))
    return out
