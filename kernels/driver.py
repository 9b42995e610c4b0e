"""The driver: tries, read from a tableau, towards a target time, as phases of the run's
machine (kernels/machine.py).

`try_begin` begins one try on the active integrator towards its target, never past it nor
past the next kink of the field, and asks the tableau's step (the ESDIRK try of esdirk.py or
the Rosenbrock try of rosenbrock.py: Tableau.kind says which) for its first evaluation;
`try_done` (TRY_DONE) takes the try's outcome into the integrator with the step-size
controller of integrator.py and begins the next try. `integrate` (INTEGRATE) drives tries to
the target and lands on every kink; `advance` (ADVANCE, SAMPLES, SAMPLE_DONE) does the same
for a simulation and writes its samples, each integrated to by controlled steps of its own
from the start of the step that holds it. Every loop is bounded (max_steps steps in all).
With Integrator.track (a steady state's cycles) every accepted step also enters the
variational matrix Y (kernels/periodic.py): `try_done` first hands the last one, with the
Jacobian at its end that the try after it began with, to the steady state's STEP_TRACK
(runs.py), a phase of its own, so that the 2 x 2 matrix exponential it takes shares no
registers with the controller on a GPU. A simulation never tracks.
"""

import warp as wp

from .esdirk import esd_begin, esd_end, esd_newton, esd_stage_done
from .field import FieldTable, field_value, find_piece, piece_value
from .integrator import (LEFT_DOMAIN, MAX_STEPS, NEWTON_FAILURE, OK, ROSENBROCK, STEP_UNDERFLOW, Controls, Integrator,
                         Tableau, accept_factor, reject_factor)
from .machine import (ADVANCE, BEFORE, ESD_BEGIN, ESD_CONVERGED, ESD_END, ESD_EXPLICIT, ESD_NEWTON, INTEGRATE, MAIN,
                      ROS_BEGIN, ROS_END, ROS_STAGE, SAMPLE_DONE, SAMPLES, SIDE, START, STEP_TRACK, TRY_DONE, Work, nowhere,
                      refuse)
from .model import INLINE, Model, in_domain
from .rosenbrock import ros_begin, ros_end, ros_stage

wp.set_module_options({"enable_backward": False})

f64 = wp.float64


@wp.func(**INLINE)
def write_sample(xs: wp.array3d(dtype=f64), k: int, sw: int, x: wp.vec3d):
    """Store (x12, x23, x2) as bead positions (x1, x2, x3) in sample k of swimmer sw."""
    xs[k, sw, 0] = x[2] - x[0]
    xs[k, sw, 1] = x[2]
    xs[k, sw, 2] = x[2] + x[1]


@wp.func(**INLINE)
def target(W: Work, sw: int, a: int) -> f64:
    """The time integrator a integrates to."""
    if a == SIDE:
        return W.rec[sw].t_side
    return W.rec[sw].t_main


@wp.func(**INLINE)
def after_try(W: Work, sw: int, a: int) -> int:
    """The phase after a try of integrator a: the integration goes on (INTEGRATE), or, for a
    simulation's main integrator, the samples inside the step (SAMPLES)."""
    if a == SIDE:
        return INTEGRATE
    return W.rec[sw].main_next


@wp.func(**INLINE)
def try_begin(W: Work, sw: int, f: FieldTable, tab: Tableau, ctl: Controls):
    """One try of the active integrator towards its target: its size, then the Jacobian at
    its start asked for; or a status that stops the integration (too many steps, a step
    below the resolution of t)."""
    a = W.rec[sw].active
    t = W.its[sw, a].t
    if W.its[sw, a].steps >= ctl.max_steps:
        W.its[sw, a].status = MAX_STEPS
        return nowhere(after_try(W, sw, a))  # the integration stops there
    p = find_piece(f, W.its[sw, a].fi, t)
    t_stop = wp.min(target(W, sw, a), p.end)
    remaining = t_stop - t
    dt = W.its[sw, a].dt
    land = int(0)
    if dt >= remaining:
        dt = remaining
        land = 1
    if not (t + dt > t):  # the step is below the resolution of t: cannot advance
        W.its[sw, a].status = STEP_UNDERFLOW
        return nowhere(after_try(W, sw, a))
    W.rec[sw].piece = p.j
    W.rec[sw].origin = p.origin
    W.rec[sw].end = p.end
    W.rec[sw].t_stop = t_stop
    W.rec[sw].dt = dt
    W.rec[sw].land = land
    W.rec[sw].nf = 0
    W.rec[sw].code = OK
    h0 = piece_value(f, p, t)
    W.rec[sw].h0 = h0
    x = W.its[sw, a].x
    if tab.kind == ROSENBROCK:
        return ROS_BEGIN, x[0], x[1], h0 * h0
    return ESD_BEGIN, x[0], x[1], h0 * h0


