"""`swarm run`: the engine run a scenario's [run] section asks for (steady state or
simulation of every swimmer; a steady run also checks the orbit each swimmer reaches from rest,
swarm.orbits, unless run.check_rest = false), then the outputs of its [output] section (table,
recording, figure, JSON), each written atomically at the end.

    result = run_scenario(load("scenarios/swarm-1000.toml"), out_dir="out", write=False)
    result.write("out"); print(result.text())
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..engine import SteadyState, Trajectory, simulate, steady_state, takes_executor
from ..engine.noise import NoisySteadyState, noisy_simulate, noisy_steady_state
from ..groups import named_slices, proportional, regroup
from ..limits import check_swimmers
from ..orbits import OrbitCheck, rest_check
from ..outputs.io import Outputs, write_json
from ..outputs.orbit_text import orbit_lines, orbit_row, orbit_summary
from ..outputs.tables import plural, text_table, write_csv
from ..outputs.trajectories import TrajectoryTable, check_format
from ..population import PARAMS
from ..scenario import Scenario
from ..solve import Settings
from ..status import Status, status_counts, status_labels

DEFAULT_RECORD_SWIMMERS = 200  # swimmers drawn in a recording unless output.record_swimmers says otherwise
SAMPLED_OUTPUTS = frozenset({"recording", "figure", "trajectories"})  # the outputs drawn from sampled trajectories


@dataclass
class RunResult:
    scenario: Scenario
    steady: SteadyState | None
    trajectory: Trajectory | None  # simulate mode: all swimmers; steady: last cycle of the recorded subset
    recorded: np.ndarray  # indices of the swimmers in `trajectory`
    elapsed_s: float
    written: dict
    settings: Settings | None = None
    not_recorded: np.ndarray = field(default_factory=lambda: np.zeros(0, int))  # final state not a valid start
    orbits: OrbitCheck | None = None  # steady: the orbit reached from rest (run.check_rest)
    noise: NoisySteadyState | None = None  # steady under [environment] temperature: errors and diffusion

    @property
    def mode(self) -> str:
        return self.scenario.run.mode

    def displacement(self) -> np.ndarray:
        if self.steady is not None:
            return self.steady.displacement
        return self.trajectory.displacement

    def status(self) -> np.ndarray:
        return self.steady.status if self.steady is not None else self.trajectory.status

    def final_position(self) -> np.ndarray:
        return self.steady.final_x if self.steady is not None else self.trajectory.final_x

    def cycles(self) -> np.ndarray:
        if self.steady is not None:
            return self.steady.cycles
        period = self.scenario.field.period
        n = 0 if period is None else int(round(self.scenario.run.span(period) / period))
        return np.full(self.scenario.population.size, n)

    def swimmer_rows(self):
        """One dict per swimmer in group order: group, index, design, status, (velocity,)
        displacement, cycles, (multiplier: the periodic orbit's largest Floquet multiplier,
        None where it was not computed,) final position; what the JSON and the CSV table hold."""
        sc, pop = self.scenario, self.scenario.population
        labels, disp, pos, cyc = status_labels(self.status()), self.displacement(), self.final_position(), self.cycles()
        for g in sc.groups:
            for i in range(g.start, g.stop):
                s = {"group": g.name, "index": i, **pop.design(i), "status": labels[i]}
                if self.steady is not None:  # None (null in JSON, empty in the table) where it failed
                    s["velocity"] = _number(self.steady.velocity[i])
                if self.noise is not None:
                    s["velocity_error"] = _number(self.noise.velocity_error[i])
                    s["diffusion"] = _number(self.noise.diffusion[i])
                s["displacement"] = _number(disp[i])
                s["cycles"] = int(cyc[i])
                if self.steady is not None:
                    m = float(self.steady.multiplier[i])
                    s["multiplier"] = rounded_multiplier(m) if math.isfinite(m) else None
                if self.orbits is not None:
                    s["orbit_from_rest"] = orbit_row(self.orbits, i, self.steady.units)
                s["final_position"] = [float(v) for v in pos[i]]
                yield s

    def to_json(self) -> dict:
        sc = self.scenario
        out = {"scenario": sc.name, "mode": self.mode,
               "field": {"kind": sc.field.kind, "period": sc.field.period}, "units": sc.units.to_json()}
        env = sc.environment
        if env.noisy or env.wall_height is not None:
            out["environment"] = {"temperature": env.temperature, "wall_height": env.wall_height}
            if env.noisy:
                out["environment"].update(kT=env.kT(sc.units), seed=env.seed, steps_per_period=env.steps_per_period,
                                          max_motion=env.max_motion)
                if self.noise is not None:
                    out["environment"]["cycles"] = self.noise.cycles
        if self.orbits is not None:
            out["orbit_from_rest"] = orbit_summary(self.orbits)
        return {**out, "swimmers": list(self.swimmer_rows()), "not_recorded": [int(i) for i in self.not_recorded],
                "elapsed_s": self.elapsed_s}

    def not_recorded_text(self) -> str | None:
        """Which swimmers the recording leaves out, and why (None when it leaves none out)."""
        n = self.not_recorded.size
        if not n:
            return None
        labels = status_labels(self.status()[self.not_recorded])
        shown = ", ".join(f"{i} ({lab})" for i, lab in zip(self.not_recorded[:5], labels[:5]))
        more = f" and {n - 5} more" if n > 5 else ""
        return (f"not in the recording: {n} swimmer{'s' if n != 1 else ''} whose final state is not a valid "
                f"start for a simulation: {shown}{more}")

    def text(self) -> str:
        """The per-group summary `swarm run` prints, then the files written."""
        return summary_text(self)

    def write(self, out_dir: str | None = None) -> dict:
        """The outputs of the scenario's [output] section (into out_dir: default names if it
        names none). Nothing is run here: a recording or figure of a steady run shows the last
        cycle that `run_scenario` simulated for the same out_dir."""
        sc = self.scenario
        paths = output_paths(sc, out_dir)
        limit = sc.output.record_swimmers or DEFAULT_RECORD_SWIMMERS
        # the last cycle run_scenario simulated; where no swimmer's final state could start one it
        # simulated none, and not_recorded names them all
        never_recorded = self.trajectory is None and not self.not_recorded.size
        if never_recorded and SAMPLED_OUTPUTS & set(paths):
            raise ValueError(f"{' and '.join(k for k in ('recording', 'figure', 'trajectories') if k in paths)}: this result holds "
                             "no recorded cycle; run_scenario(sc, out_dir=..., write=False) simulates it for "
                             "the outputs of that folder")
        with Outputs(paths):  # all of them or none
            self.written = write_outputs(self, paths, limit)
        return self.written

    def group_summary(self) -> list[dict]:
        """Per group: count, velocity / displacement mean and spread, statuses."""
        rows = []
        u = (self.steady or self.trajectory).units
        disp, st = self.displacement(), self.status()
        for g in self.scenario.groups:
            sl = g.slice
            ok = st[sl] == Status.OK
            row = {"group": g.name, "count": g.count, "statuses": status_counts(st[sl])}
            d = disp[sl][ok]
            row["displacement"] = _stats(d)
            row["displacement_um"] = _stats(u.length_um(d))
            if self.steady is not None:
                v = self.steady.velocity[sl][ok]
                row["velocity"] = _stats(v)
                row["velocity_um_s"] = _stats(u.velocity_um_s(v))
            rows.append(row)
        return rows


def whole_groups(result: RunResult) -> list[dict]:
    """The run's groups for a recording of some of their members: size, statuses and (steady)
    the mean velocity over the ok members, as the summary gives them."""
    out = []
    for row in result.group_summary():
        g = {"name": row["group"], "swimmers": int(row["count"]), "statuses": row["statuses"]}
        if "velocity_um_s" in row:
            v = row["velocity_um_s"]["mean"]
            g["velocity_um_s"] = v if math.isfinite(v) else None
        out.append(g)
    return out


def _number(x) -> float | None:
    """A swimmer's number for JSON: None where it is NaN (a swimmer that did not finish ok)."""
    x = float(x)
    return x if math.isfinite(x) else None


