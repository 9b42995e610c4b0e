"""What the objectives share: one generation's evaluation (`Evaluation`), the engine call that
runs every candidate's swimmers in one launch (`evaluate`), and the K x K runs of the nominal
designs that the velocity and contrast objectives score (`nominal_runs`). Nothing per candidate
in Python beyond building the arrays and the field objects."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..engine import SteadyState, steady_state
from ..fields import Field
from ..population import PARAMS, Population
from ..solve import DEFAULT_SETTINGS, Settings
from ..status import Status
from .contrast import pair_layout
from .space import FAIL, Space


def evaluate(pop: Population, fields: list[Field], field_index=None,
             settings: Settings = DEFAULT_SETTINGS, allow_unsafe: bool = False, start: str = "collapsed"):
    """Steady state of swimmer i under fields[field_index[i]] for every i, in one launch.

    field_index omitted: one field per swimmer. This is the engine's field bank
    (`swarm.steady_state` with a list of fields). allow_unsafe: for the field-error cases of
    a robust objective, which play the candidates' waveforms beyond the limits on purpose.
    start = "rest": instead the orbit each swimmer settles on from rest (swarm.orbits.follow,
    one launch per field; status not periodic where it has not settled), its velocity and
    status the same fields of the result."""
    if start == "rest":
        return _from_rest(pop, list(fields), field_index, settings, allow_unsafe)
    return steady_state(pop, list(fields), settings=settings, field_index=field_index, progress=False,
                        allow_unsafe=allow_unsafe)


def _from_rest(pop: Population, fields: list[Field], field_index, settings: Settings, allow_unsafe: bool):
    """evaluate(start="rest"): the swimmers under each field followed from rest together."""
    from ..orbits import Followed, follow

    fidx = np.arange(pop.size) if field_index is None else np.asarray(field_index)
    out = Followed.start(pop.rest_positions())
    for f in np.unique(fidx):
        sel = np.flatnonzero(fidx == f)
        out.put(sel, follow(pop[sel], fields[f], 0.0, out.x[sel], settings, progress=False, allow_unsafe=allow_unsafe))
    return out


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


def nominal_runs(space: Space, u, settings: Settings, penalty: float, score_of, start: str = "collapsed") -> Evaluation:
    """Every candidate's K x K (swimmer, waveform) runs of its nominal designs in one engine
    launch, scored by score_of(V) -> (c,) of the matrices V (c, K, K) of the candidates that
    built and ran well (swimmer j under waveform i at V[., i, j]); the points u (n, dim) of the
    unit cube, constraints and penalty as swarm.optimize.space describes; start: the orbit
    scored, "collapsed" (the steady state) or "rest" (see evaluate)."""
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
        res = evaluate(pop, fields, (ci * k + i_of).astype(np.int32), settings, start=start)
        runs = pop.size
        v = res.velocity.reshape(cand.size, k, k)
        good = (res.status == Status.OK).reshape(cand.size, -1).all(axis=1) & np.isfinite(v).all(axis=(1, 2))
        matrix[cand] = v
        ok[cand] = good
    score = np.full(n, np.nan)
    if ok.any():
        m = matrix[ok]
        score[ok] = score_of(m)
    fitness = np.where(ok, np.nan_to_num(score, nan=FAIL), FAIL - violation) - penalty * outside
    return Evaluation(fitness, score, matrix, ok, p, violation, outside, runs)
