"""Reports of an addressing study: the matrix and selectivity tables (text and CSV), the
heatmap (PNG, matplotlib Agg), the design rounds, the per-family spread of achieved
displacements; the recording tabs are swarm.outputs.recording.design."""

from __future__ import annotations

import numpy as np

from ..outputs.io import atomic_path
from ..outputs.tables import text_table, write_csv
from ..units import Units
from .designer import DesignResult
from .matrix import AddressingMatrix, margins, selectivity


def _f(x: float, d: int = 4) -> str:
    return "nan" if x is None or not np.isfinite(x) else f"{x:.{d}g}"


class Lengths:
    """Design lengths (held in units of a) as a report shows them: in `shown` (design.units,
    "a" or "um") first, the other beside it, with the scenario's `units`."""

    def __init__(self, units: Units, shown: str = "a"):
        self.units, self.shown = units, shown

    def value(self, x: float) -> float:
        """x (units of a) in the shown unit."""
        return float(self.units.length_um(x)) if self.shown == "um" else float(x)

    def text(self, x: float, signed: bool = False) -> str:
        """`+5 a (10 um)`, or with shown = "um" `+10 um (5 a)`."""
        fmt = "+.4g" if signed else ".4g"
        um = float(self.units.length_um(x))
        if self.shown == "um":
            return f"{um:{fmt}} um ({x:{fmt}} a)"
        return f"{x:{fmt}} a ({um:{fmt}} um)"

    def cell(self, x: float) -> str:
        """`10.38 a` in the shown unit, for a table cell."""
        return f"{_f(self.value(x))} {self.shown}"


def _speed_unit(units: Units) -> str:
    return f"a/tau; 1 a/tau = {float(units.velocity_um_s(1.0)):.4g} um/s"


def matrix_text(m: AddressingMatrix, units: Units) -> list[str]:
    """Group-mean velocity (a / tau; +/- sd within the group) under every waveform."""
    v, sd = m.group_velocity(), m.group_spread()
    sizes = [sl.stop - sl.start for sl in m.slices]
    rows = []
    for j, w in enumerate(m.library):
        rows.append([str(j), w.label, _f(w.period), _f(float(units.time_s(w.period)), 3)] + [
            _f(v[g, j]) + (f" ± {_f(sd[g, j], 2)}" if sizes[g] > 1 else "") for g in range(len(m.groups))])
    out = [f"addressing matrix: steady-state velocity ({_speed_unit(units)}) per group (mean ± sd over the group)"]
    out += text_table(["#", "waveform", "period (tau)", "period (s)"] + list(m.groups), rows)
    fails = m.failures()
    if fails:
        out.append("no periodic state: " + ", ".join(f"{g} under #{w}: {n}" for (g, w), n in fails.items()))
    if m.library.dropped:
        out.append(f"{len(m.library.dropped)} grid point(s) dropped: " + "; ".join(m.library.dropped[:3])
                   + (" ..." if len(m.library.dropped) > 3 else ""))
    return out


def selectivity_text(m: AddressingMatrix, units: Units) -> list[str]:
    rows = [[s.group, f"#{s.waveform} {m.library[s.waveform].label}", _f(s.speed), _f(s.leak), _f(s.ratio, 3),
             _f(s.margin), _f(s.robust_margin), _f(s.robust_ratio, 3)] for s in selectivity(m)]
    out = ["selectivity: speed s = |v| of the group, leak l = fastest |v| of the other groups, ratio l/s, "
           f"margin s - l (speeds and margins in {_speed_unit(units)}); robust: slowest member against the fastest "
           "non-member"]
    return out + text_table(["group", "best waveform", "speed", "leak", "ratio", "margin", "robust margin",
                         "robust ratio"], rows)


def _achieved(achieved: float, target: float, error: float, lengths: Lengths) -> str:
    """`10.38 a (+3.8%)`; against a zero ("stay put") target in absolute terms: `0.09433 a (+0.094 off)`."""
    if target == 0:
        return f"{lengths.cell(achieved)} ({lengths.value(achieved):+.2g} off)"
    return f"{lengths.cell(achieved)} ({100 * error:+.1f}%)"


def _duration(tau: float, units) -> str:
    """A schedule's duration in units of tau and in seconds: `76.8 tau (1.69 s)`."""
    return f"{_f(tau, 5)} tau ({_f(float(units.time_s(tau)), 3)} s)"


