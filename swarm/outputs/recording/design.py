"""The design tabs of a `swarm design` recording: the addressing matrix (velocities and
margins as tensors, the labels, the heatmap image, the report) and, for a fraction design, the
histogram of the fresh validation members with each family's validated share.

Callers pass plain arrays and texts, so this module knows rerun and nothing of the planner."""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb


def design_views(fraction: bool = False) -> list:
    """Blueprint tabs for the addressing matrix (and the fraction histogram) in a design recording."""
    views = [rrb.TensorView(origin="/design/velocity", name="Matrix V (a/tau)"),
             rrb.Spatial2DView(origin="/design/heatmap", name="Heatmap"),
             rrb.TextDocumentView(origin="/design/report", name="Design")]
    if fraction:
        views.append(rrb.Vertical(rrb.Spatial2DView(origin="/design/fraction/histogram", name="Histogram"),
                                  rrb.TextDocumentView(origin="/design/fraction/stress", name="Stress certificate"),
                                  name="Fraction", row_shares=[3, 2]))
    return views


def log_design(rec, velocity, margin, groups, waveforms, report: str, png: bytes | None):
    """Log the matrix (/design/velocity and /design/margin as tensors, group x waveform), the
    labels, the heatmap image and the report as markdown into an open recording stream."""
    rec.log("/design/velocity", rr.Tensor(np.nan_to_num(velocity), dim_names=["group", "waveform"]), static=True)
    rec.log("/design/margin", rr.Tensor(np.nan_to_num(margin), dim_names=["group", "waveform"]), static=True)
    rec.log("/design/labels", rr.AnyValues(groups=list(groups), waveforms=list(waveforms)), static=True)
    if png is not None:
        rec.log("/design/heatmap", rr.EncodedImage(contents=png, media_type="image/png"), static=True)
    rec.log("/design/report", rr.TextDocument(f"```\n{report}\n```\n", media_type=rr.MediaType.MARKDOWN),
            static=True)


def log_fraction(rec, png: bytes, families, stress: str | None = None, shares: dict | None = None):
    """/design/fraction/histogram (the PNG) and per family (name, validated share, (ci95 lo, hi),
    in-sample share or None, displacements of the fresh members) the validated share, its
    interval and the displacements; the stress certificate as a markdown table
    (/design/fraction/stress) and its shares per case and family ({case: {family: {share, ci95}}})."""
    if stress is not None:
        rec.log("/design/fraction/stress", rr.TextDocument(stress, media_type=rr.MediaType.MARKDOWN), static=True)
    for i, (case, fams) in enumerate((shares or {}).items()):
        for name, v in fams.items():
            rec.log(f"/design/fraction/stress/{name}/case{i}", rr.AnyValues(case=case, share=v["share"],
                                                                           ci95_lo=v["ci95"][0],
                                                                           ci95_hi=v["ci95"][1]), static=True)
    rec.log("/design/fraction/histogram", rr.EncodedImage(contents=png, media_type="image/png"), static=True)
    for name, share, (lo, hi), in_sample, displacement in families:
        rec.log(f"/design/fraction/{name}", rr.AnyValues(validated=share, ci95_lo=lo, ci95_hi=hi,
                                                         in_sample=np.nan if in_sample is None else in_sample,
                                                         displacement=np.asarray(displacement)), static=True)
