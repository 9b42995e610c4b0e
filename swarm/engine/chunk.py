"""A chunk: the unit of work of an engine batch, and the pure function that runs it.

A `Chunk` holds only numpy arrays and plain values (the run kind, its swimmers' design
arrays, the fields they use as a `FieldBank`, the Settings value, the run's parameters and
the per-swimmer inputs), so it pickles and can run in another process or on another
machine. `run_chunk(chunk)` builds the Warp arrays and structs inside the executing process
(the kernels are compiled once, then loaded from the Warp kernel cache on first use) and
returns the outputs as numpy arrays. Every swimmer is integrated independently, so a
swimmer's result does not depend on which chunk it is in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kernels.structs import OUTPUTS
from ..model import LABORATORY, NOMINAL, PARAMS
from ..solve import Settings

KINDS = tuple(OUTPUTS)  # "steady", "simulate"


@dataclass(frozen=True)
class FieldBank:
    """Piece tables of several fields back to back, as the kernels' FieldTable reads them:
    field i owns pieces first[i] .. first[i] + n[i] - 1."""

    start: np.ndarray
    stop: np.ndarray
    kind: np.ndarray
    coef: np.ndarray
    first: np.ndarray
    n: np.ndarray
    period: np.ndarray
    shift: np.ndarray

    @classmethod
    def of(cls, tables) -> "FieldBank":
        """The bank of a list of swarm.fields.PieceTable."""
        n = np.array([t.n for t in tables], np.int32)
        return cls(start=np.concatenate([t.knots[:-1] for t in tables]).astype(np.float64),
                   stop=np.concatenate([t.knots[1:] for t in tables]).astype(np.float64),
                   kind=np.concatenate([t.kind for t in tables]).astype(np.int32),
                   coef=np.concatenate([t.coef for t in tables]).astype(np.float64).reshape(-1, 4),
                   first=np.concatenate([[0], np.cumsum(n)[:-1]]).astype(np.int32), n=n,
                   period=np.array([float(t.period) for t in tables]),
                   shift=np.array([float(t.shift) for t in tables]))

    def struct(self, device: str, laboratory: bool = False):
        from ..kernels.laboratory import module

        return fill(module("field", laboratory).FieldTable, self.__dict__, device)


@dataclass(frozen=True)
class Chunk:
    """Swimmers lo .. lo + size - 1 of a batch of kind 'steady' or 'simulate'.

    design: the model arrays (swarm.model.MODEL_PARAMS) of these swimmers; bank: the
    fields they use; settings: how to integrate; device: where ('cpu', 'cuda:0');
    params: run-wide values (scalars and shared arrays such as the sample times);
    inputs: per-swimmer arrays whose first axis is the swimmer (field_index into `bank`,
    start positions x0); reduce: None, or a module-level function `reduce(chunk, outputs)
    -> outputs` applied where the chunk runs (on a cluster worker: only its results travel
    back and are kept as parts), every output with the swimmer on its first axis."""

    kind: str
    lo: int
    design: dict
    bank: FieldBank
    settings: Settings
    device: str
    params: dict
    inputs: dict
    reduce: object = None

    @property
    def size(self) -> int:
        return int(self.design[PARAMS[0]].size)

    @property
    def laboratory(self) -> bool:
        """Whether a swimmer has a laboratory's parameter off its nominal value (a bead's magnetic
        factor, a wall): the chunk then runs on the kernels compiled with those terms
        (swarm.kernels.laboratory), which at nominal values give the bulk kernels' results bit for bit."""
        return any(np.any(self.design[k] != NOMINAL[k]) for k in LABORATORY if k in self.design)


def warp_array(a, dtype, device: str):
    """`a` as a Warp array of `dtype` on `device`; on the CPU it references the numpy memory
    (no copy: the Warp array keeps `a` alive), elsewhere it is copied to the device."""
    import warp as wp

    scalar = getattr(dtype, "_wp_scalar_type_", dtype)
    a = np.ascontiguousarray(a, dtype=wp.dtype_to_numpy(scalar))
    return wp.array(a, dtype=dtype, device=device, copy=not str(device).startswith("cpu"))


def fill(struct_type, values: dict, device: str):
    """A Warp struct of `struct_type` with every field taken from `values` by name; array
    fields get Warp arrays of the declared dtype, scalars are cast."""
    import warp as wp

    s = struct_type()
    for name, var in struct_type.vars.items():
        v = values[name]
        if wp.types.is_array(var.type) and not isinstance(v, wp.array):
            v = warp_array(v, var.type.dtype, device)
        else:
            v = var.type(v) if var.type in (wp.int32, wp.float64, wp.int64, wp.uint64) else v
        setattr(s, name, v)
    return s


_SOLVER_STRUCTS: dict = {}  # (id(settings), device, laboratory) -> (settings, tableau, controls): reused by a batch


