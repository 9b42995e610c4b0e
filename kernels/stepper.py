"""One generic stepper that reads its method from a tableau: (E)SDIRK steps here, Rosenbrock
steps in rosenbrock.py (Tableau.kind says which; the step-size control, kink landing and
samples are shared).

A step of size dt solves each implicit stage z = base + dt a_ii f(z) for the shape
(x12, x23) by simplified Newton: one iteration matrix (I - dt gamma J)^-1 per step from the
analytic Jacobian J at the step's start (the rates do not depend on x2, so x2 follows by
quadrature), every iterate kept inside the FENE domain by damping, stopped by the
estimated remaining correction. The error is estimated with the tableau's embedded
weights. `integrate_to` drives steps to a target time under a PI step-size controller
(Gustafsson) and lands on every kink of the field; `advance` does the same and writes
samples, each integrated to by controlled steps of its own from the start of the step
that holds it. Every loop is bounded (max_steps steps, max_newton iterations).
"""

import warp as wp

from .field import FieldTable, Piece, field_value, find_piece, piece_value
from .model import Design, in_domain, shape_rate, shape_rate_jacobian
from .periodic import step_sensitivity
from .structs import Samples

wp.set_module_options({"enable_backward": False})

f64 = wp.float64
MAX_STAGES = 8
Stages = wp.types.matrix(shape=(MAX_STAGES, 3), dtype=wp.float64)

# statuses (mirrored by swarm.status.Status)
OK = wp.constant(0)
MAX_STEPS = wp.constant(1)
STEP_UNDERFLOW = wp.constant(2)
NEWTON_FAILURE = wp.constant(3)
LEFT_DOMAIN = wp.constant(4)
NOT_PERIODIC = wp.constant(5)
NONFINITE = wp.constant(6)

FAC_LAYER = wp.constant(wp.float64(0.01))  # step-size cut on a second rejection whose error did not fall

# method kinds (Tableau.kind)
ESDIRK = wp.constant(0)
ROSENBROCK = wp.constant(1)


@wp.struct
class Tableau:
    a: wp.array2d(dtype=wp.float64)  # stage matrix, diagonal included
    pred: wp.array2d(dtype=wp.float64)  # stage predictors (strictly lower)
    b: wp.array(dtype=wp.float64)  # solution weights
    e: wp.array(dtype=wp.float64)  # error weights b - b_embedded
    c: wp.array(dtype=wp.float64)  # stage times
    stages: wp.int32
    gamma: wp.float64  # the common diagonal of the implicit stages
    exponent: wp.float64  # 1 / (embedded order + 1)
    kind: wp.int32  # ESDIRK or ROSENBROCK: which step function reads this tableau
    C: wp.array2d(dtype=wp.float64)  # Rosenbrock only: stage couplings (transformed form)
    d: wp.array(dtype=wp.float64)  # Rosenbrock only: weights of the time derivative


@wp.struct
class Controls:
    atol: wp.float64
    rtol: wp.float64
    safety: wp.float64
    fac_min: wp.float64
    fac_max: wp.float64
    dt0: wp.float64  # first step (at most a tenth of the swimmer's field period)
    dt_min: wp.float64
    dt_max: wp.float64
    newton_tol: wp.float64
    beta1: wp.float64  # PI control: dt *= safety err^(-beta1/k) err_prev^(beta2/k), k = q + 1
    beta2: wp.float64
    max_newton: wp.int32
    max_steps: wp.int32
    order: wp.int32  # hydrodynamic expansion order


@wp.struct
class Integrator:
    t: wp.float64
    dt: wp.float64  # next step size to try
    x: wp.vec3d  # (x12, x23, x2)
    f: wp.vec3d  # rates at x (first stage of the next step)
    fi: wp.int32  # index of this swimmer's field in the field bank
    err_prev: wp.float64  # error norm of the last accepted step (PI control)
    dt_acc: wp.float64  # its size when it was a full (not a landing) step, else 0 (predictive control)
    rej_dt: wp.float64  # size and error of the last rejected try at this t (0: none)
    rej_err: wp.float64
    steps: wp.int32
    rejected: wp.int32
    status: wp.int32
    last_failure: wp.int32
    rhs_evals: wp.int32  # evaluations of the rates (Jacobian evaluations count separately)
    jac_evals: wp.int32
    track: wp.int32  # 1: accepted steps update Y, the variational matrix of the shape
    Y: wp.mat22d  # d(x12, x23) / d(x12, x23) at the last reset (kernels/periodic.py)
    Jp: wp.mat22d  # shape Jacobian at the start of the last accepted step, and its size,
    dtp: wp.float64  # not yet in Y (0: none): it enters with the Jacobian at the step's end


