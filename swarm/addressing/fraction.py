"""The fraction criterion: a schedule that puts the largest possible share of every targeted
family's members inside the band, as a mixed-integer linear program over the members
(scipy.optimize.milp).

Data as in swarm.addressing.planner, one row r per member (D_rj: displacement per cycle of
member r under waveform j; T_r, b_r: its family's target and band; G(r): its family).
Variables: n_j >= 0 whole periods, y_j in {0, 1} waveform used, z_r in {0, 1} "member r
lands inside the band", f in [0, 1] the smallest family fraction. With the big-M bound
M_r = sum_j |D_rj| N_j + |T_r| + b_r (N_j = max_periods), so that z_r = 0 frees the row:

    stage 1   maximize  f
              subject to  sum_j D_rj n_j + M_r z_r <= T_r + mu b_r + M_r        every member r
                          sum_j D_rj n_j - M_r z_r >= T_r - mu b_r - M_r
                          f <= (1 / |G|) sum_{r in G} z_r                       every family G
                          y_j <= n_j <= N_j y_j,   1 <= sum_j y_j <= S

    stage 2   minimize  sum_j P_j n_j + sigma sum_j y_j
              subject to  the same, with sum_{r in G} z_r >= ceil(f* |G|) for every family

Stage 1 also charges a tiny multiple of the time; its dual bound gives a proven upper bound
of f (Plan.upper), also when the solver stops at its time limit. When not one member of some family fits
(f* = 0), stage 1 maximizes the summed family shares instead, so that an unreachable
request still ends at the best point for the other families (and stage 2 keeps those
counts).
Re-planning on simulated members uses the same program on the segments of the simulated
schedule with their measured in-context rates and the achieved displacement A_r (see
planner.adjust): T_r is replaced by T_r - A_r + sum_k D_rk n_k^old and n_k >= 1.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import Bounds, LinearConstraint

from .milp import milp
from .planner import Plan, _link


def family_index(labels) -> tuple[list[str], np.ndarray]:
    """(family names in order of appearance, family index of every row)."""
    names = list(dict.fromkeys(labels))
    return names, np.array([names.index(lab) for lab in labels], int)


def fractions_of(values, T, b, fam: np.ndarray, k: int) -> np.ndarray:
    """Per family the share of rows with |value - T| <= b (a NaN value is outside)."""
    inside = np.abs(np.asarray(values, float) - T) <= b
    return np.array([float(np.mean(inside[fam == g])) if np.any(fam == g) else 0.0 for g in range(k)])


def solve_fraction(D, T, b, periods, usable, labels, *, max_periods: int = 500, max_segments: int | None = None,
                   switch_cost: float = 0.0, margin: float = 1.0, min_periods=0,
                   time_limit: float = 60.0) -> Plan | None:
    """The plan with the largest smallest family fraction inside margin * band, then the
    shortest such plan (module docstring). Returns None when the solver finds nothing
    (e.g. no usable waveform); Plan.fractions holds the model's fraction per family."""
    D, T, b, P = (np.asarray(a, float) for a in (D, T, b, periods))
    r, w = D.shape
    names, fam = family_index(labels)
    k = len(names)
    # a member without a periodic state under waveform j (NaN) cannot count once j is used:
    # z_r + y_j <= 1 for those pairs; a waveform is unusable only if no member has a value
    ok = np.asarray(usable, bool) & np.any(np.isfinite(D), axis=0)
    if not ok.any():
        return None
    nmax = np.where(ok, max_periods, 0).astype(float)
    nmin = np.minimum(np.broadcast_to(np.asarray(min_periods, float), (w,)), nmax)
    Dz = np.nan_to_num(D)
    band = margin * b - 1e-9 * (1.0 + np.abs(T))
    M = np.abs(Dz) @ nmax + np.abs(T) + band + 1.0
    size = np.bincount(fam, minlength=k).astype(float)
    # variables [n (w), y (w), z (r), f (1)]
    nv = 2 * w + r + 1
    zw, I = np.zeros((r, w)), np.diag(M)
    cons = [LinearConstraint(np.hstack([Dz, zw, I, np.zeros((r, 1))]), -np.inf, T + band + M),
            LinearConstraint(np.hstack([Dz, zw, -I, np.zeros((r, 1))]), T - band - M, np.inf)]
    share = np.zeros((k, r))
    share[fam, np.arange(r)] = -1.0 / size[fam]
    cons.append(LinearConstraint(np.hstack([np.zeros((k, 2 * w)), share, np.ones((k, 1))]), -np.inf, 0.0))
    cons += _link(w, nmax, max_segments or w, extra=r + 1)
    bad_r, bad_j = np.nonzero(~np.isfinite(D) & ok[None, :])
    if bad_r.size:
        A = np.zeros((bad_r.size, nv))
        A[np.arange(bad_r.size), w + bad_j] = 1.0
        A[np.arange(bad_r.size), 2 * w + bad_r] = 1.0
        cons.append(LinearConstraint(A, -np.inf, 1.0))
    integ = np.concatenate([np.ones(2 * w + r), [0.0]])
    lb = np.concatenate([nmin, (nmin > 0).astype(float), np.zeros(r + 1)])
    ub = np.concatenate([nmax, ok.astype(float), np.ones(r + 1)])
    time_c = np.concatenate([P, np.full(w, switch_cost), np.zeros(r + 1)])
    eps = 0.25 / (size.max() * max(1.0, float(time_c[:2 * w] @ ub[:2 * w])))
    c1 = eps * time_c
    c1[-1] = -1.0
    opts = {"time_limit": time_limit}
    # members exactly on a band edge are degenerate for the solver's tolerances; the data
    # of real designs (simulated displacements) are not. HiGHS's presolve can stall on these
    # big-M programs far beyond its time limit (design-paper-spread's feasibility bound: over ten
    # minutes in presolve where the solve without it takes seconds), so the first solve goes without
    res = milp(c1, integrality=integ, bounds=Bounds(lb, ub), constraints=cons, options={**opts, "presolve": False})
    if res.x is None:
        return None
    # HiGHS's presolve can declare a wrong optimum on these big-M programs (seen on small
    # and on nearly diagonal cases): when the plan for the family means does better, solve
    # again without it
    hint = _means_plan(Dz, T, b, P, ok, fam, k, nmax, nmin, max_segments or w)
    if hint is not None and min(fractions_of(Dz @ hint, T, band, fam, k)) > res.x[-1] + 1e-9:
        res = milp(c1, integrality=integ, bounds=Bounds(lb, ub), constraints=cons,
                   options={**opts, "presolve": False})
    # a proven upper bound of f: objective eps time - f >= the solver's dual bound
    dual = getattr(res, "mip_dual_bound", None)
    upper = 1.0 if dual is None or not np.isfinite(dual) else float(min(1.0, 0.25 / size.max() - dual))
    keep = res.x[-1] < 0.5 / size.max()
    if keep:
        # no member of some family fits: then the summed shares of the others decide
        c1[2 * w:2 * w + r] = -1.0 / size[fam]
        c1[-1] = 0.0
        res = milp(c1, integrality=integ, bounds=Bounds(lb, ub), constraints=cons, options=opts)
    z = np.round(res.x[2 * w:2 * w + r])
    floor = np.zeros((k, nv))
    floor[fam, 2 * w + np.arange(r)] = 1.0
    count = np.bincount(fam, weights=z, minlength=k)
    fstar = float(np.min(count / size))
    need = count if keep else np.ceil(fstar * size - 1e-9)
    res2 = milp(time_c, integrality=integ, bounds=Bounds(lb, ub),
                constraints=cons + [LinearConstraint(floor, need, np.inf)], options=opts)
    x = res2.x if res2.x is not None else res.x
    n = np.round(x[:w]).astype(int)
    pred = np.where(np.any(~np.isfinite(D[:, n > 0]), axis=1), np.nan, Dz @ n)  # NaN: no periodic state
    frac = fractions_of(pred, T, margin * b, fam, k)
    plan = Plan(n, pred, True, float(P @ n), margin, optimal=res.status == 0 and res2.status == 0)
    plan.fractions = dict(zip(names, map(float, frac)))
    plan.upper = upper
    return plan


