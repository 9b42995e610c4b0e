"""The stress certificate of a fraction design: the chosen schedule played on fresh members
under every case of a stress set (more spread, correlated spreads, a bead-gap spread, twice the
beads' magnetic spread, a field amplitude error, a second play from where the first ended, ...),
all from the design's start. Per case and family: the share inside the band with its 95 % Wilson interval.

Every case draws its members with the validation seeds (group i: validation_seed + i), so a
case is replayed by `swarm run` of the written scenario with those seeds and the case's
changes (`Case.replay`). Without noise all cases run in as few engine calls as there are play
counts: the members of every case, each under its own field (a field bank), in one batch; under
noise one call per case (as its replay runs). The calls run at once on one pool of threads
(engine.concurrently), so no core waits for one call's last chunk."""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field

import numpy as np

from ..engine import simulate
from ..engine.executors import concurrently
from ..errors import ScenarioError
from ..population import Population
from ..scenario.schema import Table, offset_seed, shown
from ..scenario.environment import MAX_TEMPERATURE
from ..scenario.uncertainty import (MAGNETIC, MAX_HEIGHT_SPREAD, UNCERTAIN, Uncertainty, _param_names,
                                  correlation_problem)
from .library import Library
from .validate import Validation, fresh_members, judge
from .verify import NOMINAL, Segment, build_schedule

DEFAULT_GAP = 0.03  # relative sd of the bead gaps in the "bead gap" case (0.12 of lmin = 4: about 1 % of lmax)
DEFAULT_AMPLITUDE = 0.02  # field amplitude error of the default cases, when [uncertainty] names none
DEFAULT_SCALE = 1.5  # spread scale of the default cases, when [uncertainty] has no envelope
MAGNETIC_FACTOR = 2.0  # the "magnetic" case: the uncertainty's spreads of m1, m2, m3 times this
DEFAULT_TEMPERATURE_ERROR = 5.0  # K: the chamber's temperature error of the default cases, when [uncertainty] names none
DEFAULT_HEIGHT_ERROR = 0.2  # a: the wall height's error of the default cases, when [uncertainty] names none
DEFAULT_CASE_NAMES = ("as designed", "correlated", "bead gap", "second play")
CASE_KEYS = ("name", "scale", "kind", "dof", "shared", "gap", "magnetic", "amplitude", "slew", "temperature", "height",
             "play")


