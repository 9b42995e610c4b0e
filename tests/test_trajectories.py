"""Trajectory tables: `[output] trajectories` of `swarm run` (simulate: every swimmer; steady:
the recorded period), `swarm export RECORDING --trajectories`, and their errors."""

import csv
import json
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

import swarm
from swarm.cli import main
from swarm.outputs.trajectories import COLUMNS, TrajectoryTable

SCENARIO = """
[scenario]
name = "traj"
[[swimmers]]
name = "A"
l1 = [13.2, 13.0]
l2 = 17.0
c1 = 8.1
c2 = 9.8
[[swimmers]]
name = "B"
l1 = 10.0
l2 = 17.0
c1 = 8.1
c2 = 9.8
[field]
kind = "triangle"
hi = 1.02
lo = 0.55
dbdt = 0.59
phi0 = 0.3
[run]
mode = "{mode}"
cycles = 2
samples_per_period = 20
[output]
trajectories = "{path}"
"""


def run(tmp_path, mode: str, name: str, *extra) -> tuple[int, dict]:
    sc = tmp_path / "traj.toml"
    sc.write_text(SCENARIO.format(mode=mode, path=(tmp_path / name).as_posix()))
    code = main(["run", str(sc), "--json", "--no-progress", *extra])
    return code, sc


def read(path) -> dict:
    if str(path).endswith(".parquet"):
        return pq.read_table(path).to_pydict()
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {c: [r[c] for r in rows] for c in rows[0]}


def test_simulate_writes_every_swimmer_at_every_sample(tmp_path, capsys):
    code, _ = run(tmp_path, "simulate", "t.parquet")
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    d = read(tmp_path / "t.parquet")
    assert list(d) == list(COLUMNS)
    samples = 2 * 20 + 1
    assert len(d["t"]) == 3 * samples
    assert d["swimmer"] == [0] * samples + [1] * samples + [2] * samples
    assert d["group"] == ["A"] * 2 * samples + ["B"] * samples
    assert set(d["status"]) == {"ok"}
    field = swarm.Triangle(1.02, 0.55, 0.59, phi0=0.3)
    t = np.array(d["t"][:samples])
    assert t[0] == 0.0 and t[-1] == pytest.approx(2 * field.period)
    assert np.allclose(d["t_s"][:samples], t * swarm.DEFAULT_UNITS.tau)
    assert np.allclose(d["h"][:samples], field(t))
    # the last sample of each swimmer is the final position of the run's table
    for i, s in enumerate(out["swimmers"]):
        last = (i + 1) * samples - 1
        assert [d["x1"][last], d["x2"][last], d["x3"][last]] == pytest.approx(s["final_position"])


def test_steady_writes_the_recorded_period(tmp_path, capsys):
    code, _ = run(tmp_path, "steady", "t.csv")
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    d = read(tmp_path / "t.csv")
    samples = 20 + 1
    assert len(d["t"]) == 3 * samples
    period = swarm.Triangle(1.02, 0.55, 0.59, phi0=0.3).period
    assert float(d["t"][0]) == 0.0 and float(d["t"][samples - 1]) == pytest.approx(period)
    # one period of the periodic state: each swimmer moves by its displacement per cycle
    for i, s in enumerate(out["swimmers"]):
        x0 = np.mean([float(d[k][i * samples]) for k in ("x1", "x2", "x3")])
        x1 = np.mean([float(d[k][(i + 1) * samples - 1]) for k in ("x1", "x2", "x3")])
        assert x1 - x0 == pytest.approx(s["displacement"], rel=1e-3, abs=1e-6)


def test_wrong_suffix_is_refused_naming_the_key(tmp_path, capsys):
    code, _ = run(tmp_path, "simulate", "t.xlsx")
    assert code == 2
    err = capsys.readouterr().err
    assert "output.trajectories" in err and ".parquet or .csv" in err and "Traceback" not in err


def test_parquet_without_pyarrow_names_the_key_and_suggests_csv(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)  # as if pyarrow were not installed
    code, _ = run(tmp_path, "simulate", "t.parquet")
    assert code == 2
    err = capsys.readouterr().err
    assert "output.trajectories" in err and "pyarrow" in err and ".csv" in err
    assert not (tmp_path / "t.parquet").exists()