def rounds_text(r: DesignResult, units: Units, shown: str = "a") -> list[str]:
    """The design rounds (achieved displacements in `shown`, design.units, beside the
    targets in both a and um), then the outcome."""
    lengths = Lengths(units, shown)
    names = list(r.targets)
    rows = []
    for rd in r.rounds:
        sched = " + ".join(f"{s.periods}x#{s.waveform}" for s in rd.segments)
        rows.append([str(rd.index), rd.kind, sched, _f(rd.duration, 5), _f(float(units.time_s(rd.duration)), 3)]
                    + [_achieved(rd.achieved[g], r.targets[g], rd.error[g], lengths) for g in names]
                    + ["yes" if rd.within else "no"])
    out = ["design rounds: achieved displacement by full simulation (error against the target; bands "
           + ", ".join(f"{g} ± {lengths.text(r.bands[g])}" for g in names) + ")"]
    out += text_table(["round", "kind", "schedule", "duration (tau)", "duration (s)"]
                      + [f"{g} -> {lengths.text(r.targets[g], signed=True)}" for g in names]
                  + ["within"], rows)
    if r.outcome == "infeasible":
        out.append("INFEASIBLE: no schedule from this library meets every target within tolerance:")
        out += [f"  - {why}" for why in r.reasons]
        fin = r.final
        out.append("  closest reachable point (linear model; simulated): " + ", ".join(
            f"{g} {lengths.cell(r.closest[g])}; {lengths.cell(fin.achieved[g])} (target {lengths.cell(r.targets[g])})"
            for g in names))
    elif r.outcome == "missed":
        out.append(f"MISSED: after {len(r.rounds)} round(s) the best schedule (round {r.final.index}) is still "
                   "outside the tolerance; raise design.max_rounds or loosen design.tolerance")
        if r.stopped:
            out.append("  " + r.stopped)
    else:
        if r.criterion == "mean":
            out.append(f"OK (group means): in round {r.final.index} the mean displacement of every targeted group "
                       f"is within tolerance, in time {_duration(r.final.duration, units)}; single swimmers may lie outside "
                       "their band (criterion = \"every\" asks it of each swimmer)")
        elif r.criterion == "fraction" and r.final.fractions is not None:
            out.append(f"OK (fraction): in round {r.final.index} " + ", ".join(
                f"{100 * v:.0f}% of {g}" for g, v in r.final.fractions.items()) + " of the design members are inside "
                f"their band, in time {_duration(r.final.duration, units)}; validation on fresh members below")
        else:
            out.append(f"OK (every swimmer): in round {r.final.index} every swimmer of every targeted group is "
                       f"within tolerance, in time {_duration(r.final.duration, units)}")
    return out


def spread_stats(r: DesignResult, m: AddressingMatrix) -> dict:
    """Per family: count, mean, sd, min, max of the achieved displacement, the worst miss
    and the fraction of swimmers within the band (targeted families only for the last two)."""
    out = {}
    for name, sl in zip(m.groups, m.slices):
        d = r.displacement[sl][np.asarray(r.status[sl]) == 0]
        s = {"count": int(sl.stop - sl.start), "ok": int(d.size)}
        if d.size:
            s.update(mean=float(d.mean()), std=float(d.std()), min=float(d.min()), max=float(d.max()))
            if name in r.targets:
                miss = np.abs(d - r.targets[name])
                s.update(worst=float(d[np.argmax(miss)]), within=float(np.mean(miss <= r.bands[name])))
        out[name] = s
    return out


def spread_text(r: DesignResult, m: AddressingMatrix, nominal: AddressingMatrix | None, units: Units,
                shown: str = "a") -> list[str]:
    """Per-family distribution of the achieved displacement (in `shown`, design.units), and
    the selectivity of the family's nominal (mean) design against the population's means and
    worst members (a/tau)."""
    if all(sl.stop - sl.start <= 1 for sl in m.slices):
        return []
    st, lengths = spread_stats(r, m), Lengths(units, shown)

    def shown_f(x, d=4):
        return _f(None if x is None else lengths.value(x), d)

    rows = [[g, str(s["count"]), shown_f(s.get("mean")), shown_f(s.get("std"), 3), shown_f(s.get("min")),
             shown_f(s.get("max")), shown_f(s.get("worst")), "-" if "within" not in s else f"{100 * s['within']:.0f}%"]
            for g, s in st.items()]
    out = [f"spread: achieved displacement ({lengths.shown}; 1 a = {float(units.length_um(1.0)):.4g} um) per family "
           "under the chosen schedule"]
    out += text_table(["family", "n", "mean", "sd", "min", "max", "worst", "within band"], rows)
    out.append("selectivity with spread, margin (a/tau) and leak ratio of each family's selective waveform: "
               + ("nominal design -> " if nominal is not None else "") + "population means -> worst members")
    for i, s in enumerate(selectivity(m)):
        head = ""
        if nominal is not None:
            v = np.abs(nominal.group_velocity()[:, s.waveform])
            leak = np.delete(v, i).max() if v.size > 1 else 0.0
            head = f"{_f(v[i] - leak)} ({_f(leak / v[i] if v[i] > 0 else np.inf, 3)}) -> "
        out.append(f"  {s.group} #{s.waveform}: {head}{_f(s.margin)} ({_f(s.ratio, 3)}) -> "
                   f"{_f(s.robust_margin)} ({_f(s.robust_ratio, 3)})")
    return out


