"""The robust share objective (`objective = "robust_share"`): the smallest share, over the
families and over the cases of the uncertainty envelope, of manufactured members that land
inside their band: what a fraction design's stress certificate checks, scored at steady state.

Each family j is represented by M members per case. The members are drawn from the
uncertainty (the scenario's [uncertainty], else the l and c of [optimize.spread]) as changed by
each steady-state case of the default stress set (`swarm.addressing.stress.default_cases`
without the second play: as designed, the envelope's larger spreads, shared draws, a bead-gap
spread, the field amplitude and slew errors). The draws are the same for every candidate of
the search (common random numbers: two candidates differ by their designs, not by their luck).
V[c, i, j, m] is the steady velocity of member m of family j under waveform i in case c.

The durations are the plan a fraction design starts from: T solves

    sum_i Vref[i, j] T_i = D_j            for every family j

with Vref the median of V over the members of all cases and D the design targets, rounded to
whole periods of each waveform (at least one), as a schedule plays them. Member m of family j
then moves d = sum_i V[c, i, j, m] T_i and is inside when |d - D_j| <= band |D_j|.

    share[c, j] = the mean over m of inside (a member with a failed run is outside)
    score       = min over c and j of share[c, j]
    fitness     = score + (TIE / M) min over c and j of soft[c, j]

soft is the share with a smooth inside (a logistic in the distance to the band's edge), so the
search sees progress between two steps 1/M of the score; TIE < 1 keeps the order of the
scores. A plan without positive durations scores 0. The transients (the ramp from rest, the
switch between waveforms, a second play) are left to `swarm design`, whose planner and
certificate simulate the schedule."""

from __future__ import annotations

import numpy as np

from ..physics.diffusion import centre_diffusion
from ..status import Status

TIE = 0.5  # weight of the smooth share, in units of one member's step of the score
SOFT_WIDTH = 0.25  # logistic width of the smooth inside, in units of the band


def steady_cases(spread):
    """The stress cases that a steady state can judge (spread: swarm.optimize.robust.SpreadSpec):
    every default case but the second play and the temperature's (the members are scored under
    the [environment]'s noise in every case), the wall height's on a wall."""
    from ..addressing.stress import default_cases

    return [c for c in default_cases(spread.uncertainty, walled=bool(np.isfinite(spread.height))) if c.play == 1]


NOISE_STREAM = 977  # second seed word of the members' noise draws (robust_share under thermal noise)


def noise_draws(spread, shape, fresh: bool = False) -> np.ndarray:
    """The members' standard normal noise draws (Q, K, M), the same for every candidate
    (common random numbers); `fresh`: the re-check's."""
    return np.random.default_rng([spread.seed_of(0, fresh), NOISE_STREAM]).standard_normal(shape)


def case_factors(spread, k: int, fresh: bool = False) -> tuple[list, list[int], list[dict]]:
    """(cases, member set of each case, member sets): a member set is {parameter: (K, M)
    factors 1 + s z} drawn for the cases that share their members (family j with seed
    seed + j; `fresh`: the re-check's seeds)."""
    u = spread.uncertainty
    cases = steady_cases(spread)
    keys, sets, index = [], [], []
    for c in cases:
        if c.members_key not in keys:
            adj = c.adjust(u)
            draws = [adj.draw(spread.seed_of(j, fresh), spread.size(fresh)) for j in range(k)]
            names = sorted({p for d in draws for p in d})
            sets.append({p: np.stack([d[p] for d in draws]) for p in names})
            keys.append(c.members_key)
        index.append(keys.index(c.members_key))
    return cases, index, sets


def plan_durations(vref: np.ndarray, targets: np.ndarray, periods: np.ndarray | None = None) -> np.ndarray:
    """T (n, K) with sum_i vref[n, i, j] T[n, i] = targets[j], rounded to whole periods (n, K)
    when given (at least one); nan where there is no plan with positive durations."""
    n, k, _ = vref.shape
    T = np.full((n, k), np.nan)
    for c in range(n):
        a = vref[c].T
        if not np.isfinite(a).all():
            continue
        try:
            t = np.linalg.solve(a, targets)
        except np.linalg.LinAlgError:
            continue
        if np.all(t > 0) and np.all(np.isfinite(t)):
            T[c] = t if periods is None else np.maximum(1.0, np.round(t / periods[c])) * periods[c]
    return T


