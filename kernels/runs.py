"""Kernels, one thread per swimmer: a simulation over [t0, t1] with samples, a steady-state
velocity (headstart, then cycle by cycle until periodic, all on the device), and a plain
evaluation of the model for tests and analyses."""

import warp as wp

from .field import FieldTable, field_value
from .model import Design, bead_forces, collapsed_state, in_domain, make_design, mobility, shape_rate, shape_rate_jacobian
from .periodic import (HISTORY, NOISE_LEVEL, NOISE_REFINEMENTS, Orbit, extrapolate, orbit_push, orbit_restart,
                       stationary, window_change)
from .stepper import (NONFINITE, NOT_PERIODIC, OK, Controls, Integrator, Tableau, advance, start,
                      write_sample)

wp.set_module_options({"enable_backward": False})

f64 = wp.float64


@wp.func
def load_design(i: int, l1: wp.array(dtype=f64), l2: wp.array(dtype=f64), c1: wp.array(dtype=f64),
                c2: wp.array(dtype=f64), lmax1: wp.array(dtype=f64), lmax2: wp.array(dtype=f64)) -> Design:
    return make_design(l1[i], l2[i], c1[i], c2[i], lmax1[i], lmax2[i])


@wp.func
def bead_positions(x: wp.vec3d) -> wp.vec3d:
    return wp.vec3d(x[2] - x[0], x[2], x[2] + x[1])


@wp.func
def finish(it: Integrator, sw: int, final_x: wp.array2d(dtype=f64), status: wp.array(dtype=wp.int32),
           steps: wp.array(dtype=wp.int32), rhs_evals: wp.array(dtype=wp.int32), jac_evals: wp.array(dtype=wp.int32)):
    xb = bead_positions(it.x)
    s = it.status
    if s == OK and not (wp.isfinite(xb[0]) and wp.isfinite(xb[1]) and wp.isfinite(xb[2])):
        s = NONFINITE
    for c in range(3):
        final_x[sw, c] = xb[c]
    status[sw] = s
    steps[sw] = it.steps
    rhs_evals[sw] = it.rhs_evals
    jac_evals[sw] = it.jac_evals


@wp.func
def jump(it: Integrator, xstar: wp.vec2d, f: FieldTable, d: Design, ctl: Controls) -> Integrator:
    """Move the shape to the extrapolated fixed point (x2 is kept: it does not feed back)."""
    it.x = wp.vec3d(xstar[0], xstar[1], it.x[2])
    hv = field_value(f, it.fi, it.t)
    it.f = shape_rate(it.x[0], it.x[1], hv * hv, d, ctl.order)
    it.rhs_evals = it.rhs_evals + 1
    return it


@wp.kernel
def simulate_kernel(l1: wp.array(dtype=f64), l2: wp.array(dtype=f64), c1: wp.array(dtype=f64),
                    c2: wp.array(dtype=f64), lmax1: wp.array(dtype=f64), lmax2: wp.array(dtype=f64),
                    field: FieldTable, tab: Tableau, ctl: Controls,
                    collapsed: int, t0: f64, t1: f64, h0: f64, sample_t: wp.array(dtype=f64),
                    field_index: wp.array(dtype=wp.int32), x0: wp.array2d(dtype=f64), out: wp.array3d(dtype=f64),
                    final_x: wp.array2d(dtype=f64), status: wp.array(dtype=wp.int32),
                    steps: wp.array(dtype=wp.int32), rhs_evals: wp.array(dtype=wp.int32),
                    jac_evals: wp.array(dtype=wp.int32)):
    sw = wp.tid()
    d = load_design(sw, l1, l2, c1, c2, lmax1, lmax2)
    fi = field_index[sw]
    x = wp.vec3d(x0[sw, 1] - x0[sw, 0], x0[sw, 2] - x0[sw, 1], x0[sw, 1])
    if collapsed != 0:
        x = collapsed_state(field_value(field, fi, t0), d)
    it = start(x, t0, h0, field, fi, d, ctl)
    k = int(0)
    while k < sample_t.shape[0]:
        if sample_t[k] > t0:
            break
        write_sample(out, k, sw, x)
        k = k + 1
    it, k = advance(it, t1, field, d, tab, ctl, sample_t, out, k, sw)
    finish(it, sw, final_x, status, steps, rhs_evals, jac_evals)


