"""`swarm design`: from a scenario with a [design] section to a verified schedule, a runnable
scenario file holding it, a recording, the matrix table, heatmap and a report.

The designed scenario (field kind "schedule", run mode "simulate", started from rest with the
ramp up from h = 0 in its turning points, or collapsed at t = 0 with `start = "collapsed"`,
run for one period of the schedule: cycles = 1) is written, read back and run the way
`swarm run` runs it; its displacements must equal the verified ones (checked). A validated
design carries a stress certificate (swarm.addressing.stress)."""

from __future__ import annotations

import copy
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..engine import takes_executor
from ..errors import ScenarioError
from ..groups import named_slices
from .run import DEFAULT_RECORD_SWIMMERS, RunResult, run_scenario
from .run import outputs_beside, replay_command, write_outputs as write_run_outputs
from ..outputs.io import Outputs, atomic_path, write_json
from ..population import PARAMS, Population
from ..scenario import Scenario, dumps, loads, write_scenario
from ..scenario.schema import derived_name
from ..addressing.designer import DesignResult, design
from ..addressing.matrix import AddressingMatrix, addressing_matrix, margins, selectivity
from ..addressing.report import (Lengths, matrix_text, rounds_text, selectivity_text, spread_stats, spread_text,
                     write_heatmap, write_matrix_csv)
from ..addressing.spec import DesignSpec
from ..addressing.verify import NOMINAL, schedule_json
from ..addressing.bound import Bound, feasibility_bound
from ..addressing.validate import Validation
from ..addressing.stress import Case, Certificate, certify, envelope_cases, envelope_draws
from ..addressing.histogram import histogram_png
from ..outputs.recording.design import design_views, log_design, log_fraction

DEFAULT_NAMES = {"scenario_file": "{name}-designed.toml", "recording": "{name}-design.rrd",
                 "figure": "{name}-design.png", "heatmap": "{name}-matrix.png", "table": "{name}-matrix.csv", "report": "{name}-design.json",
                 "histogram": "{name}-fraction.png"}


