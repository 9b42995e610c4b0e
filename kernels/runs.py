"""Kernels, one thread per swimmer: a simulation over [t0, t1] with samples, a steady-state
velocity (headstart, then cycle by cycle until periodic, all on the device), and a plain
evaluation of the model for tests and analyses. Inputs and outputs are the named structs
of kernels/structs.py; the run kernels are resumable machines (kernels/machine.py): each
loops over one evaluation of the model and the phase that asked for it, their state in the
device memory of `Work` (allocated by `work`)."""

import warp as wp

from ..solve.tableaux import MAX_STAGES
from .driver import advance, resume_try, sample_done, samples, start, write_sample
from .field import FieldTable, field_value
from .integrator import NONFINITE, NOT_PERIODIC, OK, Controls, Integrator, Tableau, restart_controller
from .machine import (ADVANCE, CYCLE, CYCLE_END, CYCLE_TRACK, DONE, HEADSTART_DONE, INTEGRATE, INTEGRATORS, JUMP, MAIN,
                      SAMPLE_DONE, SAMPLES, STEP_TRACK, TRACK, Machine, Work, evaluate, nowhere, refuse, try_phase)
from .model import (INLINE, Model, bead_forces, bead_positions, collapsed_state, mobility, shape_rate_jacobian,
                    start_state)
from .periodic import NOISE_REFINEMENTS, Orbit, next_state, spectral_radius, step_sensitivity
from .structs import Designs, SimulateOut, SimulateRun, SteadyOut, SteadyRun, load_model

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

# On CUDA every thread runs one swimmer and returns: Warp launches a thread per swimmer, so the kernels need no
# grid-stride loop, whose 64-bit index would stay live through the whole run. And the module's kernels are compiled
# with at most CUDA_REGISTERS registers per thread (Warp's cuda_max_registers, CUDA's __maxnreg__; Warp 1.20 and
# newer; SWARM_CUDA_MAX_REGISTERS overrides it, swarm.engine.startup): the budget the run kernels are held to
# (docs/pages/explanation/gpu.md says why, and gpu-record.md what was measured). Neither changes the CPU code.
CUDA_REGISTERS = 128
wp.set_module_options({"enable_backward": False, "default_grid_stride": False, "cuda_max_registers": CUDA_REGISTERS})

f64 = wp.float64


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


# --- a simulation ------------------------------------------------------------------


@wp.func(**INLINE)
def resume_simulation(phase: int, W: Work, sw: int, r: wp.vec3d, J: wp.mat33d, g: wp.vec3d, f: FieldTable,
                      tab: Tableau, ctl: Controls, run: SimulateRun, xs: wp.array3d(dtype=f64)):
    """The phase of a simulation after the evaluation it asked for: one of a try's
    (driver.resume_try), the samples inside a step, or the next try; any other code is refused
    (machine.refuse)."""
    if try_phase(phase):
        return resume_try(phase, W, sw, r, J, g, f, W.rec[sw].model, tab, ctl)
    if phase == SAMPLES:
        return samples(W, sw, run.sample_t, xs, f, tab, ctl)
    if phase == SAMPLE_DONE:
        return sample_done(W, sw, xs)
    if phase == ADVANCE:
        return advance(W, sw, f, tab, ctl)
    return refuse(W, sw)


@wp.kernel
def simulate_kernel(designs: Designs, field: FieldTable, tab: Tableau, ctl: Controls, run: SimulateRun,
                    out: SimulateOut, W: Work):
    sw = wp.tid()
    d = load_model(designs, sw)
    fi = run.field_index[sw]
    x = start_state(run.x0, sw, run.collapsed, field_value(field, fi, run.t0), d)
    k = int(0)
    while k < run.sample_t.shape[0]:
        if run.sample_t[k] > run.t0:
            break
        write_sample(out.x, k, sw, x)
        k = k + 1
    W.rec[sw].sample = k
    W.rec[sw].t_main = run.t1
    W.rec[sw].main_next = SAMPLES
    W.rec[sw].main_done = DONE
    phase, x12, x23, h2 = start(W, sw, x, run.t0, field, fi, d, ctl, ADVANCE)
    while phase != DONE:
        r, J, g = evaluate(phase, x12, x23, h2, W.rec[sw].model, ctl.order)
        phase, x12, x23, h2 = resume_simulation(phase, W, sw, r, J, g, field, tab, ctl, run, out.x)
    finish(W.its[sw, MAIN], sw, out.final_x, out.status, out.steps, out.rhs_evals, out.jac_evals)


# --- a steady state ----------------------------------------------------------------


@wp.struct
class Cycles:
    """A steady state's cycles: their count, the last one's start and mean displacement,
    the orbit's Newton steps (periodic.py) and the swimmer's own tolerances (a noisy period
    map tightens them)."""

    P: wp.float64  # the cycle's length
    n: wp.int32
    xs: wp.vec3d
    disp: wp.float64
    periodic: wp.int32
    orbit: Orbit
    dt_cycle: wp.float64  # every cycle starts with the same controller state
    e_cycle: wp.float64
    atol: wp.float64
    rtol: wp.float64
    tightened: wp.int32


