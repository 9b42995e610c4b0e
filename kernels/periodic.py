"""Acceleration of the steady state: Newton on the period map.

The steady state is the fixed point x* = Phi(x*) of the period map Phi: (x12, x23) at t ->
at t + P. Plain cycles converge like x_k - x* ~ M^k (x_0 - x*), M the monodromy matrix
dPhi/dx, so a slowly contracting orbit (spectral radius of M near 1) needs hundreds of
cycles. Every accelerated cycle integrates the variational equation Y' = J Y (Y = I at the
cycle's start, J the 2 x 2 shape Jacobian the steps already evaluate) beside the shape,
which gives M_k = Y at the cycle's end, and a Newton step on x - Phi(x) = 0 from x_k:

    x_new = x_k + (I - M_k)^-1 r_k,   r_k = x_{k+1} - x_k.

Y advances per accepted step by exp(dt (J0 + J1) / 2), J0 and J1 the Jacobians at the
step's ends (the one at its end is the next step's own, so tracking costs one Jacobian
per cycle and a 2 x 2 exponential per step). A first Newton step is taken only when the
iterates are in the linear regime of the orbit they approach (so that no hysteresis
branch is skipped): for LINEAR_CYCLES cycles in a row the change was the one the secant
of the last two monodromies predicts (r_k = (M_{k-1} + M_k) / 2 r_{k-1} within
LINEAR_TOL), M_k contracts (all eigenvalues inside the unit circle: a stable orbit),
x_new lies in the FENE domain and each of x12, x23 moves by no more than a geometric
series of its own changes could (TRUST). Near an unstable orbit or a ghost the prediction
fails or the spectral radius is not below 1, and plain cycles go on. After a step, the next cycle's own monodromy gives the next Newton step while the
changes shrink at least twofold; the kernel accepts a state only after a plain cycle from
it changes the shape by less than the cycle tolerance.

At a loose tolerance the period map of a swimmer with fast collapses can be noisier than the
cycle tolerance: its changes stay small but follow no linear model (the integration error
of a cycle, not a slow orbit). A swimmer whose changes stay below NOISE_LEVEL cycle
tolerances without a linear model for NOISE_CYCLES cycles is integrated on at a tolerance
ten times tighter (at most NOISE_REFINEMENTS times), which lowers the noise below the
cycle tolerance.
"""

import warp as wp

from .model import INLINE, OUT_OF_LINE, Model, in_domain

wp.set_module_options({"enable_backward": False})

f64 = wp.float64
LINEAR_TOL = wp.constant(wp.float64(0.1))  # largest relative miss of the change the secant predicts (linear_regime)
LINEAR_CYCLES = wp.constant(2)  # predicted changes in a row before a first Newton step
TRUST = wp.constant(wp.float64(2.0))  # a step moves x12 (x23) by at most TRUST |its changes| / (1 - rho)
RHO_MAX = wp.constant(wp.float64(0.9999))  # largest spectral radius of M for a Newton step
NOISE_LEVEL = wp.constant(wp.float64(1.0e3))  # changes below this many cycle tolerances without a linear model: noise
NOISE_CYCLES = wp.constant(2)  # that many cycles in a row before the tolerance is tightened
NOISE_REFINEMENTS = wp.constant(2)


@wp.struct
class Orbit:
    r: wp.vec2d  # change of the shape over the last cycle
    M: wp.mat22d  # monodromy of the last cycle
    known: wp.int32  # 1: r, M belong to the cycle just before (no jump since)
    linear: wp.int32  # cycles in a row whose change the previous cycle predicted
    newton: wp.int32  # 1: the last cycle started from a Newton step
    r_jump: wp.float64  # size of the change that led to the last Newton step
    jumps: wp.int32
    quiet: wp.int32  # cycles in a row with small changes and no linear model


@wp.func
def expm2(A: wp.mat22d) -> wp.mat22d:
    """The matrix exponential of a 2 x 2 matrix in closed form: A = s I + B with B traceless,
    B^2 = q I, exp(A) = e^s (cosh(sqrt q) I + sinh(sqrt q) / sqrt q B) (cos and sin for q < 0),
    written with the eigenvalues s +- sqrt q so that a stiff one underflows to 0 cleanly."""
    s = f64(0.5) * (A[0, 0] + A[1, 1])
    I = wp.identity(2, dtype=wp.float64)
    B = A - s * I
    q = B[0, 0] * B[0, 0] + B[0, 1] * B[1, 0]
    c = f64(0.0)
    g = f64(0.0)  # exp(A) = c I + g B
    if q > f64(1.0e-12):
        w = wp.sqrt(q)
        ep = wp.exp(s + w)
        em = wp.exp(s - w)
        c = f64(0.5) * (ep + em)
        g = f64(0.5) * (ep - em) / w
    elif q < f64(-1.0e-12):
        w = wp.sqrt(-q)
        es = wp.exp(s)
        c = es * wp.cos(w)
        g = es * wp.sin(w) / w
    else:
        es = wp.exp(s)
        c = es * (f64(1.0) + f64(0.5) * q)
        g = es * (f64(1.0) + q / f64(6.0))
    return c * I + g * B


