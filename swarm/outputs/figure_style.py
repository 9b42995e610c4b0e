"""How swarm draws its PNG figures: one idiom for all of them (run figures, analyses, the
addressing heatmap). A figure is a `matplotlib.figure.Figure` (no pyplot state, so figures can be
drawn from any thread), laid out by matplotlib's constrained layout and written atomically.
Colours come from swarm.outputs.palette."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from . import palette
from .io import atomic_path

DPI = 150
NAME_CHARS = 48  # longer group / swimmer names are shortened in titles and legends
FIELD_SAMPLES = 2000  # points of a drawn h(t) besides its corners
MAX_KINKS = 20_000  # corners of h(t) drawn at most (a run of a million cycles is drawn sampled)


def figure(width_in: float, height_in: float, dpi: int = DPI):
    """A new figure with constrained layout."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width_in, height_in), dpi=dpi, layout="constrained")


def png_bytes(fig, dpi: int = DPI) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def save_png(fig, path, dpi: int = DPI) -> Path:
    """Write `fig` to `path` (which must end in .png) atomically."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"figure: {str(path)!r} must end in .png")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return path


def short(name, limit: int = NAME_CHARS) -> str:
    """A name as it appears in a figure or viewer label: at most `limit` characters."""
    s = str(name)
    return s if len(s) <= limit else s[: limit - 1] + "…"


def tau_label(units) -> str:
    return f"dimensionless time t / τ (τ = {units.tau:.3g} s)"


def length_label(what: str, units) -> str:
    """An axis of lengths in bead radii, with the bead radius in micrometres (on a second line)."""
    return f"{what} / a\n(a = {float(units.length_um(1.0)):.3g} µm)"


def physical_time_axis(ax, units):
    """A top axis in seconds beside a bottom axis in units of tau."""
    top = ax.secondary_xaxis("top", functions=(lambda s: s * units.tau, lambda s: s / units.tau))
    top.set_xlabel("physical time (s)", fontsize=8)
    top.tick_params(labelsize=7)
    return top


def field_times(field, t: np.ndarray, extra: int = FIELD_SAMPLES, max_kinks: int = MAX_KINKS) -> np.ndarray:
    """Times at which to draw h(t) over the span of `t`: `t` itself, `extra` evenly spaced
    points and the field's corners when there are at most `max_kinks` of them (beyond that the
    curve is drawn from the samples alone, so a very long run costs no more than a short one)."""
    t = np.asarray(t, dtype=float)
    t0, t1 = float(t[0]), float(t[-1])
    parts = [t, np.linspace(t0, t1, extra)] if extra else [t]
    if _kink_count(field, t0, t1) <= max_kinks:
        k = np.asarray(field.kinks(t0, t1), dtype=float)
        parts.append(k[(k >= t0) & (k <= t1)])
    return np.unique(np.concatenate(parts))


def _kink_count(field, t0: float, t1: float) -> float:
    """The number of corners of the field in [t0, t1] (for a periodic field an upper estimate
    from one period, without listing them)."""
    period = getattr(field, "period", None)
    if not period:
        return float(len(field.kinks(t0, t1)))
    return ((t1 - t0) / period + 2.0) * max(len(field.kinks(0.0, float(period))), 1)


def rgb(color) -> tuple[float, float, float]:
    """A palette colour for matplotlib."""
    return palette.mpl(color)
