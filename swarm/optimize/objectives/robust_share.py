"""objective = "robust_share": the smallest share, over the families and the cases of the
uncertainty envelope, of manufactured members that land inside their band
(swarm.optimize.share); the best is re-checked on fresh members before anything is written."""

from __future__ import annotations

import numpy as np

from ..objective import PAIRS, SPREAD, Objective, pair_lines, register, robust_json
from ..robust import SpreadSpec
from ..recheck import recheck, share_table
from ..share import evaluate_share, steady_cases


def _evaluate(space, u, settings, penalty, spread, fresh=False):
    return evaluate_share(space, u, settings, penalty, spread or SpreadSpec(), fresh)


def _members(spec) -> int:
    """Every family's members under every waveform in every steady case."""
    return spec.spread.members * len(steady_cases(spec.spread)) * spec.k


def _best_json(result, m) -> dict:
    b = result.best
    return {**robust_json(result, m), "shares": share_table(b.shares, b.cases), "recheck": result.recheck}


def share_lines(result) -> list[str]:
    """The smallest share in the search and on fresh members, and the case table."""
    sp, b, r = result.spec, result.best, result.recheck
    s = sp.spread
    lines = [f"best smallest share inside +/-{100 * s.band:g} % of the targets {s.design_targets(sp.k)} a: "
             f"{100 * b.score:.1f} % on {s.members} members per family and case ({s.describe()}; cases: "
             f"{', '.join(b.cases)})"]
    if r:
        lines.append(f"re-checked on {r['members']} fresh members per family and case: best {100 * r['best']:.1f} %, "
                     f"start {100 * r['start']:.1f} %" + ("; the start does better and is kept" if r["kept"] == "start"
                                                          else ""))
    names = [f"S{j + 1}" for j in range(sp.k)]
    shares = r["shares"] if r else share_table(b.shares, b.cases)
    w = max(len(c) for c in shares) + 2
    lines.append("  " + "case".ljust(w) + "".join(n.rjust(8) for n in names)
                 + ("   (fresh members)" if r else "   (search members)"))
    for c, row in shares.items():
        lines.append("  " + c.ljust(w) + "".join(f"{100 * row[n]:7.1f}%" for n in names))
    return lines


def _summary(result, best: dict) -> list[str]:
    return [*share_lines(result), f"nominal designs (the written files): contrast score {best['score']:.6f}; "
            "per waveform " + ", ".join(f"{c:.4f}" for c in best["contrasts"]), *pair_lines(best)]


def _recording_tab(result, info: dict) -> list[str]:
    """The best share, the re-check and the case table on fresh members."""
    b, r = result.best, result.recheck or {}
    lines = [f"- best smallest share inside ±{100 * result.spec.spread.band:g} % of the targets: "
             f"{100 * b.score:.1f} % on the search's members (generation {b.generation}); "
             f"nominal contrast score {info['best']['score']:.6g} a/τ"]
    if r:
        lines.append(f"- re-checked on {r['members']} fresh members per family and case: best "
                     f"{100 * r['best']:.1f} %, start {100 * r['start']:.1f} % (kept: {r['kept']})")
    shares = r.get("shares") or info["best"].get("shares") or {}
    if shares:
        names = list(next(iter(shares.values())))
        lines += ["", "| case | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
        lines += [f"| {c} | " + " | ".join(f"{100 * row[n]:.1f} %" for n in names) + " |" for c, row in shares.items()]
    return lines


def _design_note(result) -> str:
    r, b = result.recheck, result.best
    fresh = f", {100 * r[r['kept']]:.1f} % on fresh members" if r else ""
    return f"smallest share inside the band over the envelope {100 * b.score:.1f} % in the search{fresh}"


ROBUST_SHARE = register(Objective(
    name="robust_share", doc="the smallest share of manufactured members inside their band over the envelope",
    evaluate=_evaluate, best_json=_best_json, summary=_summary, recording_tab=_recording_tab, keys=(PAIRS, SPREAD),
    members=_members, rank_by_fitness=True, stress_cases=True, after_search=recheck, design_note=_design_note))
