"""The closed loop simulated end to end, and its comparison with the open loop.

A truth is one of the design's stress cases (swarm.addressing.stress.Case, one play): its
members (`members` fresh members per family, family i drawn with seed control.seed + i and
the case's change of the uncertainty, at the case's wall height), its coils (the hidden true
field gain 1 + amplitude and slew error) and its temperature (thermal noise). Where
control.unknowns holds "magnetic", one more truth per targeted family: the members as designed
with every bead of that family's members scaled by 1 + the batch sd ("S1 magnetic +5 %"). The swimmers
play every field the controller commands, as those coils play it, from rest; after every round
the tracker reports each member's centre with a normal error (sd control.tracking_error) and
loses each track with probability control.missing. Open and closed loop see the same members,
the same truth, the same thermal noise in every round (seed: the environment's seed + round,
one stream per member) and the same tracking errors (seeded by control.seed and the round),
so they differ by their decisions only. The share inside the band is judged on the true
final displacement (not the tracked one), with its 95 % Wilson interval."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..addressing.validate import fresh_members, wilson
from ..population import Population
from ..scenario.schema import offset_seed
from ..scenario.uncertainty import MAGNETIC
from .controller import Controller, Setup
from .rounds import commanded, play

TRACK_SEED = 7  # the tracker's errors: default_rng([control.seed, TRACK_SEED, round])


@dataclass
class Truth:
    """One simulated chamber: its members, their family indices, its coils and its kT."""

    name: str
    what: str
    pop: object
    family: np.ndarray
    gain: float = 1.0
    slew: float = 1.0
    kT: float = 0.0
    height: float = 0.0  # a added to every member's height (the hidden floor offset)
    magnetic: dict = field(default_factory=dict)  # {family: its hidden common magnetic factor}

    def truth(self, unknowns) -> dict:
        """The hidden value of every declared unknown (the estimates' counterparts)."""
        out = {"gain": self.gain, "height": self.height, "magnetic": self.magnetic}
        return {u: out[u] for u in ("gain", *unknowns) if u in out}


@dataclass
class LoopRun:
    """One experiment: the members' true final displacements and the controller's messages."""

    displacement: np.ndarray
    status: np.ndarray
    messages: list
    elapsed_s: float

    def shares(self, setup: Setup, family: np.ndarray) -> list[dict]:
        out = []
        for f, name in enumerate(setup.names):
            d = self.displacement[family == f]
            ok = self.status[family == f] == 0
            k = int(np.sum(ok & (np.abs(d - setup.targets[f]) <= setup.bands[f])))
            out.append({"family": name, "share": k / d.size, "ci95": list(wilson(k, d.size)), "members": int(d.size),
                        "mean": float(np.mean(d)), "sd": float(np.std(d))})
        return out


def observe(x: np.ndarray, family: np.ndarray, sd: float, missing: float, seed: int, rnd: int) -> dict:
    """What the tracker reports after round `rnd`: {member: (family, centre + error)}, some lost."""
    rng = np.random.default_rng([int(seed) % 2**63, TRACK_SEED, rnd])
    c = x.mean(axis=1) + (rng.normal(0.0, sd, x.shape[0]) if sd > 0 else 0.0)
    seen = rng.random(x.shape[0]) >= missing
    return {int(i): (int(family[i]), float(c[i])) for i in np.flatnonzero(seen)}


def run_loop(setup: Setup, truth: Truth, closed: bool, *, track_sd: float, missing: float, seed: int,
             noise_seed: int = 0, settings=None, steps_per_period=None, max_motion: float = 0.0,
             units=None) -> LoopRun:
    """Play one experiment (module docstring); track_sd in units of a."""
    t0 = time.perf_counter()
    ctl = Controller(setup, closed)
    x = truth.pop.rest_positions()
    start = x.mean(axis=1)
    status = np.zeros(truth.pop.size, np.int32)
    msgs = [ctl.start(observe(x, truth.family, track_sd, missing, seed, 0))]
    rnd = 0
    while msgs[-1]["type"] == "play":
        rnd += 1
        field = commanded(msgs[-1], truth.gain, truth.slew)
        x, _, st = play(truth.pop, field, x, kT=truth.kT, seed=offset_seed(noise_seed, rnd), settings=settings,
                        steps_per_period=steps_per_period, max_motion=max_motion, units=units)
        status = np.maximum(status, st)
        msgs.append(ctl.observe(observe(x, truth.family, track_sd, missing, seed, rnd)))
    return LoopRun(x.mean(axis=1) - start, status, msgs, time.perf_counter() - t0)


def magnetic_cases(setup: Setup) -> dict:
    """{truth name: (family, factor)}: one per targeted family where "magnetic" is declared."""
    p = setup.posterior.priors.get("magnetic")
    if p is None:
        return {}
    return {f"{n} magnetic +{100 * p.sd:g} %": (n, 1.0 + p.sd) for n in setup.names}


def scaled_magnetic(pop, family: np.ndarray, f: int, factor: float):
    """`pop` with every bead of family f's members scaled by `factor` (m1, m2, m3)."""
    a = pop.arrays()
    mine = family == f
    return Population(**{k: (np.where(mine, v * factor, v) if k in MAGNETIC else v) for k, v in a.items()},
                     labels=pop.labels)


def truths(sc, setup: Setup, members: int, seed: int, names=()) -> list[Truth]:
    """The stress cases of the scenario's design (one-play cases) and the magnetic truths
    (module docstring) as truths; `names`: only those."""
    design = sc.sections["design"]
    magnetic = magnetic_cases(setup)
    known = [c.name for c in design.stress_set] + list(magnetic)
    missing = [n for n in names if n not in known]
    if missing:
        from ..errors import ScenarioError

        raise ScenarioError(f"control.cases: no stress case named {missing[0]!r} (cases: {', '.join(known)})")
    cases = [c for c in design.stress_set if c.play == 1 and (not names or c.name in names)]
    specs = [g for g in sc.group_specs if g.name in setup.names]
    out = []
    for c in cases:
        pop, groups = fresh_members(specs, members, seed, c.adjust)
        family = np.concatenate([np.full(sl.stop - sl.start, setup.names.index(n)) for n, sl in groups])
        t = sc.environment.temperature + c.temperature
        out.append(Truth(c.name, c.describe(), c.placed(pop), family, *c.coils,
                         kT=sc.units.kT(t) if t > 0 else 0.0, height=c.height,
                         magnetic=dict.fromkeys(setup.names, 1.0)))
    t = sc.environment.temperature
    for name, (fam, factor) in magnetic.items():
        if names and name not in names:
            continue
        pop, groups = fresh_members(specs, members, seed)
        family = np.concatenate([np.full(sl.stop - sl.start, setup.names.index(n)) for n, sl in groups])
        f = setup.names.index(fam)
        out.append(Truth(name, f"every bead of {fam} x {factor:g}", scaled_magnetic(pop, family, f, factor), family,
                         kT=sc.units.kT(t) if t > 0 else 0.0,
                         magnetic={n: (factor if n == fam else 1.0) for n in setup.names}))
    return out
