"""One generic (E)SDIRK stepper that reads its method from a Butcher tableau.

A step solves each implicit stage z = base + h a_ii f(z) for the shape (x12, x23) by
Newton's method on the analytic Jacobian (the rates do not depend on x2, so x2 follows by
quadrature), keeps every iterate inside the FENE domain by damping, and estimates the
error with the tableau's embedded weights. `advance` drives steps to a target time under
an integral step-size controller, lands on every kink of the field, and writes samples by
cubic Hermite interpolation.
"""

import warp as wp

from .field import FieldTable, Piece, field_value, find_piece, piece_value
from .model import Design, in_domain, shape_rate, shape_rate_jacobian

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
    h_min: wp.float64
    h_max: wp.float64
    newton_tol: wp.float64
    beta1: wp.float64  # PI control: h *= safety err^(-beta1/k) err_prev^(beta2/k), k = q + 1
    beta2: wp.float64
    max_newton: wp.int32
    max_steps: wp.int32
    order: wp.int32  # hydrodynamic expansion order


@wp.struct
class Integrator:
    t: wp.float64
    h: wp.float64  # next step size to try
    x: wp.vec3d  # (x12, x23, x2)
    f: wp.vec3d  # rates at x (first stage of the next step)
    fi: wp.int32  # index of this swimmer's field in the field bank
    err_prev: wp.float64  # error norm of the last accepted step (PI control)
    rej_h: wp.float64  # size and error of the last rejected try at this t (0: none)
    rej_err: wp.float64
    steps: wp.int32
    rejected: wp.int32
    status: wp.int32
    last_failure: wp.int32
    rhs_evals: wp.int32  # right-hand side evaluations (a Jacobian evaluation counts separately)
    jac_evals: wp.int32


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
def solve_stage(base: wp.vec3d, z0: wp.vec3d, hg: f64, h2: f64, Ainv: wp.mat22d, d: Design, ctl: Controls):
    """Simplified Newton for z = base + hg f(z) on the shape with the step's iteration
    matrix Ainv = (I - hg J)^-1; returns (code, rates at z, right-hand side evaluations)."""
    z = wp.vec2d(z0[0], z0[1])
    prev = f64(0.0)
    for it in range(ctl.max_newton):
        rate = shape_rate(z[0], z[1], h2, d, ctl.order)
        G = z - wp.vec2d(base[0], base[1]) - hg * wp.vec2d(rate[0], rate[1])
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
def attempt_step(it: Integrator, hs: f64, f: FieldTable, p: Piece, d: Design, tab: Tableau, ctl: Controls):
    """One trial ESDIRK step of size hs; returns (code, x_new, rates at x_new, error norm,
    right-hand side evaluations). One Jacobian evaluation."""
    K = Stages()
    K[0] = it.f
    h0v = piece_value(f, p, it.t)
    f0, J0 = shape_rate_jacobian(it.x[0], it.x[1], h0v * h0v, d, ctl.order)  # f0 equals it.f
    Ainv = wp.inverse(wp.identity(2, dtype=wp.float64) - hs * tab.gamma * J0)
    nf = int(0)
    for i in range(1, tab.stages):
        base = it.x + hs * stage_sum(K, tab.a, i)
        hv = piece_value(f, p, it.t + tab.c[i] * hs)
        g = tab.a[i, i]
        if g == f64(0.0):
            if not in_domain(base[0], base[1], d):
                return LEFT_DOMAIN, it.x, it.f, f64(0.0), nf
            K[i] = shape_rate(base[0], base[1], hv * hv, d, ctl.order)
            nf = nf + 1
        else:
            z0 = it.x + hs * stage_sum(K, tab.pred, i)
            code, rate, n_it = solve_stage(base, z0, hs * g, hv * hv, Ainv, d, ctl)
            nf = nf + n_it
            if code != OK:
                return code, it.x, it.f, f64(0.0), nf
            K[i] = rate
    dx = wp.vec3d()
    err = wp.vec3d()
    for i in range(tab.stages):
        dx = dx + tab.b[i] * K[i]
        err = err + tab.e[i] * K[i]
    xn = it.x + hs * dx
    if not in_domain(xn[0], xn[1], d):
        return LEFT_DOMAIN, it.x, it.f, f64(0.0), nf
    hn = piece_value(f, p, it.t + hs)
    fn = shape_rate(xn[0], xn[1], hn * hn, d, ctl.order)
    return OK, xn, fn, scaled_rms(hs * err, it.x, xn, ctl), nf + 1


@wp.func
def hermite(x0: wp.vec3d, f0: wp.vec3d, x1: wp.vec3d, f1: wp.vec3d, h: f64, s: f64) -> wp.vec3d:
    """Cubic Hermite interpolant at fraction s of a step of size h."""
    s2 = s * s
    s3 = s2 * s
    return ((f64(2.0) * s3 - f64(3.0) * s2 + f64(1.0)) * x0 + (s3 - f64(2.0) * s2 + s) * h * f0
            + (f64(3.0) * s2 - f64(2.0) * s3) * x1 + (s3 - s2) * h * f1)


