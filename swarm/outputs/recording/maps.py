"""Maps over a plane in a recording: a grid of coloured cells (one box each, hovering a cell
shows its label with the values), axes with tick labels, a colour bar and point markers. Used
for the phase diagram over (c1/c2, l1/l2) and the curvature map under the configuration-space
loops. Everything is static and lies in the z = `z` plane of a top-down 3-D view."""

from __future__ import annotations

import numpy as np
import rerun as rr

from .. import palette

LABEL_RADIUS = rr.components.Radius.ui_points(0.1)


def cell_edges(c: np.ndarray, width: float = 1.0) -> np.ndarray:
    """Cell edges around centres `c` (a single cell is `width` wide)."""
    c = np.asarray(c, dtype=float)
    if c.size == 1:
        return np.array([c[0] - width / 2, c[0] + width / 2])
    mid = (c[1:] + c[:-1]) / 2
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def log_cells(rec, entity: str, x, y, rgb: np.ndarray, labels, *, z: float = 0.0, sy: float = 1.0,
              width: float = 1.0):
    """Cells centred on the grid x (nx) by y (ny); rgb (ny, nx, 3) uint8, labels (ny*nx) in
    row order (y outer). y is drawn scaled by `sy`; a single column is `width` wide."""
    ex, ey = cell_edges(x, width), cell_edges(y) * sy
    X, Y = np.meshgrid((ex[1:] + ex[:-1]) / 2, (ey[1:] + ey[:-1]) / 2)
    HX, HY = np.meshgrid(np.diff(ex) / 2, np.diff(ey) / 2)
    centers = np.stack([X.ravel(), Y.ravel(), np.full(X.size, z)], axis=1)
    half = np.stack([HX.ravel(), HY.ravel(), np.zeros(X.size)], axis=1)
    rec.log(entity, rr.Boxes3D(centers=centers, half_sizes=half, colors=np.asarray(rgb).reshape(-1, 3),
                               labels=list(labels), show_labels=False, fill_mode="solid"), static=True)


def log_frame(rec, entity: str, xlim, ylim, xlabel: str, ylabel: str, *, z: float = 0.0, sy: float = 1.0,
              ticks: int = 5, xticks=None, yticks=None):
    """Two axes along the lower and left edges with their names and tick labels (`ticks`
    evenly spaced over the axis, or at the values xticks / yticks)."""
    (x0, x1), (y0, y1) = xlim, (ylim[0] * sy, ylim[1] * sy)
    span = max(x1 - x0, y1 - y0)
    o = [x0, y0, z]
    rec.log(f"{entity}/axes", rr.Arrows3D(origins=[o, o], vectors=[[x1 - x0, 0, 0], [0, y1 - y0, 0]],
                                         colors=[palette.AXES], radii=0.003 * span), static=True)
    xt = np.linspace(x0, x1, ticks) if xticks is None else np.asarray(xticks, dtype=float)
    yt = np.linspace(ylim[0], ylim[1], ticks) if yticks is None else np.asarray(yticks, dtype=float)
    pts = [[v, y0 - 0.035 * span, z] for v in xt] + [[x0 - 0.06 * span, v * sy, z] for v in yt]
    text = [f"{v:.3g}" for v in xt] + [f"{v:.3g}" for v in yt]
    rec.log(f"{entity}/ticks", rr.Points3D(pts, radii=LABEL_RADIUS, labels=text, colors=[palette.AXES],
                                           show_labels=True), static=True)
    rec.log(f"{entity}/names", rr.Points3D([[(x0 + x1) / 2, y0 - 0.1 * span, z], [x0 - 0.06 * span, y1 + 0.05 * span, z]],
                                           radii=LABEL_RADIUS, labels=[xlabel, ylabel], colors=[palette.AXES],
                                           show_labels=True), static=True)


def log_colorbar(rec, entity: str, cmap: str, values, norm, label: str, *, x: float, y0: float, y1: float,
                 width: float, z: float = 0.0, steps: int = 64):
    """A vertical colour bar from y0 to y1 at x: `norm` maps values to [0, 1]; labelled at the
    lowest, highest and (if inside) zero value."""
    lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
    v = np.linspace(lo, hi, steps)
    yc = np.linspace(y0, y1, steps)
    rgb = palette.colormap_rgb(cmap, norm(v))[:, None, :]
    log_cells(rec, f"{entity}/bar", [x + width / 2], yc, rgb, [f"{label} = {u:.4g}" for u in v], z=z, width=width)
    marks = [lo, hi] + ([0.0] if lo < 0 < hi else [])
    ym = [y0 + (m - lo) / (hi - lo) * (y1 - y0) if hi > lo else y0 for m in marks]
    rec.log(f"{entity}/labels", rr.Points3D([[x + 2.2 * width, yy, z] for yy in ym], radii=LABEL_RADIUS,
                                            labels=[f"{m:.3g}" for m in marks], colors=[palette.AXES],
                                            show_labels=True), static=True)
    rec.log(f"{entity}/name", rr.Points3D([[x + width / 2, y1 + 0.06 * (y1 - y0), z]], radii=LABEL_RADIUS, labels=[label],
                                          colors=[palette.AXES], show_labels=True), static=True)


def log_markers(rec, entity: str, points, colors, labels, *, radius: float, z: float = 0.0,
                show_labels: bool = True):
    """Coloured dots with their labels (shown on hover); with show_labels, the labels are
    also written beside them in dark ink at ENTITY/names (the viewer draws a label in its
    entity's colour on a grey box, where a light colour is faint)."""
    pts = [[px, py, z] for px, py in points]
    rec.log(entity, rr.Points3D(pts, radii=radius, colors=colors, labels=labels, show_labels=False), static=True)
    if show_labels:
        rec.log(f"{entity}/names", rr.Points3D(pts, radii=0.05 * radius, colors=[palette.INK], labels=labels,
                                               show_labels=True), static=True)