def share_scores(V: np.ndarray, ok: np.ndarray, targets, band: float, periods: np.ndarray | None = None,
                 noise: np.ndarray | None = None) -> dict:
    """Shares of velocities V (n, Q, K, K, M) [candidate, case, waveform i, family j, member]
    with run statuses ok (same shape), the waveforms' periods (n, K) (None: durations not
    rounded), module docstring: {"score" (n,), "fitness" (n,) before penalties, "shares"
    (n, Q, K), "vref" (n, K, K), "durations" (n, K)}. noise (n, Q, K, M): under thermal noise
    each member's sqrt(2 D) xi (D its centre's diffusion, xi its draw): its displacement gains
    sqrt(2 D t) xi over the plan's duration t."""
    n, q, k, _, m = V.shape
    D = np.asarray(targets, float)
    Vm = np.where(ok, V, np.nan)
    vref = np.nanmedian(Vm.transpose(0, 2, 3, 1, 4).reshape(n, k, k, q * m), axis=-1)
    T = plan_durations(vref, D, periods)
    planned = np.isfinite(T).all(axis=1)
    d = np.einsum("ncijm,ni->ncjm", np.where(ok, V, 0.0), np.nan_to_num(T))
    if noise is not None:
        d = d + noise * np.sqrt(np.nan_to_num(T).sum(axis=1))[:, None, None, None]
    member_ok = ok.all(axis=2)  # (n, Q, K, M): every run of the member ended well
    miss = np.abs(d - D[None, None, :, None]) / np.abs(D)[None, None, :, None]
    inside = member_ok & (miss <= band)
    soft = member_ok / (1.0 + np.exp(np.clip((miss - band) / (SOFT_WIDTH * band), -50, 50)))
    shares = np.where(planned[:, None, None], inside.mean(axis=-1), 0.0)
    soft_min = np.where(planned, soft.mean(axis=-1).min(axis=(1, 2)), 0.0)
    score = shares.min(axis=(1, 2))
    return {"score": score, "fitness": score + TIE / m * soft_min, "shares": shares, "vref": vref,
            "durations": T}


def evaluate_share(space, u, settings, penalty: float, spread, fresh: bool = False):
    """robust_share: every candidate's cases x K waveforms x K families x M members in one
    engine launch (swarm.optimize.objective.evaluate_candidates)."""
    from ..addressing.verify import NOMINAL, played
    from ..population import Population
    from .evaluation import Evaluation, evaluate
    from .space import FAIL
    from .robust import member_params

    uc, outside = space.clip(u)
    n, k = uc.shape[0], space.k
    p, viol = space.parameters(space.values(uc))
    violation = viol.sum(axis=1)
    cand = np.flatnonzero(violation == 0)
    cases, set_of, sets = case_factors(spread, k, fresh)
    mm, nq = spread.size(fresh), len(cases)
    matrix, fractions = np.full((n, k, k), np.nan), np.full((n, k), np.nan)
    shares = np.full((n, nq, k), np.nan)
    score, fitness = np.full(n, np.nan), np.full(n, np.nan)
    ok = np.zeros(n, bool)
    runs = 0
    if cand.size:
        pc = {name: a[cand] for name, a in p.items()}
        if np.isfinite(spread.height):  # the candidates on the [environment]'s wall
            pc["height"] = np.full(pc["l1"].shape, spread.height)
        members = [member_params(pc, f, mm) for f in sets]  # per member set {name: (c, K, M)}
        fkeys = list(dict.fromkeys(c.coils for c in cases))
        waves = [[space.field(pc, (c, i)) for i in range(k)] for c in range(cand.size)]
        periods = np.array([[w.period for w in row] for row in waves])
        fields = [played(w, *key) for row in waves for key in fkeys for w in row]  # (candidate, coils, waveform)
        # run order (candidate, case, waveform i, family j, member m)
        c_of, q_of, i_of, j_of, m_of = (a.ravel() for a in np.meshgrid(
            np.arange(cand.size), np.arange(nq), np.arange(k), np.arange(k), np.arange(mm), indexing="ij"))
        s_of = np.asarray(set_of)[q_of]
        fk_of = np.asarray([fkeys.index(c.coils) for c in cases])[q_of]
        names = tuple(members[0])  # the design's and the laboratory's parameters
        stacked = {name: np.stack([ms[name] for ms in members], axis=1) for name in names}  # (c, S, K, M)
        params = {name: stacked[name][c_of, s_of, j_of, m_of] for name in names}
        params["height"] = params["height"] + np.asarray([c.height for c in cases])[q_of]  # the wall's cases
        pop = Population(**params)
        res = evaluate(pop, fields, ((c_of * len(fkeys) + fk_of) * k + i_of).astype(np.int32), settings,
                       allow_unsafe=fkeys != [NOMINAL])
        runs = pop.size
        shape = (cand.size, nq, k, k, mm)
        V = res.velocity.reshape(shape)
        good = (res.status == Status.OK).reshape(shape) & np.isfinite(V)
        noise = None
        if spread.kT > 0:  # every member's noise, from its design (the first waveform's run of it)
            first = (i_of == 0)
            sd = np.sqrt(2 * centre_diffusion(params["l1"][first], params["l2"][first], spread.kT,
                                              params["height"][first], settings.order))  # sqrt(2 D)
            noise = sd.reshape(cand.size, nq, k, mm) * noise_draws(spread, (nq, k, mm), fresh)[None]
        s = share_scores(V, good, spread.design_targets(k), spread.band, periods, noise)
        score[cand], fitness[cand] = s["score"], s["fitness"]
        shares[cand] = s["shares"]
        fractions[cand] = s["shares"].min(axis=1)
        matrix[cand] = s["vref"]
        ok[cand] = True
    fit = np.where(ok, np.nan_to_num(fitness, nan=FAIL), FAIL - violation) - penalty * outside
    return Evaluation(fit, score, matrix, ok, p, violation, outside, runs, fractions, shares=shares,
                      cases=[c.name for c in cases], members=mm)
