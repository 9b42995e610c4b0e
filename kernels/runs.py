"""Kernels, one thread per swimmer: a simulation over [t0, t1] with samples, a steady-state
velocity (headstart, then cycle by cycle until periodic, all on the device), and a plain
evaluation of the model for tests and analyses. Inputs and outputs are the named structs
of kernels/structs.py."""

import warp as wp

from .field import FieldTable, field_value
from .model import Design, bead_forces, collapsed_state, make_design, mobility, shape_rate, shape_rate_jacobian
from .driver import advance, integrate_to, start, write_sample
from .integrator import NONFINITE, NOT_PERIODIC, OK, Controls, Integrator, Tableau, restart_controller
from .periodic import NOISE_REFINEMENTS, Orbit, next_state, spectral_radius, tracked_monodromy
from .structs import Designs, SimulateOut, SimulateRun, SteadyOut, SteadyRun

# The shortest cycle of a steady state, in units of tau. A field period shorter than this is far
# below the swimmer's relaxation times: a change of the shape below cycle_tol over one such period
# says nothing about periodicity. The cycle is then the smallest whole number of field periods
# lasting MIN_CYCLE (still a period of the field, so a periodic state is the same orbit).
MIN_CYCLE = wp.constant(wp.float64(1.0))


@wp.func
def cycle_length(P: wp.float64) -> wp.float64:
    if P >= MIN_CYCLE:
        return P
    return wp.ceil(MIN_CYCLE / P) * P

wp.set_module_options({"enable_backward": False})

f64 = wp.float64


@wp.func
def load_design(ds: Designs, i: int) -> Design:
    return make_design(ds.l1[i], ds.l2[i], ds.c1[i], ds.c2[i], ds.lmax1[i], ds.lmax2[i])


@wp.func
def bead_positions(x: wp.vec3d) -> wp.vec3d:
    return wp.vec3d(x[2] - x[0], x[2], x[2] + x[1])


@wp.func
def finish(it: Integrator, sw: int, final_x: wp.array2d(dtype=f64), status: wp.array(dtype=wp.int32),
           steps: wp.array(dtype=wp.int32), rhs_evals: wp.array(dtype=wp.int32), jac_evals: wp.array(dtype=wp.int32)):
    """Final bead positions, status (NONFINITE if success was reported with a non-finite
    state), step and evaluation counts of swimmer sw."""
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
    """Move the shape to a Newton step's fixed-point estimate (x2 is kept: it does not feed back)."""
    it.x = wp.vec3d(xstar[0], xstar[1], it.x[2])
    hv = field_value(f, it.fi, it.t)
    it.f = shape_rate(it.x[0], it.x[1], hv * hv, d, ctl.order)
    it.rhs_evals = it.rhs_evals + 1
    return it


@wp.kernel
def simulate_kernel(designs: Designs, field: FieldTable, tab: Tableau, ctl: Controls, run: SimulateRun,
                    out: SimulateOut):
    sw = wp.tid()
    d = load_design(designs, sw)
    fi = run.field_index[sw]
    x = wp.vec3d(run.x0[sw, 1] - run.x0[sw, 0], run.x0[sw, 2] - run.x0[sw, 1], run.x0[sw, 1])
    if run.collapsed != 0:
        x = collapsed_state(field_value(field, fi, run.t0), d)
    it = start(x, run.t0, field, fi, d, ctl)
    k = int(0)
    while k < run.sample_t.shape[0]:
        if run.sample_t[k] > run.t0:
            break
        write_sample(out.x, k, sw, x)
        k = k + 1
    it, k = advance(it, run.t1, field, d, tab, ctl, run.sample_t, out.x, k, sw)
    finish(it, sw, out.final_x, out.status, out.steps, out.rhs_evals, out.jac_evals)


@wp.kernel
def steady_kernel(designs: Designs, field: FieldTable, tab: Tableau, ctl: Controls, run: SteadyRun,
                  out: SteadyOut):
    sw = wp.tid()
    d = load_design(designs, sw)
    fi = run.field_index[sw]
    Pf = field.period[fi]
    P = cycle_length(Pf)
    t0 = -run.headstart * Pf
    it = start(collapsed_state(field_value(field, fi, t0), d), t0, field, fi, d, ctl)
    it = integrate_to(it, f64(0.0), field, d, tab, ctl)
    n = int(0)
    disp = f64(0.0)
    periodic = bool(False)
    orbit = Orbit()
    dt_cycle = it.dt
    e_cycle = it.err_prev
    cc = ctl  # the swimmer's own controls: a noisy period map tightens its tolerance
    tightened = int(0)
    it.track = run.accelerate
    while n < run.max_cycles and it.status == OK and not periodic:
        xs = it.x
        # every cycle starts with the same controller state, so the period map is a function
        # of the shape alone (no memory of the last cycle's step sequence)
        it = restart_controller(it, dt_cycle, e_cycle)
        it.Y = wp.identity(2, dtype=wp.float64)  # tracked_monodromy left no step pending
        it = integrate_to(it, f64(n + 1) * P, field, d, tab, cc)
        it = tracked_monodromy(it, field, d, cc)
        n = n + 1
        dx = it.x - xs
        # mean bead displacement: x2 + (x23 - x12)/3
        disp = dx[2] + (dx[1] - dx[0]) / f64(3.0)
        periodic = wp.max(wp.abs(dx[0]), wp.abs(dx[1])) < run.cycle_tol
        if run.accelerate != 0 and not periodic and it.status == OK:
            action, xn, orbit = next_state(orbit, wp.vec2d(it.x[0], it.x[1]), wp.vec2d(dx[0], dx[1]), it.Y,
                                           run.cycle_tol, d)
            if action == 1:
                it = jump(it, xn, field, d, cc)
            elif action == 2 and tightened < NOISE_REFINEMENTS:
                cc.atol = cc.atol * f64(0.1)
                cc.rtol = cc.rtol * f64(0.1)
                tightened = tightened + 1
    if it.status == OK and not periodic:
        it.status = NOT_PERIODIC
    finish(it, sw, out.final_x, out.status, out.steps, out.rhs_evals, out.jac_evals)
    out.accelerated[sw] = 0
    if orbit.jumps > 0:
        out.accelerated[sw] = 1
    out.refined[sw] = tightened
    out.multiplier[sw] = f64(wp.nan)
    if run.accelerate != 0 and n > 0:
        out.multiplier[sw] = spectral_radius(it.Y)
    out.velocity[sw] = disp / P
    out.displacement[sw] = disp * (Pf / P)  # per field period
    out.cycles[sw] = n
    out.final_t[sw] = it.t


@wp.kernel
def evaluate_kernel(designs: Designs, x12: wp.array(dtype=f64), x23: wp.array(dtype=f64), h: wp.array(dtype=f64),
                    order: int, forces: wp.array2d(dtype=f64), mob: wp.array3d(dtype=f64),
                    rates: wp.array2d(dtype=f64), jac: wp.array3d(dtype=f64)):
    """Forces, mobility, rates and Jacobian at given states: exposes the device model to tests."""
    i = wp.tid()
    d = load_design(designs, i)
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
