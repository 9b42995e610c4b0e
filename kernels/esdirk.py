"""The (E)SDIRK try read from a Butcher tableau (swarm/solve/tableaux.py), as phases of the
run's machine (kernels/machine.py).

A try of size dt solves each implicit stage z = base + dt a_ii f(z) for the shape
(x12, x23) by simplified Newton: one iteration matrix (I - dt gamma J)^-1 per step from the
analytic Jacobian J at the step's start (the rates do not depend on x2, so x2 follows by
quadrature), every iterate kept inside the FENE domain by damping, stopped by the
estimated remaining correction (at most max_newton iterations). The error is estimated
with the tableau's embedded weights. A try asks for the Jacobian at its start (ESD_BEGIN),
the rates at each explicit stage (ESD_EXPLICIT), at each Newton iterate (ESD_NEWTON) and at
a converged stage (ESD_CONVERGED), and at its end (ESD_END).
"""

import warp as wp

from .field import FieldTable, piece_value
from .integrator import LEFT_DOMAIN, NEWTON_FAILURE, OK, Controls, Tableau, scaled_rms
from .machine import ESD_CONVERGED, ESD_END, ESD_EXPLICIT, ESD_NEWTON, TRY_DONE, Work, nowhere, piece_of
from .model import INLINE, Model, in_domain

wp.set_module_options({"enable_backward": False})

f64 = wp.float64


@wp.func(**INLINE)
def failed(W: Work, sw: int, code: int):
    """The try ends without a new state."""
    W.rec[sw].code = code
    return nowhere(TRY_DONE)


@wp.func(**INLINE)
def esd_stage(W: Work, sw: int, i: int, f: FieldTable, d: Model, tab: Tableau, ctl: Controls):
    """Begin stage i (ask for the rates at an explicit stage's point, or at the first Newton
    iterate of an implicit one), or after the last stage ask for the rates at the new state."""
    a = W.rec[sw].active
    x = W.its[sw, a].x
    t = W.its[sw, a].t
    dt = W.rec[sw].dt
    if i < tab.stages:
        sa = wp.vec3d()  # the stage's sums of the earlier stages, with its row of a and of pred
        sp = wp.vec3d()
        for j in range(i):
            sa = sa + tab.a[i, j] * W.stages[sw, j]
            sp = sp + tab.pred[i, j] * W.stages[sw, j]
        base = x + dt * sa
        hv = piece_value(f, piece_of(W, sw), t + tab.c[i] * dt)
        g = tab.a[i, i]
        W.rec[sw].stage = i
        if g == f64(0.0):
            if not in_domain(base[0], base[1], d):
                return failed(W, sw, LEFT_DOMAIN)
            return ESD_EXPLICIT, base[0], base[1], hv * hv
        z0 = x + dt * sp
        W.rec[sw].z = wp.vec2d(z0[0], z0[1])
        W.rec[sw].base = wp.vec2d(base[0], base[1])
        W.rec[sw].dtg = dt * g
        W.rec[sw].h2 = hv * hv
        W.rec[sw].prev = f64(0.0)
        W.rec[sw].newton = 0
        if ctl.max_newton <= 0:
            W.rec[sw].nf = W.rec[sw].nf + ctl.max_newton
            return failed(W, sw, NEWTON_FAILURE)
        return ESD_NEWTON, z0[0], z0[1], hv * hv
    dx = wp.vec3d()
    for k in range(tab.stages):
        dx = dx + tab.b[k] * W.stages[sw, k]
    xn = x + dt * dx
    if not in_domain(xn[0], xn[1], d):
        return failed(W, sw, LEFT_DOMAIN)
    hn = piece_value(f, piece_of(W, sw), t + dt)
    W.rec[sw].xn = xn
    return ESD_END, xn[0], xn[1], hn * hn


