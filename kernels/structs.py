"""The named inputs and outputs of the run kernels (kernels/runs.py), filled by name on the
host (swarm/engine/chunk.py): the designs of a launch, the settings of a steady-state or
simulate run, and their outputs.

The outputs are declared once, as `Output` rows (STEADY_OUTPUTS, SIMULATE_OUTPUTS): the
kernels' out structs (SteadyOut, SimulateOut), the host's arrays of a chunk
(swarm.engine.chunk.output_shapes), the swimmer axis the chunks are assembled along and the
fields, documentation and `subset` of the results (swarm.engine.SteadyState, Trajectory) all
come from these rows. A new per-swimmer output is one row here and the line of kernel code
that writes it (docs/pages/explanation/kernels.md)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import warp as wp

from ..model import MODEL_PARAMS
from .model import Model, make_model

wp.set_module_options({"enable_backward": False})

f64 = wp.float64

# axes of an output and their sizes in a chunk of m swimmers: the swimmer, the three beads
# (x1, x2, x3), the sample times of a simulation
SWIMMER, BEAD, SAMPLE = "swimmer", "bead", "sample"
BEADS = 3


@dataclass(frozen=True)
class Output:
    """One output of a run kernel: its name (the field of the out struct, of the chunk's
    outputs and of the host's result), its dtype in the kernel (wp.float64 or wp.int32),
    what it means (the result's documentation), its axes (one of them the swimmer) and
    `flag`: written 0/1 by the kernel, bool on the host."""

    name: str
    dtype: type
    doc: str
    axes: tuple = (SWIMMER,)
    flag: bool = False

    @property
    def swimmer_axis(self) -> int:
        return self.axes.index(SWIMMER)

    @property
    def array_type(self):
        """The Warp array type of the out struct's field."""
        return wp.array(dtype=self.dtype, ndim=len(self.axes))

    @property
    def numpy_dtype(self):
        return np.dtype(wp.dtype_to_numpy(self.dtype))

    def shape(self, swimmers: int, samples: int = 0) -> tuple:
        sizes = {SWIMMER: swimmers, BEAD: BEADS, SAMPLE: samples}
        return tuple(sizes[a] for a in self.axes)


def out_struct(name: str, outputs, doc: str = "") -> type:
    """The Warp struct `name` with one array field per output, in their order."""
    cls = type(name, (), {"__annotations__": {o.name: o.array_type for o in outputs}, "__module__": __name__,
                          "__qualname__": name, "__doc__": doc})
    return wp.struct(cls)


# the outputs every run writes when its swimmer is done (runs.finish)
FINAL_X = Output("final_x", f64, "bead positions (x1, x2, x3) at the end of the run", (SWIMMER, BEAD))
STATUS = Output("status", wp.int32, "how the integration ended (swarm.Status codes)")
STEPS = Output("steps", wp.int32, "steps taken, accepted and rejected")
RHS_EVALS = Output("rhs_evals", wp.int32, "evaluations of the rates")
JAC_EVALS = Output("jac_evals", wp.int32, "evaluations of their Jacobian")

STEADY_OUTPUTS = (
    Output("velocity", f64, "mean bead velocity over the last (periodic) cycle, units a / tau"),
    Output("displacement", f64, "mean bead displacement per field period (velocity * period)"),
    Output("cycles", wp.int32, "cycles integrated after the headstart (plain cycles, the last one verifying an "
           "accelerated result)"),
    STATUS,
    Output("final_t", f64, "time at the end of the last cycle"),
    replace(FINAL_X, doc="bead positions (x1, x2, x3) at the end of the last cycle"),
    STEPS,
    RHS_EVALS,
    JAC_EVALS,
    Output("accelerated", wp.int32, "True where a Newton step on the period map was taken (Settings.accelerate)",
           flag=True),
    Output("refined", wp.int32, "how many times (0-2) the tolerance was tightened tenfold because the period map "
           "was noisier than the cycle tolerance"),
    Output("multiplier", f64, "spectral radius of the monodromy matrix of the last cycle: the largest Floquet "
           "multiplier of the periodic orbit, below 1 on a stable one (a perturbation of the shape shrinks by this "
           "factor per cycle), from the variational equations of an accelerated steady state (NaN with "
           "accelerate = false)"),
)

SIMULATE_OUTPUTS = (
    Output("x", f64, "bead positions (x1, x2, x3) at the sample times", (SAMPLE, SWIMMER, BEAD)),
    STATUS,
    replace(FINAL_X, doc="bead positions (x1, x2, x3) at t1"),
    STEPS,
    RHS_EVALS,
    JAC_EVALS,
)

LANGEVIN_OUTPUTS = (
    Output("x", f64, "bead positions (x1, x2, x3) at the sample times (NaN after a failed step)",
           (SAMPLE, SWIMMER, BEAD)),
    replace(STATUS, doc="how the noisy integration ended (swarm.Status codes)"),
    replace(FINAL_X, doc="bead positions (x1, x2, x3) at the end (the last state reached)"),
    replace(STEPS, doc="steps taken, refined substeps counted one by one"),
)

OUTPUTS = {"steady": STEADY_OUTPUTS, "simulate": SIMULATE_OUTPUTS, "langevin": LANGEVIN_OUTPUTS}

SteadyOut = out_struct("SteadyOut", STEADY_OUTPUTS, "The outputs of steady_kernel (STEADY_OUTPUTS).")
SimulateOut = out_struct("SimulateOut", SIMULATE_OUTPUTS, "The outputs of simulate_kernel (SIMULATE_OUTPUTS).")
LangevinOut = out_struct("LangevinOut", LANGEVIN_OUTPUTS, "The outputs of langevin_kernel (LANGEVIN_OUTPUTS).")


Designs = wp.struct(type("Designs", (), {
    "__annotations__": {k: wp.array(dtype=wp.float64) for k in MODEL_PARAMS}, "__module__": __name__,
    "__qualname__": "Designs",
    "__doc__": "The models of the swimmers of one launch, one entry per swimmer: an array per name of "
               "swarm.model.MODEL_PARAMS (the design in SPEC names, the beads' magnetic factors, the wall's height)."}))


@wp.struct
class SteadyRun:
    headstart: wp.float64  # periods integrated before t = 0
    max_cycles: wp.int32
    cycle_tol: wp.float64
    accelerate: wp.int32  # 1: Newton on the period map (kernels/periodic.py)
    field_index: wp.array(dtype=wp.int32)  # per swimmer, into the field bank


@wp.struct
class SimulateRun:
    collapsed: wp.int32  # 1: start collapsed at t0 (SPEC section 3); 0: start at x0
    t0: wp.float64
    t1: wp.float64
    sample_t: wp.array(dtype=wp.float64)  # (T,) sample times; empty when a run stores no samples
    field_index: wp.array(dtype=wp.int32)
    x0: wp.array2d(dtype=wp.float64)  # (N, 3) bead positions at t0


@wp.struct
class LangevinRun:
    """A noisy run (kernels/langevin.py): steps of dt from t0, a sample after each of the steps
    sample_steps (non-decreasing step counts, the last one the run's end)."""

    t0: wp.float64
    dt: wp.float64
    kT: wp.float64  # thermal energy in the energy unit
    drift: wp.float64  # 1: the thermal drift kT div M in; 0: out (only for the check that it is needed)
    tol: wp.float64  # Newton's relative tolerance on (x12, x23)
    motion: wp.float64  # the largest deterministic motion of a substep relative to the shape (0: fixed steps)
    seed: wp.uint64
    collapsed: wp.int32  # 1: start collapsed at t0; 0: at x0
    field_index: wp.array(dtype=wp.int32)
    x0: wp.array2d(dtype=wp.float64)
    sample_steps: wp.array(dtype=wp.int32)  # shared by every swimmer
    stream: wp.array(dtype=wp.int64)  # per swimmer: the index its noise is keyed by


@wp.func
def load_model(ds: Designs, i: int) -> Model:
    """Swimmer i's model: its design and the laboratory's parameters (Designs)."""
    return make_model(ds.l1[i], ds.l2[i], ds.c1[i], ds.c2[i], ds.lmax1[i], ds.lmax2[i], ds.m1[i], ds.m2[i], ds.m3[i],
                      ds.height[i])