@wp.func
def write_sample(out: wp.array3d(dtype=wp.float64), k: int, sw: int, x: wp.vec3d):
    """Store (x12, x23, x2) as bead positions (x1, x2, x3)."""
    out[k, sw, 0] = x[2] - x[0]
    out[k, sw, 1] = x[2]
    out[k, sw, 2] = x[2] + x[1]


@wp.func
def accept_factor(en: f64, err_prev: f64, tab: Tableau, ctl: Controls) -> f64:
    """PI step-size factor after an accepted step (integral only on the first step)."""
    if en <= f64(0.0):
        return ctl.fac_max
    fac = ctl.safety * wp.pow(en, -ctl.beta1 * tab.exponent)
    if err_prev > f64(0.0):
        fac = fac * wp.pow(err_prev, ctl.beta2 * tab.exponent)
    return wp.clamp(fac, ctl.fac_min, ctl.fac_max)


@wp.func
def reject_factor(en: f64, hs: f64, rej_h: f64, rej_err: f64, tab: Tableau, ctl: Controls) -> f64:
    """Step-size factor after an error rejection. On a second rejection at the same time
    the error's observed order in h, from the two tries, replaces the method's order, so a
    fast transient where the error falls slowly with h costs two or three tries, not ten."""
    q = f64(1.0) / tab.exponent
    lo = ctl.fac_min
    if rej_h > hs and rej_err > en:
        q = wp.clamp(wp.log(rej_err / en) / wp.log(rej_h / hs), f64(0.2), q)
        lo = f64(0.01)
    return wp.clamp(ctl.safety * wp.pow(en, -f64(1.0) / q), lo, f64(0.9))


@wp.func
def advance(it: Integrator, t_end: f64, f: FieldTable, d: Design, tab: Tableau, ctl: Controls,
            sample_t: wp.array(dtype=wp.float64), out: wp.array3d(dtype=wp.float64), k: int, sw: int):
    """Integrate to t_end exactly (landing on every kink); samples k.. within reach are written."""
    while it.t < t_end and it.status == OK:
        if it.steps >= ctl.max_steps:
            it.status = MAX_STEPS
            break
        p = find_piece(f, it.fi, it.t)
        t_stop = wp.min(t_end, p.end)
        remaining = t_stop - it.t
        hs = it.h
        land = bool(False)
        if hs >= remaining:
            hs = remaining
            land = True
        code = int(OK)
        xn = wp.vec3d()
        fn = wp.vec3d()
        en = f64(0.0)
        nf = int(0)
        if tab.kind == ROSENBROCK:
            code, xn, fn, en, nf = rosenbrock_step(it, hs, f, p, d, tab, ctl)
        else:
            code, xn, fn, en, nf = attempt_step(it, hs, f, p, d, tab, ctl)
        it.steps = it.steps + 1
        it.rhs_evals = it.rhs_evals + nf
        it.jac_evals = it.jac_evals + 1
        if code == OK and en <= f64(1.0):
            t_new = it.t + hs
            if land:
                t_new = t_stop
            while k < sample_t.shape[0]:
                if sample_t[k] > t_new:
                    break
                write_sample(out, k, sw, hermite(it.x, it.f, xn, fn, hs, (sample_t[k] - it.t) / hs))
                k = k + 1
            fac = accept_factor(en, it.err_prev, tab, ctl)
            it.err_prev = wp.max(en, f64(1.0e-4))
            it.rej_h = f64(0.0)
            h_next = hs * fac
            if land and fac >= f64(1.0):
                h_next = wp.max(h_next, it.h)
            it.t = t_new
            it.x = xn
            it.f = fn
            it.h = wp.min(h_next, ctl.h_max)
        else:
            it.rejected = it.rejected + 1
            fac = f64(0.25)
            if code != OK:
                it.last_failure = code
            elif wp.isfinite(en):
                it.last_failure = STEP_UNDERFLOW
                fac = reject_factor(en, hs, it.rej_h, it.rej_err, tab, ctl)
                it.rej_h = hs
                it.rej_err = en
            else:
                it.last_failure = NEWTON_FAILURE
            it.h = hs * fac
            if it.h < ctl.h_min:
                it.status = it.last_failure
    return it, k


@wp.func
def start(x: wp.vec3d, t: f64, h0: f64, f: FieldTable, fi: int, d: Design, ctl: Controls) -> Integrator:
    it = Integrator()
    it.fi = fi
    it.t = t
    it.h = h0
    it.x = x
    hv = field_value(f, fi, t)
    it.f = shape_rate(x[0], x[1], hv * hv, d, ctl.order)
    it.rhs_evals = 1
    it.status = OK
    if not in_domain(x[0], x[1], d):
        it.status = LEFT_DOMAIN
    return it


from .rosenbrock import rosenbrock_step  # noqa: E402  (reads the structs above)