def _means_plan(D, T, b, P, ok, fam, k, nmax, nmin, smax) -> np.ndarray | None:
    """Periods that bring every family's mean displacement inside its band (a check on the
    solver, see solve_fraction), or None."""
    from .planner import solve

    G = np.array([D[fam == g].mean(axis=0) for g in range(k)])
    Tg = np.array([T[fam == g][0] for g in range(k)])
    bg = np.array([b[fam == g][0] for g in range(k)])
    p = solve(G, Tg, bg, P, ok, max_periods=int(max(nmax.max(), 1)), max_segments=smax, min_periods=nmin)
    return None if p is None else p.counts


def plan_fraction(D, T, b, periods, keys, labels, fraction: float, *, max_periods: int = 500,
                  max_segments: int | None = None, switch_cost: float | None = None, margin: float = 0.5,
                  min_periods=0) -> Plan:
    """The best fraction plan over the library, split by schedule key (dbdt, clip) as in
    planner.plan: inside margin * band first, else the full band; the largest smallest
    fraction wins, then the shortest. `feasible` when every family reaches `fraction`."""
    P = np.asarray(periods, float)
    parts = sorted({k for k in keys if k is not None})
    fam = family_index(labels)[1]
    best, best_key = None, None
    for mu in dict.fromkeys((margin, 1.0)):
        # the narrower band first: its plan centres the members; it is kept when it meets
        # the requested share of the full band
        best, best_key = None, None
        for key in parts:
            m = np.array([k == key for k in keys])
            sc = float(np.mean(P[m]) / 2) if switch_cost is None else switch_cost
            p = solve_fraction(D, T, b, P, m, labels, max_periods=max_periods, max_segments=max_segments,
                               switch_cost=sc, margin=mu, min_periods=min_periods)
            if p is None:
                continue
            p.fractions = dict(zip(p.fractions, fractions_of(p.predicted, T, b, fam, len(p.fractions))))
            score = (min(p.fractions.values()), -(p.model_time + sc * p.used.size))
            if best is None or score > best_key:
                best, best_key = p, score
        if best is not None and min(best.fractions.values()) >= fraction:
            break
    if best is None:
        raise RuntimeError("fraction plan: no usable triangle waveform in the library")
    best.feasible = min(best.fractions.values()) >= fraction
    return best