@dataclass(frozen=True)
class Case:
    """One stress case: how its members are drawn and how the field is played."""

    name: str
    scale: float | None = None  # every spread times this (absolute: 1 is the nominal spread)
    kind: str | None = None  # another distribution kind (same standard deviations)
    dof: float | None = None
    shared: tuple = ()  # pairs (p, q) drawn together (correlation 1)
    gap: float | None = None  # relative sd of the bead gaps g_i = l_i - lmax_i
    magnetic: tuple | None = None  # relative sds of the magnetic factors (m1, m2, m3)
    amplitude: float = 0.0  # h played at 1 + amplitude times the design
    slew: float = 0.0  # dh/dt once more times 1 + slew
    temperature: float = 0.0  # K added to the [environment]'s temperature (its thermal noise)
    height: float = 0.0  # a added to every member's height above the wall
    play: int = 1  # 2: the second play from where the first ended
    where: str = field(default="", compare=False)  # the key that gave the case ("design.stress[0]"), "" for a default

    @property
    def members_key(self) -> tuple:
        return (self.scale, self.kind, self.dof, self.shared, self.gap, self.magnetic, self.height)

    @property
    def unit_key(self) -> tuple:
        """What a run of this case's members depends on: its members, its coils, its temperature."""
        return (self.members_key, self.coils, self.temperature)

    def placed(self, pop: Population) -> Population:
        """The members at this case's height (each member's own height + `height`; a swimmer
        without a wall stays without one)."""
        if not self.height:
            return pop
        a = pop.arrays()
        h = a["height"] + self.height
        bad = np.flatnonzero(~(h > 1.0))
        if bad.size:
            i = int(bad[0])
            raise ScenarioError(f"{self.where or 'the stress case ' + repr(self.name)}: lowers member {i} to a height "
                                f"of {h[i]:.4g} a ({bad.size} of {h.size} at or below 1, the bead touching the wall); "
                                "raise the design's height or lower the height error")
        return Population(**{k: a[k] for k in a if k != "height"}, height=h, labels=pop.labels)

    @property
    def coils(self) -> tuple:
        """(gain, slew) of the coils that play this case's field (swarm.addressing.verify.NOMINAL: as designed)."""
        return (1.0 + self.amplitude, 1.0 + self.slew)

    def adjust(self, u: Uncertainty) -> Uncertainty:
        kw = {}
        if self.scale is not None:
            kw["scale"] = (float(self.scale),)
        if self.kind is not None:
            kw["kind"], kw["dof"] = self.kind, self.dof
        if self.shared:
            pairs = {(p, q): rho for p, q, rho in u.correlation}
            pairs.update({pq: 1.0 for pq in self.shared})
            kw["correlation"] = tuple((p, q, rho) for (p, q), rho in pairs.items())
            bad = correlation_problem(kw["correlation"])
            if bad:
                shared = ", ".join(f"{p}-{q}" for p, q in self.shared)
                if self.where:
                    with_ = f" with the correlations of {u.path}" if u.correlation else ""
                    msg = f"{self.where}.shared: {shared} drawn together{with_}"
                else:
                    msg = (f"{u.path}.correlation: these coefficients with the shared draws of the default stress "
                           f"case {self.name!r} ({shared})")
                raise ScenarioError(f"{msg} are no correlation matrix: {bad}; change some of them")
        if self.gap is not None:
            kw["spread"] = {**u.spread, "g1": self.gap, "g2": self.gap}
        if self.magnetic is not None:
            kw["spread"] = {**kw.get("spread", u.spread), **dict(zip(MAGNETIC, self.magnetic))}
        return u.with_(**kw)

    def describe(self) -> str:
        parts = []
        if self.scale is not None:
            parts.append(f"spread x {self.scale:g}")
        if self.kind is not None:
            parts.append(self.kind + (f" ({self.dof:g} dof)" if self.dof else ""))
        if self.shared:
            parts.append("shared " + ", ".join(f"{p}={q}" for p, q in self.shared))
        if self.gap is not None:
            parts.append(f"bead gap sd {100 * self.gap:g} %")
        if self.magnetic is not None:
            parts.append("m sd " + "/".join(dict.fromkeys(f"{100 * v:g}" for v in self.magnetic)) + " %")
        if self.amplitude:
            parts.append(f"h x {1 + self.amplitude:g}")
        if self.slew:
            parts.append(f"dh/dt x {1 + self.slew:g}")
        if self.temperature:
            parts.append(f"temperature {self.temperature:+g} K")
        if self.height:
            parts.append(f"wall height {self.height:+g} a")
        if self.play == 2:
            parts.append("second play")
        return ", ".join(parts) or "the designed uncertainty"

    def replay_sets(self, groups: list[int], environment=None, heights: dict | None = None) -> list[str]:
        """The `--set` options (beside seed and count) that make `swarm run` of the written
        scenario draw this case's members (groups: the indices of the groups with an
        `uncertainty` table; heights: {group index: its own height}) and play it (a second play:
        two cycles); environment: the scenario's [environment] (swarm.scenario.Environment)."""
        out = ["--set run.cycles=2"] if self.play == 2 else []
        if self.amplitude or self.slew:  # the schedule as the coils play it, beyond the limits on purpose
            out += ([f"--set field.gain={1 + self.amplitude:g}"] if self.amplitude else []) \
                + ([f"--set field.slew={1 + self.slew:g}"] if self.slew else []) + ["--set field.allow_unsafe=true"]
        if self.temperature:
            out.append(f"--set environment.temperature={(environment.temperature if environment else 0.0) + self.temperature:.12g}")
        if self.height:
            if environment is not None and environment.wall_height is not None:
                out.append(f"--set environment.wall.height={environment.wall_height + self.height:.12g}")
            out += [f"--set swimmers[{i}].height={h + self.height:.12g}" for i, h in (heights or {}).items()]
        if self.scale is not None:
            out.append(f"--set uncertainty.scale={self.scale:g}")
        for i in groups:
            u = f"swimmers[{i}].uncertainty"
            if self.kind is not None:
                out.append(f"--set {u}.kind={self.kind}" + (f" --set {u}.dof={self.dof:g}" if self.dof else ""))
            out += [f"--set {u}.correlation.{p}-{q}=1.0" for p, q in self.shared]
            if self.gap is not None:
                out += [f"--set {u}.spread.g1={self.gap:g}", f"--set {u}.spread.g2={self.gap:g}"]
            if self.magnetic is not None:
                out += [f"--set {u}.spread.{m}={v:g}" for m, v in zip(MAGNETIC, self.magnetic)]
        return out


