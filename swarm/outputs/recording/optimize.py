"""The rerun recording of an optimization (`swarm optimize`): fitness and search over the
generations, the population in the unit cube of the search space, the best parameters, the
summary and the scenario.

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
import rerun as rr
import rerun.blueprint as rrb

from ...units import DEFAULT_UNITS
from .blueprint import whole_run
from .compat import time_panel
from .stream import markdown, open_stream, scenario_document, title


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


PARAM_KINDS = (("l", "Best lengths l (a)"), ("c", "Best stiffness parameters c"), ("", "Best field parameters"))


def _param_kind(label: str) -> str:
    """'l' for l1, l2 (and lmax), 'c' for c1, c2, '' for the field's: each kind gets its own
    plot, so that lengths of 14 to 21 and fields of 0.4 to 1.2 do not share one axis."""
    base = label.split("[")[0]
    return base[0] if base[:1] in ("l", "c") and base[1:2].isdigit() or base.startswith("lmax") else ""


def _blueprint(labels):
    plots = [rrb.TimeSeriesView(origin="/params", name=name, axis_x=whole_run(),
                                contents=[f"/params/{lab}" for lab in labels if _param_kind(lab) == kind])
             for kind, name in PARAM_KINDS if any(_param_kind(lab) == kind for lab in labels)]
    return rrb.Blueprint(rrb.Horizontal(
        rrb.Vertical(rrb.TimeSeriesView(origin="/fitness", name="Fitness", axis_x=whole_run()),
                     rrb.TimeSeriesView(origin="/search", name="Search", axis_x=whole_run())),
        rrb.Spatial3DView(origin="/population", name="Population (unit cube)",
                          eye_controls=rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=(2.3, 1.9, 1.7),
                                                         look_target=(0.5, 0.5, 0.5), eye_up=(0.0, 0.0, 1.0))),
        rrb.Vertical(*plots,
                     rrb.Tabs(rrb.TextDocumentView(origin="/optimize", name="Summary"),
                              rrb.TextDocumentView(origin="/scenario", name="Scenario")))),
        time_panel("generation"),
        collapse_panels=True)


def write_recording(path, result, app_id: str = "swarm-optimize"):
    """The optimization as a rerun recording (layout in the module docstring), atomically,
    through the one recording stream of swarm.outputs.recording."""
    from ...optimize.record import history_table

    space, records = result.spec.space, result.records
    gens = np.array([r.generation for r in records], dtype=np.int64)
    times = [rr.TimeColumn("generation", sequence=gens)]
    header, rows = history_table(result)
    table = np.array(rows, dtype=float).reshape(len(rows), len(header))
    col = {h: table[:, i] for i, h in enumerate(header)}
    axes = _axes(space)
    labels = space.labels()
    with open_stream(path, title("optimize", result.scenario.name), _blueprint(labels), app_id=app_id) as rec:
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
        ends = [[0.55, -0.1, 0], [-0.1, 0.55, 0], [0, 0, 1.1]]  # beside each axis, inside the view
        rec.log("/population/axis_names", rr.Points3D(
            [e for e, a in zip(ends, axes) if a >= 0], radii=0.001, colors=[[235, 235, 235, 255]], show_labels=True,
            labels=[f"{x}: {labels[a]} {_bound(space, a, 0)} → {_bound(space, a, 1)}"
                    for x, a in zip("xyz", axes) if a >= 0]), static=True)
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


def _bound(space, a: int, end: int) -> str:
    """The physical value at 0 (end 0) or 1 (end 1) of search coordinate a."""
    j = a % space.d
    return f"{(space.lower if end == 0 else space.upper)[j]:g}"


def _summary(result, info: dict) -> str:
    sp = result.spec
    what = "velocity" if sp.objective == "velocity" else "contrast score"
    value = info["best"]["velocity" if sp.objective == "velocity" else "score"]
    if sp.objective == "robust_share":
        best = (f"- best smallest share inside ±{100 * sp.spread.band:g} % of the targets: "
                f"{100 * result.best.score:.1f} % on the search's members (generation {result.best.generation}); "
                f"nominal contrast score {value:.6g} a/τ")
    else:
        best = (f"- best {what}: {value:.6g} a/τ"
                + (f" ({float(DEFAULT_UNITS.velocity_um_s(value)):.4g} µm/s)" if sp.objective == "velocity" else "")
                + f" (generation {result.best.generation})")
    lines = [f"# swarm optimize {result.scenario.name}", "",
             f"- objective: {sp.objective} ({sp.field_class} class, K = {sp.k})", best,
             f"- generations: {result.generations} ({result.search.stop}), evaluations: {result.evaluations}",
             f"- strategy: {sp.strategy}, population {sp.population}, seed {sp.seed}, sigma {sp.sigma:g}",
             f"- elapsed: {result.elapsed_s:.2f} s"]
    if sp.objective == "robust_share":  # the re-check and the case table on fresh members
        r = result.recheck or {}
        if r:
            lines.append(f"- re-checked on {r['members']} fresh members per family and case: best "
                         f"{100 * r['best']:.1f} %, start {100 * r['start']:.1f} % (kept: {r['kept']})")
        shares = r.get("shares") or info["best"].get("shares") or {}
        if shares:
            names = list(next(iter(shares.values())))
            lines += ["", "| case | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
            lines += [f"| {c} | " + " | ".join(f"{100 * row[n]:.1f} %" for n in names) + " |" for c, row in shares.items()]
    if sp.objective == "robust_contrast" and result.recheck:  # the families' fractions on fresh members
        r = result.recheck
        lines.append(f"- re-checked on {r['members']} fresh members per family: robust score best {r['best']:.6g}, "
                     f"start {r['start']:.6g} a/τ (kept: {r['kept']}); fractions (95 % interval): " + ", ".join(
                         f"{g} {100 * v:.1f} % ({100 * r['intervals'][g][0]:.1f}–{100 * r['intervals'][g][1]:.1f} %)"
                         for g, v in r["fractions"].items()))
    lines += ["", "| pair | parameter | value |", "|---|---|---|"]
    for i, pair in enumerate(result.best.pairs):
        for k, v in {**pair["swimmer"], **pair["field"]}.items():
            lines.append(f"| {i} | {k} | {v if isinstance(v, str) else f'{v:.6g}'} |")
    return "\n".join(lines) + "\n"
