"""PNG figures of the analyses in the paper's symbols, drawn in the one figure style
(swarm.outputs.figure_style) with the one palette (swarm.outputs.palette).

Every figure is written atomically (temporary file, then rename)."""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps

from ..outputs import figure_style as fstyle
from ..outputs import palette
from . import bifurcation as bif
from .phase import MARKERS, REGIMES, PhaseDiagram

STABLE, UNSTABLE = dict(ls="-", lw=2.0), dict(ls="--", lw=1.5)
COLLAPSE_STYLE = dict(color="tab:blue", ls="-.", lw=2)
DETACH_STYLE = dict(color="tab:green", ls="--", lw=2)


def save(fig, path, dpi: int = fstyle.DPI):
    """Write `fig` to `path` as PNG atomically."""
    fstyle.save_png(fig, path, dpi)


def regime_color(code: int) -> str:
    return palette.hex_color(palette.REGIMES[REGIMES[code]])


# --- two spheres -----------------------------------------------------------------------

def _branch(ax, diagram: bif.BranchDiagram, color, label=None):
    r, beta, st = diagram.r, diagram.beta, diagram.stable
    for mask, style in ((st, STABLE), (~st, UNSTABLE)):
        ax.plot(r, np.where(mask, beta, np.nan), color=color, **style, label=label if mask is st else None)


def bifurcation_figure(eps: float, betas=(0.15, 0.25, 0.3), eps_marks=(0.65, 0.75, 0.85), path=None):
    """Paper Figs. 2 and 3: (a) U2(r) for the fields `betas` with their minima, (b) the
    bifurcation diagram for `eps`, (c) diagrams for `eps_marks` and the locus of all
    bifurcations, (d) r and (e) beta at the bifurcations against eps. Returns the figure."""
    fig = fstyle.figure(15, 9)
    top, bottom = fig.subfigures(2, 1)
    ax_u, ax_b = top.subplots(1, 2)
    ax_c, ax_r, ax_beta = bottom.subplots(1, 3)
    colors = colormaps["viridis"](np.linspace(0.1, 0.85, len(betas)))
    diagram = bif.bifurcation_diagram(eps)
    b = diagram.bifurcations

    r = np.linspace(1 - eps, 1 + eps, 2001)[1:-1]
    for beta, col in zip(betas, colors):
        u = bif.potential(r, eps, beta)
        ax_u.plot(r, u, color=col, label=rf"$\beta = {beta:g}$")
        for e in bif.equilibria(eps, beta):
            if e.stable:
                ax_u.plot(e.r, e.energy, "o", ms=9, mfc="none", mec=col, mew=2)
        ax_b.axhline(beta, color=col, ls=":", lw=1.2)
    lo = min(np.nanmin(bif.potential(r, eps, max(betas))), -0.05)
    ax_u.set(ylim=(lo * 1.1, 0.5), xlabel=r"$r = x/\ell$", ylabel=r"$U_2$ (units of $k\ell^2$)",
             title=rf"(a) two-sphere potential, $\epsilon = {eps:g}$ (circles: minima)")
    ax_u.legend()

    _branch(ax_b, diagram, "tab:purple", "equilibria (solid: stable, dashed: unstable)")
    if b.hysteretic:
        for sn, name, style in ((b.collapse, "collapse", COLLAPSE_STYLE), (b.detach, "detach", DETACH_STYLE)):
            ax_b.plot(sn.r, sn.beta, "v" if name == "collapse" else "^", ms=11, color="tab:red",
                      label=rf"{name}: $r = {sn.r:.3f}$, $\beta = {sn.beta:.3f}$")
        ax_b.annotate("", (b.detach.r, b.collapse.beta), (b.collapse.r, b.collapse.beta),
                      arrowprops=dict(arrowstyle="->", color="tab:red", lw=1.5))
        ax_b.annotate("", (b.collapse.r + 0.5 * (1 - b.collapse.r), b.detach.beta), (b.detach.r, b.detach.beta),
                      arrowprops=dict(arrowstyle="->", color="tab:red", lw=1.5))
        ax_b.set_ylim(0, 1.6 * b.collapse.beta)
    ax_b.set(xlabel=r"$r = x/\ell$", ylabel=r"$\beta$ (rescaled field)", xlim=(1 - eps, 1.02),
             title=r"(b) bifurcation diagram (arrows: collapse and detach)")
    ax_b.legend(loc="upper right", fontsize=8)

    eps_scan = np.linspace(bif.CUSP_EPS + 1e-6, 0.995, 400)
    loc = bif.bifurcation_locations(eps_scan)
    mark_colors = colormaps["plasma"](np.linspace(0.2, 0.8, len(eps_marks)))
    for e, col in zip(eps_marks, mark_colors):
        _branch(ax_c, bif.bifurcation_diagram(e, beta_max=0.6), col, rf"$\epsilon = {e:g}$")
        for ax in (ax_r, ax_beta):
            ax.axvline(e, color=col, ls=":", lw=1.2)
    ax_c.plot(np.r_[loc.r_detach[::-1], loc.r_collapse], np.r_[loc.beta_detach[::-1], loc.beta_collapse],
              color="tab:green", ls="--", lw=1.2, label="all bifurcations")
    ax_c.set(xlabel=r"$r = x/\ell$", ylabel=r"$\beta$", xlim=(0, 1.02), ylim=(0, 0.6),
             title=r"(c) bifurcation diagrams for several $\epsilon$")
    ax_c.legend(fontsize=8)

    for ax, (yc, yd), ylabel, cusp, title in (
            (ax_r, (loc.r_collapse, loc.r_detach), r"$r$ at bifurcation", bif.CUSP_R, "(d) location in $r$"),
            (ax_beta, (loc.beta_collapse, loc.beta_detach), r"$\beta$ at bifurcation", bif.CUSP_BETA,
             r"(e) location in $\beta$")):
        ax.plot(eps_scan, yc, **COLLAPSE_STYLE, label="collapse")
        ax.plot(eps_scan, yd, **DETACH_STYLE, label="detach")
        ax.plot(bif.CUSP_EPS, cusp, "*", ms=14, color="tab:pink", label=r"cusp ($\epsilon = 1/\sqrt{3}$)")
        ax.set(xlabel=r"extensibility $\epsilon = \ell_{max}/\ell$", ylabel=ylabel, xlim=(0.5, 1.0), title=title)
        ax.legend(fontsize=8)
    ax_r.plot(eps_scan, 4 * (1 - eps_scan) / 3, color="0.5", lw=1, ls=":", label=r"$4(1-\epsilon)/3$")
    ax_r.legend(fontsize=8)
    if path is not None:
        save(fig, path)
    return fig