def _nan(x) -> float:
    """A swimmer's number for the CSV table: nan where the JSON has None."""
    return math.nan if x is None else x


def _stats(a) -> dict:
    a = np.asarray(a, float)
    if a.size == 0:
        return {"mean": float("nan"), "std": float("nan"), "min": float("nan"), "max": float("nan")}
    return {"mean": float(a.mean()), "std": float(a.std()), "min": float(a.min()), "max": float(a.max())}


def record_last_cycle(result: RunResult, settings: Settings, limit: int):
    """Simulate one period from the periodic state of the swimmers a recording shows
    (an even spread of each group, at most about `limit`, finite final states only); under
    thermal noise one noisy period from where each swimmer ended (the same noise's stream)."""
    sc, steady = result.scenario, result.steady
    recorded = proportional(sc.groups, limit)
    ok = restartable(sc.population[recorded], steady.final_x[recorded])
    result.recorded, result.not_recorded = recorded[ok], recorded[~ok]
    recorded = result.recorded
    if recorded.size:
        env, P = sc.environment, sc.field.period
        if env.noisy:
            result.trajectory = noisy_simulate(sc.population[recorded], sc.field, 0.0, P, env.kT(sc.units),
                                               seed=env.seed, steps_per_period=env.steps_per_period,
                                               max_motion=env.max_motion, samples=sc.run.samples_per_period + 1,
                                               x0=steady.final_x[recorded],
                                               settings=settings, progress=False,
                                               allow_unsafe=sc.allow_unsafe, units=sc.units).as_trajectory()
        else:
            result.trajectory = simulate(sc.population[recorded], sc.field, 0.0, P,
                                         samples=sc.run.samples_per_period + 1, x0=steady.final_x[recorded],
                                         settings=settings, progress=False, allow_unsafe=sc.allow_unsafe,
                                         units=sc.units)


