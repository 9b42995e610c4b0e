"""objective = "robust_contrast": K swimmer designs and K waveforms scored on manufactured
members of every family instead of the nominal designs (swarm.optimize.robust: the quantile of
the own velocity minus the quantile of the leak, the worst over the waveforms)."""

from __future__ import annotations

import numpy as np

from ...population import Population
from ...status import Status
from ..evaluation import Evaluation, evaluate
from ..objective import PAIRS, SPREAD, Objective, pair_lines, register, robust_json
from ..robust import SpreadSpec, family_fractions, member_params, robust_scores
from ..recheck import recheck
from ..space import FAIL
from .contrast import recording_tab


def _evaluate(space, u, settings, penalty: float, spread, fresh: bool = False) -> Evaluation:
    """Every candidate's K waveforms x K families x M members in one launch (fresh: the
    re-check's members, swarm.optimize.recheck)."""
    spread = spread or SpreadSpec()
    uc, outside = space.clip(u)
    n, k, mm = uc.shape[0], space.k, spread.size(fresh)
    p, viol = space.parameters(space.values(uc))
    violation = viol.sum(axis=1)
    cand = np.flatnonzero(violation == 0)
    matrix = np.full((n, k, k), np.nan)
    fractions = np.full((n, k), np.nan)
    score = np.full(n, np.nan)
    ok = np.zeros(n, bool)
    runs = 0
    if cand.size:
        mp = member_params({name: a[cand] for name, a in p.items()}, spread.contrast_factors(k, fresh))
        fields = [space.field(p, (c, i)) for c in cand for i in range(k)]
        # run order (candidate, waveform i, family j, member m)
        c_of, i_of, j_of, m_of = (a.ravel() for a in np.meshgrid(np.arange(cand.size), np.arange(k), np.arange(k),
                                                                 np.arange(mm), indexing="ij"))
        names = ("l1", "l2", "c1", "c2", "lmax1", "lmax2")
        pop = Population(**{name: mp[name][c_of, j_of, m_of] for name in names})
        res = evaluate(pop, fields, (c_of * k + i_of).astype(np.int32), settings)
        runs = pop.size
        shape = (cand.size, k, k, mm)
        V = res.velocity.reshape(shape)
        good = (res.status == Status.OK).reshape(shape) & np.isfinite(V)
        s, _ = robust_scores(np.nan_to_num(V), good, spread.quantile)
        score[cand] = s
        matrix[cand] = np.nanmedian(np.where(good, V, np.nan), axis=-1)
        fractions[cand] = family_fractions(V, good, spread.band)
        ok[cand] = True
    fitness = np.where(ok, np.nan_to_num(score, nan=FAIL), FAIL - violation) - penalty * outside
    return Evaluation(fitness, score, matrix, ok, p, violation, outside, runs, fractions, members=mm)


def _summary(result, best: dict) -> list[str]:
    """The robust score in the search and on fresh members, and each family's fraction on the
    fresh members with its 95 % interval, each figure with its member count."""
    s, r = result.spec.spread, result.recheck
    lines = [f"best robust score {best['robust_score']:.6f} a/tau on the search's {s.members} members per family "
             f"({s.describe()}; {100 * s.quantile:g} % quantile of the own velocity minus "
             f"{100 - 100 * s.quantile:g} % quantile of the leak)"]
    behave = f"within +/-{100 * s.band:g} % of their family and still under the other waveforms"
    if r:
        lines.append(f"re-checked on {r['members']} fresh members per family: robust score best {r['best']:.6f}, "
                     f"start {r['start']:.6f} a/tau" + ("; the start does better and is kept" if r["kept"] == "start"
                                                        else ""))
        lines.append(f"  fresh members {behave} (of {r['members']} per family, 95 % interval): " + ", ".join(
            f"{g} {100 * v:.1f} % ({100 * r['intervals'][g][0]:.1f}-{100 * r['intervals'][g][1]:.1f} %)"
            for g, v in r["fractions"].items()))
    lines.append(f"  the search's members {behave} (of {s.members} per family, which chose the design): "
                 + ", ".join(f"{g} {100 * v:.1f} %" for g, v in best["search_fractions"].items()))
    return lines + [f"nominal designs (the written files): contrast score {best['score']:.6f}; per waveform "
                    + ", ".join(f"{c:.4f}" for c in best["contrasts"]), *pair_lines(best)]


def _recording_tab(result, info: dict) -> list[str]:
    """The contrast tab's lines, and the families' fractions on fresh members."""
    lines = recording_tab(result, info)
    r = result.recheck
    if r:
        lines.append(f"- re-checked on {r['members']} fresh members per family: robust score best {r['best']:.6g}, "
                     f"start {r['start']:.6g} a/τ (kept: {r['kept']}); fractions (95 % interval): " + ", ".join(
                         f"{g} {100 * v:.1f} % ({100 * r['intervals'][g][0]:.1f}–{100 * r['intervals'][g][1]:.1f} %)"
                         for g, v in r["fractions"].items()))
    return lines


def _design_note(result) -> str:
    r, b, s = result.recheck, result.best, result.spec.spread
    fresh = f", {r[r['kept']]:.4f} on {r['members']} fresh members per family" if r else ""
    return f"robust score {b.score:.4f} on the search's {s.members} members per family{fresh}"


ROBUST_CONTRAST = register(Objective(
    name="robust_contrast", doc="the selectivity of K families of manufactured members under K waveforms",
    evaluate=_evaluate, best_json=robust_json, summary=_summary, recording_tab=_recording_tab,
    keys=(PAIRS, SPREAD), after_search=recheck, design_note=_design_note))
