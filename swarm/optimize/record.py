"""Outputs of an optimization besides the scenario file: the history table (one row per
generation) and a rerun recording of the search.

Recording layout (timeline `generation`):
  /fitness/best, /fitness/generation_best, /fitness/mean   objective scores (Scalars)
  /search/sigma, /search/feasible                           step size, feasible fraction
  /params/<name>                                            best parameters so far (physical)
  /population                                               candidates in the unit cube (Points3D)
  /population/best                                          the best point so far
  /population/axes                                          which parameters the 3 axes show
  /optimize (text), /optimize/info, /scenario               summary and the scenario text
"""

from __future__ import annotations

import json

import numpy as np

from ..outputs.tables import write_csv


def history_table(result) -> tuple[list[str], list[list]]:
    """Header and rows of the history: generation, evaluations, best, generation_best, mean,
    sigma, feasible, then the best parameter values so far (physical units)."""
    space = result.spec.space
    labels = space.labels()
    header = ["generation", "evaluations", "best", "generation_best", "mean", "sigma", "feasible", *labels]
    rows = []
    for r in result.records:
        best = space.values(r.best_u[None]).ravel()
        rows.append([r.generation, r.evaluations, float(r.best), float(r.generation_best), float(r.mean),
                     float(r.sigma), float(r.feasible), *map(float, best)])
    return header, rows


def write_history(path, result):
    """The history table as CSV, written atomically; returns the path."""
    write_csv(path, *history_table(result))
    return path


def read_history(path) -> dict[str, np.ndarray]:
    """A history CSV back as columns."""
    with open(path) as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {h: data[:, i] for i, h in enumerate(header)}


def _axes(space) -> list[int]:
    """Three search coordinates to draw: the first three of the first pair (padded)."""
    idx = list(range(min(3, space.dim)))
    return idx + [-1] * (3 - len(idx))


def _colors(score: np.ndarray) -> np.ndarray:
    """Blue (worst) to yellow (best) by rank within the generation; grey when infeasible."""
    c = np.tile(np.array([128, 128, 128, 255], np.uint8), (score.size, 1))
    ok = np.isfinite(score)
    if ok.sum() >= 1:
        r = np.argsort(np.argsort(score[ok])) / max(1, ok.sum() - 1)
        c[ok, 0] = (40 + 215 * r).astype(np.uint8)
        c[ok, 1] = (60 + 170 * r).astype(np.uint8)
        c[ok, 2] = (200 - 170 * r).astype(np.uint8)
    return c


def _blueprint():
    import rerun.blueprint as rrb

    from ..outputs.recording.blueprint import whole_run
    from ..outputs.recording.compat import time_panel

    return rrb.Blueprint(rrb.Horizontal(
        rrb.Vertical(rrb.TimeSeriesView(origin="/fitness", name="Fitness", axis_x=whole_run()),
                     rrb.TimeSeriesView(origin="/search", name="Search", axis_x=whole_run())),
        rrb.Spatial3DView(origin="/population", name="Population (unit cube)",
                          eye_controls=rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=(2.3, 1.9, 1.7),
                                                         look_target=(0.5, 0.5, 0.5), eye_up=(0.0, 0.0, 1.0))),
        rrb.Vertical(rrb.TimeSeriesView(origin="/params", name="Best parameters", axis_x=whole_run()),
                     rrb.Tabs(rrb.TextDocumentView(origin="/optimize", name="Summary"),
                              rrb.TextDocumentView(origin="/scenario", name="Scenario")))),
        time_panel("generation"),
        collapse_panels=True)


def write_recording(path, result, app_id: str = "swarm-optimize"):
    """The optimization as a rerun recording (layout in the module docstring), atomically,
    through the one recording stream of swarm.outputs.recording."""
    import rerun as rr

    from ..outputs.recording.stream import markdown, open_stream, scenario_document, title

    space, records = result.spec.space, result.records
    gens = np.array([r.generation for r in records], dtype=np.int64)
    times = [rr.TimeColumn("generation", sequence=gens)]
    header, rows = history_table(result)
    table = np.array(rows, dtype=float).reshape(len(rows), len(header))
    col = {h: table[:, i] for i, h in enumerate(header)}
    axes = _axes(space)
    labels = space.labels()
    with open_stream(path, title("optimize", result.scenario.name), _blueprint(), app_id=app_id) as rec:
        for name, entity in (("best", "/fitness/best"), ("generation_best", "/fitness/generation_best"),
                             ("mean", "/fitness/mean"), ("sigma", "/search/sigma"),
                             ("feasible", "/search/feasible")):
            rec.send_columns(entity, times, rr.Scalars.columns(scalars=col[name]))
        for lab in labels:
            rec.send_columns(f"/params/{lab}", times, rr.Scalars.columns(scalars=col[lab]))
        names = [labels[a] if a >= 0 else "-" for a in axes]
        rec.log("/population/axes", rr.TextDocument(
            "Axes (unit cube, 0 = lower bound, 1 = upper bound): " + ", ".join(
                f"{x} = {n}" for x, n in zip("xyz", names))), static=True)
        rec.log("/population/box", rr.Boxes3D(centers=[[0.5, 0.5, 0.5]], half_sizes=[[0.5, 0.5, 0.5]],
                                              colors=[[200, 200, 200, 255]]), static=True)
        for r in records:
            rec.set_time("generation", sequence=int(r.generation))
            pts = np.stack([r.u[:, a] if a >= 0 else np.zeros(r.u.shape[0]) for a in axes], axis=1)
            rec.log("/population", rr.Points3D(pts, radii=0.008, colors=_colors(r.score)))
            b = np.array([[r.best_u[a] if a >= 0 else 0.0 for a in axes]])
            rec.log("/population/best", rr.Points3D(b, radii=0.02, colors=[[230, 30, 30, 255]]))
        info = result.to_json()
        rec.log("/optimize/info", rr.AnyValues(summary=json.dumps(info)), static=True)
        rec.log("/optimize", markdown(_summary(result, info)), static=True)
        if result.scenario.text:
            rec.log("/scenario", scenario_document(result.scenario.text), static=True)
    return path


def _summary(result, info: dict) -> str:
    sp = result.spec
    what = "velocity" if sp.objective == "velocity" else "contrast score"
    value = info["best"]["velocity" if sp.objective == "velocity" else "score"]
    lines = [f"# swarm optimize {result.scenario.name}", "",
             f"- objective: {sp.objective} ({sp.field_class} class, K = {sp.k})",
             f"- best {what}: {value:.6g} (generation {result.best.generation})",
             f"- generations: {result.generations} ({result.search.stop}), evaluations: {result.evaluations}",
             f"- strategy: {sp.strategy}, population {sp.population}, seed {sp.seed}, sigma {sp.sigma:g}",
             f"- elapsed: {result.elapsed_s:.2f} s", "", "| pair | parameter | value |", "|---|---|---|"]
    for i, pair in enumerate(result.best.pairs):
        for k, v in {**pair["swimmer"], **pair["field"]}.items():
            lines.append(f"| {i} | {k} | {v if isinstance(v, str) else f'{v:.6g}'} |")
    return "\n".join(lines) + "\n"