@wp.func(**INLINE)
def integrate(W: Work, sw: int, f: FieldTable, tab: Tableau, ctl: Controls):
    """integrate_to (INTEGRATE): another try while the active integrator is short of its
    target and has not stopped, else the phase that follows its integration."""
    a = W.rec[sw].active
    if W.its[sw, a].t < target(W, sw, a) and W.its[sw, a].status == OK:
        return try_begin(W, sw, f, tab, ctl)
    if a == SIDE:
        return nowhere(SAMPLE_DONE)
    return nowhere(W.rec[sw].main_done)


@wp.func(**INLINE)
def next_try(W: Work, sw: int, f: FieldTable, tab: Tableau, ctl: Controls):
    """What follows a try: the integration goes on, or (a simulation's main integrator) the
    samples inside the step."""
    phase = after_try(W, sw, W.rec[sw].active)
    if phase == INTEGRATE:
        return integrate(W, sw, f, tab, ctl)
    return nowhere(phase)


@wp.func(**INLINE)
def try_done(W: Work, sw: int, f: FieldTable, tab: Tableau, ctl: Controls):
    """The try's outcome: accepted, it moves the integrator on and proposes the next dt by PI
    control; rejected, it shrinks dt (and gives up with a status below dt_min). Counts one
    step either way. While tracking, the last accepted step enters Y first (STEP_TRACK, which
    comes back here with it done)."""
    a = W.rec[sw].active
    tracking = W.its[sw, a].track != 0
    if tracking and W.its[sw, a].dtp > f64(0.0):
        W.rec[sw].then = TRY_DONE
        return nowhere(STEP_TRACK)
    code = W.rec[sw].code
    en = W.rec[sw].en
    dt = W.rec[sw].dt
    land = W.rec[sw].land != 0
    W.its[sw, a].steps = W.its[sw, a].steps + 1
    W.its[sw, a].rhs_evals = W.its[sw, a].rhs_evals + W.rec[sw].nf
    W.its[sw, a].jac_evals = W.its[sw, a].jac_evals + 1
    if code == OK and en <= f64(1.0):
        fac = accept_factor(en, W.its[sw, a].err_prev, dt, W.its[sw, a].dt_acc, tab, ctl)
        W.its[sw, a].err_prev = wp.max(en, f64(1.0e-4))
        W.its[sw, a].dt_acc = dt
        if land:
            W.its[sw, a].dt_acc = f64(0.0)
        W.its[sw, a].rej_dt = f64(0.0)
        dt_next = dt * fac
        if land and fac >= f64(1.0):  # a step cut short to land keeps the proposed dt
            dt_next = wp.max(dt_next, W.its[sw, a].dt)
        t = W.its[sw, a].t + dt
        if land:
            t = W.rec[sw].t_stop
        W.its[sw, a].t = t
        W.its[sw, a].x = W.rec[sw].xn
        W.its[sw, a].f = W.rec[sw].fn
        W.its[sw, a].dt = wp.min(dt_next, ctl.dt_max)
        if tracking:
            W.its[sw, a].Jp = W.rec[sw].J
            W.its[sw, a].dtp = dt
    else:
        W.its[sw, a].rejected = W.its[sw, a].rejected + 1
        fac = f64(0.25)
        if code != OK:
            W.its[sw, a].last_failure = code
        elif wp.isfinite(en):
            W.its[sw, a].last_failure = STEP_UNDERFLOW
            fac = reject_factor(en, dt, W.its[sw, a].rej_dt, W.its[sw, a].rej_err, tab, ctl)
            W.its[sw, a].rej_dt = dt
            W.its[sw, a].rej_err = en
        else:
            W.its[sw, a].last_failure = NEWTON_FAILURE
        dt_next = dt * fac
        W.its[sw, a].dt = dt_next
        if dt_next < ctl.dt_min:
            W.its[sw, a].status = W.its[sw, a].last_failure
    return next_try(W, sw, f, tab, ctl)


@wp.func(**INLINE)
def start(W: Work, sw: int, x: wp.vec3d, t: f64, f: FieldTable, fi: int, d: Model, ctl: Controls, then: int):
    """The main integrator at (t, x) on field fi, its rates asked for (START), then `then`.
    The first step is ctl.dt0, at most a tenth of the field's own period, so that it depends
    on this swimmer's field only."""
    it = Integrator()
    it.fi = fi
    it.t = t
    it.dt = ctl.dt0
    if f.period[fi] > f64(0.0):
        it.dt = wp.min(it.dt, f.period[fi] / f64(10.0))
    it.x = x
    it.rhs_evals = 1
    it.status = OK
    it.Y = wp.identity(2, dtype=wp.float64)
    if not in_domain(x[0], x[1], d):
        it.status = LEFT_DOMAIN
    W.its[sw, MAIN] = it
    W.rec[sw].model = d
    W.rec[sw].active = MAIN
    W.rec[sw].then = then
    hv = field_value(f, fi, t)
    return START, x[0], x[1], hv * hv