@wp.func(**INLINE)
def headstart_done(W: Work, C: wp.array(dtype=Cycles), sw: int, run: SteadyRun):
    """The headstart is at t = 0: the cycles begin, with its controller state."""
    C[sw].dt_cycle = W.its[sw, MAIN].dt
    C[sw].e_cycle = W.its[sw, MAIN].err_prev
    W.its[sw, MAIN].track = run.accelerate
    return nowhere(CYCLE)


@wp.func(**INLINE)
def cycle(W: Work, C: wp.array(dtype=Cycles), sw: int, run: SteadyRun):
    """The next cycle (while not periodic, not stopped and under max_cycles): integrate to
    its end from the same controller state as every cycle, so that the period map is a
    function of the shape alone (no memory of the last cycle's step sequence)."""
    n = C[sw].n
    if n < run.max_cycles and W.its[sw, MAIN].status == OK and C[sw].periodic == 0:
        it = W.its[sw, MAIN]
        C[sw].xs = it.x
        it = restart_controller(it, C[sw].dt_cycle, C[sw].e_cycle)
        it.Y = wp.identity(2, dtype=wp.float64)  # the last cycle's tracking left no step pending
        W.its[sw, MAIN] = it
        W.rec[sw].t_main = f64(n + 1) * C[sw].P
        W.rec[sw].main_done = CYCLE_TRACK
        return nowhere(INTEGRATE)
    return nowhere(DONE)


@wp.func(**INLINE)
def cycle_track(W: Work, sw: int, f: FieldTable):
    """Y complete at the cycle's end: the last step enters with the Jacobian there (TRACK)."""
    if W.its[sw, MAIN].dtp > f64(0.0):
        x = W.its[sw, MAIN].x
        hv = field_value(f, W.its[sw, MAIN].fi, W.its[sw, MAIN].t)
        return TRACK, x[0], x[1], hv * hv
    return nowhere(CYCLE_END)


@wp.func(**INLINE)
def tracked(W: Work, sw: int, J: wp.mat33d):
    """The Jacobian at the cycle's end (TRACK): the cycle's last step enters Y with it
    (STEP_TRACK), then the cycle ends (CYCLE_END)."""
    W.its[sw, MAIN].jac_evals = W.its[sw, MAIN].jac_evals + 1
    W.rec[sw].J = wp.mat22d(J[0, 0], J[0, 1], J[1, 0], J[1, 1])
    W.rec[sw].then = CYCLE_END
    return nowhere(STEP_TRACK)


@wp.func(**INLINE)
def step_tracked(W: Work, sw: int):
    """The last accepted step into the variational matrix Y (STEP_TRACK) with the shape
    Jacobian at its end (Machine.J; periodic.step_sensitivity), then the phase that asked
    (Machine.then): the outcome of the try after that step (TRY_DONE), or a cycle's end
    (CYCLE_END). The one place a step enters Y."""
    dtp = W.its[sw, MAIN].dtp
    if dtp > f64(0.0):
        W.its[sw, MAIN].Y = step_sensitivity(dtp, W.its[sw, MAIN].Jp, W.rec[sw].J) * W.its[sw, MAIN].Y
        W.its[sw, MAIN].dtp = f64(0.0)
    return nowhere(W.rec[sw].then)


@wp.func(**INLINE)
def cycle_end(W: Work, C: wp.array(dtype=Cycles), sw: int, f: FieldTable, run: SteadyRun):
    """A cycle is done: its displacement, whether it is periodic, and with acceleration the
    orbit's next state: a Newton step to its fixed-point estimate (x2 is kept: it does not
    feed back; the rates there asked for, JUMP) or a tightening of the tolerances."""
    n = C[sw].n + 1
    C[sw].n = n
    it = W.its[sw, MAIN]
    dx = it.x - C[sw].xs
    # mean bead displacement: x2 + (x23 - x12)/3
    C[sw].disp = dx[2] + (dx[1] - dx[0]) / f64(3.0)
    periodic = wp.max(wp.abs(dx[0]), wp.abs(dx[1])) < run.cycle_tol
    if periodic:
        C[sw].periodic = 1
    if run.accelerate != 0 and not periodic and it.status == OK:
        action, xn, orbit = next_state(C[sw].orbit, wp.vec2d(it.x[0], it.x[1]), wp.vec2d(dx[0], dx[1]), it.Y,
                                       run.cycle_tol, W.rec[sw].model)
        C[sw].orbit = orbit
        if action == 1:
            x = wp.vec3d(xn[0], xn[1], it.x[2])
            W.its[sw, MAIN].x = x
            hv = field_value(f, it.fi, it.t)
            return JUMP, x[0], x[1], hv * hv
        elif action == 2 and C[sw].tightened < NOISE_REFINEMENTS:
            C[sw].atol = C[sw].atol * f64(0.1)
            C[sw].rtol = C[sw].rtol * f64(0.1)
            C[sw].tightened = C[sw].tightened + 1
    return nowhere(CYCLE)