@dataclass(repr=False)
class DesignRun:
    """Everything `swarm design` computed: the matrix, the design rounds, the designed
    scenario (text and data), its reproduction by `swarm run`, and what was written."""

    scenario: Scenario
    spec: DesignSpec
    matrix: AddressingMatrix
    result: DesignResult
    designed: dict
    designed_text: str
    reproduced: np.ndarray  # per swimmer displacement from running the designed scenario
    elapsed_s: float
    written: dict = field(default_factory=dict)
    nominal: AddressingMatrix | None = None  # matrix of each group's mean design (groups with spread)
    bound: Bound | None = None  # criterion "fraction": the feasibility bound computed before planning
    validation: Validation | None = None  # the chosen schedule on fresh members ("as designed")
    certificate: Certificate | None = None  # every stress case on fresh members
    own: np.ndarray | None = None  # indices of the scenario's own members among the design members

    def __repr__(self) -> str:
        """One line: the scenario, the outcome and the chosen round (the rest stays in the fields)."""
        return (f"DesignRun({self.scenario.name}: {self.outcome}; {self.result!r}; "
                f"written: {sorted(self.written) or '-'})")

    @property
    def outcome(self) -> str:
        """The design's outcome; a fraction request beyond the feasibility bound that the
        simulation does not meet either, or one that a stress case does not meet, is
        "infeasible"."""
        out = self.result.outcome
        if out == "missed" and self.bound is not None and self.bound.short(self.spec.fraction):
            return "infeasible"
        if out == "ok" and self.stress_failed:
            return "infeasible"
        return out

    @property
    def stress_failed(self) -> bool:
        return self.spec.criterion == "fraction" and self.certificate is not None and not self.certificate.passed

    def in_sample(self) -> dict[str, float]:
        """Share of each targeted group's design members inside the band under the chosen schedule."""
        r, out = self.result, {}
        for name, sl in zip(self.matrix.groups, self.matrix.slices):
            if name in r.targets:
                d = r.displacement[sl]
                out[name] = float(np.mean((np.asarray(r.status[sl]) == 0) & (np.abs(d - r.targets[name])
                                                                              <= r.bands[name])))
        return out
    reproduction: RunResult | None = None  # the designed scenario run as `swarm run` runs it
    header: str = ""  # the comment block of the designed scenario file

    @property
    def scenario_file(self) -> str:
        return self.written.get("scenario_file", "")

    def to_json(self) -> dict:
        """The object `swarm design --json` prints (a fixed set of keys)."""
        r = self.result
        out = {"matrix": self.matrix.to_json(),
               "schedule": [s.to_json() for s in r.final.segments],
               "targets": dict(r.targets),
               "achieved": {g: r.final.achieved[g] for g in self.matrix.groups},
               "duration": float(r.final.duration),
               "rounds": len(r.rounds),
               "scenario_file": self.scenario_file}
        if self.validation is not None:
            out["fraction"] = self.validation.fractions_json()
        if self.certificate is not None:
            out["stress"] = self.certificate.to_json()
        return out

    def report(self) -> dict:
        """The detailed report (written to the report file): every round, selectivity,
        spread, infeasibility, reproduction check, timings."""
        r, u = self.result, self.scenario.units
        um = {k: {g: float(u.length_um(v)) for g, v in d.items()} for k, d in
              (("targets_um", r.targets), ("bands_um", r.bands), ("achieved_um", self.to_json()["achieved"]))}
        return {**self.to_json(), "outcome": self.outcome, "bands": r.bands, **um,
                "duration_s": float(u.time_s(r.final.duration)),
                "units": {"lengths": "a", "velocities": "a/tau", "times": "tau", "design_units": self.spec.units,
                          **u.to_json()},
                "criterion": self.spec.criterion, "bound": None if self.bound is None else self.bound.to_json(),
                "closest_fractions": r.closest_fractions,
                "validation": None if self.validation is None else self.validation.to_json(),
                "certificate": None if self.certificate is None else self.certificate.detail_json(),
                "start": self.spec.start, "repeat": self.spec.repeat,
                "rounds_detail": [rd.to_json() for rd in r.rounds], "best_round": r.final.index,
                "selectivity": [s.to_json() for s in selectivity(self.matrix)],
                "nominal_velocity": None if self.nominal is None else self.nominal.to_json()["velocity"],
                "spread": spread_stats(r, self.matrix), "reasons": r.reasons, "closest": r.closest,
                "reproduced_max_diff": float(np.nanmax(np.abs(self.reproduced - r.displacement[self.own]))),
                "design_members": int(self.matrix.velocity.shape[0]), "envelope_members": self.spec.envelope_members,
                "dropped_waveforms": self.matrix.library.dropped, "matrix_elapsed_s": self.matrix.elapsed_s,
                "elapsed_s": self.elapsed_s, "written": self.written}

    def text(self) -> str:
        """Matrix, selectivity, rounds and spread tables, then the files written."""
        u, shown = self.scenario.units, self.spec.units
        lines = matrix_text(self.matrix, u) + [""] + selectivity_text(self.matrix, u) + [""]
        if self.bound is not None:
            lines += self.bound.text(self.spec.fraction) + [""]
        lines += rounds_text(self.result, u, shown)
        spread = spread_text(self.result, self.matrix, self.nominal, u, shown)
        if spread:
            lines += [""] + spread
        if self.validation is not None:
            lines += [""] + self.validation.text(Lengths(u, shown) if shown != "a" else None)
            if self.written.get("scenario_file"):
                lines.append("  replay: " + self.replay_base(self.written["scenario_file"]))
        if self.certificate is not None:
            lines += [""] + self.certificate.text()
            if self.written.get("scenario_file"):
                lines += self.replays(self.written["scenario_file"])
        if self.stress_failed:
            c = self.certificate
            lines.append(f"STRESS: {100 * self.spec.fraction:g}% of every family inside its band fails in "
                         + "; ".join(f"'{case}' ({g} {100 * v:.1f}%)" for case, g, v in c.failures())
                         + "; the closest reachable shares over every case: " + ", ".join(
                             f"{g} {100 * v:.1f}%" for g, v in c.worst().items())
                         + ("; plan for a second play with design.repeat = true"
                            if not self.spec.repeat and {f[0] for f in c.failures()} == {"second play"} else "")
                         + ("" if self.bound is None else "; feasibility bound (steady-state model): " + ", ".join(
                             f"{g} {100 * v:.0f}%" for g, v in self.bound.reach.items())))
        lines += self.noise_lines()
        if self.outcome == "infeasible" and self.bound is not None and self.bound.short(self.spec.fraction):
            lines.append(f"INFEASIBLE: {100 * self.spec.fraction:.0f}% of every family inside its band is out of "
                         "reach; the feasibility bound allows at most " + ", ".join(
                             f"{g} {100 * v:.0f}%" for g, v in self.bound.reach.items())
                         + "; closest reachable with this library (model): " + ", ".join(
                             f"{g} {100 * v:.0f}%" for g, v in (self.result.closest_fractions or {}).items()))
        elif self.outcome != "ok" and self.bound is not None and self.bound.waveforms:
            lines.append("the allowed field range reaches more than this library: in the steady-state model "
                         + " + ".join(self.bound.waveforms) + " puts " + ", ".join(
                             f"{100 * v:.0f}% of {g}" for g, v in self.bound.reach.items())
                         + " inside the band; add these waveforms to design.waveforms")
        lines += [f"wrote {k}: {v}" for k, v in self.written.items() if isinstance(v, str)]
        return "\n".join(lines)

    def noise_lines(self) -> list[str]:
        """Under thermal noise, per targeted family whose band the noise alone fills: the spread
        sqrt(2 D t) over the schedule (D: its mean design's rod centre at its height,
        swarm.physics.diffusion), about the share it leaves at best, and how much farther a target must be to leave the requested
        share (the band grows with the schedule, the noise as its square root)."""
        env, r = self.scenario.environment, self.result
        if not env.noisy or self.spec.criterion != "fraction":
            return []
        from ..physics.diffusion import centre_diffusion, noise_share, noise_spread, target_scale

        out, t, pop = [], float(r.final.duration), self.scenario.population
        for g in self.scenario.groups:
            if g.name not in r.targets:
                continue
            sl = g.slice
            D = float(centre_diffusion(pop.l1[sl].mean(), pop.l2[sl].mean(), env.kT(self.scenario.units),
                                       pop.height[sl].mean(), self.scenario.settings.order))
            sd = float(noise_spread(D, t))
            band, best = r.bands[g.name], float(noise_share(r.bands[g.name], sd))
            if best < self.spec.fraction + 0.02:
                k = target_scale(band, sd, self.spec.fraction)
                out.append(f"NOISE: {g.name}: thermal noise alone spreads its displacement by about {sd:.3g} a over "
                           f"the schedule's {t:.4g} tau (sqrt(2 D t), D = {D:.3g} a^2/tau of its rigid rod's centre"
                           f"{'' if not np.isfinite(pop.height[sl]).all() else ' on the floor'}) against a band of "
                           f"+/-{band:.3g} a: about {100 * best:.1f}% inside at best; the band grows with the target, "
                           "the noise as its "
                           f"square root: a target {k:.2g} x farther ({k * r.targets[g.name]:+.3g} a) leaves "
                           f"{100 * self.spec.fraction:g}%")
        return out

    def replay_base(self, path: str) -> str:
        """The `swarm run` command that replays the fresh members as designed (and their noise)."""
        seed = self.certificate.extra.get("noise_seed") if self.certificate is not None else None
        return self.validation.replay(path) + ("" if seed is None else f" --set environment.seed={seed}")

    def replays(self, path: str) -> list[str]:
        """The `swarm run` commands that replay each stress case's members."""
        c = self.certificate
        base = self.replay_base(path)
        groups = self.designed["swimmers"]
        heights = {i: float(g["height"]) for i, g in enumerate(groups)
                   if isinstance(g.get("height"), (int, float)) and not isinstance(g.get("height"), bool)}
        out = []
        for case in c.cases[1:]:
            sets = case.replay_sets([i for i, g in enumerate(groups) if "uncertainty" in g], self.scenario.environment,
                                    heights)
            note = " (its displacement minus the first play's)" if case.play == 2 else ""
            out.append(f"  replay '{case.name}': {base} {' '.join(sets)}{note}")
        return out

    def write(self, out_dir: str | None = None) -> dict:
        """The designed scenario file, the matrix table and heatmap, the recording of the
        designed run and the report (into out_dir, else the [design] paths or out/)."""
        paths = output_paths(self.scenario, self.spec, out_dir)
        with Outputs(paths):  # all of them or none
            self.written = write_outputs(self, self.reproduction, paths, self.header)
        return self.written


