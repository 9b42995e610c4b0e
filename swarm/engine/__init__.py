"""The engine: batches of swimmers integrated by the Warp kernels under one field.

`steady_state` and `simulate` (batch.py) are the public runs; chunk.py holds the unit of
work (Chunk, run_chunk) that an executor runs; launch.py the device choice, the local
executor and the sharded launches (its docstring describes the executor interface)."""

from .batch import SteadyState, Trajectory, check_start, sample_times, simulate, steady_state
from .chunk import Chunk, FieldBank, run_chunk, solver_structs
from .launch import (LocalExecutor, Progress, default_threads, init, launch_sharded, make_chunks, resolve_device,
                     shards)


def field_struct(fields, device: str):
    """The kernels' FieldTable of a list of fields (the bank of their piece tables)."""
    return FieldBank.of([f.table for f in fields]).struct(device)


__all__ = ["Chunk", "FieldBank", "LocalExecutor", "Progress", "SteadyState", "Trajectory", "check_start",
           "default_threads", "field_struct", "init", "launch_sharded", "make_chunks", "resolve_device", "run_chunk",
           "sample_times", "shards", "simulate", "solver_structs", "steady_state"]
