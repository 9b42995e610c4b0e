"""Running a scenario: the engine call its [run] section asks for, then the outputs of its
[output] section (table, recording, figure, JSON), each written atomically at the end."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..outputs.io import Outputs, write_csv, write_json
from ..population import PARAMS
from ..engine import SteadyState, Trajectory, simulate, steady_state
from ..scenario import Group, Scenario
from ..status import Status, status_counts, status_labels

DEFAULT_RECORD_SWIMMERS = 200  # swimmers drawn in a recording unless output.record_swimmers says otherwise


@dataclass
class RunResult:
    scenario: Scenario
    steady: SteadyState | None
    trajectory: Trajectory | None  # simulate mode: all swimmers; steady: last cycle of the recorded subset
    recorded: np.ndarray  # indices of the swimmers in `trajectory`
    elapsed_s: float
    written: dict
    not_recorded: np.ndarray = field(default_factory=lambda: np.zeros(0, int))  # final state not a valid start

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

    def to_json(self) -> dict:
        sc, pop = self.scenario, self.scenario.population
        labels, disp, pos, cyc = status_labels(self.status()), self.displacement(), self.final_position(), self.cycles()
        swimmers = []
        for g in sc.groups:
            for i in range(g.start, g.stop):
                s = {"group": g.name, "index": i, **{k: float(getattr(pop, k)[i]) for k in PARAMS},
                     "status": labels[i]}
                if self.steady is not None:
                    s["velocity"] = float(self.steady.velocity[i])
                s["displacement"] = float(disp[i])
                s["cycles"] = int(cyc[i])
                s["final_position"] = [float(v) for v in pos[i]]
                swimmers.append(s)
        return {"scenario": sc.name, "mode": self.mode,
                "field": {"kind": sc.field.kind, "period": sc.field.period},
                "swimmers": swimmers, "not_recorded": [int(i) for i in self.not_recorded],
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


def _stats(a) -> dict:
    a = np.asarray(a, float)
    if a.size == 0:
        return {"mean": float("nan"), "std": float("nan"), "min": float("nan"), "max": float("nan")}
    return {"mean": float(a.mean()), "std": float(a.std()), "min": float(a.min()), "max": float(a.max())}


def recording_subset(groups: list[Group], limit: int) -> np.ndarray:
    """At most `limit` swimmer indices, evenly spread over each group (at least one per group)."""
    total = sum(g.count for g in groups)
    if total <= limit:
        return np.arange(total)
    idx = []
    for g in groups:
        k = max(1, int(round(limit * g.count / total)))
        idx.append(np.unique(np.linspace(g.start, g.stop - 1, min(k, g.count)).round().astype(int)))
    return np.concatenate(idx)


def subset_groups(groups: list[Group], idx: np.ndarray) -> list[Group]:
    out, start = [], 0
    for g in groups:
        n = int(np.sum((idx >= g.start) & (idx < g.stop)))
        if n:
            out.append(Group(g.name, start, start + n))
            start += n
    return out


def output_paths(sc: Scenario, out_dir: str | None) -> dict:
    o = sc.output
    paths = {k: getattr(o, k) for k in ("recording", "table", "figure", "json") if getattr(o, k)}
    if out_dir is not None:
        if not paths:
            paths = {"recording": f"{sc.name}.rrd", "table": f"{sc.name}.csv"}
        paths = {k: str(Path(out_dir) / Path(v).name) for k, v in paths.items()}
    return paths


def run_scenario(sc: Scenario, device: str | None = None, out_dir: str | None = None,
                 progress: bool | None = None, write: bool = True) -> RunResult:
    sc.require_swimmers()
    sc.require_field()
    run, pop, fld = sc.run, sc.population, sc.field
    settings = sc.settings.with_(device=device)
    common = dict(settings=settings, progress=progress, allow_unsafe=sc.allow_unsafe)
    paths = output_paths(sc, out_dir) if write else {}
    outputs = Outputs(paths)  # every path checked before the work starts
    want_traj = bool({"recording", "figure"} & set(paths))
    limit = sc.output.record_swimmers or DEFAULT_RECORD_SWIMMERS
    t_start = time.perf_counter()
    steady, traj, recorded, skipped = None, None, np.arange(pop.size), np.zeros(0, int)
    if run.mode == "steady" or run.start == "steady":
        steady = steady_state(pop, fld, **common)
    if run.mode == "simulate":
        span = run.span(fld.period)
        x0, t0 = None, run.t0
        if steady is not None:
            x0, t0 = steady.final_x, 0.0
        traj = simulate(pop, fld, t0, t0 + span, samples=run.sample_count(fld.period), x0=x0, **common)
        steady = None
    elif want_traj:
        recorded = recording_subset(sc.groups, limit)
        ok = restartable(pop[recorded], steady.final_x[recorded])
        skipped, recorded = recorded[~ok], recorded[ok]
        if recorded.size:
            traj = simulate(pop[recorded], fld, 0.0, fld.period, samples=sc.run.samples_per_period + 1,
                            x0=steady.final_x[recorded], **{**common, "progress": False})
    elapsed = time.perf_counter() - t_start
    result = RunResult(sc, steady, traj, recorded, elapsed, {}, skipped)
    if write:
        with outputs:
            result.written = write_outputs(result, paths, limit)
    return result


def restartable(pop, x: np.ndarray) -> np.ndarray:
    """Which bead positions are a valid start for `simulate` (finite, strictly inside the
    FENE domain): a swimmer whose final state is not cannot be re-simulated for a recording."""
    x = np.asarray(x, float)
    with np.errstate(invalid="ignore"):
        x12, x23 = x[:, 1] - x[:, 0], x[:, 2] - x[:, 1]
        return (np.all(np.isfinite(x), axis=1) & (np.abs(x12 - pop.l1) < pop.lmax1)
                & (np.abs(x23 - pop.l2) < pop.lmax2))


def table_rows(result: RunResult):
    sc, pop = result.scenario, result.scenario.population
    u = (result.steady or result.trajectory).units
    labels, disp, pos, cyc = status_labels(result.status()), result.displacement(), result.final_position(), result.cycles()
    header = ["group", "index", *PARAMS, "status"]
    if result.steady is not None:
        header += ["velocity", "velocity_um_s"]
    header += ["displacement", "displacement_um", "cycles", "x1", "x2", "x3"]
    rows = []
    for g in sc.groups:
        for i in range(g.start, g.stop):
            row = [g.name, i, *[float(getattr(pop, k)[i]) for k in PARAMS], labels[i].replace(" ", "_")]
            if result.steady is not None:
                v = float(result.steady.velocity[i])
                row += [v, float(u.velocity_um_s(v))]
            row += [float(disp[i]), float(u.length_um(disp[i])), int(cyc[i]), *map(float, pos[i])]
            rows.append(row)
    return header, rows


def write_outputs(result: RunResult, paths: dict, limit: int, extra_log=None, extra_views=()) -> dict:
    """Write the outputs named in `paths` (table, recording, figure, json). extra_log and
    extra_views go to the recording (more entities and their blueprint tabs)."""
    sc = result.scenario
    written = {}
    if "table" in paths:
        write_csv(paths["table"], *table_rows(result))
        written["table"] = paths["table"]
    traj = result.trajectory
    if traj is not None and {"recording", "figure"} & set(paths):
        idx = result.recorded if result.steady is not None else recording_subset(sc.groups, limit)
        groups = subset_groups(sc.groups, idx)
        if result.steady is None and idx.size < traj.x.shape[1]:
            traj = replace(traj, x=traj.x[:, idx], status=traj.status[idx], final_x=traj.final_x[idx],
                           steps=traj.steps[idx])
        sub = sc.population[idx]
        named = [(g.name, g.slice) for g in groups]
        if "recording" in paths:
            from ..outputs.recording import DEFAULT_MAX_SAMPLES, write_recording

            steady = None
            if result.steady is not None:
                st = result.steady
                steady = replace(st, **{k: getattr(st, k)[idx] for k in
                                        ("velocity", "displacement", "cycles", "status", "final_t", "final_x", "steps")},
                                 period=st.period if np.isscalar(st.period) else st.period[idx])
            write_recording(paths["recording"], traj, sub, sc.field, groups=named, scenario_text=sc.text,
                            scenario_name=sc.name, mode=result.mode, steady=steady,
                            max_samples=sc.output.record_samples or DEFAULT_MAX_SAMPLES,
                            population_index=idx, population_size=sc.population.size,
                            extra_log=extra_log, extra_views=extra_views)
            written["recording"] = paths["recording"]
        if "figure" in paths:
            from ..outputs.run_figure import write_figure

            write_figure(paths["figure"], traj, sc.field, groups=named, population=sub, title=sc.name)
            written["figure"] = paths["figure"]
    if "json" in paths:
        write_json(paths["json"], result.to_json())
        written["json"] = paths["json"]
    return written