# --- phase diagram ---------------------------------------------------------------------

def phase_figure(pd: PhaseDiagram, path=None, title: str | None = None):
    """Heat map of the displacement per cycle over (c1/c2, l1/l2) with the regime borders,
    the paper's three markers, and the maximum and minimum. Returns the figure."""
    from matplotlib.colors import TwoSlopeNorm

    fig = fstyle.figure(8.5, 7.5)
    ax = fig.subplots()
    d = np.where(np.isfinite(pd.displacement), pd.displacement, np.nan)
    vmax, vmin = max(np.nanmax(d), 1e-9), min(np.nanmin(d), -1e-9)
    m = ax.pcolormesh(pd.c_ratio, pd.l_ratio, d, cmap=palette.DISPLACEMENT_CMAP, norm=TwoSlopeNorm(0.0, vmin, vmax),
                      shading="nearest")
    um = pd.units.length_um(1.0)
    fig.colorbar(m, ax=ax, label=rf"net displacement $\Delta x_2$ per cycle (units of $a$ = {um:g} µm)")
    for code in np.unique(pd.regime):
        ax.contour(pd.c_ratio, pd.l_ratio, (pd.regime == code).astype(float), levels=[0.5], colors="k",
                   linewidths=0.8)
    reps = pd.representatives()
    for code, (marker, _, shape) in MARKERS.items():
        rep = reps.get(REGIMES[code])
        if rep:
            ax.plot(rep["c_ratio"], rep["l_ratio"], marker, ms=12, mfc=regime_color(code), mec="k", mew=1.2, ls="none",
                    label=f"{REGIMES[code]}: $\\Delta x_2$ = {rep['displacement']:.3g}")
    for kind, marker in (("max", "*"), ("min", "X")):
        e = pd.extremum(kind)
        ax.plot(e["c_ratio"], e["l_ratio"], marker, ms=13, mfc="yellow", mec="k", ls="none",
                label=f"{kind} {e['displacement']:.3g} at ({e['c_ratio']:.3g}, {e['l_ratio']:.3g})")
    for code, name in enumerate(REGIMES):  # name each region at its most central cell
        cells = np.argwhere(pd.regime == code)
        if cells.size:
            il, ic = cells[np.argmin(np.sum((cells - cells.mean(axis=0)) ** 2, axis=1))]
            ax.text(pd.c_ratio[ic], pd.l_ratio[il], name, ha="center", va="center", fontsize=8,
                    color=regime_color(code), fontweight="bold",
                    bbox=dict(boxstyle="round", fc="white", alpha=0.8, lw=0))
    p = pd.population
    ax.set(xlabel=r"stiffness ratio $c_1/c_2$", ylabel=r"rest-length ratio $\ell_1/\ell_2$",
           title=title or (rf"$\ell_2 = {p.l2[0]:g}$, $c_2 = {p.c2[0]:g}$, $\ell_i - \ell_{{i,max}} = "
                           rf"{p.l1[0] - p.lmax1[0]:g}$; {_field_text(pd.field)}"))
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncols=2, fontsize=8, frameon=False)
    if path is not None:
        save(fig, path)
    return fig