@wp.kernel
def steady_kernel(l1: wp.array(dtype=f64), l2: wp.array(dtype=f64), c1: wp.array(dtype=f64),
                  c2: wp.array(dtype=f64), lmax1: wp.array(dtype=f64), lmax2: wp.array(dtype=f64),
                  field: FieldTable, tab: Tableau, ctl: Controls,
                  headstart: f64, max_cycles: int, cycle_tol: f64, h0: f64, accelerate: int,
                  no_t: wp.array(dtype=f64), no_out: wp.array3d(dtype=f64),
                  field_index: wp.array(dtype=wp.int32), velocity: wp.array(dtype=f64), displacement: wp.array(dtype=f64),
                  cycles: wp.array(dtype=wp.int32), final_t: wp.array(dtype=f64),
                  final_x: wp.array2d(dtype=f64), status: wp.array(dtype=wp.int32),
                  steps: wp.array(dtype=wp.int32), rhs_evals: wp.array(dtype=wp.int32),
                  jac_evals: wp.array(dtype=wp.int32), accelerated: wp.array(dtype=wp.int32),
                  refined: wp.array(dtype=wp.int32)):
    sw = wp.tid()
    d = load_design(sw, l1, l2, c1, c2, lmax1, lmax2)
    fi = field_index[sw]
    P = field.period[fi]
    t0 = -headstart * P
    it = start(collapsed_state(field_value(field, fi, t0), d), t0, h0, field, fi, d, ctl)
    it, k = advance(it, f64(0.0), field, d, tab, ctl, no_t, no_out, 0, sw)
    n = int(0)
    disp = f64(0.0)
    periodic = bool(False)
    orbit = orbit_restart(Orbit(), it.x)
    h_cycle = it.h
    e_cycle = it.err_prev
    cc = ctl  # the swimmer's own controls: a noisy period map tightens its tolerance
    tightened = int(0)
    while n < max_cycles and it.status == OK and not periodic:
        xs = it.x
        # every cycle starts with the same controller state, so the period map is a function
        # of the shape alone (no memory of the last cycle's step sequence)
        it.h = h_cycle
        it.err_prev = e_cycle
        it.rej_h = f64(0.0)
        it, k = advance(it, f64(n + 1) * P, field, d, tab, cc, no_t, no_out, 0, sw)
        n = n + 1
        dx = it.x - xs
        # mean bead displacement: x2 + (x23 - x12)/3
        disp = dx[2] + (dx[1] - dx[0]) / f64(3.0)
        periodic = wp.max(wp.abs(dx[0]), wp.abs(dx[1])) < cycle_tol
        orbit = orbit_push(orbit, it.x)
        if accelerate != 0 and not periodic and it.status == OK and orbit.n == HISTORY:
            linear, xstar, rho = extrapolate(orbit)
            if linear and stationary(orbit, rho) and in_domain(xstar[0], xstar[1], d):
                it = jump(it, xstar, field, d, cc)
                orbit = orbit_restart(orbit, it.x)
                orbit.rho_prev = rho  # same orbit, same contraction: the next window may jump at once
                orbit.jumps = orbit.jumps + 1
            elif not linear and tightened < NOISE_REFINEMENTS and window_change(orbit) < NOISE_LEVEL * cycle_tol:
                cc.atol = cc.atol * f64(0.1)
                cc.rtol = cc.rtol * f64(0.1)
                tightened = tightened + 1
                orbit = orbit_restart(orbit, it.x)
            elif linear:
                orbit.rho_prev = rho
            else:
                orbit.rho_prev = f64(-1.0)
    if it.status == OK and not periodic:
        it.status = NOT_PERIODIC
    finish(it, sw, final_x, status, steps, rhs_evals, jac_evals)
    accelerated[sw] = 0
    if orbit.jumps > 0:
        accelerated[sw] = 1
    refined[sw] = tightened
    velocity[sw] = disp / P
    displacement[sw] = disp
    cycles[sw] = n
    final_t[sw] = it.t


@wp.kernel
def evaluate_kernel(l1: wp.array(dtype=f64), l2: wp.array(dtype=f64), c1: wp.array(dtype=f64),
                    c2: wp.array(dtype=f64), lmax1: wp.array(dtype=f64), lmax2: wp.array(dtype=f64),
                    x12: wp.array(dtype=f64), x23: wp.array(dtype=f64), h: wp.array(dtype=f64), order: int,
                    forces: wp.array2d(dtype=f64), mob: wp.array3d(dtype=f64),
                    rates: wp.array2d(dtype=f64), jac: wp.array3d(dtype=f64)):
    """Forces, mobility, rates and Jacobian at given states: exposes the device model to tests."""
    i = wp.tid()
    d = load_design(i, l1, l2, c1, c2, lmax1, lmax2)
    F = bead_forces(x12[i], x23[i], h[i] * h[i], d)
    M = mobility(x12[i], x23[i], order)
    r, J = shape_rate_jacobian(x12[i], x23[i], h[i] * h[i], d, order)
    for a in range(3):
        forces[i, a] = F[a]
        rates[i, a] = r[a]
        for b in range(3):
            mob[i, a, b] = M[a, b]
    for a in range(2):
        for b in range(2):
            jac[i, a, b] = J[a, b]


@wp.kernel
def field_kernel(field: FieldTable, fi: int, t: wp.array(dtype=f64), h: wp.array(dtype=f64)):
    i = wp.tid()
    h[i] = field_value(field, fi, t[i])