@wp.func(**INLINE)
def jumped(W: Work, sw: int, rate: wp.vec3d):
    W.its[sw, MAIN].f = rate
    W.its[sw, MAIN].rhs_evals = W.its[sw, MAIN].rhs_evals + 1
    return nowhere(CYCLE)


@wp.func(**INLINE)
def resume_steady(phase: int, W: Work, C: wp.array(dtype=Cycles), sw: int, r: wp.vec3d, J: wp.mat33d, g: wp.vec3d,
                  f: FieldTable, tab: Tableau, ctl: Controls, run: SteadyRun):
    """The phase of a steady state after the evaluation it asked for: one of a try's
    (driver.resume_try), or of its cycles; any other code is refused (machine.refuse)."""
    if try_phase(phase):
        return resume_try(phase, W, sw, r, J, g, f, W.rec[sw].model, tab, ctl)
    if phase == CYCLE:
        return cycle(W, C, sw, run)
    if phase == CYCLE_TRACK:
        return cycle_track(W, sw, f)
    if phase == STEP_TRACK:
        return step_tracked(W, sw)
    if phase == TRACK:
        return tracked(W, sw, J)
    if phase == CYCLE_END:
        return cycle_end(W, C, sw, f, run)
    if phase == JUMP:
        return jumped(W, sw, r)
    if phase == HEADSTART_DONE:
        return headstart_done(W, C, sw, run)
    return refuse(W, sw)


@wp.kernel
def steady_kernel(designs: Designs, field: FieldTable, tab: Tableau, ctl: Controls, run: SteadyRun,
                  out: SteadyOut, W: Work, C: wp.array(dtype=Cycles)):
    sw = wp.tid()
    d = load_model(designs, sw)
    fi = run.field_index[sw]
    Pf = field.period[fi]
    P = cycle_length(Pf)
    t0 = -run.headstart * Pf
    C[sw].P = P
    C[sw].atol = ctl.atol
    C[sw].rtol = ctl.rtol
    W.rec[sw].t_main = f64(0.0)
    W.rec[sw].main_next = INTEGRATE
    W.rec[sw].main_done = HEADSTART_DONE
    phase, x12, x23, h2 = start(W, sw, collapsed_state(field_value(field, fi, t0), d), t0, field, fi, d, ctl, INTEGRATE)
    while phase != DONE:
        r, J, g = evaluate(phase, x12, x23, h2, W.rec[sw].model, ctl.order)
        cc = ctl  # the swimmer's own controls: a noisy period map tightens its tolerance
        cc.atol = C[sw].atol
        cc.rtol = C[sw].rtol
        phase, x12, x23, h2 = resume_steady(phase, W, C, sw, r, J, g, field, tab, cc, run)
    it = W.its[sw, MAIN]
    n = C[sw].n
    if it.status == OK and C[sw].periodic == 0:
        it.status = NOT_PERIODIC
    finish(it, sw, out.final_x, out.status, out.steps, out.rhs_evals, out.jac_evals)
    out.accelerated[sw] = 0
    if C[sw].orbit.jumps > 0:
        out.accelerated[sw] = 1
    out.refined[sw] = C[sw].tightened
    out.multiplier[sw] = f64(wp.nan)
    if run.accelerate != 0 and n > 0:
        out.multiplier[sw] = spectral_radius(it.Y)
    disp = C[sw].disp
    P = C[sw].P  # read again, as Pf: nothing of the start is held across the loop
    Pf = field.period[it.fi]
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
    d = load_model(designs, i)
    F = bead_forces(x12[i], x23[i], h[i] * h[i], d)
    M = mobility(x12[i], x23[i], d, order)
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


def work(kind: str, n: int, device: str) -> tuple:
    """The device memory the run kernels of `kind` ("steady", "simulate") keep for n
    swimmers, zeroed, as the kernel's last arguments: (Work,), and for a steady state
    (Work, Cycles)."""
    w = Work()
    w.rec = wp.zeros(n, dtype=Machine, device=device)
    w.its = wp.zeros((n, INTEGRATORS), dtype=Integrator, device=device)
    w.stages = wp.zeros((n, MAX_STAGES), dtype=wp.vec3d, device=device)
    if kind == "steady":
        return w, wp.zeros(n, dtype=Cycles, device=device)
    return (w,)


def work_bytes(kind: str) -> int:
    """Bytes of device memory `work` takes per swimmer."""
    args = work(kind, 1, "cpu")
    arrays = [args[0].rec, args[0].its, args[0].stages, *args[1:]]
    return sum(a.capacity for a in arrays)
