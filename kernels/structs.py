"""The named inputs and outputs of the run kernels (kernels/runs.py), filled by name on the
host (swarm/engine/chunk.py): the designs of a launch, the settings of a steady-state or
simulate run, their outputs, and the samples a simulation writes."""

import warp as wp

wp.set_module_options({"enable_backward": False})

f64 = wp.float64


@wp.struct
class Designs:
    """The designs of the swimmers of one launch, one entry per swimmer (SPEC names)."""

    l1: wp.array(dtype=wp.float64)
    l2: wp.array(dtype=wp.float64)
    c1: wp.array(dtype=wp.float64)
    c2: wp.array(dtype=wp.float64)
    lmax1: wp.array(dtype=wp.float64)
    lmax2: wp.array(dtype=wp.float64)


@wp.struct
class Samples:
    """Sample times t (T,) and the bead positions x (T, N, 3) written at them; empty
    arrays when a run stores no samples."""

    t: wp.array(dtype=wp.float64)
    x: wp.array3d(dtype=wp.float64)


@wp.struct
class SteadyRun:
    headstart: wp.float64  # periods integrated before t = 0
    max_cycles: wp.int32
    cycle_tol: wp.float64
    accelerate: wp.int32  # 1: Newton on the period map (kernels/periodic.py)
    field_index: wp.array(dtype=wp.int32)  # per swimmer, into the field bank


@wp.struct
class SteadyOut:
    velocity: wp.array(dtype=wp.float64)
    displacement: wp.array(dtype=wp.float64)
    cycles: wp.array(dtype=wp.int32)
    final_t: wp.array(dtype=wp.float64)
    final_x: wp.array2d(dtype=wp.float64)
    status: wp.array(dtype=wp.int32)
    steps: wp.array(dtype=wp.int32)
    rhs_evals: wp.array(dtype=wp.int32)
    jac_evals: wp.array(dtype=wp.int32)
    accelerated: wp.array(dtype=wp.int32)  # 1: a Newton step on the period map was taken
    refined: wp.array(dtype=wp.int32)  # times the tolerance was tightened tenfold (noisy period map)
    multiplier: wp.array(dtype=wp.float64)  # spectral radius of the last cycle's monodromy (NaN: not tracked)


@wp.struct
class SimulateRun:
    collapsed: wp.int32  # 1: start collapsed at t0 (SPEC section 3); 0: start at x0
    t0: wp.float64
    t1: wp.float64
    field_index: wp.array(dtype=wp.int32)
    x0: wp.array2d(dtype=wp.float64)  # (N, 3) bead positions at t0


@wp.struct
class SimulateOut:
    samples: Samples
    final_x: wp.array2d(dtype=wp.float64)
    status: wp.array(dtype=wp.int32)
    steps: wp.array(dtype=wp.int32)
    rhs_evals: wp.array(dtype=wp.int32)
    jac_evals: wp.array(dtype=wp.int32)