@wp.func
def scaled_rms(v: wp.vec3d, x: wp.vec3d, y: wp.vec3d, ctl: Controls) -> f64:
    s = f64(0.0)
    for i in range(3):
        w = ctl.atol + ctl.rtol * wp.max(wp.abs(x[i]), wp.abs(y[i]))
        s = s + (v[i] / w) * (v[i] / w)
    return wp.sqrt(s / f64(3.0))


@wp.func
def stage_sum(K: Stages, w: wp.array2d(dtype=wp.float64), i: int) -> wp.vec3d:
    s = wp.vec3d()
    for j in range(i):
        s = s + w[i, j] * K[j]
    return s


@wp.func
def solve_stage(base: wp.vec3d, z0: wp.vec3d, dtg: f64, h2: f64, Ainv: wp.mat22d, d: Design, ctl: Controls):
    """Simplified Newton for z = base + dtg f(z) on the shape with the step's iteration
    matrix Ainv = (I - dtg J)^-1 (h2: the field squared at the stage); returns (code, rates
    at z, rate evaluations)."""
    z = wp.vec2d(z0[0], z0[1])
    prev = f64(0.0)
    for it in range(ctl.max_newton):
        rate = shape_rate(z[0], z[1], h2, d, ctl.order)
        G = z - wp.vec2d(base[0], base[1]) - dtg * wp.vec2d(rate[0], rate[1])
        dz = -(Ainv * G)
        lam = f64(1.0)
        zn = z + dz
        k = int(0)
        while not in_domain(zn[0], zn[1], d) and k < 10:
            lam = lam * f64(0.5)
            zn = z + lam * dz
            k = k + 1
        if not in_domain(zn[0], zn[1], d):
            return LEFT_DOMAIN, wp.vec3d(), it + 1
        z = zn
        w0 = ctl.atol + ctl.rtol * wp.abs(z[0])
        w1 = ctl.atol + ctl.rtol * wp.abs(z[1])
        norm = wp.sqrt(f64(0.5) * ((dz[0] / w0) * (dz[0] / w0) + (dz[1] / w1) * (dz[1] / w1)))
        if not wp.isfinite(norm):
            return NEWTON_FAILURE, wp.vec3d(), it + 1
        eta = norm
        if it > 0:
            theta = norm / prev
            if theta >= f64(0.99):
                return NEWTON_FAILURE, wp.vec3d(), it + 1
            eta = theta / (f64(1.0) - theta) * norm
        if (eta < ctl.newton_tol or norm < f64(1.0e-3) * ctl.newton_tol) and lam == f64(1.0):
            return OK, shape_rate(z[0], z[1], h2, d, ctl.order), it + 2
        prev = norm
    return NEWTON_FAILURE, wp.vec3d(), ctl.max_newton


@wp.func
def attempt_step(it: Integrator, dt: f64, f: FieldTable, p: Piece, d: Design, tab: Tableau, ctl: Controls):
    """One trial ESDIRK step of size dt; returns (code, x_new, rates at x_new, error norm,
    rate evaluations, shape Jacobian at the start). One Jacobian evaluation."""
    K = Stages()
    K[0] = it.f
    hv0 = piece_value(f, p, it.t)
    f0, J0 = shape_rate_jacobian(it.x[0], it.x[1], hv0 * hv0, d, ctl.order)  # f0 equals it.f
    Ainv = wp.inverse(wp.identity(2, dtype=wp.float64) - dt * tab.gamma * J0)
    nf = int(0)
    for i in range(1, tab.stages):
        base = it.x + dt * stage_sum(K, tab.a, i)
        hv = piece_value(f, p, it.t + tab.c[i] * dt)
        g = tab.a[i, i]
        if g == f64(0.0):
            if not in_domain(base[0], base[1], d):
                return LEFT_DOMAIN, it.x, it.f, f64(0.0), nf, J0
            K[i] = shape_rate(base[0], base[1], hv * hv, d, ctl.order)
            nf = nf + 1
        else:
            z0 = it.x + dt * stage_sum(K, tab.pred, i)
            code, rate, n_it = solve_stage(base, z0, dt * g, hv * hv, Ainv, d, ctl)
            nf = nf + n_it
            if code != OK:
                return code, it.x, it.f, f64(0.0), nf, J0
            K[i] = rate
    dx = wp.vec3d()
    err = wp.vec3d()
    for i in range(tab.stages):
        dx = dx + tab.b[i] * K[i]
        err = err + tab.e[i] * K[i]
    xn = it.x + dt * dx
    if not in_domain(xn[0], xn[1], d):
        return LEFT_DOMAIN, it.x, it.f, f64(0.0), nf, J0
    hn = piece_value(f, p, it.t + dt)
    fn = shape_rate(xn[0], xn[1], hn * hn, d, ctl.order)
    return OK, xn, fn, scaled_rms(dt * err, it.x, xn, ctl), nf + 1, J0


