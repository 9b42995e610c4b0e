"""objective = "velocity": the steady-state velocity of one swimmer under its field (K = 1)."""

from __future__ import annotations

from ..evaluation import nominal_runs
from ..objective import Objective, register, velocity_json


def _evaluate(space, u, settings, penalty, spread, start="collapsed"):
    return nominal_runs(space, u, settings, penalty, lambda V: V[:, 0, 0], start)


def _summary(result, best: dict) -> list[str]:
    same = abs(best["velocity"] - best["search_velocity"]) <= 1e-9
    check = "reproduced by the written scenario" if same else f"the search gave {best['search_velocity']:.6f}"
    um_s = float(result.scenario.units.velocity_um_s(best["velocity"]))
    return [f"best velocity {best['velocity']:.6f} a/tau = {um_s:.4g} "
            f"um/s ({check})", "  " + ", ".join(f"{k} = {v:.6g}" for k, v in best["params"].items())]


def _recording_tab(result, info: dict) -> list[str]:
    v = info["best"]["velocity"]
    return [f"- best velocity: {v:.6g} a/τ ({float(result.scenario.units.velocity_um_s(v)):.4g} µm/s) "
            f"(generation {result.best.generation})"]


VELOCITY = register(Objective(name="velocity", doc="the steady-state velocity of one swimmer under its field",
                              evaluate=_evaluate, best_json=velocity_json, summary=_summary,
                              recording_tab=_recording_tab, starts=("collapsed", "rest")))
