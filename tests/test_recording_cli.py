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


def _messages(data: bytes) -> list[int]:
    """Where each message of an .rrd stream starts (after the 12-byte file header, each
    message is an 8-byte kind, an 8-byte length and that many bytes)."""
    starts, pos = [], 12
    while pos + 16 <= len(data):
        starts.append(pos)
        pos += 16 + int.from_bytes(data[pos + 8:pos + 16], "little")
    return starts


def _inspect(path):
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    return subprocess.run([sys.executable, "-m", "swarm", "inspect", str(path)], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(root)}, timeout=300)


def _damaged(rrd, tmp_path, name, change):
    data = bytearray(rrd.read_bytes())
    change(data)
    path = tmp_path / name
    path.write_bytes(bytes(data))
    r = _inspect(path)
    assert r.returncode == 2, (name, r.stdout, r.stderr)
    assert "complete    yes" not in r.stdout, (name, r.stdout)
    assert "\x1b[" not in r.stderr + r.stdout and "re_log_encoding" not in r.stderr, (name, r.stderr)  # no raw log
    return r


def test_a_changed_header_byte_or_a_damaged_message_is_never_complete(rrd, tmp_path):
    """A flipped byte at offset 12 (the first message's kind) once gave "complete yes" with 0
    swimmers and exit 0, with rerun's coloured log lines on stderr."""
    third = _messages(rrd.read_bytes())[3]

    def flip(at):
        def change(data):
            data[at] ^= 0xFF
        return change

    r = _damaged(rrd, tmp_path, "header.rrd", flip(12))
    assert "complete    no: damaged at byte 12" in r.stdout and "incomplete recording" in r.stderr
    r = _damaged(rrd, tmp_path, "kind.rrd", flip(third))
    assert f"complete    no: damaged at byte {third}" in r.stdout
    assert _damaged(rrd, tmp_path, "version.rrd", flip(6)).stdout.count("complete    no: damaged") == 1

    def scribble(data):  # the middle of a message's payload overwritten
        mid = third + 16 + 8
        data[mid:mid + 48] = bytes(range(48))

    r = _damaged(rrd, tmp_path, "payload.rrd", scribble)
    assert "complete    no: damaged" in r.stdout or "not a readable rerun recording" in r.stderr, r.stderr



def test_inspect_an_optimize_recording_tells_its_search(tmp_path, capsys):
    """An optimize recording logs no swimmers and no simulated time: inspect shows its
    generation timeline and what the search did, not `swimmers 0 logged` and `time -`."""
    assert main(["optimize", "optimize-triangle", "--set", "optimize.generations=2", "--set", "optimize.population=4",
                 "--no-progress", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    rrd = tmp_path / "optimize-triangle-optimize.rrd"
    assert main(["inspect", str(rrd), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["sequences"] == {"generation": [0.0, 1.0]}
    assert {k: out["search"][k] for k in ("objective", "generations", "evaluations", "stop")} == {
        "objective": "velocity", "generations": 2, "evaluations": 8, "stop": "generations"}
    assert out["search"]["best"] > 0 and out["search"]["best_generation"] in (0, 1)
    assert main(["inspect", str(rrd)]) == 0
    text = capsys.readouterr().out
    assert "search      velocity over triangle fields (K = 1), CMA_ES, seed 0" in text
    assert "2 generations, 8 evaluations (stopped: generations)" in text
    assert "generation  0 ... 1 (timeline generation)" in text
    assert "swimmers" not in text and "time        -" not in text and "physical" not in text
