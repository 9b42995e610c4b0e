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
    ("swimmers[0].seed=-1", ["swimmers[0].seed: must be a whole number from 0 to 2^128 - 1"]),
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
    from swarm.workflows.run import DEFAULT_RECORD_SWIMMERS, record_last_cycle, restartable, run_scenario

    sc = load(TRI, ["swimmers[0].count=3", "swimmers[0].c1={uniform=[7.5, 8.5]}"])
    res = run_scenario(sc, write=False, progress=False)
    st = res.steady
    st.final_x[1] = [0.0, sc.population.l1[1] + sc.population.lmax1[1], 30.0]  # x12 on the FENE boundary
    assert list(restartable(sc.population, st.final_x)) == [True, False, True]
    record_last_cycle(res, res.settings, DEFAULT_RECORD_SWIMMERS)  # as run_scenario does for a recording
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


# --- one number reader, one bounded reader, one size check (independent fuzzer's findings) -----

BIG = "1" + "0" * 400  # a TOML integer beyond float64


@pytest.mark.parametrize("override, key", [
    (f"field.hi={BIG}", "field.hi"),
    (f"swimmers[0].c1=[8.0, {BIG}]", "swimmers[0].c1[1]"),
    (f"swimmers[0].c1={{uniform=[1.0, {BIG}]}}", "swimmers[0].c1.uniform[1]"),
    (f"swimmers[0].l1={{linspace=[10.0, 14.0, {BIG}]}}", "swimmers[0].l1.linspace[2]"),
    (f"solver.tol={BIG}", "solver.tol"),
    (f"field={{kind='samples', t=[0.0, {BIG}], h=[0.1, 0.2]}}", "field.t[1]"),
])
def test_integers_beyond_float_name_the_key(override, key):
    msg = error_of(TRI, override)
    assert msg.startswith(f"{key}: "), msg
    assert "\n" not in msg and len(msg) < 300


def test_design_targets_beyond_float_and_strings_name_the_key():
    msg = error_of(SC / "design-paper-pair.toml", f"design.targets={{A={BIG}, B=20.0}}")
    assert msg.startswith("design.targets.A: ") and "beyond the range of float64" in msg
    msg = error_of(SC / "design-paper-pair.toml", "design.targets={A='10', B=20.0}")
    assert msg.startswith("design.targets.A: expected a number, got string '10'") and "quoted number" in msg


@pytest.mark.parametrize("value, where, words", [
    ("t=[0.0, 'x'], h=[0.1, 0.2]", "field.t[1]", "got string 'x'"),
    ("t=[0.0, '1.0'], h=[0.1, 0.2]", "field.t[1]", "quoted number"),
    ("t=[0.0, true], h=[0.1, 0.2]", "field.t[1]", "got boolean"),
    ("t=[0.0, 1.0], h=[[0.1], [0.2]]", "field.h[0]", "got array"),
    ("t=[0.0, 1979-05-27], h=[0.1, 0.2]", "field.t[1]", "got date"),
    ("t=[0.0, {a=1}], h=[0.1, 0.2]", "field.t[1]", "got table"),
])
def test_samples_elements_are_numbers_named_by_index(value, where, words):
    msg = error_of(TRI, f"field={{kind='samples', {value}}}")
    assert msg.startswith(f"{where}: expected a number") and words in msg, msg


def test_turning_points_elements_are_numbers_named_by_index():
    msg = error_of(TRI, "field={kind='schedule', dbdt=0.59, turning_points=[1.0, '0.5']}")
    assert msg.startswith("field.turning_points[1]: expected a number, got string '0.5'")
    msg = error_of(TRI, "field={kind='schedule', dbdt=0.59, turning_points=[1.0, [0.5, 0.2]]}")
    assert msg.startswith("field.turning_points[1]: expected a number, got array")


def test_messages_show_plain_numbers_not_numpy_reprs():
    msg = error_of(TRI, "field={kind='samples', t=[0.0, 1.0, 1.0], h=[0.1, 0.5, 0.2]}")
    assert msg == "field.t[2]: times must increase strictly (1.0 after 1.0)"
    msg = error_of(TRI, "field={kind='schedule', dbdt=0.59, turning_points=[0.5, 0.5]}")
    assert "np.float64" not in msg and "(0.5)" in msg


