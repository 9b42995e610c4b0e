"""The engine: batches of swimmers integrated by the Warp kernels under one field.

`steady_state` and `simulate` (batch.py) are the public runs (`simulate_reduced`: a simulation
whose samples are reduced where each chunk runs); chunk.py holds the unit of
work (Chunk, run_chunk) that an executor runs; launch.py the sharded launch of a batch;
executors.py the executor interface, the local executor and the `executing` block; device.py
the device policy (SWARM_DEVICE); startup.py Warp's start-up (init, the register cap of
SWARM_CUDA_MAX_REGISTERS, the compile notice)."""

from .batch import SteadyState, Trajectory, check_start, sample_times, simulate, simulate_reduced, steady_state
from .chunk import Chunk, FieldBank, run_chunk, solver_structs
from .device import default_threads, resolve_device
from .executors import LocalExecutor, current_executor, executing, takes_executor
from .launch import Progress, launch_sharded, make_chunks, shards
from .startup import init, register_cap, register_cap_source


def field_struct(fields, device: str):
    """The kernels' FieldTable of a list of fields (the bank of their piece tables)."""
    return FieldBank.of([f.table for f in fields]).struct(device)


__all__ = ["Chunk", "FieldBank", "LocalExecutor", "Progress", "SteadyState", "Trajectory", "check_start",
           "current_executor", "default_threads", "executing", "field_struct", "init", "launch_sharded", "make_chunks",
           "register_cap", "register_cap_source", "resolve_device", "run_chunk", "sample_times", "shards", "simulate",
           "simulate_reduced", "solver_structs", "steady_state", "takes_executor"]