def default_cases(uncertainty: Uncertainty | None, environment=None, walled: bool = False) -> list[Case]:
    """The default stress set (all from the design's start): as designed, the envelope's
    larger spreads (else 1.5 x), l1/l2 and c1/c2 sharing one draw, a bead-gap spread, twice the
    magnetic spread (when the uncertainty has one), the wall height +- its error (else 0.2 a;
    swimmers on a wall: `walled`), the temperature + its error (else 5 K; under thermal noise:
    the environment's temperature above 0), the field amplitude +- its error (else 2 %), the
    slew rate +- its error if given, a second play."""
    u = uncertainty or Uncertainty()
    cases = [Case("as designed")]
    scales = [s for s in u.scale[1:] if s != u.scale[0]] or [DEFAULT_SCALE * u.scale[0]]
    cases += [Case(f"{s:g} x spread", scale=s) for s in scales]
    cases.append(Case("correlated", shared=(("l1", "l2"), ("c1", "c2"))))
    if not (u.spread.get("g1") or u.spread.get("g2")):
        cases.append(Case("bead gap", gap=DEFAULT_GAP))
    magnetic = tuple(u.spread.get(m, 0.0) for m in MAGNETIC)
    if any(magnetic):
        cases.append(Case(f"{MAGNETIC_FACTOR:g} x magnetic", magnetic=tuple(MAGNETIC_FACTOR * v for v in magnetic)))
    if walled:
        dh = u.height_error or DEFAULT_HEIGHT_ERROR
        cases += [Case(f"wall +{dh:g} a", height=dh), Case(f"wall -{dh:g} a", height=-dh)]
    if environment is not None and environment.noisy:
        cases.append(Case(f"temperature +{u.temperature_error or DEFAULT_TEMPERATURE_ERROR:g} K",
                          temperature=u.temperature_error or DEFAULT_TEMPERATURE_ERROR))
    a = u.amplitude or DEFAULT_AMPLITUDE
    cases += [Case(f"field +{100 * a:g} %", amplitude=a), Case(f"field -{100 * a:g} %", amplitude=-a)]
    if u.slew:
        cases += [Case(f"slew +{100 * u.slew:g} %", slew=u.slew), Case(f"slew -{100 * u.slew:g} %", slew=-u.slew)]
    cases.append(Case("second play", play=2))
    return cases


ENVELOPE_SEED = 100003  # a fraction design's k-th envelope case draws a group's members with its seed + ENVELOPE_SEED k


def envelope_cases(cases) -> list[Case]:
    """The cases a fraction design plans on beside the members as designed: one per other
    (members, coils) of the stress set (a second play needs no members of its own)."""
    base = (Case("as designed").members_key, NOMINAL)
    return [c for key, c in {(c.members_key, c.coils): c for c in cases}.items() if key != base]


def envelope_draws(group, cases: list[Case], count: int) -> list[Population]:
    """`count` members of a swarm.scenario.swimmers.GroupSpec under each envelope case (its seed +
    ENVELOPE_SEED k for the k-th), for a group whose members differ (an uncertainty and more than
    one swimmer); none for another."""
    if group.uncertainty is None or group.points * group.count <= 1:
        return []
    return [c.placed(group.members(offset_seed(group.seed, ENVELOPE_SEED * (k + 1)), count, c.adjust))
            for k, c in enumerate(cases)]


