"""The engine: batches of swimmers integrated by the Warp kernels under one field.

`steady_state` and `simulate` (batch.py) are the public runs; launch.py holds the device
choice, the structs the kernels read and the sharded launches."""

from .batch import SteadyState, Trajectory, check_start, sample_times, simulate, steady_state
from .launch import Progress, default_threads, field_struct, init, launch_sharded, resolve_device, shards, solver_structs

__all__ = ["Progress", "SteadyState", "Trajectory", "check_start", "default_threads", "field_struct", "init",
           "launch_sharded", "resolve_device", "sample_times", "shards", "simulate", "solver_structs", "steady_state"]