def write_matrix_csv(path, m: AddressingMatrix, units: Units):
    """One row per (group, waveform): velocity statistics (a/tau), displacement per cycle (a),
    margins (a/tau), with the period in s, the velocity in um/s and the displacement in um beside."""
    v, sd, disp = m.group_velocity(), m.group_spread(), m.group_displacement()
    lo, hi = m.group_extremes()
    mg, rmg = margins(m)
    fails = m.failures()
    header = ["group", "waveform", "label", "period", "period_s", "velocity", "velocity_um_s", "velocity_sd",
              "speed_min", "speed_max", "displacement_per_cycle", "displacement_per_cycle_um", "margin",
              "robust_margin", "no_periodic_state"]
    rows = [[g, j, w.label.replace(",", ";"), w.period, float(units.time_s(w.period)), v[i, j],
             float(units.velocity_um_s(v[i, j])), sd[i, j], lo[i, j], hi[i, j], disp[i, j],
             float(units.length_um(disp[i, j])), mg[i, j], rmg[i, j], fails.get((g, j), 0)]
            for i, g in enumerate(m.groups) for j, w in enumerate(m.library)]
    write_csv(path, header, [[float(x) if isinstance(x, (float, np.floating)) else x for x in r] for r in rows])


HEATMAP_FONT = 7.0  # points: the cell numbers' size where they fit
SMALLEST_FONT = 4.5  # below this the cell numbers are left out (the colour and the CSV hold them)
CHAR_WIDTH = 0.62  # a digit's width, in units of the font size


def cell_font(cell_width_pt: float, chars: int) -> float | None:
    """The font size at which `chars` characters fit a cell `cell_width_pt` points wide (at
    most HEATMAP_FONT), or None where even SMALLEST_FONT does not fit."""
    size = min(HEATMAP_FONT, 0.9 * cell_width_pt / (CHAR_WIDTH * max(chars, 1)))
    return size if size >= SMALLEST_FONT else None


def heatmap_figure(m: AddressingMatrix, units: Units, title: str = ""):
    """The heatmap (velocity and selectivity margin per group and waveform, each group's
    selective waveform starred) as a matplotlib Figure."""
    from ..outputs import figure_style as style
    from ..outputs import palette

    v = m.group_velocity()
    mg, _ = margins(m)
    G, W = v.shape
    width = min(24.0, max(7.0, 3.0 + 1.2 * W))
    fig = style.figure(width, min(16.0, 3.4 + 0.55 * G), dpi=110)
    axes = fig.subplots(1, 2, squeeze=False)
    best = {s.group: s.waveform for s in selectivity(m)}
    um_s = float(units.velocity_um_s(1.0))
    unit = f"a/τ; 1 a/τ = {um_s:.3g} µm/s"
    for ax, data, name, cmap in ((axes[0, 0], v, "steady-state velocity", palette.DISPLACEMENT_CMAP),
                                 (axes[0, 1], mg, "selectivity margin: |v| − largest |v| of the other groups", "PiYG")):
        lim = float(np.nanmax(np.abs(data))) if np.isfinite(data).any() else 1.0
        im = ax.imshow(np.ma.masked_invalid(data), cmap=cmap, vmin=-lim, vmax=lim, aspect="auto")
        ax.set_xticks(range(W), [style.short(f"#{j} {w.label}") for j, w in enumerate(m.library)], rotation=35 if W > 1 else 0,
                      ha="right" if W > 1 else "center", fontsize=7)
        ax.set_yticks(range(G), [style.short(g) for g in m.groups])
        ax.set_xlabel("waveform (# in the library)", fontsize=8)
        ax.set_ylabel("swimmer group", fontsize=8)
        ax.set_title(name, fontsize=9)
        fig.colorbar(im, ax=ax, fraction=0.05).set_label(f"{name.split(':')[0]} ({unit})", fontsize=8)
        labels = [[f"{_f(data[i, j], 2)}{'*' if best.get(m.groups[i]) == j else ''}" for j in range(W)]
                  for i in range(G)]
        cell_pt = 72.0 * (width / 2 - 1.6) / W  # a panel's width less its labels and colour bar, per column
        size = cell_font(cell_pt, max(len(s) for row in labels for s in row)) if G * W <= 400 else None
        if size is None:
            continue
        for i in range(G):
            for j in range(W):
                dark = np.isfinite(data[i, j]) and abs(data[i, j]) > 0.6 * lim
                ax.text(j, i, labels[i][j], ha="center", va="center", fontsize=size,
                        color="white" if dark else "black")
    fig.supxlabel("* each group's selective waveform: the largest margin (speed of the group less the largest "
                  "speed of the others under it)", fontsize=8)
    if title:
        fig.suptitle(style.short(title, 120), fontsize=10)
    return fig


def heatmap_png(m: AddressingMatrix, units: Units, title: str = "") -> bytes:
    """The heatmap of `heatmap_figure` as PNG."""
    from ..outputs import figure_style as style

    return style.png_bytes(heatmap_figure(m, units, title), dpi=110)


def write_heatmap(path, m: AddressingMatrix, units: Units, title: str = "") -> bytes:
    png = heatmap_png(m, units, title)
    with atomic_path(path) as tmp:
        tmp.write_bytes(png)
    return png
