"""The registry of the optimizer's objectives, as the field kinds have theirs
(swarm.fields.registry): each objective is one `Objective`, declared and registered in a module
of its own in swarm/optimize/objectives/ (every module there is loaded with swarm.optimize), with
the [optimize] keys it takes, its evaluation of a generation, its summary (the `--json` object
and the lines `swarm optimize` prints) and its recording tab. The scenario's `objective` key, the
search, the written files and the recording all read it, so a new objective is one file
(docs/pages/how-to/extending.md has an example; tests/test_optimize_objectives.py runs it)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..solve import DEFAULT_SETTINGS, Settings
from .evaluation import Evaluation
from .space import Space

PAIRS, SPREAD = "k", "spread"  # the [optimize] keys an objective may take beyond the common ones


@dataclass(frozen=True)
class Objective:
    """One objective of the optimizer.

    name: the value of [optimize] objective; doc: what it scores, in one line; keys: the
    [optimize] keys it takes beyond the common ones: PAIRS ("k": K >= 2 pairs of swimmers and
    waveforms, one scenario file per waveform; without it K = 1, one swimmer under one field)
    and SPREAD ("spread": [optimize.spread], manufactured members; it writes a design
    scenario); evaluate(space, u, settings, penalty, spread) -> Evaluation: the fitness of a
    generation's points u of the unit cube; best_json(result, matrix) -> dict: the "best"
    object of `--json` (matrix: V[i, j] as the written files run it); summary(result, best) ->
    lines of the printed summary about the best (best: that object); recording_tab(result,
    info) -> Markdown lines about the best on the recording's summary tab (info: the `--json`
    object). Optional: members(spec) -> swimmers run per pair of a candidate (default: the
    spread's members, else 1), rank_by_fitness (ties of the score broken by the fitness),
    after_search(result, start) (start: the Evaluation of the start point),
    design_note(result) -> str (what the design scenario's description says was found) and
    starts: the swimmer starts it can score (evaluate then takes start=, "collapsed" or "rest")."""

    name: str
    doc: str
    evaluate: Callable[..., Evaluation]
    best_json: Callable[..., dict]
    summary: Callable[..., list]
    recording_tab: Callable[..., list]
    keys: tuple = ()
    members: Callable | None = None
    rank_by_fitness: bool = False
    after_search: Callable | None = None
    design_note: Callable | None = None
    starts: tuple = ("collapsed",)  # the swimmer starts it can score ([optimize] swimmer_start)
    stress_cases: bool = False  # its members are drawn under every stress case of the envelope (robust_share)

    @property
    def pairs(self) -> bool:
        return PAIRS in self.keys

    @property
    def spread(self) -> bool:
        return SPREAD in self.keys

    def swimmers_per_pair(self, spec) -> int:
        """How many swimmers one pair of one candidate runs per generation."""
        if self.members is not None:
            return self.members(spec)
        return spec.spread.members if spec.spread is not None else 1


_OBJECTIVES: dict[str, Objective] = {}


def register(objective: Objective) -> Objective:
    """Add an objective (its name must be new); returns it."""
    if objective.name in _OBJECTIVES:
        raise ValueError(f"objective {objective.name!r} is registered already")
    if not set(objective.keys) <= {PAIRS, SPREAD}:
        raise ValueError(f"objective {objective.name!r}: keys must be among {PAIRS!r}, {SPREAD!r}")
    if objective.spread and (objective.design_note is None or not objective.pairs):
        raise ValueError(f"objective {objective.name!r}: one that takes {SPREAD!r} writes a design scenario of K "
                         f"families: it takes {PAIRS!r} too and needs a design_note")
    _OBJECTIVES[objective.name] = objective
    return objective


def unregister(name: str):
    """Remove an objective (a test's own)."""
    _OBJECTIVES.pop(name, None)


def names() -> tuple[str, ...]:
    return tuple(_OBJECTIVES)


def get(name: str) -> Objective:
    try:
        return _OBJECTIVES[name]
    except KeyError:
        raise ValueError(f"objective: must be one of {', '.join(map(repr, names()))}, got {name!r}") from None


def evaluate_candidates(space: Space, u, objective: str = "velocity", settings: Settings = DEFAULT_SETTINGS,
                        penalty: float = 1.0, spread=None, start: str = "collapsed", **options) -> Evaluation:
    """Fitness of the points u (n, dim) of the unit cube under the registered `objective` (see
    swarm.optimize.space for the constraint handling; `spread`: the SpreadSpec of an objective
    that takes [optimize.spread]; start: the swimmer start scored, one of the objective's
    `starts`; options: what the objective's evaluate takes beyond these)."""
    obj = get(objective)
    if start not in obj.starts:
        raise ValueError(f"swimmer_start: {objective!r} scores the starts {', '.join(obj.starts)}, not {start!r}")
    if len(obj.starts) > 1:
        options["start"] = start
    return obj.evaluate(space, u, settings, penalty, spread, **options)


def flat_params(pair: dict) -> dict:
    """{"swimmer": {...}, "field": {kind, ...}} as one flat dict (without the kind)."""
    return {**pair["swimmer"], **{k: v for k, v in pair["field"].items() if k != "kind"}}


def velocity_json(result, m) -> dict:
    """The `--json` best of a one-swimmer objective: the velocity the written file runs, the
    search's, and the parameters."""
    b = result.best
    return {"velocity": float(m[0, 0]), "search_velocity": float(b.matrix[0, 0]), "params": flat_params(b.pairs[0])}


def contrast_json(result, m) -> dict:
    """The `--json` best of a pairs objective: the contrast of the matrix m the written files
    run, the search's score, the smallest own velocity, the per-waveform contrasts, m, and the
    parameters of every pair."""
    from .contrast import contrast_score, contrast_scores

    b = result.best
    return {"score": float(contrast_score(m)), "search_score": float(b.score),
            "velocity": float(np.min(np.diagonal(m))),
            "contrasts": contrast_scores(m).tolist(), "matrix": m.tolist(),
            "params": [flat_params(p) for p in b.pairs]}


def robust_json(result, m) -> dict:
    """The `--json` best of a spread objective: contrast_json (the nominal designs as the written
    files run them), with the search's robust score and matrix, the member fractions (measured on
    the re-check's fresh members, with their 95 % intervals in `recheck`; search_fractions: on the
    search's own members, which chose the design) and the spread."""
    from .contrast import contrast_score

    b, s = result.best, result.spec.spread
    searched = {f"S{j + 1}": float(x) for j, x in enumerate(b.fractions)}
    return {**contrast_json(result, m), "search_score": float(contrast_score(b.matrix)), "robust_score": float(b.score),
            "search_matrix": b.matrix.tolist(), "fractions": result.recheck["fractions"] if result.recheck else searched,
            "search_fractions": searched, "recheck": result.recheck,
            "spread": {**({"l": s.l, "c": s.c} if s.given is None else {}), "members": s.members,
                       "quantile": s.quantile, "band": s.band, "seed": s.seed, "uncertainty": s.uncertainty.to_json()}}


def pair_lines(best: dict) -> list[str]:
    """The summary's lines of a pairs objective's best: each waveform's row of the matrix and each
    pair's parameters."""
    lines = [f"  waveform {i + 1} (velocity, a/tau): " + "  ".join(f"S{j + 1} {v:+.5f}" for j, v in enumerate(row))
             for i, row in enumerate(best["matrix"])]
    return lines + [f"  pair {i + 1}: " + ", ".join(f"{k} = {v:.6g}" for k, v in p.items())
                    for i, p in enumerate(best["params"])]
