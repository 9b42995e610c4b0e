"""The `swarm` command: run, validate, list, exit codes, JSON, atomic outputs."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from swarm.cli import main
from swarm.scenario import shipped_dir

SC = shipped_dir()


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "swarm.cli", *args], capture_output=True, text=True, timeout=600)


def test_run_json_triangle_optimum(capsys, tmp_path):
    assert main(["run", str(SC / "paper-triangle-optimum.toml"), "--json", "--out", str(tmp_path),
                 "--set", "run.headstart=0.3", "--no-progress"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"scenario", "mode", "field", "units", "orbit_from_rest", "swimmers", "not_recorded", "elapsed_s"}
    assert out["mode"] == "steady" and out["field"]["kind"] == "triangle"
    assert abs(out["field"]["period"] - 1.59322) < 1e-4
    (s,) = out["swimmers"]
    assert s["group"] == "A" and s["status"] == "ok" and abs(s["velocity"] - 0.48274) < 1e-4
    assert set(s) >= {"index", "l1", "l2", "c1", "c2", "lmax1", "lmax2", "displacement", "cycles", "final_position"}
    assert 0.0 <= s["multiplier"] < 1.0  # a stable periodic orbit
    table = (tmp_path / "paper-triangle-optimum.csv").read_text().splitlines()
    assert table[0].startswith("group,index,l1") and len(table) == 2
    row = dict(zip(table[0].split(","), table[1].split(",")))
    assert float(row["multiplier"]) == pytest.approx(s["multiplier"], rel=1e-4)


def test_run_summary_and_simulate_mode(capsys):
    assert main(["run", str(SC / "paper-independent-control.toml"), "--set", "output={}", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "paper-independent-control: simulate" in text and "A" in text and "B" in text
    assert main(["run", str(SC / "paper-independent-control.toml"), "--set", "output={}", "--json",
                 "--no-progress"]) == 0
    out = json.loads(capsys.readouterr().out)
    a, b = out["swimmers"]
    assert abs(a["final_position"][1] - 7.536) < 2e-3
    assert b["displacement"] > a["displacement"] > 5  # both swim, each in its own part of the schedule


def test_invalid_scenario_exits_2_before_any_work(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((SC / "paper-triangle-optimum.toml").read_text().replace("c1 = 8.1", "c1 = 8.1\nc3 = 1"))
    out_dir = tmp_path / "out"
    r = run_cli("run", str(bad), "--out", str(out_dir))
    assert r.returncode == 2
    assert "swimmers[0].c3: unknown key" in r.stderr
    assert not out_dir.exists()
    r = run_cli("validate", str(bad))
    assert r.returncode == 2
    r = run_cli("run", str(tmp_path / "missing.toml"))
    assert r.returncode == 2 and "no such scenario file" in r.stderr


def test_validate_list_version_help():
    r = run_cli("validate", str(SC / "swarm-1000.toml"))
    assert r.returncode == 0 and "1000 swimmers" in r.stdout
    r = run_cli("validate", str(SC / "paper-triangle-optimum.toml"))
    assert r.returncode == 0 and "1 swimmer in" in r.stdout  # not "1 swimmers"
    r = run_cli("list")
    assert r.returncode == 0 and len(r.stdout.strip().splitlines()) == len(list(SC.glob("*.toml")))
    assert "swarm run NAME" in r.stderr
    names = [line.split()[0] for line in r.stdout.strip().splitlines()]
    assert sorted(names) == sorted(f.stem for f in SC.glob("*.toml"))
    assert run_cli("--version").stdout.startswith("swarm ")
    for cmd in ("run", "validate", "list"):
        assert run_cli(cmd, "--help").returncode == 0


def test_failed_output_leaves_nothing_behind(tmp_path, monkeypatch):
    """An error while writing outputs leaves none of them: the table written before the
    failure is not renamed into place either."""
    import swarm.workflows.run as ex

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(ex, "write_json", boom)
    with pytest.raises(RuntimeError):
        main(["run", str(SC / "paper-triangle-optimum.toml"), "--set", "output={json='x.json', table='t.csv'}",
              "--out", str(tmp_path), "--no-progress"])
    left = sorted(p.name for p in Path(tmp_path).iterdir())
    assert left == []  # no table without its JSON, and no temporary files


def test_unavailable_device_is_an_input_error():
    import warp as wp

    if wp.is_cuda_available():
        pytest.skip("a CUDA device is present")
    r = run_cli("run", str(SC / "paper-triangle-optimum.toml"), "--device", "cuda", "--set", "output={}")
    assert r.returncode == 2 and "no CUDA device" in r.stderr


@pytest.mark.parametrize("args, line", [
    (["bench", "--threads", "100000"], "swarm bench: error: argument --threads: must be at most 4096, got 100000"),
    (["bench", "--seed", "-1"], "swarm bench: error: argument --seed: must be at least 0, got -1"),
    (["analyze", "phase-diagram", "--threads", "5000"],
     "swarm analyze phase-diagram: error: argument --threads: must be at most 4096, got 5000"),
])
def test_thread_counts_and_seeds_out_of_range_are_usage_errors(capsys, args, line):
    """--threads beyond what solver.threads allows, and a negative --seed, are the command's
    usage error (exit 2, one line naming the option), not a traceback from deeper in."""
    with pytest.raises(SystemExit) as e:
        main(args)
    assert e.value.code == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == line


def test_solver_threads_and_the_option_share_their_limit():
    from swarm.limits import MAX_THREADS
    from swarm.solve import Settings

    assert Settings(threads=MAX_THREADS).threads == MAX_THREADS
    with pytest.raises(ValueError, match=f"solver.threads: must be a whole number from 1 to {MAX_THREADS}"):
        Settings(threads=MAX_THREADS + 1)


def test_a_nested_command_names_itself_whole_in_its_messages(capsys):
    """`swarm analyze curvature` errors begin with that name, as argparse's own errors for it do."""
    assert main(["analyze", "curvature", "--points", str(10**20), "--no-progress"]) == 2
    assert capsys.readouterr().err.startswith("swarm analyze curvature: error: --points: the curvature map's")