def solver_structs(settings: Settings, device: str, laboratory: bool = False):
    """The method (Tableau) and the controls (Controls) of a run as the kernels read them
    (built once per Settings value, device and kernels package; the kernels only read them)."""
    key = (id(settings), device, laboratory)
    hit = _SOLVER_STRUCTS.get(key)
    if hit is not None and hit[0] is settings:
        return hit[1], hit[2]
    tab, ctl = _solver_structs(settings, device, laboratory)
    if len(_SOLVER_STRUCTS) >= 64:
        _SOLVER_STRUCTS.clear()
    _SOLVER_STRUCTS[key] = (settings, tab, ctl)
    return tab, ctl


def _solver_structs(settings: Settings, device: str, laboratory: bool):
    from ..kernels.laboratory import module
    from ..solve.tableaux import METHOD_KINDS

    Controls, Tableau = module("integrator", laboratory).Controls, module("integrator", laboratory).Tableau
    m = settings.method
    tab = fill(Tableau, {"a": m.a, "pred": m.pred, "b": np.asarray(m.b, float), "e": m.error_weights,
                         "c": np.asarray(m.c, float), "stages": m.stages, "gamma": m.gamma,
                         "exponent": 1.0 / (m.embedded_order + 1), "kind": METHOD_KINDS.index(m.kind),
                         "C": getattr(m, "C", np.zeros((1, 1))), "d": getattr(m, "d", np.zeros(1))}, device)
    c = settings.controller
    ctl = {name: float(getattr(c, name)) for name in ("atol", "rtol", "safety", "fac_min", "fac_max", "beta1", "beta2")}
    ctl.update(dt0=float(c.dt0), dt_min=float(c.dt_min), dt_max=float(min(c.dt_max, 1e300)),
               newton_tol=float(settings.newton.tol),
               max_newton=int(settings.newton.max_iter), max_steps=int(c.max_steps), order=int(settings.order))
    return tab, fill(Controls, ctl, device)


def output_shapes(chunk: Chunk) -> dict:
    """name -> (numpy dtype, shape) of the outputs of `chunk`, as kernels/structs.py declares
    them (OUTPUTS); the swimmer axis is the one of size chunk.size (SWIMMER_AXIS)."""
    samples = chunk.params["sample_t"].size if "sample_t" in chunk.params else 0
    return {o.name: (o.numpy_dtype, o.shape(chunk.size, samples)) for o in OUTPUTS[chunk.kind]}


SWIMMER_AXIS = {o.name: o.swimmer_axis for outputs in OUTPUTS.values() for o in outputs}


def run_chunk(chunk: Chunk) -> dict[str, np.ndarray]:
    """Integrate the swimmers of `chunk` in one kernel launch; outputs as numpy arrays."""
    import warp as wp

    from ..kernels.laboratory import module
    from .startup import cap_kernels, init, preload

    init()
    if chunk.kind not in KINDS:
        raise ValueError(f"chunk.kind: must be one of {KINDS}, got {chunk.kind!r}")
    dev, lab = chunk.device, chunk.laboratory
    cap_kernels(lab)
    runs, structs = module("runs", lab), module("structs", lab)
    tab, ctl = solver_structs(chunk.settings, dev, lab)
    host = {name: np.zeros(shape, dt) for name, (dt, shape) in output_shapes(chunk).items()}
    outs = {name: warp_array(a, wp.int32 if a.dtype == np.int32 else wp.float64, dev) for name, a in host.items()}
    values = {**chunk.params, **chunk.inputs}
    if chunk.kind == "langevin":  # thermal noise (kernels/langevin.py): a fixed step, no work memory
        kernel = module("langevin", lab).langevin_kernel
        run, out = fill(structs.LangevinRun, values, dev), fill(structs.LangevinOut, outs, dev)
        preload(kernel, dev)
        wp.launch(kernel, dim=chunk.size, inputs=[fill(structs.Designs, chunk.design, dev), chunk.bank.struct(dev, lab),
                                                  ctl, run, out], device=dev)
    else:
        if chunk.kind == "steady":
            kernel, run = runs.steady_kernel, fill(structs.SteadyRun, values, dev)
            out = fill(structs.SteadyOut, outs, dev)
        else:
            kernel, run = runs.simulate_kernel, fill(structs.SimulateRun, values, dev)
            out = fill(structs.SimulateOut, outs, dev)
        preload(kernel, dev)
        wp.launch(kernel, dim=chunk.size, inputs=[fill(structs.Designs, chunk.design, dev), chunk.bank.struct(dev, lab),
                                                  tab, ctl, run, out, *runs.work(chunk.kind, chunk.size, dev)],
                  device=dev)
    result = host if str(dev).startswith("cpu") else {name: o.numpy() for name, o in outs.items()}  # CPU: written in place
    return result if chunk.reduce is None else chunk.reduce(chunk, result)
