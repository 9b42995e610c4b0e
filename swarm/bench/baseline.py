"""The reference the engine is measured against: scipy's LSODA in a plain Python loop.

This is what a careful user without the engine would write to get the steady-state
velocity of a list of swimmers (SPEC section 3), one swimmer after the other:

- the same model as the engine and as `swarm.model` (SPEC section 1), integrated in the
  same variables (x12, x23, x2), with a scalar right-hand side on Python floats generated
  from the model's one declaration (no numpy inside the RHS: on a 3-component system
  numpy's per-call overhead would dominate). It is checked against `swarm.model.shape_rate`
  by the tests;
- the same tolerance: ``atol = tol`` (1e-6) and ``rtol`` = the smallest value
  ``solve_ivp`` accepts (100 machine epsilons; anything smaller is raised to it with a
  warning). With pair distances of order 10 that rtol adds about 1e-13 to the tolerance,
  so the control is purely absolute, like the engine's ``rtol = 0``. LSODA measures the
  error in a max norm, the engine in an RMS norm over the three components: for the same
  atol LSODA is therefore the (slightly, at most sqrt(3)) stricter of the two, which can
  only make the baseline more accurate and a little slower, never less accurate;
- the same algorithm: start collapsed at t0 = -headstart * P, integrate to t = 0, then
  period by period until max(|dx12|, |dx23|) over one period is below ``tol`` (at most
  ``max_cycles``); velocity = mean bead displacement over the last period / P;
- the field's kinks are stepped onto by integrating piece by piece: every period is
  split at the times of ``field.kinks`` and each piece is its own ``solve_ivp`` call
  started from the end of the previous one, so LSODA never has to discover a corner by
  rejecting steps. On a piece where the field is linear (every piece of a triangle) h(t)
  is evaluated as ``a + b t`` from two host evaluations; otherwise the field is called.

LSODA's Jacobian comes from its own finite differences (three extra RHS calls for a 3x3
system, recomputed only when its Newton iteration slows down).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .. import model
from ..physics import terms
from ..fields import Field
from ..population import Population

#: smallest rtol that scipy.integrate.solve_ivp accepts without raising it
RTOL_MIN = 100 * np.finfo(float).eps


def make_rhs(design: dict, order: int = 6, h_of_t=None):
    """Scalar right-hand side ``f(t, y) -> [dx12/dt, dx23/dt, dx2/dt]`` for one design.

    ``design`` is a dict as from `swarm.model.design_of`; ``h_of_t`` maps t to the field
    (a float). Returns a closure on Python floats around the bulk model's scalar rates,
    generated from the model's declaration (swarm.physics.terms.bulk_shape_rates: forces,
    mobility and 10^6 M F written out term by term, each order's terms weighted 1 or 0)."""
    args = (design["l1"], design["l2"], design["k1"], design["k2"], design["lmax1"], design["lmax2"],
            *model.weights(order).values())
    rates = terms.bulk_shape_rates

    def rhs(t, y):
        x12, x23, _ = y
        h = h_of_t(t)
        return list(rates(x12, x23, h * h, *args))

    return rhs


def field_pieces(field: Field, t0: float, t1: float) -> list[tuple[float, float, tuple | None]]:
    """[(ta, tb, coef), ...] covering [t0, t1], split at the field's kinks.

    On a piece where the field is linear (checked at its midpoint and quarter points)
    ``coef = (a, b)`` with h = a + b t; on any other piece ``coef`` is None and the
    field itself is called."""
    k = np.asarray(field.kinks(t0, t1), dtype=float)
    span = max(abs(t1 - t0), 1.0)
    k = k[(k > t0 + 1e-12 * span) & (k < t1 - 1e-12 * span)]
    edges = [t0, *k.tolist(), t1]
    pieces = []
    for ta, tb in zip(edges[:-1], edges[1:]):
        ts = np.array([ta, 0.75 * ta + 0.25 * tb, 0.5 * (ta + tb), 0.25 * ta + 0.75 * tb, tb])
        hs = np.asarray(field(ts), dtype=float)
        b = (hs[-1] - hs[0]) / (tb - ta)
        a = hs[0] - b * ta
        linear = np.allclose(a + b * ts, hs, rtol=0.0, atol=1e-13)
        pieces.append((float(ta), float(tb), (float(a), float(b)) if linear else None))
    return pieces


def _field_function(field: Field, coef, shift: float):
    """h(t) on one piece shifted by ``shift`` (whole periods): closed form when linear."""
    if coef is None:
        return lambda t: float(field(t))
    a, b = coef
    a = a - b * shift
    return lambda t: a + b * t


