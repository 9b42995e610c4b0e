"""The (E)SDIRK step read from a Butcher tableau (swarm/solve/tableaux.py).

A step of size dt solves each implicit stage z = base + dt a_ii f(z) for the shape
(x12, x23) by simplified Newton: one iteration matrix (I - dt gamma J)^-1 per step from the
analytic Jacobian J at the step's start (the rates do not depend on x2, so x2 follows by
quadrature), every iterate kept inside the FENE domain by damping, stopped by the
estimated remaining correction (at most max_newton iterations). The error is estimated
with the tableau's embedded weights.
"""

import warp as wp

from .field import FieldTable, Piece, piece_value
from .integrator import LEFT_DOMAIN, NEWTON_FAILURE, OK, Controls, Integrator, Stages, Tableau, scaled_rms
from .model import Design, in_domain, shape_rate, shape_rate_jacobian

wp.set_module_options({"enable_backward": False})

f64 = wp.float64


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
def esdirk_step(it: Integrator, dt: f64, f: FieldTable, p: Piece, d: Design, tab: Tableau, ctl: Controls):
    """One trial ESDIRK step of size dt; returns (code, x_new, rates at x_new, error norm,
    rate evaluations, shape Jacobian at the start). One Jacobian evaluation."""
    K = Stages()
    K[0] = it.f
    hv0 = piece_value(f, p, it.t)
    f0, J0 = shape_rate_jacobian(it.x[0], it.x[1], hv0 * hv0, d, ctl.order)  # f0 equals it.f
    Ainv = wp.inverse(wp.identity(2, dtype=wp.float64) - dt * tab.gamma * J0)
    nf = int(0)
    for i in range(1, tab.stages):
        sa = wp.vec3d()  # the stage's sums of the earlier stages, with its row of a and of pred
        sp = wp.vec3d()
        for j in range(i):
            sa = sa + tab.a[i, j] * K[j]
            sp = sp + tab.pred[i, j] * K[j]
        base = it.x + dt * sa
        hv = piece_value(f, p, it.t + tab.c[i] * dt)
        g = tab.a[i, i]
        if g == f64(0.0):
            if not in_domain(base[0], base[1], d):
                return LEFT_DOMAIN, it.x, it.f, f64(0.0), nf, J0
            K[i] = shape_rate(base[0], base[1], hv * hv, d, ctl.order)
            nf = nf + 1
        else:
            z0 = it.x + dt * sp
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