def output_paths(sc: Scenario, spec: DesignSpec, out_dir: str | None) -> dict:
    paths = {}
    for k, pattern in DEFAULT_NAMES.items():
        p = (spec.outputs or {}).get(k) or str(Path("out") / pattern.format(name=sc.name))
        paths[k] = str(Path(out_dir) / Path(p).name) if out_dir is not None else p
    return paths


def designed_scenario(sc: Scenario, spec: DesignSpec, run: DesignResult, lib, scenario_file: str) -> dict:
    """The runnable scenario of the chosen schedule: same swimmers (each group's uncertainty
    written out as its own `uncertainty` table: the same members) and solver, field kind
    "schedule" (periodic), mode "simulate" from the design's start for one period of it; its
    recording, table and figure go beside `scenario_file`, where it is written."""
    out_name = derived_name(Path(scenario_file).stem)
    fin = run.final
    total = sum(s.periods for s in fin.segments)
    fld = schedule_json(lib, fin.segments, spec.start)
    if spec.allow_unsafe:
        fld["allow_unsafe"] = True
    data = {"scenario": {"name": out_name, "description": (
        f"Designed by `swarm design` from {sc.name}: " + ", ".join(f"{g} {v:+.4g} a" for g, v in fin.achieved.items())
        + f" in time {fin.duration:.6g} tau (targets " + ", ".join(f"{g} {v:+.4g} a" for g, v in run.targets.items())
        + f"; a = {float(sc.units.length_um(1.0)):.4g} um, tau = {sc.units.tau:.4g} s)")}}
    if "solver" in sc.raw:
        data["solver"] = copy.deepcopy(sc.raw["solver"])
    if "environment" in sc.raw:  # the same floor and noise (its seed: the design members' noise)
        data["environment"] = copy.deepcopy(sc.raw["environment"])
    data["swimmers"] = [written_group(g, spec_g) for g, spec_g in zip(sc.raw["swimmers"], sc.group_specs)]
    for section in ("uncertainty", "units"):  # the same members, on the same physical scale
        if section in sc.raw:
            data[section] = copy.deepcopy(sc.raw[section])
    data["field"] = fld
    data["run"] = {"mode": "simulate", "cycles": 1, "start": spec.start, "t0": 0.0,
                   "samples": int(min(4001, max(201, spec.samples_per_period * total + 1)))}
    data["output"] = outputs_beside(scenario_file)
    return data


