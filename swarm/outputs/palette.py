"""The one set of colours of swarm's outputs: PNG figures (matplotlib) and rerun recordings alike.

Regimes keep the paper's colours (full loop red, late detachment orange, early collapse pink);
groups of a run take GROUPS in order, unless a group is named after a regime. The field line is
light, so that it shows on the viewer's dark plot background as well as on white paper."""

from __future__ import annotations

RGB = tuple[int, int, int]

#: one colour per dynamical regime of the phase diagram (names as in swarm.analysis.phase.REGIMES)
REGIMES: dict[str, RGB] = {
    "full loop": (214, 39, 40),        # paper: red diamond
    "late detachment": (255, 127, 14),  # paper: orange circle
    "early collapse": (227, 119, 194),  # paper: pink triangle
    "reversed loop": (148, 103, 189),
    "incomplete": (140, 140, 140),
}
#: groups of a run, in order (regime colours excluded, so that no group looks like a regime)
GROUPS: list[RGB] = [(31, 119, 180), (44, 160, 44), (23, 190, 207), (188, 189, 34), (140, 86, 75),
                     (255, 187, 120), (152, 223, 138), (174, 199, 232), (197, 176, 213), (196, 156, 148)]
BEAD: RGB = (200, 16, 46)  # the paper draws the spheres red ...
SPRING: RGB = (150, 170, 200)  # ... and the springs silver-blue
FAILED: RGB = (110, 110, 110)
FIELD: RGB = (235, 172, 0)  # gold: visible on the viewer's black plots and on white paper
INK: RGB = (20, 20, 20)  # near black: names read clearly on the viewer's grey label boxes
AXES: RGB = INK  # axes, ticks and their labels
#: colour maps (matplotlib names) of the two maps: displacement per cycle (diverging about 0)
#: and ln f of the configuration-space curvature
DISPLACEMENT_CMAP = "RdBu_r"
CURVATURE_CMAP = "viridis"  # the regime colours of the loops drawn over it stand out


def regime_color(name: str) -> RGB | None:
    return REGIMES.get(str(name))


def group_color(index: int, name: str | None = None) -> RGB:
    """The colour of group `index` (named `name`): its regime's colour if it is named after
    one (analysis recordings), else the index-th group colour."""
    rc = regime_color(name) if name is not None else None
    return rc if rc is not None else GROUPS[index % len(GROUPS)]


def mean_color(rgb: RGB) -> RGB:
    """The colour of a group's mean line: a light tint of the group's colour, so that the
    means of two groups differ and stand out above their members on the dark plots."""
    return tuple(int(round(c + 0.6 * (255 - c))) for c in rgb)


def hex_color(rgb: RGB) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def mpl(rgb: RGB) -> tuple[float, float, float]:
    """An sRGB triple in matplotlib's 0..1 form."""
    return tuple(c / 255.0 for c in rgb)


def colormap_rgb(name: str, u) -> "np.ndarray":
    """Colours (N, 3) uint8 of the matplotlib colour map `name` at u in [0, 1] (NaN: grey)."""
    import numpy as np
    from matplotlib import colormaps

    u = np.asarray(u, dtype=float)
    rgba = colormaps[name](np.clip(np.nan_to_num(u, nan=0.0), 0.0, 1.0))
    out = (255 * rgba[..., :3]).round().astype(np.uint8)
    out[~np.isfinite(u)] = FAILED
    return out
