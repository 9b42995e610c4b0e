"""`swarm analyze bifurcation | phase-diagram | curvature`: outputs, JSON, recordings, errors."""

import contextlib
import csv
import json
import shutil
import subprocess

import numpy as np
import pyarrow as pa
import pytest

from swarm.analysis import bifurcation as bif
from swarm.cli import main

OPTIMUM_SCENARIO = """
[scenario]
name = "loops-test"

[[swimmers]]
name = "opt"
l1 = 13.2
l2 = 17.0
c1 = 8.1
c2 = 9.8

[field]
kind = "triangle"
hi = 1.02
lo = 0.55
dbdt = 0.59
phi0 = 0.3

[analysis]
points = 40
"""

GRID_SCENARIO = """
[scenario]
name = "grid-test"

[[swimmers]]
name = "grid"
l1 = {linspace = [12.5, 25.0, 3]}
l2 = 25.0
c1 = {linspace = [4.0, 10.0, 4]}
c2 = 10.0

[field]
kind = "triangle"
hi = 1.0
lo = 0.0
dbdt = 1e-3
"""


def run_json(capsys, *argv):
    assert main(list(argv) + ["--json"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1  # exactly one JSON object
    return json.loads(out)


def chunks_by_entity(path):
    from rerun.chunk import RrdReader

    out = {}
    for ch in RrdReader(str(path)).store().stream():
        out.setdefault(ch.entity_path, []).append(ch)
    return out


def scalar_series(chunks):
    for ch in chunks:
        if not ch.is_static:
            rb = ch.to_record_batch()
            col = [n for n in rb.schema.names if n.endswith(":scalars")][0]
            from swarm.outputs.recording.timelines import tau_scale

            name = next(n for n in ch.timeline_names if tau_scale(n))  # dimensionless time: t seconds = t tau
            t = rb.column(name).cast(pa.int64()).to_numpy() * 1e-9
            v = np.array([x[0] for x in rb.column(col).to_pylist()])
            return t, v
    raise AssertionError("no temporal data")


def test_bifurcation_json_and_files(capsys, tmp_path):
    png, table = tmp_path / "b.png", tmp_path / "b.csv"
    r = run_json(capsys, "analyze", "bifurcation", "--eps", "0.75", "--png", str(png), "--csv", str(table),
                 "--stiffness", "10")
    b = bif.saddle_nodes(0.75)
    assert r["eps"] == 0.75
    assert r["collapse"] == {"r": pytest.approx(b.collapse.r), "beta": pytest.approx(b.collapse.beta)}
    assert r["detach"]["r"] < r["collapse"]["r"] and r["detach"]["beta"] < r["collapse"]["beta"]
    assert [len([p for p in e["points"] if p["stable"]]) for e in r["equilibria"]] == [1, 2, 1]
    assert r["field"]["h_collapse"] == pytest.approx(b.collapse.beta * np.sqrt(10))
    assert png.read_bytes()[:4] == b"\x89PNG"
    rows = list(csv.DictReader(table.open()))
    assert len(rows) > 100 and float(rows[0]["eps"]) > bif.CUSP_EPS
    assert all(float(x["r_detach"]) < float(x["r_collapse"]) for x in rows)


def test_bifurcation_below_the_cusp(capsys, tmp_path):
    r = run_json(capsys, "analyze", "bifurcation", "--eps", "0.5", "--out", str(tmp_path))
    assert r["collapse"] is None and r["detach"] is None and r["hysteretic"] is False
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bifurcation-eps0.5.png", "bifurcation-locations.csv"]


@pytest.mark.parametrize("argv", [["--eps", "1.2"], ["--eps", "0"], ["--eps", "0.75", "--beta", "x"],
                                  ["--eps", "0.75", "--beta", "-1"], ["--eps", "0.75", "--stiffness", "-3"]])
def test_bifurcation_invalid_input(capsys, tmp_path, argv):
    assert main(["analyze", "bifurcation", *argv, "--out", str(tmp_path)]) == 2
    assert "error" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_phase_diagram_command(capsys, tmp_path):
    r = run_json(capsys, "analyze", "phase-diagram", "--resolution", "6", "--out", str(tmp_path))
    assert r["grid"]["swimmers"] == 36 and r["grid"]["c_ratio"] == [0.1, 2.0, 6]
    assert r["max"]["displacement"] >= r["min"]["displacement"]
    assert {"c_ratio", "l_ratio", "displacement", "regime"} <= set(r["max"])
    names = {p.name for p in tmp_path.iterdir()}
    assert names == {"phase-diagram.csv", "phase-diagram.png", "phase-diagram.rrd"}
    rows = list(csv.DictReader((tmp_path / "phase-diagram.csv").open()))
    assert len(rows) == 36
    best = max(rows, key=lambda x: float(x["displacement"]))
    assert float(best["displacement"]) == pytest.approx(r["max"]["displacement"])
    assert float(best["c_ratio"]) == pytest.approx(r["max"]["c_ratio"])
    # the recording holds the loops of the representatives of the regimes
    ents = chunks_by_entity(tmp_path / "phase-diagram.rrd")
    loops = [e for e in ents if e.startswith("/config/") and e.endswith("/loop")]
    assert len(loops) == len(r["regimes"]) >= 1
    assert "/plots/field" in ents


def test_phase_diagram_from_a_scenario_grid(capsys, tmp_path):
    sc = tmp_path / "grid.toml"
    sc.write_text(GRID_SCENARIO)
    r = run_json(capsys, "analyze", "phase-diagram", str(sc), "--out", str(tmp_path), "--rrd", "-", "--png", "-")
    assert r["scenario"] == "grid-test"
    assert r["grid"]["c_ratio"] == [0.4, 1.0, 4] and r["grid"]["l_ratio"] == [0.5, 1.0, 3]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid-test-phase-diagram.csv", "grid.toml"]


def test_phase_diagram_from_an_analysis_section(capsys, tmp_path):
    sc = tmp_path / "section.toml"
    sc.write_text('[scenario]\nname = "section-test"\n\n[analysis]\nresolution = [3, 2]\nc_ratio = [0.5, 0.9]\n'
                  'l_ratio = [0.6, 0.8]\nl2 = 20.0\n')
    r = run_json(capsys, "analyze", "phase-diagram", str(sc), "--out", str(tmp_path), "--rrd", "-", "--png", "-")
    assert r["grid"]["c_ratio"] == [0.5, 0.9, 3] and r["grid"]["l_ratio"] == [0.6, 0.8, 2]
    assert r["field"]["period"] == pytest.approx(2000.0)  # no [field]: the quasi-static triangle
    assert r["max"]["l2"] == 20.0 and r["max"]["l1"] in (pytest.approx(12.0), pytest.approx(16.0))
    sc.write_text('[scenario]\nname = "bad"\n\n[analysis]\nresolution = 1\n')
    assert main(["analyze", "phase-diagram", str(sc), "--out", str(tmp_path)]) == 2
    assert "analysis.resolution" in capsys.readouterr().err


def test_phase_diagram_invalid_input(capsys, tmp_path):
    for argv in (["--resolution", "1"], ["--resolution", "4,x"], ["--c-ratio", "2,1"], ["--l-ratio", "0.05,1"]):
        assert main(["analyze", "phase-diagram", *argv, "--out", str(tmp_path)]) == 2
    sc = tmp_path / "bad.toml"
    sc.write_text(GRID_SCENARIO.replace("l1 = {linspace = [12.5, 25.0, 3]}", "l1 = [12.5, 20.0, 25.0]")
                  .replace("c1 = {linspace = [4.0, 10.0, 4]}", "c1 = [4.0, 6.0, 10.0]"))
    assert main(["analyze", "phase-diagram", str(sc), "--out", str(tmp_path)]) == 2
    assert "grid" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_curvature_from_a_scenario(capsys, tmp_path):
    sc = tmp_path / "opt.toml"
    sc.write_text(OPTIMUM_SCENARIO)
    r = run_json(capsys, "analyze", "curvature", str(sc), "--out", str(tmp_path))
    s = r["swimmers"][0]
    assert s["label"] == "opt[0]" and s["status"] == "ok"
    assert s["displacement"] == pytest.approx(0.7691, rel=2e-3)  # SPEC section 9
    assert s["area_integral"] == pytest.approx(s["displacement"], rel=0.01)
    assert r["map"]["x12"][2] == 40 and r["map"]["f_min"] > 0
    rrd = tmp_path / "loops-test-curvature.rrd"
    ents = chunks_by_entity(rrd)
    assert {"/config/opt_0/loop", "/config/opt_0/state", "/plots/displacement/opt_0", "/plots/field",
            "/analysis/summary"} <= set(ents)
    t, x2 = scalar_series(ents["/plots/displacement/opt_0"])
    # the recorded swimmer path covers one period and ends one displacement per cycle away
    assert t[0] == pytest.approx(0) and t[-1] == pytest.approx(r["field"]["period"], abs=1e-3)
    assert x2[-1] == pytest.approx(s["displacement"], rel=1e-3)
    rows = list(csv.DictReader((tmp_path / "loops-test-curvature.csv").open()))
    assert len(rows) == 40 * 40 and all(float(x["f"]) > 0 for x in rows[:50])
    if shutil.which("rerun"):
        assert subprocess.run(["rerun", "rrd", "verify", str(rrd)], capture_output=True).returncode == 0


def test_curvature_with_explicit_swimmers(capsys, tmp_path):
    r = run_json(capsys, "analyze", "curvature", "--swimmer", "18.75,25,7.5,10", "--swimmer", "25,18.75,10,7.5",
                 "--points", "30", "--out", str(tmp_path), "--rrd", "-", "--csv", "-")
    a, b = r["swimmers"]
    assert a["displacement"] > 1.0  # the full loop under the quasi-static field
    assert b["displacement"] == pytest.approx(-a["displacement"], rel=1e-3)  # its mirror image swims backwards
    for s in (a, b):
        assert abs(s["relative_difference"]) < 0.03
    assert sorted(p.name for p in tmp_path.iterdir()) == ["curvature.png"]


@pytest.mark.parametrize("argv", [["--swimmer", "1,2,3"], ["--swimmer", "13,17,8,x"], ["--swimmer", "3,17,8,9"],
                                  ["--points", "1"], ["--x12", "1,20"], ["--order", "0"]])
def test_curvature_invalid_input(capsys, tmp_path, argv):
    with pytest.raises(SystemExit) if argv[0] == "--order" else contextlib.nullcontext():
        assert main(["analyze", "curvature", *argv, "--out", str(tmp_path)]) == 2
    assert not list(tmp_path.iterdir())