def restartable(pop, x: np.ndarray) -> np.ndarray:
    """Which bead positions are a valid start for `simulate` (finite, strictly inside the
    FENE domain): a swimmer whose final state is not cannot be re-simulated for a recording."""
    x = np.asarray(x, float)
    with np.errstate(invalid="ignore"):
        x12, x23 = x[:, 1] - x[:, 0], x[:, 2] - x[:, 1]
        return (np.all(np.isfinite(x), axis=1) & (np.abs(x12 - pop.l1) < pop.lmax1)
                & (np.abs(x23 - pop.l2) < pop.lmax2))


RUN_OUTPUTS = ("recording", "table", "figure", "json", "trajectories")  # the keys of [output] that name files
DEFAULT_SUFFIXES = {"recording": ".rrd", "table": ".csv", "figure": ".png"}  # what --out DIR writes at least


def outputs_beside(scenario_file) -> dict:
    """The [output] of a scenario file that a command writes (a designed or optimized one):
    a recording, table and figure beside it, named after it."""
    p = Path(scenario_file)
    return {k: str(p.parent / f"{p.stem}{ext}") for k, ext in DEFAULT_SUFFIXES.items()}


def replay_command(scenario_file) -> str:
    """The `swarm run` command that replays a written scenario with its outputs beside it."""
    import shlex

    return f"swarm run {shlex.quote(str(scenario_file))} --out {shlex.quote(str(Path(scenario_file).parent))}"


def output_paths(sc: Scenario, out_dir: str | None) -> dict:
    """{output: path} of a run. With out_dir every output goes there: the [output] paths by
    their file names, and a recording, table and figure under default names (NAME.rrd, .csv,
    .png) where [output] names none and no named file has that name. Without it the [output] paths, and the figure beside the
    table (or recording) under its name with .png when output.figure is not given.
    output.figure = false writes no figure."""
    o = sc.output
    paths = {k: getattr(o, k) for k in RUN_OUTPUTS if getattr(o, k)}
    if out_dir is not None:
        taken = {Path(v).name for v in paths.values()}  # a default name never takes a named file's place
        defaults = {k: f"{sc.name}{ext}" for k, ext in DEFAULT_SUFFIXES.items() if f"{sc.name}{ext}" not in taken}
        paths = {k: str(Path(out_dir) / Path(v).name) for k, v in {**defaults, **paths}.items()}
    elif o.figure is None and ("table" in paths or "recording" in paths):
        paths["figure"] = str(Path(paths.get("table") or paths["recording"]).with_suffix(".png"))
    if o.figure is False:
        paths.pop("figure", None)
    return paths