def written_group(raw: dict, spec) -> dict:
    """A [[swimmers]] table for the designed scenario: the group's uncertainty (its `spread`,
    its own `uncertainty` or the scenario's [uncertainty]; spec: its
    swarm.scenario.swimmers.GroupSpec) as the group's `uncertainty` table, every parameter by
    its own name (no shorthand), so that a stress case's replay can set one of them."""
    g = copy.deepcopy(raw)
    own = "spread" in g or "uncertainty" in g
    g.pop("spread", None)
    if own or spec.spread:
        g["uncertainty"] = spec.uncertainty.group_table()
    return g


def envelope_members(sc: Scenario, cases: list[Case], count: int):
    """The members a fraction design plans on: each group's own members, then `count` members
    of it under every stress case that draws other members (more spread, correlated draws, a
    bead-gap spread) or plays the field with an error (amplitude, slew: the designed
    uncertainty, heard through those coils); seed: the group's seed + ENVELOPE_SEED k for the k-th
    such case. (A second play needs no members of its own: the steady-state model plans it as
    the first.) Returns the population, the (name, slice) groups, the indices of the own
    members and the coils (keys, index) every member hears (swarm.addressing.verify.evaluate)."""
    other = envelope_cases(cases)
    keys = [NOMINAL] + list(dict.fromkeys(c.coils for c in other if c.coils != NOMINAL))
    parts, groups, own, play, at = [], [], [], [], 0
    for g, spec in zip(sc.groups, sc.group_specs):
        pg = sc.population[g.start:g.stop]
        parts.append(pg)
        play.append(np.zeros(pg.size, np.int32))
        own.append(np.arange(at, at + pg.size))
        size = pg.size
        for c, p in zip(other, envelope_draws(spec, other, count)):
            parts.append(p)
            play.append(np.full(p.size, keys.index(c.coils), np.int32))
            size += p.size
        groups.append((g.name, slice(at, at + size)))
        at += size
    return Population.concat(parts), groups, np.concatenate(own), (keys, np.concatenate(play))


