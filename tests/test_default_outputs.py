"""The outputs a user expects: every run writes its figure beside its table and recording;
`--out DIR` puts every output in DIR (default names for those [output] does not name); a
designed scenario writes its outputs beside itself and its header's replay command is complete."""

import json
import shlex
from pathlib import Path

import pytest

from swarm.cli import main
from swarm.errors import ScenarioError
from swarm.scenario import load
from swarm.workflows.run import output_paths

ROOT = Path(__file__).resolve().parents[1]
BASE = """
[scenario]
name = "mine"
[[swimmers]]
name = "A"
l1 = 13.2
l2 = 17.0
c1 = 8.1
c2 = 9.8
[field]
kind = "triangle"
hi = 1.02
lo = 0.55
dbdt = 0.59
[run]
samples_per_period = 20
"""


def scenario(tmp_path, output: str = ""):
    p = tmp_path / "mine.toml"
    p.write_text(BASE + ("[output]\n" + output if output else ""))
    return load(p)


def test_a_figure_beside_the_table_by_default(tmp_path):
    sc = scenario(tmp_path, 'table = "res/mine.csv"\nrecording = "rec/mine.rrd"\n')
    assert output_paths(sc, None) == {"table": "res/mine.csv", "recording": "rec/mine.rrd", "figure": "res/mine.png"}
    sc = scenario(tmp_path, 'recording = "rec/run.rrd"\n')
    assert output_paths(sc, None) == {"recording": "rec/run.rrd", "figure": "rec/run.png"}
    sc = scenario(tmp_path, 'table = "res/mine.csv"\nfigure = false\n')
    assert output_paths(sc, None) == {"table": "res/mine.csv"}
    with pytest.raises(ScenarioError, match=r"^output.figure: true is what leaving it out does"):
        scenario(tmp_path, "figure = true\n")
    with pytest.raises(ScenarioError, match=r"^output.figure: must end in .png"):
        scenario(tmp_path, "figure = \"x.jpg\"\n")


def test_out_puts_every_output_in_the_folder(tmp_path):
    sc = scenario(tmp_path, 'table = "res/t.csv"\ntrajectories = "res/traj.csv"\n')
    assert output_paths(sc, "o") == {"recording": "o/mine.rrd", "table": "o/t.csv", "figure": "o/mine.png",
                                     "trajectories": "o/traj.csv"}
    assert output_paths(scenario(tmp_path), "o") == {"recording": "o/mine.rrd", "table": "o/mine.csv",
                                                     "figure": "o/mine.png"}
    sc = scenario(tmp_path, 'trajectories = "res/mine.csv"\n')  # the default table's name is taken
    assert output_paths(sc, "o") == {"recording": "o/mine.rrd", "figure": "o/mine.png", "trajectories": "o/mine.csv"}


def test_run_with_one_output_set_and_out_writes_all_three(tmp_path, capsys):
    sc = tmp_path / "mine.toml"
    sc.write_text(BASE)
    assert main(["run", str(sc), "--no-progress", "--json", "--set", 'output.table="x/mine-table.csv"',
                 "--out", str(tmp_path / "o")]) == 0
    capsys.readouterr()
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["mine-table.csv", "mine.png", "mine.rrd"]
    assert (tmp_path / "o" / "mine.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_designed_scenario_writes_beside_itself_and_its_replay_is_complete(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["design", str(ROOT / "scenarios" / "design-paper-pair.toml"), "--out", "res", "--no-progress",
                 "--json"]) == 0
    written = json.loads(capsys.readouterr().out)["scenario_file"]
    assert written == "res/design-paper-pair-designed.toml"
    assert (tmp_path / "res" / "design-paper-pair-design.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = (tmp_path / written).read_text()
    assert load(tmp_path / written).output.recording == "res/design-paper-pair-designed.rrd"
    replay = text.split("run it with `", 1)[1].split("`", 1)[0]
    assert replay == "swarm run res/design-paper-pair-designed.toml --out res"
    assert main([*shlex.split(replay)[1:], "--no-progress"]) == 0
    capsys.readouterr()
    assert {"design-paper-pair-designed.rrd", "design-paper-pair-designed.csv",
            "design-paper-pair-designed.png"} <= {p.name for p in (tmp_path / "res").iterdir()}
    assert not (tmp_path / "out").exists()


def test_optimized_scenarios_write_beside_themselves(tmp_path):
    from swarm.scenario import loads, write_scenario
    from swarm.workflows.optimize import runnable

    path = tmp_path / "res" / "mine-best.toml"
    data, header = runnable(path, {"scenario": {"name": "mine-best"}, "swimmers": [
        {"name": "best", "l1": 13.2, "l2": 17.0, "c1": 8.1, "c2": 9.8}],
        "field": {"kind": "triangle", "hi": 1.02, "lo": 0.55, "dbdt": 0.59}}, "# written by swarm optimize")
    write_scenario(path, data, header)
    sc = loads(path.read_text())
    assert output_paths(sc, None) == {k: str(tmp_path / "res" / f"mine-best.{e}")
                                      for k, e in (("recording", "rrd"), ("table", "csv"), ("figure", "png"))}
    assert f"# run it with `swarm run {path} --out {tmp_path / 'res'}`" in path.read_text()