@wp.func(**INLINE)
def started(W: Work, sw: int, rate: wp.vec3d):
    W.its[sw, MAIN].f = rate
    return nowhere(W.rec[sw].then)


@wp.func(**INLINE)
def advance(W: Work, sw: int, f: FieldTable, tab: Tableau, ctl: Controls):
    """A simulation's next try (ADVANCE): while the main integrator is short of its target
    and has not stopped, a try from a copy of its state (BEFORE), then the samples inside the
    step (SAMPLES); else the simulation is done."""
    if W.its[sw, MAIN].t < W.rec[sw].t_main and W.its[sw, MAIN].status == OK:
        W.its[sw, BEFORE] = W.its[sw, MAIN]
        W.rec[sw].active = MAIN
        return try_begin(W, sw, f, tab, ctl)
    return nowhere(W.rec[sw].main_done)


@wp.func(**INLINE)
def samples(W: Work, sw: int, sample_t: wp.array(dtype=f64), xs: wp.array3d(dtype=f64), f: FieldTable, tab: Tableau,
            ctl: Controls):
    """The next sample inside the last step (SAMPLES): one at the step's end is written; one
    inside it is integrated to from the step's start by controlled steps of its own (SIDE,
    counted in the main integrator's steps): it is what integrate_to(sample time) gives, as
    accurate as a step, and the trajectory and its step sizes are the same whatever the
    samples."""
    t = W.its[sw, MAIN].t
    tb = W.its[sw, BEFORE].t
    k = W.rec[sw].sample
    if t > tb and k < sample_t.shape[0]:
        ts = sample_t[k]
        if ts > t:
            return advance(W, sw, f, tab, ctl)
        if ts < t:
            side = W.its[sw, BEFORE]
            side.steps = W.its[sw, MAIN].steps
            side.rhs_evals = W.its[sw, MAIN].rhs_evals
            side.jac_evals = W.its[sw, MAIN].jac_evals
            side.dt = ts - tb
            W.its[sw, SIDE] = side
            W.rec[sw].t_side = ts
            W.rec[sw].active = SIDE
            return nowhere(INTEGRATE)
        write_sample(xs, k, sw, W.its[sw, MAIN].x)
        W.rec[sw].sample = k + 1
        return nowhere(SAMPLES)
    return advance(W, sw, f, tab, ctl)


@wp.func(**INLINE)
def sample_done(W: Work, sw: int, xs: wp.array3d(dtype=f64)):
    """A sample's integration is done (SAMPLE_DONE): its counts go back to the main
    integrator and its state into the sample; a failure stops the simulation."""
    W.its[sw, MAIN].steps = W.its[sw, SIDE].steps
    W.its[sw, MAIN].rhs_evals = W.its[sw, SIDE].rhs_evals
    W.its[sw, MAIN].jac_evals = W.its[sw, SIDE].jac_evals
    W.rec[sw].active = MAIN
    if W.its[sw, SIDE].status != OK:
        W.its[sw, MAIN].status = W.its[sw, SIDE].status
        return nowhere(ADVANCE)
    k = W.rec[sw].sample
    write_sample(xs, k, sw, W.its[sw, SIDE].x)
    W.rec[sw].sample = k + 1
    return nowhere(SAMPLES)


@wp.func(**INLINE)
def resume_try(phase: int, W: Work, sw: int, r: wp.vec3d, J: wp.mat33d, g: wp.vec3d, f: FieldTable, d: Model,
               tab: Tableau, ctl: Controls):
    """The phases of a try and of an integration (level "try" of kernels/phases.py), given the
    evaluation `phase` asked for; any other code is refused (machine.refuse)."""
    if phase == ROS_STAGE:
        return ros_stage(W, sw, r, f, d, tab)
    if phase == ESD_NEWTON:
        return esd_newton(W, sw, r, d, ctl)
    if phase == ESD_EXPLICIT or phase == ESD_CONVERGED:
        return esd_stage_done(W, sw, r, f, d, tab, ctl)
    if phase == ROS_BEGIN:
        return ros_begin(W, sw, J, g, f, d, tab)
    if phase == ESD_BEGIN:
        return esd_begin(W, sw, J, f, d, tab, ctl)
    if phase == ROS_END:
        return ros_end(W, sw, r, tab, ctl)
    if phase == ESD_END:
        return esd_end(W, sw, r, tab, ctl)
    if phase == TRY_DONE:
        return try_done(W, sw, f, tab, ctl)
    if phase == START:
        return started(W, sw, r)
    if phase == INTEGRATE:
        return integrate(W, sw, f, tab, ctl)
    return refuse(W, sw)