def test_set_value_with_a_second_line_is_refused_not_cut():
    msg = error_of(TRI, "field.phi0=0.3\nrun.mode='simulate'")
    assert msg.startswith("--set field.phi0: the value holds more than one value") and "'run'" in msg
    msg = error_of(TRI, "field.phi0=0.3\nnot toml at all")
    assert msg.startswith("--set field.phi0: the value spans several lines")
    assert load(TRI, ["field.phi0=0.3"]).field.phi0 == 0.3


def test_utf8_byte_order_mark_is_read(tmp_path):
    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + TRI.read_bytes())
    assert load(p).name == load(TRI).name


def test_endless_stream_is_refused_by_size_after_a_bounded_read():
    msg = error_of("/dev/zero")
    assert msg.startswith("/dev/zero: more than 64 MiB; too large for a scenario file")
    r = swarm_cli("validate", "/dev/zero")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "too large" in r.stderr


def test_fifo_without_a_writer_is_refused_not_waited_for(tmp_path, monkeypatch):
    import fcntl
    import struct
    import termios
    import threading
    import time

    from swarm.outputs import io

    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    monkeypatch.setattr(io, "READ_IDLE_S", 0.5)
    assert error_of(fifo).startswith(f"{fifo}: a FIFO that sent nothing and did not end within 0.5 s")
    monkeypatch.setattr(io, "READ_IDLE_S", 3600)  # below: the stream's end, not a bound, ends the read
    # a FIFO that does get written is read: the scenario waits in the pipe, held open by this
    # process, until the reader has taken it all; then the end of the stream
    hold = os.open(fifo, os.O_RDWR)  # a writer that needs no reader yet

    def unread() -> int:
        return struct.unpack("i", fcntl.ioctl(hold, termios.FIONREAD, b"\0" * 4))[0]

    os.write(hold, TRI.read_bytes())
    got = {}
    th = threading.Thread(target=lambda: got.update(scenario=load(fifo)))
    th.start()
    while unread() and th.is_alive():
        time.sleep(0.01)
    os.close(hold)
    th.join()
    assert got["scenario"].name == "paper-triangle-optimum"


def test_cosine_phase_is_reduced_exactly():
    """phi0 = 1e300 or 1e16 is the same steady state as any other phase (0.40828), not v = 0."""
    from swarm.fields import Cosine
    from swarm.fields.waveforms import reduce_angle

    ref = load(SC / "paper-cosine-optimum.toml")
    v = swarm.steady_state(ref.population, ref.field).velocity
    for phi0 in (1e300, 1e16, -3e20):
        sc = load(SC / "paper-cosine-optimum.toml", [f"field.phi0={phi0!r}"])
        res = swarm.steady_state(sc.population, sc.field)
        assert res.status_counts() == {"ok": 1}
        np.testing.assert_allclose(res.velocity, v, rtol=1e-6)
    assert reduce_angle(1.5) == 1.5 and reduce_angle(-6.0) == -6.0  # shipped phases keep their bits
    assert reduce_angle(100.0) == pytest.approx(100.0 - 32 * np.pi, abs=1e-13)
    # 1e16 exactly: 1e16 - 2 pi n with n = 1591549430918953, against pi to 50 digits
    from decimal import Decimal, localcontext
    with localcontext() as ctx:
        ctx.prec = 60
        pi = Decimal("3.14159265358979323846264338327950288419716939937510582")
        assert reduce_angle(1e16) == float(Decimal(10**16) - 1591549430918953 * 2 * pi)
    assert -np.pi <= Cosine(0.1, 1.0, dbdt=0.59, phi0=1e300).table.coef[0][3] <= np.pi


