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
    from swarm.engine import startup
    from swarm.kernels import runs

    swarm.steady_state(swarm.Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8), swarm.Triangle(1.02, 0.55, 0.59),
                       progress=False)  # now in Warp's cache
    kernel = next(getattr(runs, n) for n in dir(runs) if isinstance(getattr(runs, n), wp.Kernel))
    capfd.readouterr()
    saved_cache, saved_seen = wp.config.kernel_cache_dir, set(startup._announced)
    try:
        startup._announced.clear()
        assert not startup.announce_compile(kernel, "cpu")  # cached: silent
        wp.config.kernel_cache_dir = str(tmp_path)  # a fresh install: nothing cached
        startup._announced.clear()
        assert startup.announce_compile(kernel, "cpu")
        assert not startup.announce_compile(kernel, "cpu")  # once
    finally:
        wp.config.kernel_cache_dir = saved_cache
        startup._announced.clear()
        startup._announced.update(saved_seen)
    err = capfd.readouterr().err
    assert err.count("compiling kernels (first run only") == 1


def test_design_says_each_verification_round_and_which_criterion_was_met(tmp_path):
    rc, out, err = call("design", str(ROOT / "scenarios" / "design-paper-pair.toml"), "--out", str(tmp_path))
    assert rc == 0
    assert re.search(r"verification round 1 of at most \d+: simulating \d+ candidate schedule\(s\) on 2 swimmer", err)
    assert "verification round 1: within tolerance (group means)" in err
    assert "OK (group means): in round 1 the mean displacement of every targeted group is within tolerance" in out
    # durations and periods in seconds beside tau
    from swarm.units import DEFAULT_UNITS

    tau, s = map(float, re.search(r"in time ([\d.]+) tau \(([\d.]+) s\)", out).groups())
    assert s == pytest.approx(tau * DEFAULT_UNITS.tau, rel=2e-3)
    assert re.search(r"duration \(tau\)\s+duration \(s\)", out) and re.search(r"period \(tau\)\s+period \(s\)", out)
    from swarm.outputs.recording import read_recording

    assert read_recording(tmp_path / "design-paper-pair-design.rrd").title == "swarm design design-paper-pair"
    rc, out, err = call("design", str(ROOT / "scenarios" / "design-paper-pair.toml"), "--out", str(tmp_path),
                        "--no-progress")
    assert rc == 0 and "verification round" not in err


FLAGSHIP_TEXT = """[scenario]
name = "x"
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
"""


