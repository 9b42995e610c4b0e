"""objective = "contrast": K swimmers and K waveforms, scored by the selectivity of their
addressing matrix, min_i (V_ii - max_{j != i} |V_ij|) (swarm.optimize.contrast)."""

from __future__ import annotations

from ..contrast import contrast_score
from ..evaluation import nominal_runs
from ..objective import PAIRS, Objective, contrast_json, pair_lines, register


def _evaluate(space, u, settings, penalty, spread, start="collapsed"):
    return nominal_runs(space, u, settings, penalty, contrast_score, start)


def _summary(result, best: dict) -> list[str]:
    same = abs(best["score"] - best["search_score"]) <= 1e-9
    check = "reproduced by the written scenarios" if same else f"the search gave {best['search_score']:.6f}"
    return [f"best contrast score {best['score']:.6f} a/tau ({check}; per waveform: "
            + ", ".join(f"{c:.4f}" for c in best["contrasts"]) + ")", *pair_lines(best)]


def recording_tab(result, info: dict) -> list[str]:
    """The contrast score of the best (the nominal designs as the written files run them)."""
    return [f"- best contrast score: {info['best']['score']:.6g} a/τ (generation {result.best.generation})"]


CONTRAST = register(Objective(name="contrast", doc="the selectivity score of K swimmers under K waveforms",
                              evaluate=_evaluate, best_json=contrast_json, summary=_summary,
                              recording_tab=recording_tab, keys=(PAIRS,), starts=("collapsed", "rest")))
