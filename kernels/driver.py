"""The driver: steps, read from a tableau, towards a target time.

`try_step` takes one try with the tableau's step (the ESDIRK step of esdirk.py or the
Rosenbrock step of rosenbrock.py: Tableau.kind says which) and the step-size controller of
integrator.py; `integrate_to` drives tries to a target time and lands on every kink of the
field; `advance` does the same and writes samples, each integrated to by controlled steps
of its own from the start of the step that holds it. Every loop is bounded (max_steps
steps in all). With Integrator.track the accepted steps also carry the variational matrix
Y (kernels/periodic.py).
"""

import warp as wp

from .esdirk import esdirk_step
from .field import FieldTable, field_value, find_piece
from .integrator import (LEFT_DOMAIN, MAX_STEPS, NEWTON_FAILURE, OK, ROSENBROCK, STEP_UNDERFLOW, Controls, Integrator,
                         Tableau, accept_factor, reject_factor)
from .model import Design, in_domain, shape_rate
from .periodic import track_step
from .rosenbrock import rosenbrock_step

wp.set_module_options({"enable_backward": False})

f64 = wp.float64


@wp.func
def write_sample(xs: wp.array3d(dtype=f64), k: int, sw: int, x: wp.vec3d):
    """Store (x12, x23, x2) as bead positions (x1, x2, x3) in sample k of swimmer sw."""
    xs[k, sw, 0] = x[2] - x[0]
    xs[k, sw, 1] = x[2]
    xs[k, sw, 2] = x[2] + x[1]


@wp.func
def try_step(it: Integrator, t_end: f64, f: FieldTable, d: Design, tab: Tableau, ctl: Controls) -> Integrator:
    """One try towards t_end (never past it, nor past the next kink): accepted, it moves
    the integrator on and proposes the next dt by PI control; rejected, it shrinks dt (and
    gives up with a status below dt_min). Counts one step either way."""
    if it.steps >= ctl.max_steps:
        it.status = MAX_STEPS
        return it
    p = find_piece(f, it.fi, it.t)
    t_stop = wp.min(t_end, p.end)
    remaining = t_stop - it.t
    dt = it.dt
    land = bool(False)
    if dt >= remaining:
        dt = remaining
        land = True
    if not (it.t + dt > it.t):  # the step is below the resolution of t: cannot advance
        it.status = STEP_UNDERFLOW
        return it
    code = int(OK)
    xn = wp.vec3d()
    fn = wp.vec3d()
    en = f64(0.0)
    nf = int(0)
    J = wp.mat22d()
    if tab.kind == ROSENBROCK:
        code, xn, fn, en, nf, J = rosenbrock_step(it, dt, f, p, d, tab, ctl)
    else:
        code, xn, fn, en, nf, J = esdirk_step(it, dt, f, p, d, tab, ctl)
    it.steps = it.steps + 1
    it.rhs_evals = it.rhs_evals + nf
    it.jac_evals = it.jac_evals + 1
    if it.track != 0:
        it = track_step(it, J)  # J at it.t is the end of the last accepted step
    if code == OK and en <= f64(1.0):
        fac = accept_factor(en, it.err_prev, dt, it.dt_acc, tab, ctl)
        it.err_prev = wp.max(en, f64(1.0e-4))
        it.dt_acc = dt
        if land:
            it.dt_acc = f64(0.0)
        it.rej_dt = f64(0.0)
        dt_next = dt * fac
        if land and fac >= f64(1.0):  # a step cut short to land keeps the proposed dt
            dt_next = wp.max(dt_next, it.dt)
        it.t = it.t + dt
        if land:
            it.t = t_stop
        it.x = xn
        it.f = fn
        it.dt = wp.min(dt_next, ctl.dt_max)
        if it.track != 0:
            it.Jp = J
            it.dtp = dt
    else:
        it.rejected = it.rejected + 1
        fac = f64(0.25)
        if code != OK:
            it.last_failure = code
        elif wp.isfinite(en):
            it.last_failure = STEP_UNDERFLOW
            fac = reject_factor(en, dt, it.rej_dt, it.rej_err, tab, ctl)
            it.rej_dt = dt
            it.rej_err = en
        else:
            it.last_failure = NEWTON_FAILURE
        it.dt = dt * fac
        if it.dt < ctl.dt_min:
            it.status = it.last_failure
    return it


@wp.func
def integrate_to(it: Integrator, t_end: f64, f: FieldTable, d: Design, tab: Tableau, ctl: Controls) -> Integrator:
    """Integrate to t_end exactly, landing on every kink of the field (at most max_steps
    steps in all)."""
    while it.t < t_end and it.status == OK:
        it = try_step(it, t_end, f, d, tab, ctl)
    return it


@wp.func
def advance(it: Integrator, t_end: f64, f: FieldTable, d: Design, tab: Tableau, ctl: Controls,
            sample_t: wp.array(dtype=f64), xs: wp.array3d(dtype=f64), k: int, sw: int):
    """integrate_to(t_end), writing samples k.. (times sample_t, positions xs) on the way. A sample inside an accepted
    step is integrated to from the step's start by controlled steps of its own (counted in
    it.steps): it is what integrate_to(sample time) gives, as accurate as a step, and the
    trajectory and its step sizes are the same whatever the samples."""
    while it.t < t_end and it.status == OK:
        before = it
        it = try_step(it, t_end, f, d, tab, ctl)
        while it.t > before.t and k < sample_t.shape[0]:
            ts = sample_t[k]
            if ts > it.t:
                break
            x = it.x
            if ts < it.t:
                side = before
                side.steps = it.steps
                side.rhs_evals = it.rhs_evals
                side.jac_evals = it.jac_evals
                side.dt = ts - before.t
                side = integrate_to(side, ts, f, d, tab, ctl)
                it.steps = side.steps
                it.rhs_evals = side.rhs_evals
                it.jac_evals = side.jac_evals
                if side.status != OK:
                    it.status = side.status
                    break
                x = side.x
            write_sample(xs, k, sw, x)
            k = k + 1
    return it, k


@wp.func
def start(x: wp.vec3d, t: f64, f: FieldTable, fi: int, d: Design, ctl: Controls) -> Integrator:
    """An integrator at (t, x) on field fi. The first step is ctl.dt0, at most a tenth of
    the field's own period, so that it depends on this swimmer's field only."""
    it = Integrator()
    it.fi = fi
    it.t = t
    it.dt = ctl.dt0
    if f.period[fi] > f64(0.0):
        it.dt = wp.min(it.dt, f.period[fi] / f64(10.0))
    it.x = x
    hv = field_value(f, fi, t)
    it.f = shape_rate(x[0], x[1], hv * hv, d, ctl.order)
    it.rhs_evals = 1
    it.status = OK
    it.Y = wp.identity(2, dtype=wp.float64)
    if not in_domain(x[0], x[1], d):
        it.status = LEFT_DOMAIN
    return it