def _say(msg: str):
    print(f"swarm design: {msg}", file=sys.stderr, flush=True)


@takes_executor
def run_design(sc: Scenario, device: str | None = None, out_dir: str | None = None, progress: bool | None = None,
               write: bool = True) -> DesignRun:
    """Run the [design] section of `sc`: matrix, plan, verification rounds, designed
    scenario; with `write`, the scenario file, recording, heatmap, table and report."""
    spec = sc.sections.get("design")
    if not isinstance(spec, DesignSpec):
        raise ScenarioError("design: missing (a [design] section is required for swarm design)")
    sc.require_swimmers()
    spec.check_groups([g.name for g in sc.groups])
    settings = sc.settings.with_(device=device, headstart=spec.headstart)
    common = dict(settings=settings, allow_unsafe=spec.allow_unsafe)
    paths = output_paths(sc, spec, out_dir)
    if write:
        Outputs(paths)  # every path checked before the work starts
    start = time.perf_counter()
    groups = named_slices(sc.groups)
    cases = list(spec.stress_set)
    members, mgroups, own, coils = sc.population, groups, np.arange(sc.population.size), None
    if spec.criterion == "fraction" and spec.envelope_members:
        members, mgroups, own, coils = envelope_members(sc, cases, spec.envelope_members)
    matrix = addressing_matrix(members, mgroups, spec.library, progress=progress, coils=coils, units=sc.units, **common)
    nominal = None
    if any(g.count > 1 for g in sc.groups):  # spread: the same library for each group's mean design
        pop = sc.population
        centers = Population(*[[float(getattr(pop, k)[g.slice].mean()) for g in sc.groups] for k in PARAMS])
        nominal = addressing_matrix(centers, [(g.name, slice(i, i + 1)) for i, g in enumerate(sc.groups)],
                                    spec.library, progress=False, units=sc.units, **common)
    say = (lambda m: None) if progress is False else _say
    bound = None
    if spec.criterion == "fraction" and spec.bound:
        say(f"feasibility bound: {spec.bound_members} members per family under every allowed waveform of a grid")
        bound = feasibility_bound(sc.population, groups, spec.targets, {g: spec.band(g) for g in spec.targets},
                                  spec.library, members=spec.bound_members, max_periods=spec.max_periods,
                                  max_segments=spec.max_segments, **common)
    noise = sc.environment.noise(sc.units)
    streams = np.empty(members.size, np.int64)  # the scenario's own members: their index in it, as `swarm run` keys them
    streams[own] = np.arange(own.size)
    streams[np.setdiff1d(np.arange(members.size), own)] = own.size + np.arange(members.size - own.size)
    result = design(members, matrix, spec, log=None if progress is False else _say, coils=coils, noise=noise,
                    streams=streams, **common)
    data = designed_scenario(sc, spec, result, spec.library, paths["scenario_file"])
    header = (f"# Designed by `swarm design {sc.path or sc.name}`: schedule "
              + " + ".join(f"{s.periods} x waveform #{s.waveform}" for s in result.final.segments)
              + f"\n# outcome: {result.outcome}; run it with `{replay_command(paths['scenario_file'])}`")
    text = header + "\n\n" + dumps(data)
    designed_sc = loads(text)
    if not all(np.array_equal(getattr(designed_sc.population, k), getattr(sc.population, k)) for k in PARAMS):
        raise RuntimeError("designed scenario: its swimmers do not reproduce the design population")
    rr_ = run_scenario(designed_sc, device=device, write=False, progress=False)
    out = DesignRun(sc, spec, matrix, result, data, text, rr_.displacement(), 0.0, nominal=nominal, own=own,
                    reproduction=rr_, header=header, bound=bound)
    if spec.validate:
        say(f"validation: {spec.validation_count} fresh members per group under {len(cases)} stress case(s) "
            "over the whole schedule")
        out.certificate = certify(sc.group_specs, spec.library, result.final.segments,
                                  result.targets, result.bands, out.in_sample(), cases, spec.fraction,
                                  start=spec.start, count=spec.validation_count, seed=spec.validation_seed,
                                  environment=sc.environment, units=sc.units, **common)
        out.validation = out.certificate.results[0]
    out.header = header.replace(f"# outcome: {result.outcome};", f"# outcome: {out.outcome};")
    out.elapsed_s = time.perf_counter() - start
    if write:
        out.write(out_dir)
    return out