def parse_case(data, path: str) -> Case:
    """One `[[design.stress]]` entry (keys CASE_KEYS; amplitude and slew are signed relative errors)."""
    t = Table(data, path)
    name = t.name("name")
    scale = t.take("scale", "number", None, check=lambda x: 0 < x < 10, why="must lie in (0, 10)")
    kind = t.take("kind", "string", None, choices=("normal", "uniform", "t"))
    dof = t.take("dof", "number", None, check=lambda x: x > 2, why="must exceed 2 (a finite standard deviation)")
    if (kind == "t") != (dof is not None):
        raise ScenarioError(f"{path}.dof: " + ("missing (required for kind = 't')" if kind == "t"
                                               else "only for kind = 't'"))
    shared = []
    for i, grp in enumerate(t.take("shared", "array", [])):
        gp = f"{path}.shared[{i}]"
        if not isinstance(grp, list) or len(grp) != 2 or not all(isinstance(p, str) for p in grp):
            raise ScenarioError(f"{gp}: expected a pair of parameter names, e.g. [\"l1\", \"l2\"], got {shown(grp)}")
        a, b = (_param_names(p, gp) for p in grp)
        if len(a) != 1 or len(b) != 1 or a == b:
            raise ScenarioError(f"{gp}: two different parameters of {', '.join(UNCERTAIN)}")
        shared.append(tuple(sorted((a[0], b[0]), key=UNCERTAIN.index)))
    gap = t.take("gap", "number", None, check=lambda x: 0 <= x < 0.5, why="must be a relative sd in [0, 0.5)")
    magnetic = t.take("magnetic", "number", None, check=lambda x: 0 <= x < 0.5,
                      why="must be a relative sd of m1, m2, m3 in [0, 0.5)")
    amp = t.take("amplitude", "number", 0.0, check=lambda x: -0.5 < x < 0.5, why="must lie in (-0.5, 0.5)")
    slew = t.take("slew", "number", 0.0, check=lambda x: -0.5 < x < 0.5, why="must lie in (-0.5, 0.5)")
    temperature = t.take("temperature", "number", 0.0, check=lambda x: abs(x) <= MAX_TEMPERATURE,
                         why=f"must be a change of the temperature in K, at most {MAX_TEMPERATURE:g} in size")
    height = t.take("height", "number", 0.0, check=lambda x: abs(x) < MAX_HEIGHT_SPREAD,
                    why=f"must be a change of the wall height in a, less than {MAX_HEIGHT_SPREAD:g} in size")
    play = t.take("play", "int", 1, choices=(1, 2))
    t.done(CASE_KEYS)
    return Case(name, scale, kind, dof, tuple(shared), gap, None if magnetic is None else (float(magnetic),) * 3,
                float(amp), float(slew), float(temperature), float(height), int(play), path)