@wp.func(**INLINE)
def esd_begin(W: Work, sw: int, J: wp.mat33d, f: FieldTable, d: Model, tab: Tableau, ctl: Controls):
    """The Jacobian at the try's start is known: the iteration matrix, the first stage (the
    rates at the start, which the integrator holds)."""
    a = W.rec[sw].active
    J0 = wp.mat22d(J[0, 0], J[0, 1], J[1, 0], J[1, 1])
    dt = W.rec[sw].dt
    W.rec[sw].Ainv = wp.inverse(wp.identity(2, dtype=wp.float64) - dt * tab.gamma * J0)
    W.rec[sw].J = J0
    W.stages[sw, 0] = W.its[sw, a].f
    return esd_stage(W, sw, 1, f, d, tab, ctl)


@wp.func(**INLINE)
def esd_stage_done(W: Work, sw: int, rate: wp.vec3d, f: FieldTable, d: Model, tab: Tableau, ctl: Controls):
    """The rates of stage i are known (an explicit stage's, or a converged implicit one's)."""
    i = W.rec[sw].stage
    W.stages[sw, i] = rate
    W.rec[sw].nf = W.rec[sw].nf + 1
    return esd_stage(W, sw, i + 1, f, d, tab, ctl)


@wp.func(**INLINE)
def esd_newton(W: Work, sw: int, rate: wp.vec3d, d: Model, ctl: Controls):
    """One simplified Newton iteration for z = base + dtg f(z), the rates at the iterate z
    known: the next iterate (damped into the domain), then ask for the rates at it, at the
    converged stage, or end the try."""
    W.rec[sw].nf = W.rec[sw].nf + 1
    z = W.rec[sw].z
    k = W.rec[sw].newton
    G = z - W.rec[sw].base - W.rec[sw].dtg * wp.vec2d(rate[0], rate[1])
    dz = -(W.rec[sw].Ainv * G)
    lam = f64(1.0)
    zn = z + dz
    n = int(0)
    while not in_domain(zn[0], zn[1], d) and n < 10:
        lam = lam * f64(0.5)
        zn = z + lam * dz
        n = n + 1
    if not in_domain(zn[0], zn[1], d):
        return failed(W, sw, LEFT_DOMAIN)
    z = zn
    w0 = ctl.atol + ctl.rtol * wp.abs(z[0])
    w1 = ctl.atol + ctl.rtol * wp.abs(z[1])
    norm = wp.sqrt(f64(0.5) * ((dz[0] / w0) * (dz[0] / w0) + (dz[1] / w1) * (dz[1] / w1)))
    if not wp.isfinite(norm):
        return failed(W, sw, NEWTON_FAILURE)
    eta = norm
    if k > 0:
        theta = norm / W.rec[sw].prev
        if theta >= f64(0.99):
            return failed(W, sw, NEWTON_FAILURE)
        eta = theta / (f64(1.0) - theta) * norm
    W.rec[sw].z = z
    if (eta < ctl.newton_tol or norm < f64(1.0e-3) * ctl.newton_tol) and lam == f64(1.0):
        return ESD_CONVERGED, z[0], z[1], W.rec[sw].h2
    W.rec[sw].prev = norm
    W.rec[sw].newton = k + 1
    if k + 1 < ctl.max_newton:
        return ESD_NEWTON, z[0], z[1], W.rec[sw].h2
    return failed(W, sw, NEWTON_FAILURE)


@wp.func(**INLINE)
def esd_end(W: Work, sw: int, rate: wp.vec3d, tab: Tableau, ctl: Controls):
    """The rates at the new state are known: the error estimate, and the try is done."""
    a = W.rec[sw].active
    dt = W.rec[sw].dt
    err = wp.vec3d()
    for k in range(tab.stages):
        err = err + tab.e[k] * W.stages[sw, k]
    W.rec[sw].en = scaled_rms(dt * err, W.its[sw, a].x, W.rec[sw].xn, ctl)
    W.rec[sw].fn = rate
    W.rec[sw].nf = W.rec[sw].nf + 1
    W.rec[sw].code = OK
    return nowhere(TRY_DONE)
