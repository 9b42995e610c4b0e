"""Hostile input where it enters (scenario files, --set, the Python API): one clear message
naming the culprit, never a traceback; one reproducer per failure the fuzzer found."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import swarm
from swarm.errors import InputError, ScenarioError
from swarm.fields import FieldError, Schedule, Triangle
from swarm.fields.waveforms import ConstantFieldWarning
from swarm.population import DesignError, Population
from swarm.scenario import load, loads

ROOT = Path(__file__).resolve().parents[1]
SC = ROOT / "scenarios"
TRI = SC / "paper-triangle-optimum.toml"


def swarm_cli(*args):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "swarm", *map(str, args)], capture_output=True, text=True,
                          timeout=300, env=env, cwd=ROOT)


def error_of(path, *sets):
    with pytest.raises(ScenarioError) as e:
        load(path, list(sets))
    return str(e.value)


# --- reading the file ------------------------------------------------------------------

def test_bytes_that_are_not_utf8_name_file_line_and_column(tmp_path):
    p = tmp_path / "s.toml"
    p.write_bytes(b'[scenario]\nname = "caf\xe9"\n')
    msg = error_of(p)
    assert msg.startswith(f"{p}: line 2, column 12: byte 0xe9 is not UTF-8")


def test_nesting_a_thousand_deep_is_one_line(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("a = " + "[" * 1000 + "]" * 1000 + "\n")
    assert "nested too deeply" in error_of(p)
    p.write_text("[scenario]\nname = 'x'\nb = " + "[" * 40 + "1" + "]" * 40 + "\n")
    assert "nested deeper than 16 levels" in error_of(p)
    with pytest.raises(ScenarioError, match="nested"):
        load(TRI, ["run.x=" + "[" * 1000 + "]" * 1000])


def test_toml_error_names_file_and_position(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("[scenario\nname = 1\n")
    assert error_of(p) == f"{p}: line 1, column 10: not valid TOML: Expected ']' at the end of a table declaration"


def test_folder_is_not_a_missing_file(tmp_path):
    assert "is a folder, not a scenario file" in error_of(tmp_path)
    assert "no such scenario file" in error_of(tmp_path / "none.toml")


@pytest.mark.parametrize("key, near", [("swimmers[0].lmx1=3", "lmax1"), ("solver.tl=1e-6", "tol"),
                                       ("feild.kind='cosine'", "field"), ("run.cylces=3", "cycles")])
def test_misspelt_key_suggests_the_nearest(key, near):
    assert f"did you mean {near!r}?" in error_of(TRI, key)


def test_design_target_naming_no_group_is_invalid_at_validate():
    r = swarm_cli("validate", SC / "design-paper-pair.toml", "--set", "design.targets={A=10.0, Q=20.0}")
    assert r.returncode == 2 and r.stderr.startswith("swarm validate: error: design.targets.Q: no swimmer group")


# --- numbers where they enter --------------------------------------------------------

@pytest.mark.parametrize("override, words", [
    ("swimmers[0].count=1000000000", ["1000000000 swimmers would need", "GiB of memory"]),
    ("swimmers[0].l1={linspace=[10.0, 14.0, 1e9]}", ["swimmers[0].l1.linspace", "would need", "GiB"]),
    ("swimmers[0].seed=-1", ["swimmers[0].seed: must be a whole number >= 0"]),
    ("swimmers[0].c1=[8.0, nan]", ["swimmers[0].c1[1]: must be finite"]),
    ("swimmers[0].c1={uniform=[1.0, inf]}", ["swimmers[0].c1.uniform[1]: must be finite"]),
    ("swimmers[0].c1={linspace=[1.0, 2.0, inf]}", ["swimmers[0].c1.linspace[2]: must be finite"]),
    ("solver.max_steps=2147483648", ["solver.max_steps: must be <= 2147483647"]),
    ("solver.max_cycles=4294967296", ["solver.max_cycles: must be <= 2147483647"]),
    ("swimmers[0].name='" + "n" * 300 + "'", ["a name of 300 characters is too long"]),
])
def test_numbers_and_sizes_refused_where_they_enter(override, words):
    msg = error_of(TRI, override)
    for w in words:
        assert w in msg, msg


def test_samples_that_do_not_fit_are_refused_with_the_size():
    msg = error_of(TRI, "run.mode='simulate'", "run.samples=2147483647")
    assert msg.startswith("run.samples: 1 swimmers x 2147483647 samples would need") and "GiB" in msg
    msg = error_of(TRI, "run.mode='simulate'", "run.cycles=1e300")
    assert msg.startswith("run.cycles: the run would store")


def test_periods_1e308_is_a_message_not_an_overflow():
    with pytest.raises(ScenarioError, match=r"field.segments\[0\].periods: must be <= "):
        load(SC / "paper-independent-control.toml", ["field.segments[0].periods=1e308"])
    with pytest.raises(FieldError, match=r"segments\[0\].periods"):
        Schedule.from_segments([(1.0, 0.5, 1e308)], dbdt=0.59)
    with pytest.raises(FieldError, match=r"segments\[0\].periods"):
        Schedule.from_segments([(1.0, 0.5, float("inf"))], dbdt=0.59)


def test_normal_with_sd_minus_zero_is_sd_zero():
    sc = load(TRI, ["swimmers[0].c1={normal=[8.1, -0.0]}", "swimmers[0].count=3"])
    assert np.all(sc.population.c1 == 8.1)


def test_l1_below_lmin_speaks_of_l1_and_lmin():
    msg = error_of(TRI, "swimmers[0].l1=3.2")
    assert msg.startswith("swimmers[0].l1: ") and "l1 = 3.2 is not above lmin = 4" in msg
    assert "-0.8" not in msg and "make l1 larger than 4" in msg
    with pytest.raises(DesignError) as e:
        Population(l1=3.2, l2=17.0, c1=8.1, c2=9.8)
    assert e.value.param == "l1" and "lmax1 = -0.8" not in str(e.value)
    with pytest.raises(DesignError, match=r"give lmax1 below l1 - 2 = 11.2"):
        Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8, lmax1=12.0)


def test_constant_clipped_field_warns():
    with pytest.warns(ConstantFieldWarning, match=r"constant.*inside the clip range \[0, 1\]"):
        Triangle(hi=1.02, lo=1.2, dbdt=0.59)
    # the advice names what to change in each kind of field
    from swarm.fields import Samples, Schedule
    with pytest.warns(ConstantFieldWarning, match="choose hi and lo that differ by more than float64"):
        Triangle(0.5 + 2e-15, 0.5, 0.59)
    with pytest.warns(ConstantFieldWarning, match="choose turning points so that part of the cycle"):
        Schedule([1.2, 1.5], dbdt=0.59)
    with pytest.warns(ConstantFieldWarning, match="give samples h that change"):
        Samples([0.0, 1.0], [0.5, 0.5])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Triangle(hi=1.02, lo=0.55, dbdt=0.59)  # the paper's field does not warn
    r = swarm_cli("validate", TRI, "--set", "field={kind='triangle', hi=1.02, lo=1.2, dbdt=0.59}")
    assert r.returncode == 0
    assert r.stderr.startswith("swarm validate: warning: ") and "constant (h = 1)" in r.stderr


def test_errors_are_input_errors_with_one_line():
    for sets in (["swimmers[0].count=1000000000"], ["swimmers[0].seed=-5"], ["run.mode='simulate'", "run.samples=2147483647"]):
        with pytest.raises(InputError) as e:
            load(TRI, sets)
        assert "\n" not in str(e.value)


# --- a failed swimmer on the FENE boundary does not abort the recording ----------------------

def test_swimmer_whose_final_state_is_not_a_valid_start_is_left_out_and_named(tmp_path):
    from swarm.workflows.run import restartable, run_scenario

    sc = load(TRI, ["swimmers[0].count=3", "swimmers[0].c1={uniform=[7.5, 8.5]}"])
    res = run_scenario(sc, write=False, progress=False)
    st = res.steady
    st.final_x[1] = [0.0, sc.population.l1[1] + sc.population.lmax1[1], 30.0]  # x12 on the FENE boundary
    assert list(restartable(sc.population, st.final_x)) == [True, False, True]
    res.trajectory = None
    written = res.write(str(tmp_path))
    assert "recording" in written and list(res.recorded) == [0, 2] and list(res.not_recorded) == [1]
    assert "not in the recording: 1 swimmer whose final state is not a valid start" in res.text()
    assert res.to_json()["not_recorded"] == [1]


def test_api_population_rejects_what_the_scenario_rejects():
    with pytest.raises(DesignError, match="lmin"):
        Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8, lmin=float("nan"))
    assert swarm.Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8).size == 1
    with pytest.raises(ScenarioError, match="swimmers"):
        loads("[scenario]\nname = 'x'\n[field]\nkind = 'cosine'\nhmin = 0.1\nhmax = 1.0\ndbdt = 0.5\n")


def test_api_simulate_refuses_samples_beyond_memory_before_making_arrays():
    from swarm.limits import TooLargeError

    pop = Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8)
    fld = Triangle(hi=1.02, lo=0.55, dbdt=0.59)
    with pytest.raises(TooLargeError, match=r"2147483647 samples of 1 swimmers would need .* of memory"):
        swarm.simulate(pop, fld, 0.0, 1.0, samples=2**31 - 1)
    with pytest.raises(ValueError, match=r"samples: at most 2147483647 sample times"):
        swarm.simulate(pop, fld, 0.0, 1.0, samples=2**31)
    with pytest.raises(ValueError, match="samples: must be a whole number"):
        swarm.simulate(pop, fld, 0.0, 1.0, samples=float("inf"))


@pytest.mark.parametrize("scenario, sets, key", [
    ("paper-independent-control.toml", ["run.cycles=4.3e9"], "run.cycles"),
    ("paper-triangle-optimum.toml", ["run.headstart=9.2e18"], "run.headstart"),
    ("paper-triangle-optimum.toml", ["run.mode='simulate'", "run.t0=1e17"], "run.t0"),
])
def test_times_float64_cannot_resolve_are_refused_at_validate(scenario, sets, key):
    """Found by the fuzzer: a run whose times lose the field's pieces in rounding was a
    traceback from the engine under `swarm run`; now `validate` names the key."""
    msg = error_of(SC / scenario, *sets)
    assert msg.startswith(f"{key}: ") and "float64 resolves time only" in msg
    r = swarm_cli("run", SC / scenario, "--no-progress", *[a for s in sets for a in ("--set", s)])
    assert r.returncode == 2 and r.stderr.startswith(f"swarm run: error: {key}: ") and "Traceback" not in r.stderr