@takes_executor
def run_scenario(sc: Scenario, device: str | None = None, out_dir: str | None = None,
                 progress: bool | None = None, write: bool = True) -> RunResult:
    """The engine run of the scenario's [run] section, then (`write`) its outputs into out_dir
    (None: the paths of its [output] section). A steady run whose outputs show a recording or
    a figure simulates the last cycle they show here, with `write` or with out_dir given (so
    that `result.write(out_dir)` writes them later)."""
    sc.require_swimmers()
    sc.require_field()
    run, pop, fld = sc.run, sc.population, sc.field
    settings = sc.settings.with_(device=device)
    common = dict(settings=settings, progress=progress, allow_unsafe=sc.allow_unsafe, units=sc.units)
    paths = output_paths(sc, out_dir) if write or out_dir is not None else {}
    if write and not paths:
        warnings.warn("nothing will be written: the scenario has no [output] paths; give --out DIR (a "
                      "recording, a table and a figure there) or add an [output] section (recording, table, figure, "
                      "json, trajectories)")
    Outputs(paths)  # every path checked before the work starts
    if "trajectories" in paths:
        check_format(paths["trajectories"], "output.trajectories")
    want_traj = bool(SAMPLED_OUTPUTS & set(paths))
    limit = sc.output.record_swimmers or DEFAULT_RECORD_SWIMMERS
    if want_traj and run.mode == "steady":  # the recorded period, checked before the steady states are found
        shown = len(proportional(sc.groups, limit))
        check_swimmers(shown, f"run.samples_per_period: the recorded period of {plural(shown, 'swimmer')}",
                       run.samples_per_period + 1)
    t_start = time.perf_counter()
    steady, traj, noise, env = None, None, None, sc.environment
    if env.noisy and run.mode == "steady":
        noise = noisy_steady_state(pop, fld, env.kT(sc.units), cycles=env.cycles, seed=env.seed,
                                   steps_per_period=env.steps_per_period, headstart=max(1, math.ceil(run.headstart)),
                                   max_motion=env.max_motion, **common)
        steady = noise.as_steady()
    elif run.mode == "steady" or run.start == "steady":
        steady = steady_state(pop, fld, **common)
    orbits = None
    if run.mode == "steady" and run.check_rest:
        orbits = rest_check(pop, fld, steady, settings, progress=progress, allow_unsafe=sc.allow_unsafe)
    if run.mode == "simulate":
        t0, t1, _ = run.window(fld.period)
        x0 = None
        if run.start == "rest":  # every spring at its rest length (x12 = l1, x23 = l2)
            x0 = pop.rest_positions()
        if steady is not None:
            x0 = steady.final_x
        if env.noisy:
            traj = noisy_simulate(pop, fld, t0, t1, env.kT(sc.units), seed=env.seed,
                                  samples=run.sample_count(fld.period), steps_per_period=env.steps_per_period, x0=x0,
                                  max_motion=env.max_motion, **common).as_trajectory()
        else:
            traj = simulate(pop, fld, t0, t1, samples=run.sample_count(fld.period), x0=x0, **common)
        steady = None
    result = RunResult(sc, steady, traj, np.arange(pop.size), 0.0, {}, settings, orbits=orbits, noise=noise)
    if want_traj and steady is not None:
        record_last_cycle(result, settings, limit)
    result.elapsed_s = time.perf_counter() - t_start
    if write:
        result.write(out_dir)
    return result


MULTIPLIER_DIGITS = 4  # the multiplier agrees with the period map's central differences to 1e-4
TINY_MULTIPLIER = 1e-12  # below this a multiplier says only "the orbit attracts at once"


def rounded_multiplier(m: float) -> float:
    """A Floquet multiplier to the digits it has; a tiny one (below 1e-12: the orbit attracts
    at once, and the digits are integration noise) is 0.0."""
    return 0.0 if abs(m) < TINY_MULTIPLIER else float(f"{m:.{MULTIPLIER_DIGITS}g}")



