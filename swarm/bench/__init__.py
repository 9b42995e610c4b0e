"""Speed benchmark of the engine against scipy's LSODA (issue 2, "Speed").

    swarm bench                 # N = 100, 1000, 10000; LSODA on 50 of the same swimmers
    swarm bench --quick         # N up to 1000, a smaller LSODA subset, one repeat
    swarm bench --json          # one JSON object on stdout instead of the table

Modules: `baseline` (the LSODA reference implementation of the steady-state velocity),
`runner` (the benchmark: populations, warm-up, timings, agreement) and `report` (the table).
"""

from .baseline import BaselineResult
from .baseline import steady_state as lsoda_steady_state
from .report import format_report
from .runner import DEFAULT_SIZES, make_population, optimum_field, run_benchmark

__all__ = ["BaselineResult", "DEFAULT_SIZES", "format_report", "lsoda_steady_state", "make_population",
           "optimum_field", "run_benchmark"]
