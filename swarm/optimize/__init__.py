"""Design optimization: swimmer designs and driving fields found by an evolutionary search
(evosax, CMA-ES by default) on the batch engine, one engine launch per generation.

    import swarm.scenario, swarm.optimize
    sc = swarm.scenario.load("scenarios/optimize-triangle.toml")
    result = swarm.workflows.optimize.optimize(sc, generations=40)
    result.best.score, result.best.pairs[0]          # velocity, {"swimmer": ..., "field": ...}
    swarm.workflows.optimize.write_outputs(result, "out")      # scenario file, history CSV, recording

Objectives: one module each in swarm/optimize/objectives/ (velocity, contrast, robust_contrast,
robust_share), registered in swarm.optimize.objective. Constraint handling is described in
swarm.optimize.space.
"""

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