@wp.func
def write_sample(samples: Samples, k: int, sw: int, x: wp.vec3d):
    """Store (x12, x23, x2) as bead positions (x1, x2, x3) in sample k of swimmer sw."""
    samples.x[k, sw, 0] = x[2] - x[0]
    samples.x[k, sw, 1] = x[2]
    samples.x[k, sw, 2] = x[2] + x[1]


@wp.func
def accept_factor(en: f64, err_prev: f64, dt: f64, dt_acc: f64, tab: Tableau, ctl: Controls) -> f64:
    """Step-size factor after an accepted step: PI control (integral only on the first
    step), and after two full steps in a row at most the predictive factor of Gustafsson
    (safety (dt / dt_acc) (err_prev / en^2)^(1/k)), which extrapolates a growing error:
    where the dynamics speed up step by step (a collapse) it shrinks dt before a rejection."""
    if en <= f64(0.0):
        return ctl.fac_max
    le = wp.log(en)
    if err_prev <= f64(0.0):
        return wp.clamp(ctl.safety * wp.exp(-ctl.beta1 * tab.exponent * le), ctl.fac_min, ctl.fac_max)
    lp = wp.log(err_prev)
    fac = ctl.safety * wp.exp(tab.exponent * (ctl.beta2 * lp - ctl.beta1 * le))
    if dt_acc > f64(0.0):
        fac = wp.min(fac, ctl.safety * (dt / dt_acc) * wp.exp(tab.exponent * (lp - f64(2.0) * le)))
    return wp.clamp(fac, ctl.fac_min, ctl.fac_max)


@wp.func
def reject_factor(en: f64, dt: f64, rej_dt: f64, rej_err: f64, tab: Tableau, ctl: Controls) -> f64:
    """Step-size factor after an error rejection. On a second rejection at the same time
    the error's observed order in dt, from the two tries, replaces the method's order, so a
    fast transient where the error falls slowly with dt costs two or three tries, not ten;
    an error that did not fall at all (a boundary layer far shorter than the tries, such as
    the fast relaxation that follows a kink of the field) cuts dt a hundredfold."""
    q = f64(1.0) / tab.exponent
    lo = ctl.fac_min
    if rej_dt > dt:
        lo = FAC_LAYER
        if en >= rej_err:
            return FAC_LAYER
        q = wp.clamp(wp.log(rej_err / en) / wp.log(rej_dt / dt), f64(0.2), q)
    return wp.clamp(ctl.safety * wp.pow(en, -f64(1.0) / q), lo, f64(0.9))


@wp.func
def track_step(it: Integrator, J: wp.mat22d) -> Integrator:
    """Bring the last accepted step into Y, given the shape Jacobian J at its end."""
    if it.dtp > f64(0.0):
        it.Y = step_sensitivity(it.dtp, it.Jp, J) * it.Y
        it.dtp = f64(0.0)
    return it


@wp.func
def tracked_monodromy(it: Integrator, f: FieldTable, d: Design, ctl: Controls) -> Integrator:
    """Y complete at it.t: the last step enters with the Jacobian at it.t (one evaluation)."""
    if it.dtp > f64(0.0):
        hv = field_value(f, it.fi, it.t)
        r, J = shape_rate_jacobian(it.x[0], it.x[1], hv * hv, d, ctl.order)
        it.jac_evals = it.jac_evals + 1
        it = track_step(it, J)
    return it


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
        code, xn, fn, en, nf, J = attempt_step(it, dt, f, p, d, tab, ctl)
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
            samples: Samples, k: int, sw: int):
    """integrate_to(t_end), writing samples k.. on the way. A sample inside an accepted
    step is integrated to from the step's start by controlled steps of its own (counted in
    it.steps): it is what integrate_to(sample time) gives, as accurate as a step, and the
    trajectory and its step sizes are the same whatever the samples."""
    while it.t < t_end and it.status == OK:
        before = it
        it = try_step(it, t_end, f, d, tab, ctl)
        while it.t > before.t and k < samples.t.shape[0]:
            ts = samples.t[k]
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
            write_sample(samples, k, sw, x)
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


from .rosenbrock import rosenbrock_step  # noqa: E402  (reads the structs above)
