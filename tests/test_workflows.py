"""The workflow layer: each command as a library function to a result with to_json(), text()
and write(out_dir); writing later gives the same files as writing during the run."""

import json

import pytest

from swarm.errors import ScenarioError

from swarm.scenario import load, shipped_dir
from swarm.workflows import analyze
from swarm.workflows.run import run_scenario

SC = shipped_dir()


def test_writing_a_result_runs_nothing(tmp_path, monkeypatch):
    """The last cycle a recording of a steady run shows is simulated by run_scenario, never by
    write; a result that holds no cycle refuses to write a recording instead of running one."""
    from swarm.engine import launch

    sc = load(SC / "paper-triangle-optimum.toml")
    result = run_scenario(sc, out_dir=str(tmp_path / "a"), write=False, progress=False)
    bare = run_scenario(sc, write=False, progress=False)
    launches = []
    real = launch.launch_sharded
    monkeypatch.setattr(launch, "launch_sharded", lambda kind, *a, **k: launches.append(kind) or real(kind, *a, **k))
    files = result.write(str(tmp_path / "a"))
    assert "recording" in files and (tmp_path / "a" / f"{sc.name}.rrd").is_file()
    with pytest.raises(ValueError, match="recording and figure: this result holds no recorded cycle"):
        bare.write(str(tmp_path / "b"))
    assert launches == [] and not (tmp_path / "b").exists()


def test_run_written_later_equals_written_during_the_run(tmp_path):
    sc = load(SC / "paper-independent-control.toml")
    during = run_scenario(sc, out_dir=str(tmp_path / "a"), progress=False)
    later = run_scenario(sc, out_dir=str(tmp_path / "b"), write=False, progress=False)
    assert later.written == {}
    files = later.write(str(tmp_path / "b"))
    assert set(files) == set(during.written) and "table" in files
    a, b = (tmp_path / d / f"{sc.name}.csv" for d in ("a", "b"))
    assert a.read_text() == b.read_text()
    assert later.to_json()["swimmers"] == during.to_json()["swimmers"]
    text = later.text()
    assert text.splitlines()[0].startswith(f"scenario {sc.name}:") and f"wrote table: {files['table']}" in text


def test_analysis_results_have_the_uniform_interface(tmp_path):
    bif = analyze.bifurcation(0.75, [0.2], None)
    files = bif.write(str(tmp_path), png="-")
    assert list(files) == ["table"] and (tmp_path / "bifurcation-locations.csv").is_file()
    assert json.loads(json.dumps(bif.to_json()))["eps"] == 0.75 and "wrote table" in bif.text()

    cu = analyze.curvature(None, swimmers=[("full", [18.75, 25.0, 7.5, 10.0])], points=12, log=lambda m: None)
    assert cu.to_json()["files"] == {}
    files = cu.write(str(tmp_path), rrd="-", png="-")
    assert files == {"table": str(tmp_path / "curvature.csv")}
    js = json.loads(json.dumps(cu.to_json(), default=float))
    assert js["swimmers"][0]["label"] == "full" and js["files"] == files
    assert cu.text().startswith("curvature: f on 12 x 12")  # the default name is not repeated


def test_analysis_options_fill_what_the_scenario_leaves_open(tmp_path):
    sc_file = tmp_path / "s.toml"
    sc_file.write_text('[scenario]\nname = "opts"\n\n[solver]\norder = 4\n\n[analysis]\npoints = 9\n')
    sc = load(sc_file)
    cu = analyze.curvature(sc, swimmers=[("s", [18.75, 25.0, 7.5, 10.0])], x12=(5.0, 30.0), x23=(5.0, 30.0),
                           log=lambda m: None)
    assert cu.settings.hydro_order == 4 and cu.to_json()["order"] == 4  # the scenario's solver
    assert cu.cmap.x12.size == 9 and cu.cmap.x12[0] == 5.0  # [analysis] points, the option's range
    assert analyze.curvature(sc, swimmers=[("s", [18.75, 25.0, 7.5, 10.0])], hydro_order=6, points=5,
                             log=lambda m: None).settings.hydro_order == 6  # the option wins
    no_hydrodynamics = tmp_path / "order0.toml"
    no_hydrodynamics.write_text('[scenario]\nname = "order0"\n\n[solver]\norder = 0\n\n[analysis]\npoints = 5\n')
    with pytest.raises(ScenarioError, match="solver.order: the curvature needs hydrodynamic interaction"):
        analyze.curvature(load(no_hydrodynamics), log=lambda m: None)


def workflow_result_classes():
    """Every class of the workflow modules that the CLI prints (it has to_json)."""
    import importlib
    import inspect as pyinspect

    found = []
    for name in ("run", "design", "optimize", "analyze", "inspect", "catalog"):
        mod = importlib.import_module(f"swarm.workflows.{name}")
        found += [c for _, c in pyinspect.getmembers(mod, pyinspect.isclass)
                  if c.__module__ == mod.__name__ and hasattr(c, "to_json")]
    return found


def test_every_workflow_result_satisfies_the_result_protocol(tmp_path):
    import inspect as pyinspect

    from swarm.workflows.inspect import RecordingSummary
    from swarm.workflows.result import WorkflowResult

    classes = workflow_result_classes()
    names = {c.__name__ for c in classes}
    assert {"RunResult", "DesignRun", "OptimizeResult", "BifurcationAnalysis", "PhaseDiagramAnalysis",
            "CurvatureAnalysis", "RecordingSummary"} <= names, names
    for cls in classes:
        for method in ("to_json", "text", "write"):
            assert callable(getattr(cls, method, None)), f"{cls.__name__}.{method} is missing"
        write = pyinspect.signature(cls.write)
        write.bind(None, str(tmp_path))  # write(out_dir) works; every further parameter has a default
        assert [p for p in pyinspect.signature(cls.text).parameters] == ["self"]
        assert [p for p in pyinspect.signature(cls.to_json).parameters] == ["self"]
    sc = load(SC / "paper-independent-control.toml")
    for result in (run_scenario(sc, write=False, progress=False), RecordingSummary({})):
        assert isinstance(result, WorkflowResult)
    assert RecordingSummary({}).write(str(tmp_path)) == {}