def test_export_of_a_recording_matches_the_run(tmp_path, capsys):
    sc = tmp_path / "traj.toml"
    sc.write_text(SCENARIO.format(mode="simulate", path=(tmp_path / "run.csv").as_posix()).replace(
        "[output]", "[output]\nrecording = \"" + (tmp_path / "run.rrd").as_posix() + "\""))
    assert main(["run", str(sc), "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["export", str(tmp_path / "run.rrd"), "--trajectories", str(tmp_path / "x.parquet"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["rows"] == 3 * 41 and out["written"] == {"trajectories": str(tmp_path / "x.parquet")}
    ran, exported = read(tmp_path / "run.csv"), read(tmp_path / "x.parquet")
    assert exported["swimmer"] == [int(v) for v in ran["swimmer"]]
    assert exported["group"] == ran["group"] and exported["status"] == ran["status"]
    for k in ("t", "t_s", "h"):
        assert np.allclose(exported[k], np.array(ran[k], float), rtol=1e-8, atol=1e-9)
    for k in ("x1", "x2", "x3"):  # the recording holds float32 positions
        assert np.allclose(exported[k], np.array(ran[k], float), rtol=0, atol=1e-4)


@pytest.mark.parametrize("name, content, message", [
    ("missing.rrd", None, "no such file"),
    ("notes.txt", "hello", "not a .rrd file"),
    ("garbage.rrd", "not a recording", "not a readable rerun recording"),
])
def test_export_bad_recording_exits_2(tmp_path, capsys, name, content, message):
    path = tmp_path / name
    if content is not None:
        path.write_text(content)
    assert main(["export", str(path), "--trajectories", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and not (tmp_path / "x.csv").exists()


def test_csv_is_written_atomically_in_blocks(tmp_path, monkeypatch):
    """A table longer than one block is whole; a failure mid-way leaves the old file."""
    import swarm.outputs.tables as tables

    monkeypatch.setattr(tables, "CSV_BLOCK", 7)
    n, T = 3, 10
    tab = TrajectoryTable(np.arange(n), np.array(["A"] * n, object), np.array(["ok"] * n, object),
                          np.linspace(0, 1, T), 0.02, np.random.default_rng(0).normal(size=(T, n, 3)), np.ones(T))
    path = tmp_path / "x.csv"
    tab.write(path)
    d = read(path)
    assert len(d["t"]) == n * T and np.allclose(np.array(d["x2"], float), tab.x[:, :, 1].T.ravel())
    old = path.read_text()
    bad = TrajectoryTable(tab.swimmer, tab.group, tab.status, tab.t, tab.tau_s, tab.x[:, :2], tab.h)  # too few
    with pytest.raises(IndexError):
        bad.write(path)
    assert path.read_text() == old and [p.name for p in tmp_path.iterdir()] == ["x.csv"]


def test_export_of_a_recording_without_swimmers_says_so(tmp_path, capsys):
    from swarm.outputs.recording.stream import markdown, open_stream

    path = tmp_path / "notes.rrd"
    with open_stream(path, "notes", None) as rec:
        rec.log("/notes", markdown("no swimmers here"), static=True)
    assert main(["export", str(path), "--trajectories", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert "holds no swimmer trajectories" in err and "Traceback" not in err and not (tmp_path / "x.csv").exists()


def test_csv_quotes_a_group_name_with_a_comma(tmp_path):
    tab = TrajectoryTable(np.arange(2), np.array(['A, "fast"', "B"], object), np.array(["ok", "max steps"], object),
                          np.linspace(0, 1, 3), 0.02, np.zeros((3, 2, 3)), np.ones(3))
    tab.write(tmp_path / "x.csv")
    d = read(tmp_path / "x.csv")
    assert d["group"] == ['A, "fast"'] * 3 + ["B"] * 3 and d["status"] == ["ok"] * 3 + ["max steps"] * 3
    assert d["x3"] == ["0.0"] * 6
