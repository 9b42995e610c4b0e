"""Benchmarks of the engine.

    swarm bench                        # the engine against scipy's LSODA (runner, baseline)
    swarm bench --device cuda|cpu|auto # sizes 10^3 to 10^6 on one device, side by side with the CPU (device)
    swarm bench --method kvaerno5,...  # one row per integration method against a tight reference (methods)

Modules: `baseline` (the LSODA reference implementation of the steady-state velocity),
`runner` (the LSODA benchmark: populations, warm-up, timings, agreement), `device` (the
device benchmark), `methods` (the method table), `anchor` (the optional diffrax Kvaerno5
baseline) and `report` (the tables). Run as `python -m swarm.bench.NAME`: `engine_speed`
(the accelerated steady state and the methods), `sample_cost` (the samples of a
simulation), `cluster` (local threads against a Dask LocalCluster) and `recording` (the
time to write a recording). benchmarks/README.md has the notes.
"""

from .baseline import BaselineResult
from .baseline import steady_state as lsoda_steady_state
from .device import DEVICE_SIZES, run_device_benchmark
from .methods import run_method_benchmark
from .report import format_device_report, format_method_report, format_report
from .runner import DEFAULT_SIZES, make_box_population, make_population, optimum_field, run_benchmark

__all__ = ["BaselineResult", "DEFAULT_SIZES", "DEVICE_SIZES", "format_device_report", "format_method_report",
           "format_report", "lsoda_steady_state", "make_box_population", "make_population", "optimum_field",
           "run_benchmark", "run_device_benchmark", "run_method_benchmark"]