@dataclass
class Certificate:
    """Every case's validation (one Validation per case, in case order)."""

    cases: list[Case]
    results: list[Validation]
    fraction: float  # the requested share
    start: str
    elapsed_s: float
    calls: int  # engine calls
    extra: dict = field(default_factory=dict)

    def failures(self) -> list[tuple[str, str, float]]:
        """(case, group, share) of every targeted family below the requested share."""
        return [(c.name, g.name, g.fraction) for c, v in zip(self.cases, self.results) for g in v.groups
                if g.target is not None and g.fraction < self.fraction]

    @property
    def passed(self) -> bool:
        return not self.failures()

    def worst(self) -> dict[str, float]:
        """Per targeted family its smallest share over the cases."""
        out = {}
        for v in self.results:
            for g in v.groups:
                if g.target is not None:
                    out[g.name] = min(out.get(g.name, 1.0), g.fraction)
        return out

    def to_json(self) -> dict:
        """{case: {group: {share, ci95}}} for the targeted groups."""
        return {c.name: {g.name: {"share": g.fraction, "ci95": list(g.ci95)} for g in v.groups
                         if g.target is not None} for c, v in zip(self.cases, self.results)}

    def detail_json(self) -> dict:
        return {"fraction": self.fraction, "start": self.start, "elapsed_s": self.elapsed_s,
                "engine_calls": self.calls, "passed": self.passed, **self.extra,
                "cases": [{"name": c.name, "what": c.describe(), **v.to_json()}
                          for c, v in zip(self.cases, self.results)]}

    def text(self) -> list[str]:
        v0 = self.results[0]
        names = [g.name for g in v0.groups if g.target is not None]
        w = max(len(c.name) for c in self.cases) + 2
        seeds = f"{v0.seed}, {offset_seed(v0.seed, 1)}"
        out = [f"stress certificate: {v0.count} fresh members per group and case (seeds {seeds}, "
               f"...), from {self.start}; share inside the band [95 % Wilson interval]; requested "
               f"{100 * self.fraction:g} % ({self.elapsed_s:.1f} s, {self.calls} engine call(s))"
               + (f"; {self.extra['model']}" if self.extra.get("model") else ""),
               "  " + "case".ljust(w) + "".join(n.ljust(26) for n in names) + "what"]
        for c, v in zip(self.cases, self.results):
            cells = []
            for g in v.groups:
                if g.target is None:
                    continue
                lo, hi = g.ci95
                mark = " " if g.fraction >= self.fraction else "!"
                cells.append(f"{100 * g.fraction:5.1f}%{mark}[{100 * lo:.1f}, {100 * hi:.1f}]".ljust(26))
            out.append("  " + c.name.ljust(w) + "".join(cells) + c.describe())
        fails = self.failures()
        if fails:
            out.append("  ! below the requested share: " + "; ".join(f"{g} {100 * s:.1f}% in '{c}'"
                                                                       for c, g, s in fails))
        return out

    def markdown(self) -> str:
        v0 = self.results[0]
        names = [g.name for g in v0.groups if g.target is not None]
        rows = [f"Stress certificate: {v0.count} fresh members per family and case, from {self.start}; "
                f"requested {100 * self.fraction:g} %" + (f"; {self.extra['model']}" if self.extra.get("model") else ""),
                "",
                "| case | " + " | ".join(names) + " | what |", "|---|" + "---|" * (len(names) + 1)]
        for c, v in zip(self.cases, self.results):
            cells = [f"{100 * g.fraction:.1f} % [{100 * g.ci95[0]:.1f}, {100 * g.ci95[1]:.1f}]"
                     + ("" if g.fraction >= self.fraction else " (below)") for g in v.groups if g.target is not None]
            rows.append(f"| {c.name} | " + " | ".join(cells) + f" | {c.describe()} |")
        return "\n".join(rows) + "\n"


