"""Fitness of a generation: every candidate's K x K (swimmer, waveform) runs in one engine
launch, then the objective. Nothing per candidate in Python beyond building the arrays
and the field objects."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fields import Field
from ..population import PARAMS, Population
from ..engine import SteadyState, steady_state
from ..solve import DEFAULT_SETTINGS, Settings
from ..status import Status
from .contrast import contrast_score, pair_layout
from .robust import SpreadSpec
from .space import FAIL, Space

OBJECTIVES = ("velocity", "contrast", "robust_contrast", "robust_share")
ROBUST = ("robust_contrast", "robust_share")  # scored on manufactured members; they write a design scenario


def evaluate(pop: Population, fields: list[Field], field_index=None,
             settings: Settings = DEFAULT_SETTINGS, allow_unsafe: bool = False) -> SteadyState:
    """Steady state of swimmer i under fields[field_index[i]] for every i, in one launch.

    field_index omitted: one field per swimmer. This is the engine's field bank
    (`swarm.steady_state` with a list of fields). allow_unsafe: for the field-error cases of
    a robust objective, which play the candidates' waveforms beyond the limits on purpose."""
    return steady_state(pop, list(fields), settings=settings, field_index=field_index, progress=False,
                        allow_unsafe=allow_unsafe)


@dataclass
class Evaluation:
    """One generation's results, per candidate (n of them, K pairs each).

    fitness: what the search maximizes (score minus penalties, FAIL - violation when
    infeasible or failed); score: the objective at the repaired point (nan when not
    feasible); matrix: V[c, i, j], swimmer j under waveform i (nan when not run);
    feasible: built and every run ok; params: repaired parameters {name: (n, K)};
    violation, outside: constraint violation and squared distance clipped (unit cube)."""

    fitness: np.ndarray
    score: np.ndarray
    matrix: np.ndarray
    feasible: np.ndarray
    params: dict
    violation: np.ndarray
    outside: np.ndarray
    runs: int
    fractions: np.ndarray | None = None  # robust: (n, K) share of each family's members that behave
    shares: np.ndarray | None = None  # robust_share: (n, cases, K) share inside the band per case
    cases: list | None = None  # robust_share: the case names
    members: int = 0  # robust: members per family (and case)


def evaluate_candidates(space: Space, u, objective: str = "velocity", settings: Settings = DEFAULT_SETTINGS,
                        penalty: float = 1.0, spread=None, fresh: bool = False) -> Evaluation:
    """Fitness of the points u (n, dim) of the unit cube (see swarm.optimize.space for the
    constraint handling). objective "velocity" (K = 1): V[0, 0]; "contrast": the
    selectivity score of swarm.optimize.contrast; "robust_contrast": the score of
    swarm.optimize.robust on the members of `spread` (a SpreadSpec); "robust_share": the
    smallest share inside the band over the envelope (swarm.optimize.share). `fresh`: a
    robust objective on the re-check's members (other seeds, `spread.recheck` per family)."""
    if objective not in OBJECTIVES:
        raise ValueError(f"objective: must be one of {OBJECTIVES}, got {objective!r}")
    if objective == "robust_contrast":
        return _robust(space, u, settings, penalty, spread, fresh)
    if objective == "robust_share":
        from .share import evaluate_share

        return evaluate_share(space, u, settings, penalty, spread or SpreadSpec(), fresh)
    uc, outside = space.clip(u)
    n, k = uc.shape[0], space.k
    p, viol = space.parameters(space.values(uc))
    violation = viol.sum(axis=1)
    built = violation == 0
    matrix = np.full((n, k, k), np.nan)
    ok = np.zeros(n, bool)
    cand = np.flatnonzero(built)
    runs = 0
    if cand.size:
        fields = [space.field(p, (c, i)) for c in cand for i in range(k)]  # field f = ci * k + i
        sw, wf = pair_layout(k)
        ci = np.repeat(np.arange(cand.size), k * k)
        c_of = cand[ci]
        j_of, i_of = np.tile(sw, cand.size), np.tile(wf, cand.size)
        pop = Population(**{name: p[name][c_of, j_of] for name in PARAMS})
        res = evaluate(pop, fields, (ci * k + i_of).astype(np.int32), settings)
        runs = pop.size
        v = res.velocity.reshape(cand.size, k, k)
        good = (res.status == Status.OK).reshape(cand.size, -1).all(axis=1) & np.isfinite(v).all(axis=(1, 2))
        matrix[cand] = v
        ok[cand] = good
    score = np.full(n, np.nan)
    if ok.any():
        m = matrix[ok]
        score[ok] = m[:, 0, 0] if objective == "velocity" else contrast_score(m)
    fitness = np.where(ok, np.nan_to_num(score, nan=FAIL), FAIL - violation) - penalty * outside
    return Evaluation(fitness, score, matrix, ok, p, violation, outside, runs)


def _robust(space: Space, u, settings: Settings, penalty: float, spread, fresh: bool = False) -> Evaluation:
    """robust_contrast: every candidate's K waveforms x K families x M members in one launch."""
    from .robust import family_fractions, member_params, robust_scores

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
