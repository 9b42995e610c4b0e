"""The Rosenbrock try read from a Rosenbrock tableau (swarm/solve/rosenbrock.py), as phases
of the run's machine (kernels/machine.py).

Beside the ESDIRK try of esdirk.py: instead of Newton iterations each stage solves one
linear system with the step's matrix I - dt gamma J, J the analytic 3x3 Jacobian of the
rates at the step's start (exact: a Rosenbrock, not a W-method), and the field's time
derivative enters through dh/dt of the step's own piece. A stage outside the FENE domain
rejects the step, as in the ESDIRK step. A try asks for the Jacobian at its start
(ROS_BEGIN), the rates at each later stage (ROS_STAGE) and at its end (ROS_END): one
Jacobian and `stages` rate evaluations.
"""

import warp as wp

from .field import FieldTable, piece_rate, piece_value
from .integrator import LEFT_DOMAIN, OK, Controls, Tableau, scaled_rms
from .machine import ROS_END, ROS_STAGE, TRY_DONE, Work, nowhere, piece_of
from .model import INLINE, Model, in_domain

wp.set_module_options({"enable_backward": False})

f64 = wp.float64


@wp.func(**INLINE)
def ros_stage_value(W: Work, sw: int, i: int, fi: wp.vec3d, tab: Tableau):
    """Stage i's value U_i = dt gamma Minv (fi + sum_j C_ij U_j / dt + dt d_i ft), fi the
    rates at its point."""
    dt = W.rec[sw].dt
    hg = dt * tab.gamma
    sc = wp.vec3d()
    for j in range(i):
        sc = sc + tab.C[i, j] * W.stages[sw, j]
    rdt = fi + sc / dt + (dt * tab.d[i]) * W.rec[sw].ft
    W.stages[sw, i] = hg * (W.rec[sw].Minv * rdt)


@wp.func(**INLINE)
def ros_next(W: Work, sw: int, i: int, f: FieldTable, d: Model, tab: Tableau):
    """Ask for the rates at stage i's point, or (after the last stage) at the new state."""
    a = W.rec[sw].active
    x = W.its[sw, a].x
    t = W.its[sw, a].t
    dt = W.rec[sw].dt
    if i < tab.stages:
        sa = wp.vec3d()
        for j in range(i):
            sa = sa + tab.a[i, j] * W.stages[sw, j]
        xi = x + sa
        if not in_domain(xi[0], xi[1], d):
            W.rec[sw].code = LEFT_DOMAIN
            return nowhere(TRY_DONE)
        hv = piece_value(f, piece_of(W, sw), t + tab.c[i] * dt)
        W.rec[sw].stage = i
        return ROS_STAGE, xi[0], xi[1], hv * hv
    dx = wp.vec3d()
    for k in range(tab.stages):
        dx = dx + tab.b[k] * W.stages[sw, k]
    xn = x + dx
    if not in_domain(xn[0], xn[1], d):
        W.rec[sw].code = LEFT_DOMAIN
        return nowhere(TRY_DONE)
    hn = piece_value(f, piece_of(W, sw), t + dt)
    W.rec[sw].xn = xn
    return ROS_END, xn[0], xn[1], hn * hn


@wp.func(**INLINE)
def ros_begin(W: Work, sw: int, J: wp.mat33d, rate_h2: wp.vec3d, f: FieldTable, d: Model, tab: Tableau):
    """The Jacobian J at the try's start (and the rates' derivative in h^2) is known: the
    step's matrix, the time derivative, the first stage."""
    a = W.rec[sw].active
    dt = W.rec[sw].dt
    h0 = W.rec[sw].h0
    ft = rate_h2 * (f64(2.0) * h0 * piece_rate(f, piece_of(W, sw), W.its[sw, a].t))
    hg = dt * tab.gamma
    W.rec[sw].ft = ft
    W.rec[sw].Minv = wp.inverse(wp.identity(3, dtype=wp.float64) - hg * J)
    W.rec[sw].J = wp.mat22d(J[0, 0], J[0, 1], J[1, 0], J[1, 1])
    ros_stage_value(W, sw, 0, W.its[sw, a].f, tab)
    return ros_next(W, sw, 1, f, d, tab)


@wp.func(**INLINE)
def ros_stage(W: Work, sw: int, rate: wp.vec3d, f: FieldTable, d: Model, tab: Tableau):
    """The rates at stage i's point are known."""
    i = W.rec[sw].stage
    W.rec[sw].nf = W.rec[sw].nf + 1
    ros_stage_value(W, sw, i, rate, tab)
    return ros_next(W, sw, i + 1, f, d, tab)


@wp.func(**INLINE)
def ros_end(W: Work, sw: int, rate: wp.vec3d, tab: Tableau, ctl: Controls):
    """The rates at the new state are known: the error estimate, and the try is done."""
    a = W.rec[sw].active
    err = wp.vec3d()
    for k in range(tab.stages):
        err = err + tab.e[k] * W.stages[sw, k]
    W.rec[sw].en = scaled_rms(err, W.its[sw, a].x, W.rec[sw].xn, ctl)
    W.rec[sw].fn = rate
    W.rec[sw].nf = W.rec[sw].nf + 1
    W.rec[sw].code = OK
    return nowhere(TRY_DONE)
