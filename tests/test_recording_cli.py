"""`swarm inspect`: the summary of a recording, as text and as JSON, and its errors."""

import json

import pytest

import swarm
from swarm.cli import main
from swarm.outputs.recording import write_recording

FIELD = swarm.Triangle(1.02, 0.55, 0.59, phi0=0.3)


@pytest.fixture(scope="module")
def rrd(tmp_path_factory):
    pop = swarm.Population(l1=[13.2, 13.0, 13.4, 13.1], l2=17.0, c1=[8.1, 6.0, 8.0, 7.0], c2=[9.8, 6.9, 9.0, 8.0])
    tr = swarm.simulate(pop, FIELD, 0.0, FIELD.period, samples=61)
    path = tmp_path_factory.mktemp("inspect") / "four.rrd"
    write_recording(path, tr, pop, FIELD, groups=[("fast", [0, 2, 3]), ("slow", [1])], max_swimmers=3,
                    scenario_text="[scenario]\nname = 'four'\n", scenario_name="four")
    return path


def test_inspect_json(rrd, capsys):
    assert main(["inspect", str(rrd), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scenario"] == "four" and out["mode"] == "simulate"
    assert out["swimmers"] == 3 and out["population"] == 4
    assert [(g["name"], g["logged"]) for g in out["groups"]] == [("fast", 2), ("slow", 1)]
    assert out["groups"][0]["status"] == {"ok": 2}
    assert out["samples"] == 61
    assert out["time"]["sim_time"] == pytest.approx([0.0, FIELD.period], abs=1e-8)
    assert out["time"]["physical_time_s"][1] == pytest.approx(FIELD.period * swarm.DEFAULT_UNITS.tau, rel=1e-6)
    assert "/world/fast/beads" in out["entities"] and "/scenario" in out["entities"]
    assert out["has_blueprint"] and {"3D", "TimeSeries"} <= {v["kind"] for v in out["views"]}


def test_inspect_text(rrd, capsys):
    assert main(["inspect", str(rrd)]) == 0
    out = capsys.readouterr().out
    assert "3 of 4 logged" in out and "/plots/field" in out and "units of tau" in out and "fast" in out


@pytest.mark.parametrize("name, content, message", [
    ("missing.rrd", None, "no such file"),
    ("notes.txt", "hello", "not a .rrd file"),
    ("garbage.rrd", "not a recording", "not a readable rerun recording"),
])
def test_inspect_bad_input_exits_2(tmp_path, capsys, name, content, message):
    path = tmp_path / name
    if content is not None:
        path.write_text(content)
    assert main(["inspect", str(path)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
