"""The re-check of a robust objective's result on fresh members (other seeds, [optimize.spread]
`recheck` members per family, and per case for robust_share), before anything is written: the
best candidate and the start scored again there; where the start does better, the start is the
result (a search never returns worse than its start). What is reported of the result's families
is measured there: each family's fraction, with its 95 % (Wilson) interval on that many members."""

from __future__ import annotations

import numpy as np


def share_table(shares, cases) -> dict:
    """{case: {family: share}} of one candidate's (cases, K) shares."""
    return {c: {f"S{j + 1}": float(x) for j, x in enumerate(row)} for c, row in zip(cases, shares)}


def recheck(result, start) -> None:
    """result.recheck = {members, best, start, kept, fractions, intervals[, shares]} (`start`: the
    start's evaluation on the search's members); result.best becomes the start where it is kept."""
    from ..addressing.validate import wilson
    from .objective import evaluate_candidates

    sp, space = result.spec, result.spec.space
    u = np.stack([result.best.u, space.clip(space.x0)[0][0]])
    ev = evaluate_candidates(space, u, sp.objective, result.settings, sp.penalty, sp.spread, fresh=True)
    best_s, start_s = (float(x) for x in np.nan_to_num(ev.score, nan=0.0))
    kept = "best"
    if start_s > best_s and result.best.generation >= 0:
        b = result.best
        b.score, b.rank, b.generation, b.u = float(start.score[0]), float(start.fitness[0]), -1, u[1]
        b.pairs, b.matrix = space.describe(start.params, 0), start.matrix[0].copy()
        b.fractions, b.cases = start.fractions[0].copy(), start.cases
        b.shares = None if start.shares is None else start.shares[0].copy()
        kept = "start"
    i, n = (0 if kept == "best" else 1), ev.members
    fractions = np.nan_to_num(ev.fractions[i], nan=0.0)
    result.recheck = {"members": n, "best": best_s, "start": start_s, "kept": kept,
                      "fractions": {f"S{j + 1}": float(x) for j, x in enumerate(fractions)},
                      "intervals": {f"S{j + 1}": list(wilson(int(round(x * n)), n)) for j, x in enumerate(fractions)}}
    if ev.shares is not None:
        result.recheck["shares"] = share_table(ev.shares[i], ev.cases)