def test_a_scenario_name_that_would_leave_the_output_folder_is_refused():
    """scenario.name names output files and the parts folder of a cluster run (OUT/NAME.parts):
    a path separator or a dot name would put them elsewhere ('/tmp/x' outside OUT entirely),
    so they are refused with the key; a control character is refused in any name (names
    stand in one-line messages and table cells); spaces and letters beyond ASCII are fine."""
    for name in ("a/b", "/tmp/x", "..", ".", "a\\b"):
        msg = error_of(TRI, f"scenario.name={name!r}")
        assert msg.startswith("scenario.name: names the output files and folders, so it must not hold '/'"), name
    assert error_of(TRI, "scenario.name='a\tb'") == ("scenario.name: must not hold a control character, got "
                                                      "'a\\tb' (with '\\t')")
    assert error_of(TRI, 'swimmers[0].name="A\\nB"').startswith("swimmers[0].name: must not hold a control")
    assert load(TRI, ["scenario.name='my swimmer, été'"]).name == "my swimmer, été"


def test_a_run_that_would_end_beyond_float64_names_the_key_that_takes_it_there():
    """Times past float64's range are one line naming the key whose value takes them there:
    run.cycles (1e308 periods), run.t0 or run.duration (whichever is the larger part of the
    sum); `swarm validate` refuses them as `swarm run` does, with no traceback."""
    msg = error_of(SC / "paper-independent-control.toml", "run.cycles=1e308")
    assert msg == "run.cycles: 1e+308 periods of 54.4068 tau last longer than float64 can count; give fewer cycles"
    sim = ["run.mode='simulate'", "run.samples=3"]
    msg = error_of(TRI, *sim, "run.duration=1e308", "run.t0=1.7e308")
    assert msg == "run.t0: the run would end at t = 1.7e+308 + 1e+308 tau, beyond what float64 can count"
    assert error_of(TRI, *sim, "run.duration=1.7e308", "run.t0=1e308").startswith("run.duration: the run would end")
    for command in ("validate", "run"):
        r = subprocess.run([sys.executable, "-m", "swarm", command, str(SC / "paper-independent-control.toml"),
                            "--set", "run.cycles=1e308", "--no-progress"], capture_output=True, text=True,
                           env={**os.environ, "PYTHONPATH": str(ROOT)}, cwd=ROOT, timeout=120)
        assert r.returncode == 2 and r.stderr.startswith(f"swarm {command}: error: run.cycles: 1e+308 periods")
        assert "Traceback" not in r.stderr
    # a headstart far out: the message gives the field's real shortest piece, not 0
    msg = error_of(TRI, "run.headstart=1e308")
    assert "whose shortest piece lasts 0.0339 tau" in msg


def test_spread_seeds_beyond_32_bits_differ_and_small_seeds_keep_their_members():
    base = ["swimmers[0].spread={l=0.01, c=0.03}", "swimmers[0].count=4"]
    m0 = load(TRI, base + ["swimmers[0].seed=0"]).population
    m32 = load(TRI, base + [f"swimmers[0].seed={2**32}"]).population
    assert not np.array_equal(m0.c1, m32.c1)
    # seed 0..2^32-1: the members they always had (the stream (seed, 721))
    z = np.random.default_rng([5, 721])
    zl1 = z.standard_normal(4)
    m5 = load(TRI, base + ["swimmers[0].seed=5"]).population
    np.testing.assert_array_equal(m5.l1, 13.2 * (1 + 0.01 * zl1))


def test_optimize_population_beyond_memory_is_refused_before_any_work():
    msg = error_of(SC / "optimize-triangle.toml", f"optimize.population={2**40}")
    assert msg.startswith("optimize.population: one generation's swimmers") and "would need" in msg
    assert "TiB" in msg or "PiB" in msg


def test_design_grid_product_is_checked_before_any_point_is_made():
    msg = error_of(SC / "design-paper-pair.toml", "design.waveforms={hi={linspace=[0.8, 1.0, 100000]}, "
                   "lo={linspace=[0.2, 0.5, 100000]}, dbdt=0.59}")
    assert msg.startswith("design.waveforms: grid points: 100000 x 100000 = 1e+10 would need")


