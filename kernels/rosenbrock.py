"""The Rosenbrock step read from a Rosenbrock tableau (swarm/solve/rosenbrock.py).

Beside the ESDIRK step of esdirk.py: instead of Newton iterations each stage solves one
linear system with the step's matrix I - dt gamma J, J the analytic 3x3 Jacobian of the
rates at the step's start (exact: a Rosenbrock, not a W-method), and the field's time
derivative enters through dh/dt of the step's own piece. A stage outside the FENE domain
rejects the step, as in the ESDIRK step.
"""

import warp as wp

from .field import FieldTable, Piece, piece_rate, piece_value
from .model import Design, in_domain, rate_jacobian, shape_rate
from .integrator import LEFT_DOMAIN, OK, Controls, Integrator, Stages, Tableau, scaled_rms

wp.set_module_options({"enable_backward": False})

f64 = wp.float64


@wp.func
def rosenbrock_step(it: Integrator, dt: f64, f: FieldTable, p: Piece, d: Design, tab: Tableau, ctl: Controls):
    """One trial step of size dt; returns (code, x_new, rates at x_new, error norm,
    right-hand side evaluations, shape Jacobian at the start). One Jacobian evaluation."""
    U = Stages()
    h0 = piece_value(f, p, it.t)
    r0, J, rate_h2 = rate_jacobian(it.x[0], it.x[1], h0 * h0, d, ctl.order)
    ft = rate_h2 * (f64(2.0) * h0 * piece_rate(f, p, it.t))  # d(rates)/dt at fixed shape
    hg = dt * tab.gamma
    Minv = wp.inverse(wp.identity(3, dtype=wp.float64) - hg * J)
    Js = wp.mat22d(J[0, 0], J[0, 1], J[1, 0], J[1, 1])
    nf = int(0)
    for i in range(tab.stages):
        sa = wp.vec3d()  # the stage's sums of the earlier stages, with its row of a and of C
        sc = wp.vec3d()
        for j in range(i):
            sa = sa + tab.a[i, j] * U[j]
            sc = sc + tab.C[i, j] * U[j]
        fi = it.f
        if i > 0:
            xi = it.x + sa
            if not in_domain(xi[0], xi[1], d):
                return LEFT_DOMAIN, it.x, it.f, f64(0.0), nf, Js
            hv = piece_value(f, p, it.t + tab.c[i] * dt)
            fi = shape_rate(xi[0], xi[1], hv * hv, d, ctl.order)
            nf = nf + 1
        rdt = fi + sc / dt + (dt * tab.d[i]) * ft
        U[i] = hg * (Minv * rdt)
    dx = wp.vec3d()
    err = wp.vec3d()
    for i in range(tab.stages):
        dx = dx + tab.b[i] * U[i]
        err = err + tab.e[i] * U[i]
    xn = it.x + dx
    if not in_domain(xn[0], xn[1], d):
        return LEFT_DOMAIN, it.x, it.f, f64(0.0), nf, Js
    hn = piece_value(f, p, it.t + dt)
    fn = shape_rate(xn[0], xn[1], hn * hn, d, ctl.order)
    return OK, xn, fn, scaled_rms(err, it.x, xn, ctl), nf + 1, Js