def write_outputs(d: DesignRun, rr_, paths: dict, header: str) -> dict:
    written = {}
    write_scenario(paths["scenario_file"], d.designed, header=header)
    written["scenario_file"] = paths["scenario_file"]
    write_matrix_csv(paths["table"], d.matrix, d.scenario.units)
    written["table"] = paths["table"]
    png = write_heatmap(paths["heatmap"], d.matrix, d.scenario.units, title=f"{d.scenario.name}: addressing matrix")
    written["heatmap"] = paths["heatmap"]
    hist = None
    if d.validation is not None:
        hist = histogram_png(d.validation, title=f"{d.scenario.name}: final displacement on fresh members")
        with atomic_path(paths["histogram"]) as tmp:
            tmp.write_bytes(hist)
        written["histogram"] = paths["histogram"]

    def extra(rec):
        m = d.matrix
        log_design(rec, m.group_velocity(), margins(m)[0], m.groups, [w.label for w in m.library], d.text(), png)
        if hist is not None:
            v = d.validation
            log_fraction(rec, hist, [(g.name, g.fraction, g.ci95, g.in_sample, v.displacement[sl])
                                     for g, (_, sl) in zip(v.groups, v.slices)],
                         None if d.certificate is None else d.certificate.markdown(),
                         None if d.certificate is None else d.certificate.to_json())

    limit = rr_.scenario.output.record_swimmers or DEFAULT_RECORD_SWIMMERS
    write_run_outputs(rr_, {"recording": paths["recording"], "figure": paths["figure"]}, limit, extra_log=extra,
                      extra_views=design_views(fraction=hist is not None),
                      command="design", title_name=d.scenario.name)
    written["recording"] = paths["recording"]
    written["figure"] = paths["figure"]
    written["report"] = paths["report"]
    write_json(paths["report"], {**d.report(), "written": written})
    return written
