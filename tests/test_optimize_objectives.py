"""The optimizer's objectives are a registry: each declares its keys, its evaluation, its summary
and its recording tab, and nothing else names an objective. A toy objective registered here runs
through `swarm optimize` like the shipped ones."""

import ast
import json
from pathlib import Path

import pytest

from swarm.cli import main
from swarm.optimize import objective as registry
from swarm.optimize.evaluation import nominal_runs
from swarm.optimize.objective import Objective, register, unregister, velocity_json
from swarm.scenario import shipped_dir

ROOT = Path(__file__).resolve().parents[1]
BUILTIN = ("contrast", "robust_contrast", "robust_share", "velocity")


def test_every_shipped_objective_is_registered_from_its_own_module():
    assert set(BUILTIN) <= set(registry.names())
    for name in BUILTIN:
        assert registry.get(name).evaluate.__module__ == f"swarm.optimize.objectives.{name}"


def test_an_unknown_objective_names_the_registered_ones():
    with pytest.raises(ValueError, match="objective: must be one of 'contrast', .*'velocity', got 'fastest'"):
        registry.get("fastest")


def _names_an_objective(path: Path) -> list[int]:
    """Lines of `path` that compare something with a shipped objective's name."""
    lines = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Compare):
            parts = [node.left, *node.comparators]
            named = [p for p in parts if isinstance(p, ast.Constant) and p.value in BUILTIN]
            named += [e for p in parts if isinstance(p, (ast.Tuple, ast.List, ast.Set)) for e in p.elts
                      if isinstance(e, ast.Constant) and e.value in BUILTIN]
            if named:
                lines.append(node.lineno)
    return lines


def test_no_module_compares_objective_names():
    found = {str(p.relative_to(ROOT)): n for p in sorted((ROOT / "swarm").rglob("*.py"))
             if "kernels" not in p.parts and (n := _names_an_objective(p))}
    assert found == {}


def test_the_name_check_sees_a_comparison(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("if sp.objective == 'robust_share' or x in ('velocity', 'contrast'):\n    pass\n")
    assert _names_an_objective(f) == [1, 1]


BACKWARDS_TAB = "- slowest backwards velocity"


def _backwards():
    """A toy objective: the swimmer that swims backwards fastest (the velocity, negated)."""
    return Objective(
        name="backwards", doc="the steady velocity of one swimmer, negated",
        evaluate=lambda space, u, settings, penalty, spread: nominal_runs(space, u, settings, penalty,
                                                                          lambda V: -V[:, 0, 0]),
        best_json=velocity_json,
        summary=lambda result, best: [f"best backwards velocity {best['velocity']:.6f} a/tau"],
        recording_tab=lambda result, info: [f"{BACKWARDS_TAB}: {info['best']['velocity']:.6g} a/τ"])


def test_a_toy_objective_runs_through_swarm_optimize(tmp_path, capsys):
    text = (shipped_dir() / "optimize-triangle.toml").read_text()
    scenario = tmp_path / "backwards.toml"
    scenario.write_text(text.replace('objective = "velocity"', 'objective = "backwards"'))
    register(_backwards())
    try:
        out = tmp_path / "out"
        rc = main(["optimize", str(scenario), "--generations", "2", "--population", "6", "--out", str(out),
                   "--no-progress"])
        printed = capsys.readouterr().out
        assert rc == 0, printed
        assert "optimize optimize-triangle: backwards, triangle class, K = 1" in printed
        assert "best backwards velocity" in printed
        files = sorted(p.name for p in out.iterdir())
        assert files == ["optimize-triangle-best.toml", "optimize-triangle-history.csv",
                         "optimize-triangle-optimize.rrd"]
        from swarm.outputs.recording import read_recording

        tab = read_recording(out / "optimize-triangle-optimize.rrd").static["/optimize"]["TextDocument:text"]
        assert BACKWARDS_TAB in str(tab[0]) and "- objective: backwards" in str(tab[0])
        rc = main(["optimize", str(scenario), "--generations", "2", "--population", "6", "--json",
                   "--out", str(tmp_path / "again"), "--no-progress", "--no-recording"])
        js = json.loads(capsys.readouterr().out)
        assert rc == 0 and js["objective"] == "backwards"
        assert js["best"]["search_velocity"] <= -js["start_score"]  # never forwards of the start (score -v)
        # the written file reproduces it
        assert js["best"]["velocity"] == pytest.approx(js["best"]["search_velocity"], abs=1e-9)
    finally:
        unregister("backwards")
    assert "backwards" not in registry.names()