def _loading(pid: int, library: str) -> bool:
    """True once the process has mapped the shared library (it is being imported)."""
    try:
        return library in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


_WAIT_INSIDE = """
import importlib.abc, pathlib, runpy, sys

trigger, mark = sys.argv.pop(1), pathlib.Path(sys.argv.pop(1))


class WaitOnImport(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name == trigger:
            sys.meta_path.remove(self)
            mark.write_text(name)  # the parent's event: the module is being loaded now
            while True:  # until the signal arrives
                pass
        return None


sys.meta_path.insert(0, WaitOnImport())
sys.argv[0] = "swarm"
runpy.run_module("swarm", run_name="__main__", alter_sys=True)
"""


def _interrupted(p) -> tuple[int, str]:
    import signal

    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    return p.returncode, err


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs /proc/PID/maps")
def test_sigint_while_numpy_loads_is_the_one_line_message():
    """A SIGINT from outside once numpy's extension is being mapped (the process's own maps say
    so) is exit 130 with the one-line message."""
    import time

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.Popen([sys.executable, "-m", "swarm", "validate", str(TRI)], env=env, cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    while p.poll() is None and not _loading(p.pid, "_multiarray_umath"):
        time.sleep(0.001)
    assert p.poll() is None, "the run ended before numpy was seen loading: the case was not exercised"
    code, err = _interrupted(p)
    assert code == 130, err
    assert "Traceback" not in err and err.strip().endswith("interrupted; no partial output was written")


def test_sigint_from_outside_while_a_module_of_the_command_loads_is_the_one_line_message(tmp_path):
    """A SIGINT from outside while the command imports a module late on its way (the catalog that
    `validate` reads), sent once the child marks that it is inside that import."""
    import time

    (tmp_path / "wait_inside.py").write_text(_WAIT_INSIDE)
    mark = tmp_path / "loading"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}
    p = subprocess.Popen([sys.executable, "-m", "wait_inside", "swarm.workflows.catalog", str(mark), "validate",
                          str(TRI)], env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    while p.poll() is None and not mark.exists():
        time.sleep(0.01)
    assert mark.exists(), "the command ended before it imported the catalog: the case was not exercised"
    code, err = _interrupted(p)
    assert code == 130, err
    assert err == "swarm validate: interrupted; no partial output was written\n"


_SIGNAL_INSIDE = """
import importlib.abc, os, runpy, signal, sys

trigger, how, signame = sys.argv.pop(1), sys.argv.pop(1), sys.argv.pop(1)


class SignalOnImport(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name != trigger:
            return None
        sys.meta_path.remove(self)
        kill = "os.kill(os.getpid(), signal.%s)" % signame
        if how == "string":  # the signal ends inside code run from a string, as a dataclass is made
            exec("import os, signal\\n" + kill + "\\nfor _ in range(10**7): pass", {})
        else:  # a C extension turns it into an ImportError, as numpy's does
            try:
                eval(compile(kill, "kill", "exec"))
                for _ in range(10**7):
                    pass
            except BaseException as e:
                raise ImportError("the extension did not load") from e
        return None


sys.meta_path.insert(0, SignalOnImport())
sys.argv[0] = "swarm"
runpy.run_module("swarm", run_name="__main__", alter_sys=True)
"""


@pytest.mark.parametrize("how, signame, code, word", [("string", "SIGINT", 130, "interrupted"),
                                                      ("extension", "SIGINT", 130, "interrupted"),
                                                      ("extension", "SIGTERM", 143, "terminated")])
def test_a_signal_inside_a_module_being_loaded_is_the_one_line_message(tmp_path, how, signame, code, word):
    """A signal while the command loads a module on the way (here the catalog `validate` reads)
    ends the command with its exit code and one line, under `python -m`: also where it ends
    inside code run from a string (which the interpreter would report as a death by SIGINT)
    and where a C extension turns it into an ImportError (which a later import would repeat)."""
    (tmp_path / "signal_inside.py").write_text(_SIGNAL_INSIDE)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}
    r = subprocess.run([sys.executable, "-m", "signal_inside", "swarm.workflows.catalog", how, signame,
                        "validate", str(TRI)], env=env, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == code, r.stderr
    assert r.stderr == f"swarm validate: {word}; no partial output was written\n"
    assert r.stdout == ""


def test_import_swarm_loads_no_numpy():
    r = subprocess.run([sys.executable, "-c", "import sys, swarm, swarm.cli; print('numpy' in sys.modules)"],
                       capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)}, cwd=ROOT)
    assert r.stdout.strip() == "False", r.stderr