def test_a_misspelt_required_key_is_named(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(FLAGSHIP_TEXT.replace("c1 = 8.1", "cc1 = 8.1"))
    rc, _, err = call("validate", str(f))
    assert rc == 2 and "swimmers[0].c1: missing (required); is 'cc1' meant to be 'c1'?" in err
    f.write_text(FLAGSHIP_TEXT.replace("c2 = 9.8", "c2 = 9.8\nsprad = { l = 0.01 }"))
    rc, _, err = call("validate", str(f))
    assert rc == 2 and "did you mean 'spread'?" in err
    assert "spread" in err.split("known keys here: ")[1].split(", ")
    # the known keys are every key of the table, not only those the file gives
    f.write_text(FLAGSHIP_TEXT.replace("dbdt = 0.59", "dbdt = 0.59\nclipp = 1.0"))
    rc, _, err = call("validate", str(f))
    assert rc == 2 and "field.clipp: unknown key; did you mean 'clip'?" in err
    assert {"clip", "phi0", "hi", "lo", "dbdt"} <= set(err.strip().split("known keys here: ")[1].rstrip(")").split(", "))


def test_a_mistyped_scenario_name_gets_the_nearest_shipped_ones():
    rc, _, err = call("run", "paper-triangle-optimun")
    assert rc == 2 and "did you mean 'paper-triangle-optimum'" in err and err.count("\n") == 1
    rc, _, err = call("run", "no-such-thing-at-all.toml")
    assert rc == 2 and "no such scenario file" in err and "did you mean" not in err


def test_a_mistyped_file_of_ones_own_gets_the_nearest_beside_it(tmp_path):
    (tmp_path / "my-swimmer.toml").write_text("")
    (tmp_path / "notes.toml").write_text("")
    rc, _, err = call("run", str(tmp_path / "my-swimer.toml"))
    assert rc == 2 and err.count("\n") == 1
    assert f"did you mean '{tmp_path / 'my-swimmer.toml'}'?" in err and "notes" not in err and "swarm list" not in err
    rc, _, err = call("validate", str(tmp_path / "paper-triangle-optimun.toml"))  # nothing near it there
    assert rc == 2 and "did you mean 'paper-triangle-optimum'" in err


def test_a_run_that_writes_nothing_says_so(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(FLAGSHIP_TEXT)
    rc, out, err = call("run", str(f), "--no-progress")
    assert rc == 0 and "0.48274" in out
    assert "warning: nothing will be written" in err and "--out DIR" in err
    rc, _, err = call("run", str(f), "--no-progress", "--out", str(tmp_path / "o"))
    assert rc == 0 and "nothing will be written" not in err and (tmp_path / "o" / "x.rrd").is_file()


def test_validate_gives_the_period_to_its_digits_with_units():
    rc, out, _ = call("validate", "paper-triangle-optimum")
    assert rc == 0 and "period 1.5932 tau (0.03504 s, 28.54 Hz)" in out and "1.5932203389830508" not in out


def test_floquet_multipliers_to_their_digits(tmp_path):
    from swarm.workflows.run import rounded_multiplier

    assert rounded_multiplier(3.684107366013726e-309) == 0.0 and rounded_multiplier(-2e-13) == 0.0
    assert rounded_multiplier(0.0123456789) == 0.01235
    f = tmp_path / "s.toml"
    f.write_text(FLAGSHIP_TEXT + '[output]\ntable = "t.csv"\n')
    rc, _, err = call("run", str(f), "--no-progress", "--out", str(tmp_path))
    assert rc == 0, err
    import csv
    row = next(csv.DictReader((tmp_path / "t.csv").open()))
    m = row["multiplier"]
    assert len(m.lstrip("-0.").replace(".", "").split("e")[0]) <= 4 and "e-3" not in m, m


def test_safety_error_gives_intervals_within_one_period():
    from swarm.fields import Triangle

    for phi0 in (0.0, 0.3, 0.75):
        v = Triangle(hi=1.0, lo=0.55, dbdt=0.7, phi0=phi0).violations()
        assert v == ["t in [0, 1.28571) (the whole period): |dh/dt| = 0.7 > 0.59"], v
    v = Triangle(hi=1.3, lo=0.2, dbdt=0.7, phi0=0.3).violations()
    assert v and all("-" not in w.split(":")[0] for w in v)


def test_zero_target_reported_in_absolute_terms():
    from swarm.addressing.report import Lengths, _achieved
    from swarm.units import DEFAULT_UNITS

    a = Lengths(DEFAULT_UNITS)
    assert _achieved(0.09433, 0.0, 0.019, a) == "0.09433 a (+0.094 off)"
    assert _achieved(10.38, 10.0, 0.038, a) == "10.38 a (+3.8%)"


def test_figure_title_velocity_is_the_summarys_displacement_over_duration():
    import numpy as np

    import swarm
    from swarm.outputs.run_figure import _group_title
    from swarm.scenario import load

    sc = load("paper-independent-control")
    fld = sc.field
    traj = swarm.simulate(sc.population, fld, 0.0, fld.period / 4, samples=101)
    idx = np.arange(sc.groups[0].start, sc.groups[0].stop)
    title = _group_title("A", idx, idx, sc.population, traj.x, traj.t, traj.units)
    v = float(np.mean(traj.displacement[idx]) / (traj.t[-1] - traj.t[0]))
    assert f"= {v:.4g} a/τ" in title and "displacement / " in title


def test_phase_diagram_set_applies_to_the_built_in_scenario(tmp_path):
    rc, out, err = call("analyze", "phase-diagram", "--set", "analysis.resolution=3", "--no-progress", "--json",
                        "--out", str(tmp_path), "--png", "-", "--rrd", "-")
    assert rc == 0, err
    import json
    assert json.loads(out)["grid"]["swimmers"] == 9
    rc, _, err = call("analyze", "phase-diagram", "--set", "bogus.key=1", "--out", str(tmp_path))
    assert rc == 2 and "bogus: unknown key" in err
    rc, _, err = call("analyze", "curvature", "--set", "analysis.points=5", "--out", str(tmp_path))
    assert rc == 2 and "no built-in scenario" in err


def test_recording_of_a_large_swarm_shows_whole_groups(tmp_path):
    """swarm-1000 logs 20 of its 1000 swimmers: the Run tab, the lane labels and swarm inspect give
    each group's 500 members, their statuses and mean velocity (the summary's) beside the logged ones."""
    import json

    from swarm.outputs.recording import read_recording

    rc, out, err = call("run", "swarm-1000", "--no-progress", "--json", "--out", str(tmp_path),
                        "--set", "output.record_swimmers=20")
    assert rc == 0, err
    run = json.loads(out)
    v_a = [s["velocity"] for s in run["swimmers"] if s["group"] == "A" and s["status"] == "ok"]
    from swarm.units import DEFAULT_UNITS
    mean_a = float(DEFAULT_UNITS.velocity_um_s(sum(v_a) / len(v_a)))
    rec = read_recording(tmp_path / "swarm-1000.rrd")
    text = rec.static["/run"]["TextDocument:text"][0]
    assert f"| A | 500 | ok: 500 | {mean_a:.4g} | 10 | ok: 10 |" in text, text
    labels = [str(v) for k, d in rec.static.items() if k.endswith("/label") for v in d.get("Points3D:labels", [])]
    assert "A (10 of 500 logged)" in labels, labels
    rc, out, _ = call("inspect", str(tmp_path / "swarm-1000.rrd"), "--json")
    groups = {g["name"]: g for g in json.loads(out)["groups"]}
    assert groups["A"]["logged"] == 10 and groups["A"]["swimmers"] == 500
    assert groups["A"]["group_velocity_um_s"] == pytest.approx(mean_a, rel=1e-9)


def test_recording_views_read_without_guessing(tmp_path):
    """Group means in distinct (not white) colours, numbers on the configuration-space axes,
    and the optimizer's parameters on separate plots by kind."""
    import swarm
    from swarm.outputs.recording import read_recording, write_recording
    from swarm.outputs.recording.optimize import _param_kind

    pop = swarm.Population(l1=[13.2, 13.2, 13.0, 13.0], l2=17.0, c1=[8.1, 8.1, 6.0, 6.0], c2=[9.8, 9.8, 6.9, 6.9])
    field = swarm.fields.Triangle(hi=1.02, lo=0.55, dbdt=0.59, phi0=0.3)
    traj = swarm.simulate(pop, field, 0.0, field.period, samples=101)
    write_recording(tmp_path / "x.rrd", traj, pop, field, groups=[("A", slice(0, 2)), ("B", slice(2, None))])
    rec = read_recording(tmp_path / "x.rrd")
    means = [tuple(rec.static[f"/plots/displacement/{g}/mean"]["SeriesLines:colors"]) for g in ("A", "B")]
    assert means[0] != means[1] and all(m != ((235 << 24) | (235 << 16) | (235 << 8) | 255,) for m in means)
    ticks = rec.static["/config/ticks"]["Points3D:labels"]
    assert len(ticks) >= 4 and all(float(v) == float(v) for v in ticks)
    assert [_param_kind(n) for n in ("l1", "l2[1]", "c1", "c2[0]", "hi", "lo", "dbdt", "hmax")] == \
        ["l", "l", "c", "c", "", "", "", ""]


def test_a_script_beside_a_checkout_named_swarm_imports_the_package(tmp_path):
    """A script in the folder that holds a checkout called `swarm` gets the installed package,
    not the checkout's folder as an empty namespace package (`module 'swarm' has no attribute
    'Population'`); with no swarm installed it says so in one line."""
    (tmp_path / "swarm").symlink_to(ROOT, target_is_directory=True)
    (tmp_path / "script.py").write_text("import swarm\nprint(swarm.Population.__module__)\n")
    (tmp_path / "elsewhere").mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    installed = subprocess.run([sys.executable, "-c", "import swarm.population"], cwd=tmp_path / "elsewhere",
                               env=env, capture_output=True).returncode == 0
    r = subprocess.run([sys.executable, "script.py"], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=300)
    if installed:
        assert r.returncode == 0 and r.stdout == "swarm.population\n", r.stderr
    else:
        assert r.returncode == 1
        assert r.stderr.strip().splitlines()[-1] == (
            f"ModuleNotFoundError: `import swarm` found {tmp_path / 'swarm'}, the folder of a swarm checkout, not the "
            f"package, and no installed swarm: install it (pip install -e {tmp_path / 'swarm'}) or run from another "
            "folder")