def _field_text(field) -> str:
    prm = field.params()
    body = ", ".join(f"{k}={v:g}" for k, v in prm.items() if isinstance(v, (int, float)) and k != "clip")
    return f"{field.kind}({body})"


# --- curvature -------------------------------------------------------------------------

def curvature_figure(cmap, loops, path=None, title: str | None = None):
    """ln f over configuration space with loops drawn over it. `loops`: list of
    (label, points (T, 2)); arrows mark the direction of travel. Returns the figure."""
    fig = fstyle.figure(8, 7)
    ax = fig.subplots()
    with np.errstate(divide="ignore", invalid="ignore"):
        lf = np.log(np.where(cmap.f > 0, cmap.f, np.nan))
    m = ax.pcolormesh(cmap.x12, cmap.x23, lf, cmap=palette.CURVATURE_CMAP, shading="nearest")
    fig.colorbar(m, ax=ax, label=r"$\ln f$, $f$ = displacement per configuration-space area (1/$a$)")
    if np.any(cmap.f <= 0):
        ax.contour(cmap.x12, cmap.x23, cmap.f, levels=[0.0], colors="w", linewidths=1, linestyles=":")
    colors = [palette.hex_color(palette.group_color(i, str(label).split(":")[0])) for i, (label, _) in enumerate(loops)]
    for (label, pts), col in zip(loops, colors):
        pts = np.asarray(pts)
        ax.plot(pts[:, 0], pts[:, 1], color=col, lw=2, label=label)
        s = np.r_[0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
        for frac in (0.125, 0.375, 0.625, 0.875):  # direction arrows, evenly along the loop
            k = int(np.searchsorted(s, frac * s[-1]))
            k = min(max(k, 1), len(pts) - 1)
            ax.annotate("", pts[k], pts[k - 1], arrowprops=dict(arrowstyle="-|>", color=col, lw=1.5,
                                                                 mutation_scale=16))
    ax.set(xlabel=r"$x_{12}$ (units of $a$)", ylabel=r"$x_{23}$ (units of $a$)",
           xlim=(cmap.x12[0], cmap.x12[-1]), ylim=(cmap.x23[0], cmap.x23[-1]), aspect="equal",
           title=title or f"configuration-space curvature (mobility order {cmap.order}) and loops")
    if loops:
        ax.legend(loc="upper right", fontsize=8, framealpha=0.85)
    if path is not None:
        save(fig, path)
    return fig


# --- sweep -----------------------------------------------------------------------------

def sweep_figure(sweep, path=None, title: str | None = None):
    """The mean steady-state velocity (um/s, with a/tau on the right unless the swept key is
    one of [units]) of every group against the swept key (bars: sd over the group's ok
    swimmers). Returns the figure."""
    fig = fstyle.figure(7.0, 4.5)
    ax = fig.subplots()
    rows = sweep.rows()
    scales = {st.units for st in sweep.steady}  # one, unless the sweep runs over a [units] key
    for gi, name in enumerate(dict.fromkeys(r["group"] for r in rows)):
        mine = [r for r in rows if r["group"] == name]
        x = [r[sweep.key] for r in mine]
        y = [r["velocity_um_s"] for r in mine]
        err = [r["velocity_sd_um_s"] if r["ok"] > 1 else 0.0 for r in mine]
        ax.errorbar(x, y, yerr=err, marker="o", ms=4, lw=1.5, capsize=2, label=fstyle.short(name),
                    color=palette.hex_color(palette.group_color(gi, name)))
    ax.axhline(0.0, color="0.6", lw=0.8)
    unit = f" ({sweep.unit})" if sweep.unit else ""
    ax.set(xlabel=f"{sweep.key}{unit}", ylabel="steady-state velocity (µm/s)",
           title=title or f"velocity against {sweep.key}")
    if len(scales) == 1:  # a/tau on the right where every point has the same a/tau in um/s
        u = scales.pop()
        right = ax.secondary_yaxis("right", functions=(lambda v: v / (u.velocity * 1e6),
                                                        lambda v: v * u.velocity * 1e6))
        right.set_ylabel("velocity (a/τ)")
    ax.legend(fontsize=8)
    if path is not None:
        save(fig, path)
    return fig
