"""What a new user meets on the command line: shipped scenarios by name from any directory,
--no-progress on every command, plain wording (the README and the documentation's code blocks
are checked by tests/test_docs.py)."""

import contextlib
import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from swarm.cli import main

ROOT = Path(__file__).resolve().parents[1]


def swarm_in(cwd, *args):
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, "-m", "swarm", *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=600)


def call(*argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(list(argv))
        except SystemExit as e:  # --help
            rc = e.code
    return rc, out.getvalue(), err.getvalue()


def test_shipped_scenarios_by_name_from_any_directory(tmp_path):
    r = swarm_in(tmp_path, "list")
    assert r.returncode == 0
    names = [line.split()[0] for line in r.stdout.strip().splitlines()]
    assert "paper-triangle-optimum" in names and not any("/" in n for n in names)
    r = swarm_in(tmp_path, "validate", "paper-triangle-optimum")
    assert r.returncode == 0 and "1 swimmer in groups" in r.stdout, r.stderr
    r = swarm_in(tmp_path, "run", "paper-triangle-optimum", "--no-progress", "--out", str(tmp_path / "o"), "--json")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "o" / "paper-triangle-optimum.rrd").is_file()


@pytest.mark.parametrize("command", [["run"], ["design"], ["optimize"], ["analyze", "phase-diagram"],
                                     ["analyze", "curvature"], ["analyze", "bifurcation"], ["bench"], ["list"],
                                     ["inspect"], ["validate"], ["cluster", "job-script"]])
def test_every_command_takes_no_progress(command):
    rc, out, _ = call(*command, "--help")
    assert rc == 0 and "--no-progress" in out


def test_no_progress_on_the_quiet_commands(tmp_path):
    """list, validate and inspect accept --no-progress too, and then write nothing on stderr."""
    rc, out, err = call("list", "--no-progress")
    assert rc == 0 and "paper-triangle-optimum" in out and err == ""
    rc, out, err = call("validate", "paper-triangle-optimum", "--no-progress")
    assert rc == 0 and err == ""
    rc, _, err = call("inspect", str(tmp_path / "none.rrd"), "--no-progress")
    assert rc == 2 and "unrecognized" not in err


def test_analyze_words(tmp_path):
    rc, out, err = call("analyze", "phase-diagram", "--resolution", "3", "--no-progress", "--out", str(tmp_path),
                        "--png", "-", "--rrd", "-")
    assert rc == 0
    assert out.startswith("phase diagram: 9 swimmers, ") and "phase diagram phase-diagram" not in out
    assert err == ""  # --no-progress: nothing on stderr
    rc, out, _ = call("analyze", "--help")
    assert "Fig. 3b" in out and "Fig. 4" not in out  # the README's figure numbers


def test_first_run_says_it_compiles(tmp_path, capfd):
    """The first run waits for Warp to compile the kernels: one line says so, later runs say nothing."""
    import warp as wp

    import swarm
    from swarm.engine import launch
    from swarm.kernels import runs

    swarm.steady_state(swarm.Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8), swarm.Triangle(1.02, 0.55, 0.59),
                       progress=False)  # now in Warp's cache
    kernel = next(getattr(runs, n) for n in dir(runs) if isinstance(getattr(runs, n), wp.Kernel))
    capfd.readouterr()
    saved_cache, saved_seen = wp.config.kernel_cache_dir, set(launch._announced)
    try:
        launch._announced.clear()
        assert not launch.announce_compile(kernel, "cpu")  # cached: silent
        wp.config.kernel_cache_dir = str(tmp_path)  # a fresh install: nothing cached
        launch._announced.clear()
        assert launch.announce_compile(kernel, "cpu")
        assert not launch.announce_compile(kernel, "cpu")  # once
    finally:
        wp.config.kernel_cache_dir = saved_cache
        launch._announced.clear()
        launch._announced.update(saved_seen)
    err = capfd.readouterr().err
    assert err.count("compiling kernels (first run only") == 1


def test_design_says_each_verification_round_and_which_criterion_was_met(tmp_path):
    rc, out, err = call("design", str(ROOT / "scenarios" / "design-paper-pair.toml"), "--out", str(tmp_path))
    assert rc == 0
    assert re.search(r"verification round 1 of at most \d+: simulating \d+ candidate schedule\(s\) on 2 swimmer", err)
    assert "verification round 1: within tolerance (group means)" in err
    assert "OK (group means): in round 1 the mean displacement of every targeted group is within tolerance" in out
    from swarm.outputs.recording import read_recording

    assert read_recording(tmp_path / "design-paper-pair-design.rrd").title == "swarm design design-paper-pair"
    rc, out, err = call("design", str(ROOT / "scenarios" / "design-paper-pair.toml"), "--out", str(tmp_path),
                        "--no-progress")
    assert rc == 0 and "verification round" not in err
