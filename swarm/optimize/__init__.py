"""Design optimization: swimmer designs and driving fields found by an evolutionary search
(evosax, CMA-ES by default) on the batch engine, one engine launch per generation.

The package is also the call that runs a search (swarm.entry.optimize), from a scenario
file or from the [optimize] table as a dict:

    >>> import swarm
    >>> r = swarm.optimize(optimize={"field_class": "triangle", "objective": "velocity",
    ...     "vary": {"l1": [10, 20], "c1": [4, 12]},
    ...     "fixed": {"l2": 17.0, "c2": 9.8, "hi": 1.02, "lo": 0.55, "dbdt": 0.59},
    ...     "start": {"l1": 13.0, "c1": 6.0}, "population": 4, "generations": 1},
    ...     solver={"max_cycles": 20}, progress=False)
    >>> r.generations, list(r.history())     # one row per generation, the best point in l1 and c1
    (1, ['generation', 'evaluations', 'best', 'generation_best', 'mean', 'sigma', 'feasible', 'l1', 'c1'])
    >>> bool(10 <= r.history()["l1"][-1] <= 20)    # physical parameters, not the unit cube of the search
    True
    >>> sorted(r.best.pairs[0])              # the best design and field
    ['field', 'swimmer']

or `swarm.optimize("scenarios/optimize-triangle.toml", generations=40, out_dir="out")`, which
also writes the best scenario file, the history CSV and the recording.

Objectives: one module each in swarm/optimize/objectives/ (velocity, contrast, robust_contrast,
robust_share), registered in swarm.optimize.objective. Constraint handling is described in
swarm.optimize.space.
"""

import sys as _sys
import types as _types

from .cmaes import DEFAULT_STRATEGY, SearchResult, search, strategy_names
from .contrast import contrast_score, contrast_scores
from .evaluation import Evaluation, evaluate
from .objective import evaluate_candidates
from .space import DOMAIN, FAIL, MIN_GAP, Space
from .spec import OptimizeSpec, parse_optimize
from . import objectives  # noqa: E402,F401  (every objective registers itself)

__all__ = ["DEFAULT_STRATEGY", "DOMAIN", "Evaluation", "FAIL", "MIN_GAP",
           "OptimizeSpec", "SearchResult", "Space", "contrast_score", "contrast_scores",
           "evaluate", "evaluate_candidates", "parse_optimize", "search", "strategy_names"]


class _Package(_types.ModuleType):
    """swarm.optimize: this package, and callable as the search (swarm.entry.optimize). The call
    is the workflow's, a layer above this package (swarm.layers): it is looked up by name when
    called, as the package `swarm` looks up every public name, and nothing here depends on it."""

    def __call__(self, scenario=None, /, **kwargs):
        import importlib

        return importlib.import_module("swarm.entry").optimize(scenario, **kwargs)


_sys.modules[__name__].__class__ = _Package