@dataclass
class BaselineResult:
    """Per-swimmer results of the LSODA baseline (arrays of length n).

    status: "ok", "not periodic" or "failed: <solver message>"; cycles: periods after the
    headstart; nfev: right-hand-side calls; njev: Jacobian evaluations; steps: accepted
    steps; seconds: wall time of each swimmer."""

    velocity: np.ndarray
    displacement: np.ndarray
    cycles: np.ndarray
    status: list
    nfev: np.ndarray
    seconds: np.ndarray
    period: float
    njev: np.ndarray | None = None
    steps: np.ndarray | None = None


def steady_state_one(design: dict, field: Field, tol: float = 1e-6, hydro_order: int = 6, headstart: float = 0.3,
                     max_cycles: int = 20, rtol: float = RTOL_MIN, method: str = "LSODA", counts: dict | None = None,
                     cycle_tol: float | None = None):
    """Steady state of one swimmer with LSODA (or another ``solve_ivp`` method, e.g. "Radau"):
    (velocity, displacement, cycles, status, nfev); ``counts`` (a dict) receives nfev, njev, steps.
    ``cycle_tol``: the periodicity test (None: ``tol``, as in the engine)."""
    cycle_tol = tol if cycle_tol is None else cycle_tol
    P = float(field.period)
    t0 = -headstart * P
    x = model.collapsed_state(float(field(t0)), **design)
    y = np.array([*model.shape(x), x[1]])
    # the field is periodic: one period's pieces, shifted, serve every cycle
    head = field_pieces(field, t0, 0.0)
    cycle = field_pieces(field, 0.0, P)
    n_ = counts if counts is not None else {}
    n_.update(nfev=0, njev=0, steps=0)

    def run(pieces, shift, y):
        for ta, tb, coef in pieces:
            f = make_rhs(design, hydro_order, _field_function(field, coef, shift))
            sol = solve_ivp(f, (ta + shift, tb + shift), y, method=method, atol=tol, rtol=rtol)
            n_["nfev"] += sol.nfev
            n_["njev"] += sol.njev
            n_["steps"] += sol.t.size - 1
            if not sol.success:
                return None, f"failed: {sol.message}"
            y = sol.y[:, -1]
        return y, "ok"

    y, status = run(head, 0.0, y)
    n, disp, periodic = 0, math.nan, False
    while status == "ok" and n < max_cycles and not periodic:
        y_new, status = run(cycle, n * P, y)
        if status != "ok":
            break
        n += 1
        d = y_new - y
        disp = d[2] + (d[1] - d[0]) / 3.0
        periodic = max(abs(d[0]), abs(d[1])) < cycle_tol
        y = y_new
    if status == "ok" and not periodic:
        status = "not periodic"
    return disp / P, disp, n, status, n_["nfev"]


def steady_state(population: Population, field: Field, tol: float = 1e-6, hydro_order: int = 6, headstart: float = 0.3,
                 max_cycles: int = 20, rtol: float = RTOL_MIN, progress=None, method: str = "LSODA",
                 cycle_tol: float | None = None) -> BaselineResult:
    """LSODA (or ``method``) steady state of every swimmer of ``population``, one after the other.

    ``progress``: optional callable ``progress(i, n)`` called after each swimmer; ``cycle_tol``:
    the periodicity test (None: ``tol``)."""
    if field.period is None:
        raise ValueError(f"field: the baseline needs a periodic field, {field!r} has no period")
    n = population.size
    out = {k: np.zeros(n) for k in ("velocity", "displacement", "seconds")}
    cycles = np.zeros(n, dtype=np.int32)
    nfev, njev, steps = (np.zeros(n, dtype=np.int64) for _ in range(3))
    status = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "rtol too small" if a caller goes below RTOL_MIN
        for i in range(n):
            start = time.perf_counter()
            counts = {}
            v, d, c, s, fe = steady_state_one(model.design_of(population, i), field, tol, hydro_order, headstart,
                                              max_cycles, rtol, method, counts, cycle_tol)
            out["seconds"][i] = time.perf_counter() - start
            out["velocity"][i], out["displacement"][i], cycles[i] = v, d, c
            nfev[i], njev[i], steps[i] = counts["nfev"], counts["njev"], counts["steps"]
            status.append(s)
            if progress is not None:
                progress(i + 1, n)
    return BaselineResult(cycles=cycles, status=status, nfev=nfev, njev=njev, steps=steps, period=float(field.period),
                          **out)
