"""What the objectives share: one generation's evaluation (`Evaluation`) and the engine call
that runs every candidate's swimmers in one launch (`evaluate`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..engine import SteadyState, steady_state
from ..fields import Field
from ..population import Population
from ..solve import DEFAULT_SETTINGS, Settings


def evaluate(pop: Population, fields: list[Field], field_index=None,
             settings: Settings = DEFAULT_SETTINGS, allow_unsafe: bool = False) -> SteadyState:
    """Steady state of swimmer i under fields[field_index[i]] for every i, in one launch.

    field_index omitted: one field per swimmer. This is the engine's field bank
    (`swarm.steady_state` with a list of fields). allow_unsafe: for the field-error cases of
    a robust objective, which play the candidates' waveforms beyond the limits on purpose."""
    return steady_state(pop, list(fields), settings=settings, field_index=field_index, progress=False,
                        allow_unsafe=allow_unsafe)


@dataclass
class Evaluation:
    """One generation's results, per candidate (n of them, K pairs each).

    fitness: what the search maximizes (score minus penalties, FAIL - violation when
    infeasible or failed); score: the objective at the repaired point (nan when not
    feasible); matrix: V[c, i, j], swimmer j under waveform i (nan when not run);
    feasible: built and every run ok; params: repaired parameters {name: (n, K)};
    violation, outside: constraint violation and squared distance clipped (unit cube)."""

    fitness: np.ndarray
    score: np.ndarray
    matrix: np.ndarray
    feasible: np.ndarray
    params: dict
    violation: np.ndarray
    outside: np.ndarray
    runs: int
    fractions: np.ndarray | None = None  # robust: (n, K) share of each family's members that behave
    shares: np.ndarray | None = None  # robust_share: (n, cases, K) share inside the band per case
    cases: list | None = None  # robust_share: the case names
    members: int = 0  # robust: members per family (and case)
