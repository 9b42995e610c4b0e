"""What the steps and the driver share: the method (Tableau), the controls (Controls), the
state of one swimmer's integration (Integrator) with its step-size controller, the status
codes and the norms.

The status codes and the method kinds are the host's values (swarm.status.Status,
swarm.solve.tableaux.METHOD_KINDS), read here once; MAX_STAGES, the stages a step holds, is
the host's too, which refuses a longer tableau (swarm.solve.Settings).

The step-size controller: after an accepted step `accept_factor` (PI control, Gustafsson's
predictive factor after two full steps in a row), after a rejection `reject_factor`; its
memory is the Integrator's dt, err_prev, dt_acc, rej_dt and rej_err, which
`restart_controller` sets back at once.
"""

import warp as wp

from ..solve.tableaux import MAX_STAGES as _MAX_STAGES
from ..solve.tableaux import METHOD_KINDS
from ..status import Status

wp.set_module_options({"enable_backward": False})

f64 = wp.float64
MAX_STAGES = _MAX_STAGES
Stages = wp.types.matrix(shape=(MAX_STAGES, 3), dtype=wp.float64)

# statuses (the values of swarm.status.Status)
OK = wp.constant(int(Status.OK))
MAX_STEPS = wp.constant(int(Status.MAX_STEPS))
STEP_UNDERFLOW = wp.constant(int(Status.STEP_UNDERFLOW))
NEWTON_FAILURE = wp.constant(int(Status.NEWTON_FAILURE))
LEFT_DOMAIN = wp.constant(int(Status.LEFT_DOMAIN))
NOT_PERIODIC = wp.constant(int(Status.NOT_PERIODIC))
NONFINITE = wp.constant(int(Status.NONFINITE))
NOT_POSITIVE = wp.constant(int(Status.NOT_POSITIVE))
UNKNOWN_PHASE = wp.constant(int(Status.UNKNOWN_PHASE))

FAC_LAYER = wp.constant(wp.float64(0.01))  # step-size cut on a second rejection whose error did not fall

# method kinds (Tableau.kind: the index of the host's kind name)
ESDIRK = wp.constant(METHOD_KINDS.index("esdirk"))
ROSENBROCK = wp.constant(METHOD_KINDS.index("rosenbrock"))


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


# --- norms -------------------------------------------------------------------------


@wp.func
def scaled_rms(v: wp.vec3d, x: wp.vec3d, y: wp.vec3d, ctl: Controls) -> f64:
    s = f64(0.0)
    for i in range(3):
        w = ctl.atol + ctl.rtol * wp.max(wp.abs(x[i]), wp.abs(y[i]))
        s = s + (v[i] / w) * (v[i] / w)
    return wp.sqrt(s / f64(3.0))


# --- the step-size controller ------------------------------------------------------


@wp.func
def restart_controller(it: Integrator, dt: f64, err_prev: f64) -> Integrator:
    """The controller's memory set back: next step dt, last error err_prev, no full step
    and no rejection behind it."""
    it.dt = dt
    it.err_prev = err_prev
    it.dt_acc = f64(0.0)
    it.rej_dt = f64(0.0)
    return it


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
