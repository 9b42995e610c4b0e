"""Static figures of a run in the style of the paper's Figs. 4-6: the bead trajectories
x1(t), x2(t), x3(t) of each group above the driving field h(t), written as PNG (Agg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from . import figure_style as style
from . import palette
from .recording.layout import clean_positions, resolve_groups, spread

BEAD_COLOR = palette.hex_color(palette.BEAD)  # the paper draws the spheres red ...
SPRING_COLOR = palette.hex_color(palette.SPRING)  # ... and the springs silver-blue
MAX_GROUPS = 6


def _group_title(name, idx, shown, population, x, t, units) -> str:
    parts = [style.short(name)]
    if population is not None and idx.size == 1:
        i = int(idx[0])
        parts.append(f"l1 = {population.l1[i]:g}, l2 = {population.l2[i]:g}, c1 = {population.c1[i]:g}, "
                     f"c2 = {population.c2[i]:g}")
    elif idx.size > shown.size:
        parts.append(f"{shown.size} of {idx.size} swimmers shown")
    else:
        parts.append(f"{idx.size} swimmers" if idx.size > 1 else "1 swimmer")
    span = t[-1] - t[0]
    dx = x[-1, idx].mean(axis=-1) - x[0, idx].mean(axis=-1)  # mean bead displacement, as in the summary
    dx = dx[np.isfinite(dx)]
    if span > 0 and dx.size:
        v = float(np.mean(dx) / span)
        parts.append(f"{'mean ' if idx.size > 1 else ''}displacement / {span:.4g} τ = {v:.4g} a/τ "
                     f"({float(units.velocity_um_s(v)):.3g} µm/s)")
    return " · ".join(parts)


def _field_title(field) -> str:
    d = field.describe()
    params = ", ".join(f"{k} = {v:g}" for k, v in d.items() if isinstance(v, (int, float)) and not isinstance(v, bool))
    return f"{d.get('kind', 'field')} field ({params})" if params else f"{d.get('kind', 'field')} field"


def _draw_swimmer(ax, t, x, color, single: bool, label=None):
    """One swimmer's three bead trajectories; a lone swimmer is drawn to scale (beads of
    radius 1 as bands, the springs as the space between them)."""
    if single:
        for b in range(3):
            ax.fill_between(t, x[:, b] - 1, x[:, b] + 1, color=BEAD_COLOR, alpha=0.35, lw=0)
        for b in range(2):
            ax.fill_between(t, x[:, b] + 1, x[:, b + 1] - 1, color=SPRING_COLOR, alpha=0.25, lw=0)
    for b in range(3):
        ax.plot(t, x[:, b], color=color, lw=1.2 if single else 1.0, label=label if b == 0 else None)


def write_figure(path, trajectory, field, *, dpi: int = 150, **kw) -> Path:
    """Write the PNG of `run_figure(trajectory, field, **kw)` to `path`, atomically."""
    if Path(path).suffix.lower() != ".png":
        raise ValueError(f"figure: {str(path)!r} must end in .png")
    return style.save_png(run_figure(trajectory, field, dpi=dpi, **kw), path, dpi=dpi)


def run_figure(trajectory, field, *, groups=None, population=None, max_per_group: int = 4,
               title: str | None = None, dpi: int = 150, width_in: float = 7.5):
    """The matplotlib Figure of `trajectory` (a swarm.Trajectory) under `field`.

    One panel per group (at most six; groups as in write_recording: [(name, slice or
    indices)]) shows x1, x2, x3 over time for up to `max_per_group` swimmers, spread evenly
    through the group; a group of one swimmer is drawn to scale like the paper's figures.
    The bottom panel is h(t), with the physical time (s) on the top axis of the figure.
    `population` (optional) puts the design parameters in the panel titles."""
    t = np.asarray(trajectory.t, dtype=float)
    x_raw = np.asarray(trajectory.x, dtype=float)
    if x_raw.ndim != 3 or x_raw.shape[0] != t.size or x_raw.shape[2] != 3 or t.size == 0:
        raise ValueError(f"trajectory: positions of shape {x_raw.shape} do not match {t.size} samples")
    x, valid = clean_positions(x_raw)
    for j in np.flatnonzero(valid < t.size):  # do not draw what a failed swimmer never reached
        x[valid[j]:, j] = np.nan
    units = trajectory.units
    sel = resolve_groups(groups, x.shape[1])
    dropped = max(0, len(sel) - MAX_GROUPS)
    sel = sel[:MAX_GROUPS]

    heights = [2.4] * len(sel) + [1.3]
    fig = style.figure(width_in, sum(heights) * 0.95 + 0.6, dpi=dpi)
    axes = fig.subplots(len(sel) + 1, 1, sharex=True, gridspec_kw={"height_ratios": heights})
    for ax, (name, idx) in zip(axes, sel):
        shown = spread(idx, max(1, max_per_group))
        single = shown.size == 1
        for c, i in enumerate(shown):
            label = None if single else f"{style.short(name)}[{int(i)}]"
            _draw_swimmer(ax, t, x[:, i], BEAD_COLOR if single else palette.hex_color(palette.group_color(c)),
                          single, label)
        ax.set_ylabel(style.length_label("bead positions $x_i$", units))
        ax.set_title(_group_title(name, idx, shown, population, x, t, units), fontsize=9, loc="left")
        if not single:
            ax.legend(fontsize=7, loc="upper left", ncols=min(4, shown.size), frameon=False)
        ax.grid(alpha=0.25)
    ax_h = axes[-1]
    tf = style.field_times(field, t)
    ax_h.plot(tf, field(tf), color=palette.hex_color(palette.FIELD), lw=1.3)
    ax_h.set_ylabel("field $h(t)$")
    ax_h.set_xlabel(style.tau_label(units))
    ax_h.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1)
    ax_h.grid(alpha=0.25)
    style.physical_time_axis(axes[0], units)
    head = style.short(title, 120) if title else _field_title(field)
    if dropped:
        head += f" ({dropped} more groups not shown)"
    fig.suptitle(head, fontsize=10)
    return fig