def table_rows(result: RunResult):
    """(header, rows) of the CSV table: the swimmer rows, with um and um/s beside a and a/tau
    (a steady run with its check: the verdict on the orbit from rest and its velocity, a/tau)."""
    u = (result.steady or result.trajectory).units
    header = ["group", "index", *PARAMS, "status"]
    if result.steady is not None:
        header += ["velocity", "velocity_um_s"]
    if result.noise is not None:
        header += ["velocity_error", "diffusion", "diffusion_um2_s"]
    header += ["displacement", "displacement_um", "cycles"]
    if result.steady is not None:
        header += ["multiplier"]
    if result.orbits is not None:
        header += ["orbit_from_rest", "velocity_from_rest"]
    header += ["x1", "x2", "x3"]
    rows = []
    for s in result.swimmer_rows():
        row = [s["group"], s["index"], *[s[k] for k in PARAMS], s["status"].replace(" ", "_")]
        if result.steady is not None:
            row += [_nan(s["velocity"]), float(u.velocity_um_s(_nan(s["velocity"])))]
        if result.noise is not None:
            row += [_nan(s["velocity_error"]), _nan(s["diffusion"]), float(u.diffusion_um2_s(_nan(s["diffusion"])))]
        row += [_nan(s["displacement"]), float(u.length_um(_nan(s["displacement"]))), s["cycles"]]
        if result.steady is not None:
            row += [math.nan if s["multiplier"] is None else s["multiplier"]]
        if result.orbits is not None:
            o = s["orbit_from_rest"]
            row += [o["verdict"].replace(" ", "_"), math.nan if o["velocity"] is None else o["velocity"]]
        row += [*s["final_position"]]
        rows.append(row)
    return header, rows


def _fmt(x: float, digits: int = 5) -> str:
    return "nan" if not math.isfinite(x) else f"{x:.{digits}g}"


def summary_text(result: RunResult) -> str:
    """Header line, the per-group table (mean ± sd over ok swimmers), units, files written."""
    sc = result.scenario
    period = sc.field.period
    units = (result.steady or result.trajectory).units
    head = f"scenario {sc.name}: {result.mode}, field {sc.field.kind}"
    if period:
        head += ", " + units.period_text(period)
    out = [head + f", {plural(sc.population.size, 'swimmer')}; ran in {result.elapsed_s:.2f} s"]
    steady = result.steady is not None
    cols = ["group", "count"] + (["velocity", "um/s"] if steady else []) + ["displacement", "um", "statuses"]
    table = []
    for r in result.group_summary():
        line = [r["group"], str(r["count"])]
        if steady:
            v, vu = r["velocity"], r["velocity_um_s"]
            line += [_fmt(v["mean"]) + (f" ± {_fmt(v['std'], 2)}" if r["count"] > 1 else ""), _fmt(vu["mean"], 4)]
        d, du = r["displacement"], r["displacement_um"]
        line += [_fmt(d["mean"]) + (f" ± {_fmt(d['std'], 2)}" if r["count"] > 1 else ""), _fmt(du["mean"], 4),
                 ", ".join(f"{k}: {n}" for k, n in r["statuses"].items())]
        table.append(line)
    out += text_table(cols, table)
    scale = f"; a = {float(units.length_um(1.0)):.4g} um, tau = {units.tau:.4g} s"
    if steady:
        out.append("velocity in a/tau and um/s; displacement per cycle in a and um (mean ± sd over ok swimmers)"
                   + scale)
    else:
        out.append(f"displacement over the run in a and um (mean ± sd over ok swimmers){scale}")
    out += environment_lines(result)
    if result.orbits is not None:
        out += orbit_lines(result.orbits, result.steady, lambda i: swimmer_name(sc, i))
    if result.not_recorded_text():
        out.append(result.not_recorded_text())
    out += [f"wrote {k}: {v}" for k, v in result.written.items()]
    return "\n".join(out)


