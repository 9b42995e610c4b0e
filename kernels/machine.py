"""The run kernels as resumable machines: the phases, and the record a swimmer's run keeps
in device memory between two evaluations of the model.

A run kernel's loop evaluates the model at one call site (`evaluate`: the rates, or the rates
and their Jacobian) at the point the swimmer's run asks for, and hands the results to the phase
that asked. A phase is a short function of those results and of the state in memory; it
returns the next phase and the point it wants evaluated, (phase, x12, x23, h2), h2 the field
squared there. What a phase wants is part of its code (`wants`): nothing (it runs at once),
the rates, or the rates and their Jacobian. The phases and their codes are declared once, in
the table of kernels/phases.py; a dispatcher refuses a code it does not declare (`refuse`).

Between two evaluations everything of the run is in device memory: the record (`Machine`: the
try in progress, the targets of the integrations, the sample to write next), the integrators
(`Integrator`, kernels/integrator.py: the run's own, its copy before the try in progress and
the integration of a sample inside a step, `MAIN`, `BEFORE`, `SIDE`) and the stages of the try
(`Work.stages`). Only the swimmer's index, the phase and the evaluation's point and results
stay in registers across the model's call, so the model's working set is not added to the
run's on a GPU (docs/pages/explanation/gpu.md). The CPU runs the same phases, in the same
order of arithmetic as one structured loop would.
"""

import warp as wp

from . import phases
from .field import Piece
from .integrator import UNKNOWN_PHASE, Integrator
from .model import INLINE, Model, rate_jacobian, shape_rate

wp.set_module_options({"enable_backward": False})

f64 = wp.float64

# the phases, declared once in kernels/phases.py: each name a wp.constant of its code there (a
# code // 100 says what the phase wants evaluated: nothing, the rates, or the rates and their
# Jacobian; a code % 100 below RUN_PHASES is a phase of a try or of an integration, dispatched by
# driver.resume_try, the others are a run's, dispatched by runs.py)
RATES = wp.constant(phases.WANTS.index(phases.RATES))
JACOBIAN = wp.constant(phases.WANTS.index(phases.JACOBIAN))
RUN_PHASES = wp.constant(phases.RUN_PHASES)
globals().update({name: wp.constant(code) for name, code in phases.CODES.items()})

# the integrators of a run (Work.its[swimmer, i])
MAIN = wp.constant(0)
BEFORE = wp.constant(1)
SIDE = wp.constant(2)
INTEGRATORS = 3


@wp.struct
class Machine:
    """What one swimmer's run keeps between two evaluations, beside its integrators."""

    model: Model
    active: wp.int32  # the integrator the try runs on: MAIN or SIDE
    then: wp.int32  # the phase after the rates at the run's start (START), or after a step enters Y (STEP_TRACK)
    t_main: wp.float64  # the target of the main integration
    main_next: wp.int32  # the phase after each try of the main integration (INTEGRATE, or SAMPLES)
    main_done: wp.int32  # the phase once the main integration is at its target (or stopped)
    t_side: wp.float64  # the target of a sample's integration (SIDE)
    sample: wp.int32  # the next sample to write
    # the try in progress: its piece of the field, where it stops, its size
    piece: wp.int32
    origin: wp.float64
    end: wp.float64
    t_stop: wp.float64
    dt: wp.float64
    land: wp.int32  # 1: cut short to land on t_stop
    h0: wp.float64  # the field at the try's start
    J: wp.mat22d  # the shape Jacobian at the try's start
    stage: wp.int32
    nf: wp.int32  # rate evaluations of the try
    code: wp.int32  # how the try ended (OK, LEFT_DOMAIN, NEWTON_FAILURE)
    en: wp.float64  # its error norm
    xn: wp.vec3d  # its new state and the rates there
    fn: wp.vec3d
    # Rosenbrock: the step's matrix (I - dt gamma J)^-1 and d(rates)/dt at fixed shape
    Minv: wp.mat33d
    ft: wp.vec3d
    # ESDIRK: the iteration matrix and the Newton iteration of an implicit stage
    Ainv: wp.mat22d
    z: wp.vec2d
    base: wp.vec2d
    dtg: wp.float64
    h2: wp.float64
    prev: wp.float64
    newton: wp.int32


@wp.struct
class Work:
    """The device memory of the runs of one launch (swimmer first on every axis; the host
    allocates it zeroed, runs.work)."""

    rec: wp.array(dtype=Machine)
    its: wp.array2d(dtype=Integrator)  # (swimmers, INTEGRATORS)
    stages: wp.array2d(dtype=wp.vec3d)  # (swimmers, MAX_STAGES)


@wp.func(**INLINE)
def wants(phase: int) -> int:
    return phase // 100


@wp.func(**INLINE)
def try_phase(phase: int) -> bool:
    """A phase of a try or of an integration (driver.resume_try), not of the run itself."""
    return phase % 100 < RUN_PHASES


@wp.func(**INLINE)
def evaluate(phase: int, x12: f64, x23: f64, h2: f64, model: Model, order: int):
    """The model at the point `phase` asked for: (rates, Jacobian, d(rates)/d(h^2)); only
    the rates where it wants no Jacobian, nothing where it wants nothing."""
    r = wp.vec3d()
    J = wp.mat33d()
    g = wp.vec3d()
    w = wants(phase)
    if w == JACOBIAN:
        r, J, g = rate_jacobian(x12, x23, h2, model, order)
    elif w == RATES:
        r = shape_rate(x12, x23, h2, model, order)
    return r, J, g


@wp.func(**INLINE)
def piece_of(W: Work, sw: int) -> Piece:
    """The piece of the field the try in progress lives on."""
    p = Piece()
    p.j = W.rec[sw].piece
    p.origin = W.rec[sw].origin
    p.end = W.rec[sw].end
    return p


@wp.func(**INLINE)
def nowhere(phase: int):
    """`phase`, which wants nothing evaluated."""
    return phase, f64(0.0), f64(0.0), f64(0.0)


@wp.func(**INLINE)
def refuse(W: Work, sw: int):
    """A phase the table does not declare (kernels/phases.py): the run ends (DONE) with status
    UNKNOWN_PHASE, never running another phase in its place. Every dispatcher's last branch."""
    W.its[sw, MAIN].status = UNKNOWN_PHASE
    return nowhere(DONE)
