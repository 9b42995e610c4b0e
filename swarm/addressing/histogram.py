"""The figure of a fraction design: per family, the histogram of the final displacement of
the fresh validation members under the chosen schedule, the band shaded, the share inside
and its 95 % Wilson interval in the title (PNG via matplotlib Agg, and in the recording)."""

from __future__ import annotations

import io

import numpy as np

from .validate import Validation


def histogram_png(v: Validation, title: str = "") -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = len(v.groups)
    fig, axes = plt.subplots(1, k, figsize=(3.6 * k + 0.6, 3.2), squeeze=False)
    for ax, g, (_, sl) in zip(axes[0], v.groups, v.slices):
        d = v.displacement[sl]
        d = d[np.isfinite(d)]
        lo, hi = (float(d.min()), float(d.max())) if d.size else (0.0, 1.0)
        if g.target is not None:
            lo, hi = min(lo, g.target - 2 * g.band), max(hi, g.target + 2 * g.band)
            ax.axvspan(g.target - g.band, g.target + g.band, color="tab:green", alpha=0.18, lw=0,
                       label=f"band {g.target:+.3g} ± {g.band:.3g}")
            ax.axvline(g.target, color="tab:green", lw=1)
        ax.hist(d, bins=np.linspace(lo, hi + 1e-9, 61), color="tab:blue")
        if g.target is not None:
            a, b = g.ci95
            ax.set_title(f"{g.name}: {100 * g.fraction:.1f}% inside [{100 * a:.1f}, {100 * b:.1f}]", fontsize=9)
            ax.legend(fontsize=7, loc="upper left")
        else:
            ax.set_title(f"{g.name} (free)", fontsize=9)
        ax.set_xlabel("final displacement (a = 1 um)")
        ax.set_ylabel(f"members (of {g.members})")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()