def test_write_error_names_the_target_not_its_temporary(tmp_path):
    from swarm.cli import error_line
    from swarm.outputs.io import target_of

    tmp = tmp_path / ".table.csv.4242-0badf00d.tmp.csv"
    assert target_of(tmp) == str(tmp_path / "table.csv")
    assert error_line(OSError(28, "No space left on device", str(tmp))) == f"{tmp_path / 'table.csv'}: No space left on device"


def test_inspect_tells_a_truncated_recording_a_folder_and_a_fifo(tmp_path):
    from swarm.workflows.inspect import summarize

    r = swarm_cli("run", TRI, "--set", "run.mode='simulate'", "--out", tmp_path, "--no-progress")
    assert r.returncode == 0, r.stderr
    rrd = tmp_path / "paper-triangle-optimum.rrd"
    whole = summarize(rrd)
    assert whole["complete"] is True and whole["damage"] is None
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(rrd.read_bytes()[: rrd.stat().st_size // 3])
    with pytest.warns(UserWarning, match="incomplete recording"):
        part = summarize(cut)
    assert part["complete"] is False and "ends early" in part["damage"]
    out = swarm_cli("inspect", cut)
    assert "complete    no: the file ends early" in out.stdout and "incomplete recording" in out.stderr
    (tmp_path / "d.rrd").mkdir()
    os.mkfifo(tmp_path / "f.rrd")
    for name, what in (("d.rrd", "is a folder"), ("f.rrd", "is a FIFO")):
        with pytest.raises(ScenarioError, match=f"{name}: {what}, not a recording file"):
            summarize(tmp_path / name)
    with pytest.raises(ScenarioError, match="no such file"):
        summarize(tmp_path / "none.rrd")


def test_optimize_seed_and_population_overrides_are_checked_as_the_keys_are():
    """The search's random key holds 32 bits: a seed beyond (which jax would refuse, or fold
    onto a smaller one) is refused in the scenario and as --seed; --population goes through
    the same memory check as optimize.population."""
    from swarm.workflows.optimize import optimize

    msg = error_of(SC / "optimize-triangle.toml", f"optimize.seed={2**32}")
    assert msg == f"optimize.seed: must be a whole number from 0 to {2**32 - 1} (the search's random key holds " \
                  f"32 bits), got {2**32}"
    sc = load(SC / "optimize-triangle.toml", ["optimize.seed=4294967295"])
    for kw, start in ((dict(seed=10**20), "--seed: must be a whole number from 0 to 4294967295"),
                      (dict(seed=-1), "--seed: must be a whole number from 0"),
                      (dict(population=10**20), "--population: one generation's swimmers")):
        with pytest.raises(ScenarioError) as e:
            optimize(sc, generations=1, progress=False, **kw)
        assert str(e.value).startswith(start), str(e.value)


@pytest.mark.parametrize("call, start", [
    (dict(kind="phase", samples=10**20), "--samples: samples per period x the 64 swimmers integrated together"),
    (dict(kind="phase", resolution=(10**11, 10**11)), "--resolution: grid points: 100000000000 x 100000000000"),
    (dict(kind="curvature", points=10**20), "--points: the curvature map's grid points"),
])
def test_analysis_sizes_beyond_memory_are_refused_before_any_work(call, start):
    """Samples per period, the grid and the curvature map's points too large for memory are
    one line naming the option (a numpy traceback before, for sizes beyond its range)."""
    from swarm.limits import TooLargeError
    from swarm.workflows import analyze as wf

    kind = call.pop("kind")
    with pytest.raises(TooLargeError) as e:
        (wf.phase_diagram if kind == "phase" else wf.curvature)(**call, log=lambda m: None)
    assert str(e.value).startswith(start) and "would need" in str(e.value)


def test_samples_per_period_of_a_recorded_period_are_checked_before_the_steady_states(tmp_path):
    """A steady run's recording simulates one period with samples_per_period + 1 samples:
    2^31 - 1 per period is refused by the key's range, and a count beyond memory by the run
    before the steady states are computed, both naming run.samples_per_period."""
    msg = error_of(TRI, f"run.samples_per_period={2**31 - 1}")
    assert msg == ("run.samples_per_period: must be <= 2147483646 (a recorded period holds samples_per_period + 1 "
                   "sample times), got 2147483647")
    sets = [f"run.samples_per_period={2**31 - 2}", "swimmers[0].count=1000", "output.record_swimmers=1000"]
    r = subprocess.run([sys.executable, "-m", "swarm", "run", str(TRI), *[a for s in sets for a in ("--set", s)],
                        "--no-progress", "--out", str(tmp_path / "out")], capture_output=True, text=True,
                       env={**os.environ, "PYTHONPATH": str(ROOT)}, cwd=ROOT, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.startswith("swarm run: error: run.samples_per_period: the recorded period of 1000 swimmers "
                               "would need 141 TiB of memory"), r.stderr
    assert not (tmp_path / "out").exists()


def test_a_bad_device_from_the_environment_is_named_as_such(monkeypatch):
    """SWARM_DEVICE sets the default device; a value that is no device is an error naming the
    variable, not an unnamed 'device'."""
    from swarm.engine import resolve_device
    from swarm.errors import DeviceError

    monkeypatch.setenv("SWARM_DEVICE", "gpu9")
    with pytest.raises(DeviceError, match=r"^SWARM_DEVICE: must be 'cpu', 'cuda', 'cuda:N' or 'auto', got 'gpu9'$"):
        resolve_device(None)
    assert resolve_device("cpu") == "cpu"  # an explicit device wins over the variable
    with pytest.raises(DeviceError, match=r"^device: must be"):
        resolve_device("tpu")


@pytest.mark.parametrize("size", [5_000, 100_000])
def test_a_huge_environment_value_is_not_echoed_whole(monkeypatch, size):
    """SWARM_DEVICE and SWARM_CUDA_MAX_REGISTERS may hold anything; the error names the
    variable and a short start of the value with its length, never the whole value."""
    from swarm.engine import register_cap, resolve_device
    from swarm.errors import DeviceError

    value = "x" * size
    monkeypatch.setenv("SWARM_DEVICE", value)
    with pytest.raises(DeviceError) as device:
        resolve_device(None)
    monkeypatch.setenv("SWARM_DEVICE", "cuda" + value)  # the other message, where CUDA is absent or has no such device
    with pytest.raises(DeviceError) as cuda:
        resolve_device(None)
    with pytest.raises(DeviceError) as cap:
        register_cap({"SWARM_CUDA_MAX_REGISTERS": value})
    for e, name in ((device, "SWARM_DEVICE"), (cuda, "SWARM_DEVICE"), (cap, "SWARM_CUDA_MAX_REGISTERS")):
        msg = str(e.value)
        assert name in msg and f"({size + (4 if e is cuda else 0)} characters)" in msg and len(msg) < 300, msg[:300]


def test_a_start_time_a_steady_start_would_ignore_is_refused():
    """A steady start begins at t = 0 (the periodic state at phase 0): run.t0 beside it is
    refused, naming the key, instead of being dropped without a word."""
    sim = ["run.mode='simulate'", "run.start='steady'"]
    assert error_of(TRI, *sim, "run.t0=5").startswith("run.t0: a steady start begins at t = 0")
    assert load(TRI, sim).run.window(1.0)[:2] == (0.0, 3.0)
    assert load(TRI, ["run.mode='simulate'", "run.start='rest'", "run.t0=5"]).run.window(1.0)[:2] == (5.0, 8.0)
