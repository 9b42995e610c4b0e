"""Design optimization: swimmer designs and driving fields found by an evolutionary search
(evosax, CMA-ES by default) on the batch engine, one engine launch per generation.

    import swarm.scenario, swarm.optimize
    sc = swarm.scenario.load("scenarios/optimize-triangle.toml")
    result = swarm.workflows.optimize.optimize(sc, generations=40)
    result.best.score, result.best.pairs[0]          # velocity, {"swimmer": ..., "field": ...}
    swarm.workflows.optimize.write_outputs(result, "out")      # scenario file, history CSV, recording

Objectives: "velocity" (the steady-state velocity of one swimmer under its field) and
"contrast" (K swimmers x K waveforms, score min_i (V_ii - max_{j != i} |V_ij|), see
swarm.optimize.contrast). Constraint handling is described in swarm.optimize.space.
"""

from .cmaes import DEFAULT_STRATEGY, SearchResult, search, strategy_names
from .contrast import contrast_score, contrast_scores
from .evaluation import Evaluation, evaluate
from .objective import evaluate_candidates
from .space import DOMAIN, FAIL, MIN_GAP, Space
from .spec import OptimizeSpec, parse_optimize

__all__ = ["DEFAULT_STRATEGY", "DOMAIN", "Evaluation", "FAIL", "MIN_GAP", 
           "OptimizeSpec", "SearchResult", "Space", "contrast_score", "contrast_scores",
           "evaluate", "evaluate_candidates", "parse_optimize", "search", "strategy_names"]