@wp.func(**INLINE)
def step_sensitivity(dt: f64, J0: wp.mat22d, J1: wp.mat22d) -> wp.mat22d:
    """d x_{n+1} / d x_n over one step of size dt of the variational equation Y' = J Y, with
    J0 and J1 the shape Jacobians at the step's two ends: exp(dt (J0 + J1) / 2), second
    order in dt, exact in stiff and in unstable directions alike."""
    return expm2((f64(0.5) * dt) * (J0 + J1))


@wp.func
def spectral_radius(M: wp.mat22d) -> f64:
    half_tr = f64(0.5) * (M[0, 0] + M[1, 1])
    det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    disc = half_tr * half_tr - det
    if disc >= f64(0.0):
        s = wp.sqrt(disc)
        return wp.max(wp.abs(half_tr + s), wp.abs(half_tr - s))
    return wp.sqrt(wp.abs(det))


@wp.func
def size(r: wp.vec2d) -> f64:
    return wp.max(wp.abs(r[0]), wp.abs(r[1]))


@wp.func
def newton_step(M: wp.mat22d, x: wp.vec2d, r: wp.vec2d) -> wp.vec2d:
    """The Newton step x_k + (I - M)^-1 r_k on x - Phi(x) from x = x_{k+1} = x_k + r_k."""
    return x - r + wp.inverse(wp.identity(2, dtype=wp.float64) - M) * r


@wp.func
def trusted(o: Orbit, x: wp.vec2d, xn: wp.vec2d, r: wp.vec2d, rho: f64) -> bool:
    """The step moves each of x12, x23 by no more than a geometric series of its own changes
    could (TRUST |r_i| / (1 - rho), r_i the larger of its last two changes): a component
    that hardly changed, such as a collapsed pair, is not thrown across a hysteresis switch
    by its coupling to the other one."""
    ok = bool(True)
    for i in range(2):
        ri = wp.where(o.known != 0, wp.max(wp.abs(r[i]), wp.abs(o.r[i])), wp.abs(r[i]))
        if wp.abs(xn[i] - x[i]) > TRUST * ri / (f64(1.0) - rho):
            ok = False
    return ok


@wp.func
def linear_regime(o: Orbit, r: wp.vec2d, M: wp.mat22d) -> bool:
    """The change r of this cycle is the one the monodromies of this and the last cycle
    predict from the last change (r_k = (M_{k-1} + M_k) / 2 r_{k-1}, the secant of the
    period map to second order): the iterates are in the linear regime of one orbit (on
    an approach to a saddle or a ghost the prediction misses)."""
    if o.known == 0:
        return False
    miss = r - (f64(0.5) * (o.M + M)) * o.r
    return size(miss) <= LINEAR_TOL * size(r)


@wp.func(**OUT_OF_LINE)
def next_state(o: Orbit, x: wp.vec2d, r: wp.vec2d, M: wp.mat22d, cycle_tol: f64, d: Model):
    """(action, x_new, orbit) after a cycle that ended at x with change r and monodromy M,
    not yet periodic: action 1 is a Newton step to x_new, 2 a tolerance tightening (noise),
    0 a plain cycle."""
    rho = spectral_radius(M)
    s = size(r)
    xn = newton_step(M, x, r)
    finite = wp.isfinite(xn[0]) and wp.isfinite(xn[1])
    allowed = rho < RHO_MAX and finite and in_domain(xn[0], xn[1], d) and trusted(o, x, xn, r, rho)
    # which case: Newton goes on while the changes shrink; a linear model; noise; none
    newton = o.newton != 0
    linear = not newton and linear_regime(o, r, M)
    noise = not newton and not linear and s < NOISE_LEVEL * cycle_tol
    n_lin = wp.where(linear, o.linear + 1, wp.where(newton, o.linear, 0))
    n_quiet = wp.where(noise, o.quiet + 1, wp.where(newton, o.quiet, 0))
    action = int(0)
    if allowed and ((newton and s < f64(0.5) * o.r_jump) or (linear and n_lin >= LINEAR_CYCLES)):
        action = 1
    if noise and n_quiet >= NOISE_CYCLES:
        action = 2
    o.linear = n_lin
    o.quiet = n_quiet
    o.r = r
    o.M = M
    o.known = 1
    o.newton = 0
    if action == 1:
        o.linear = 0
        o.newton = 1
        o.r_jump = s
        o.known = 0
        o.jumps = o.jumps + 1
    if action == 2:
        o.linear = 0
        o.quiet = 0
        o.known = 0
    return action, xn, o