def environment_lines(result: RunResult) -> list[str]:
    """What the [environment] put into the run: the floor, the thermal noise and what it gives."""
    env, out = result.scenario.environment, []
    if env.wall_height is not None:
        out.append(f"on the floor: the beads' centre {env.wall_height:g} a above a no-slip wall (groups may give their "
                   "own height)")
    if env.noisy:
        kT = env.kT(result.scenario.units)
        line = (f"thermal noise at {env.temperature:g} K (kT = {kT:.3g} energy units, "
                f"{kT * result.scenario.units.energy:.3g} J, seed {env.seed})")
        r = result.noise
        if r is not None:
            ok = np.isfinite(r.velocity)
            u = r.units
            se, D = float(np.mean(r.velocity_error[ok])) if ok.any() else math.nan, \
                float(np.mean(r.diffusion[ok])) if ok.any() else math.nan
            line += (f": each swimmer's velocity is its mean over {r.cycles} periods, standard error {_fmt(se, 3)} a/tau "
                     f"({_fmt(float(u.velocity_um_s(se)), 3)} um/s) on average; effective diffusion {_fmt(D, 3)} a^2/tau "
                     f"({_fmt(float(u.diffusion_um2_s(D)), 3)} um^2/s); no periodic orbit, so no check from rest")
        out.append(line)
    return out


def orbit_recording(result: RunResult, extra_log, extra_views):
    """The recording's extra_log and extra_views with the orbit-from-rest tab added."""
    from ..outputs.recording.orbits import log_orbits, orbit_views

    check, steady = result.orbits, result.steady
    lines = orbit_lines(check, steady, lambda i: swimmer_name(result.scenario, i))

    def log(rec):
        if extra_log is not None:
            extra_log(rec)
        log_orbits(rec, lines, np.arange(steady.velocity.size), check.verdict, steady.velocity, check.velocity)

    return log, [*extra_views, *orbit_views()]


def swimmer_name(sc: Scenario, i: int) -> str:
    """Swimmer i as "group[i]" (i: its index in the population)."""
    return next(f"{g.name}[{i}]" for g in sc.groups if g.start <= i < g.stop)


def write_outputs(result: RunResult, paths: dict, limit: int, extra_log=None, extra_views=(),
                  command: str = "run", title_name: str | None = None) -> dict:
    """Write the outputs named in `paths` (table, recording, figure, json). extra_log and
    extra_views go to the recording (more entities and their blueprint tabs); `command` and
    `title_name` (default: the scenario's name) title it ("swarm run NAME")."""
    sc = result.scenario
    written = {}
    if "table" in paths:
        write_csv(paths["table"], *table_rows(result))
        written["table"] = paths["table"]
    traj = result.trajectory
    if traj is not None and "trajectories" in paths:
        write_trajectories(result, paths["trajectories"])
        written["trajectories"] = paths["trajectories"]
    if traj is not None and {"recording", "figure"} & set(paths):
        idx = result.recorded if result.steady is not None else proportional(sc.groups, limit)
        groups = regroup(sc.groups, idx)
        if result.steady is None and idx.size < traj.x.shape[1]:
            traj = traj.subset(idx)
        sub = sc.population[idx]
        named = named_slices(groups)
        if "recording" in paths:
            from ..outputs.recording import DEFAULT_MAX_SAMPLES, write_recording

            if result.orbits is not None:
                extra_log, extra_views = orbit_recording(result, extra_log, extra_views)

            steady = None if result.steady is None else result.steady.subset(idx)
            write_recording(paths["recording"], traj, sub, sc.field, groups=named, scenario_text=sc.text,
                            scenario_name=title_name or sc.name, mode=result.mode, steady=steady,
                            max_samples=sc.output.record_samples or DEFAULT_MAX_SAMPLES,
                            population_index=idx, population_size=sc.population.size,
                            extra_log=extra_log, extra_views=extra_views, command=command,
                            whole_groups=whole_groups(result), notes=environment_lines(result))
            written["recording"] = paths["recording"]
        if "figure" in paths:
            from ..outputs.run_figure import write_figure

            write_figure(paths["figure"], traj, sc.field, groups=named, population=sub, title=sc.name)
            written["figure"] = paths["figure"]
    if "json" in paths:
        write_json(paths["json"], result.to_json())
        written["json"] = paths["json"]
    return written


def write_trajectories(result: RunResult, path: str):
    """The long trajectory table (swarm.outputs.trajectories): every swimmer of a simulate
    run, the recorded period of a steady run's recorded swimmers (with their steady status)."""
    sc, idx = result.scenario, result.recorded
    names = np.empty(sc.population.size, object)
    for g in sc.groups:
        names[g.slice] = g.name
    status = None if result.steady is None else result.steady.status[idx]
    TrajectoryTable.from_run(result.trajectory, sc.field, idx, names[idx], status).write(path, "output.trajectories")