def certify(groups: list, lib: Library, segments: list[Segment],
            targets: dict, bands: dict, in_sample: dict, cases: list[Case], fraction: float, *, start: str = "rest",
            count: int = 1000, seed: int = 1000, environment=None, units=None, **run) -> Certificate:
    """Play the schedule on every case's fresh members (module docstring); `groups`: the
    scenario's swimmer groups (swarm.scenario.swimmers.GroupSpec); `environment`: its
    [environment] (swarm.scenario.Environment): a case above 0 K is played with thermal noise
    (kT in `units`), every case's members with the noise seeded by `seed` and keyed by their
    index among the case's members (common random numbers: one member meets the same noise in
    every case, as in the case's replay by `swarm run`)."""
    from ..engine.noise import noisy_simulate

    t_start = time.perf_counter()
    run = {**run, "progress": False}
    t_env = environment.temperature if environment is not None else 0.0
    steps = environment.steps_per_period if environment is not None else None
    motion = environment.max_motion if environment is not None else 0.0
    # one run unit per distinct (members, field, temperature); a second play reads the unit of its first play
    units_: dict[tuple, dict] = {}
    for c in cases:
        u = units_.setdefault(c.unit_key, {"case": c, "plays": 1})
        u["plays"] = max(u["plays"], c.play)
    fields: dict[tuple, object] = {}
    for u in units_.values():
        c = u["case"]
        if c.coils not in fields:
            fields[c.coils] = build_schedule(lib, segments, start, *c.coils)
        pop, u["groups"] = fresh_members(groups, count, seed, c.adjust)
        u["pop"], u["T"] = c.placed(pop), t_env + c.temperature

    def read(u, tr, times, cols):
        d = fields[u["case"].coils].duration
        x = [tr.x[np.searchsorted(times, p * d), cols].mean(axis=1) for p in range(u["plays"] + 1)]
        u["plays_d"] = [x[p + 1] - x[p] for p in range(u["plays"])]
        u["status"] = tr.status[cols]

    calls, reads = [], []  # the engine calls (run at once, engine.concurrently) and what each fills in
    quiet = [u for u in units_.values() if u["T"] <= 0]
    for plays in sorted({u["plays"] for u in quiet}):  # deterministic: one engine call per play count
        batch = [u for u in quiet if u["plays"] == plays]
        pop = Population.concat([u["pop"] for u in batch])
        fkeys = list(dict.fromkeys(u["case"].coils for u in batch))
        fidx = np.concatenate([np.full(u["pop"].size, fkeys.index(u["case"].coils), np.int32) for u in batch])
        times = np.unique(np.concatenate([fields[k].duration * np.arange(plays + 1) for k in fkeys]))
        x0 = pop.rest_positions() if start == "rest" else None
        unsafe = run.get("allow_unsafe", False) or any(k != NOMINAL for k in fkeys)
        calls.append(functools.partial(simulate, pop, [fields[k] for k in fkeys], 0.0, float(times[-1]), samples=times,
                                       x0=x0, field_index=fidx, **{**run, "allow_unsafe": unsafe}))
        spans = np.cumsum([0] + [u["pop"].size for u in batch])
        reads.append([(u, times, slice(int(lo), int(hi))) for u, lo, hi in zip(batch, spans[:-1], spans[1:])])
    for u in (u for u in units_.values() if u["T"] > 0):  # noisy: one call per unit, as its replay runs
        c, f, pop = u["case"], fields[u["case"].coils], u["pop"]
        times = f.duration * np.arange(u["plays"] + 1)
        unsafe = run.get("allow_unsafe", False) or c.coils != NOMINAL
        calls.append(functools.partial(noisy_simulate, pop, f, 0.0, float(times[-1]), units.kT(u["T"]), seed=seed,
                                       samples=times, x0=pop.rest_positions() if start == "rest" else None,
                                       steps_per_period=steps, max_motion=motion, units=units,
                                       **{**run, "allow_unsafe": unsafe}))
        reads.append([(u, times, slice(0, pop.size))])
    threads = run.get("threads", getattr(run.get("settings"), "threads", None))
    for tr, read_call in zip(concurrently(calls, threads), reads):
        for u, times, cols in read_call:
            read(u, tr, times, cols)
    results = []
    for c in cases:
        u = units_[c.unit_key]
        d = u["plays_d"][c.play - 1]
        results.append(Validation(int(seed), int(count), judge(d, u["status"], u["groups"], targets, bands, in_sample),
                                  d, u["groups"], 0.0))
    elapsed = time.perf_counter() - t_start
    for v in results:
        v.elapsed_s = elapsed
    noisy = any(u["T"] > 0 for u in units_.values())
    h = units_[cases[0].unit_key]["pop"].height
    return Certificate(list(cases), results, float(fraction), start, elapsed, len(calls),
                       extra={"temperature": t_env, "noise_seed": int(seed) if noisy else None,
                              "model": model_text(t_env, int(seed) if noisy else None, h)})


def model_text(temperature: float, noise_seed: int | None, height: np.ndarray) -> str:
    """What the certificate's physics holds: the thermal noise and the wall (or their absence)."""
    wall = np.isfinite(height)
    if not wall.any():
        where = "in bulk (no wall)"
    else:
        lo, hi = float(height[wall].min()), float(height[wall].max())
        where = (f"{lo:.4g} a" if lo == hi else f"{lo:.4g}-{hi:.4g} a") + " above the floor" \
            + ("" if wall.all() else f" ({int(wall.sum())} of {wall.size} members; the others in bulk)")
    noise = (f"thermal noise at {temperature:g} K (noise seed {noise_seed}, the same noise for a member in every case)"
             if temperature > 0 else "no thermal noise" + (" (its cases: their own temperature)" if noise_seed is not None
                                                            else ""))
    out = f"{noise}, {where}"
    if temperature <= 0 and noise_seed is None and not wall.any():
        out += "; [environment] adds the laboratory's noise and floor"
    return out
