"""Inputs that used to crash or hang the engine: degenerate piece tables, times where the
period is lost in rounding, fields out of the float64 range, and results that depended on
who else shared a launch. Every kernel loop is bounded; every swimmer ends with a status."""

import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import swarm
from swarm.fields import ConstantFieldWarning, FieldError, PieceTable, Samples, Schedule, Triangle
from swarm.solve import PIController, Settings

POP = swarm.Population(13.2, 17.0, 8.1, 9.8)
TRI = Triangle(1.02, 0.55, 0.59, phi0=0.3)


def test_near_constant_triangle_is_a_one_piece_constant_table():
    with pytest.warns(ConstantFieldWarning, match="constant"):
        f = Triangle(0.5 + 2e-15, 0.5, 0.59)  # hi - lo below what float64 time resolves over a period
    assert f.table.n == 1 and f.table.coef[0, 1] == 0.0 and f.table.seamless
    with pytest.warns(ConstantFieldWarning, match="constant"):
        const = Samples([0.0, 1.0], [f.table.coef[0, 0]] * 2)
    a = swarm.simulate(POP, f, 0.0, 5.0, samples=11)
    b = swarm.simulate(POP, const, 0.0, 5.0, samples=11)
    assert np.all(a.status == 0) and np.all(np.isfinite(a.x))
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-5)  # two step sequences, each within tol
    assert a.steps[0] < 1000  # no stop at each of its 7e14 period boundaries
    r = swarm.steady_state(POP, f)
    assert np.all(np.isfinite(r.velocity)) and r.status[0] in tuple(swarm.Status)


def test_piece_tables_are_checked_on_construction():
    with pytest.raises(FieldError, match="n >= 1 pieces"):
        PieceTable(np.array([0.0]), np.zeros(0, np.int32), np.zeros((0, 4)), 1.0)
    with pytest.raises(FieldError, match="increase strictly"):
        PieceTable(np.array([0.0, 0.5, 0.5, 1.0]), np.zeros(3, np.int32), np.zeros((3, 4)), 1.0)
    with pytest.raises(FieldError, match="non-finite"):
        PieceTable(np.array([0.0, 1.0]), np.zeros(1, np.int32), np.array([[np.nan, 0, 0, 0]]), 1.0)
    with pytest.raises(FieldError, match="period"):
        PieceTable(np.array([0.0, 1.0]), np.zeros(1, np.int32), np.zeros((1, 4)), np.inf)


@pytest.mark.parametrize("make", [lambda: Triangle(1.02, 0.55, 1e308), lambda: Triangle(1.02, -1e308, 0.59),
                                  lambda: Schedule([0.0, 0.4, 1.0], dbdt=1e308)],
                         ids=["dbdt=1e308", "lo=-1e308", "schedule dbdt=1e308"])
def test_fields_beyond_float64_are_refused(make):
    with pytest.raises(FieldError, match="float64|finite"):
        make()


def test_nearly_coincident_turning_points_run():
    f = Schedule([1.0, 0.5, 0.5 + 1e-15, 0.9, 0.9 - 1e-16, 0.45, 0.45 + 3e-17], dbdt=0.59)
    assert f.table.n >= 1 and np.all(np.diff(f.table.knots) > 0)
    r = swarm.steady_state(POP, f)
    tr = swarm.simulate(POP, f, 0.0, 2 * f.period, samples=21)
    assert r.status[0] == 0 and tr.status[0] == 0 and np.all(np.isfinite(tr.x))
    with pytest.warns(ConstantFieldWarning, match="constant"):
        g = Schedule([0.5, 0.5 + 1e-16], dbdt=0.59)  # all points within float64 resolution: a constant
    assert swarm.simulate(POP, g, 0.0, 3.0, samples=3).status[0] == 0


@pytest.mark.parametrize("call,key", [
    (lambda: swarm.simulate(POP, TRI, 1e17, 1e17 + 10.0), "t1 = 1e+17"),
    (lambda: swarm.simulate(POP, TRI, -1e17, 0.0), "t0 = -1e+17"),
    (lambda: swarm.steady_state(POP, TRI, headstart=9.2e18), "headstart = 9.2e+18"),
    (lambda: swarm.simulate(POP, Samples([0.0, 1e-9, 2e-9], [0.0, 0.5, 0.0], periodic=True), 0.0, 1e7,
                            allow_unsafe=True), "t1 = 1e+07"),
    (lambda: swarm.steady_state(POP, [TRI, TRI], field_index=[1], headstart=1e18), r"field\[1\]"),
])
def test_times_where_the_period_is_lost_in_rounding_are_refused(call, key):
    with pytest.raises(ValueError, match=re.escape(key) if "[" not in key else key) as e:
        call()
    assert "float64 resolves time only to" in str(e.value)


def test_tiny_period_constant_field_runs():
    with pytest.warns(ConstantFieldWarning, match="constant"):
        f = Triangle(1e-20, 0.0, 0.59)  # period 3.4e-20: a constant 1e-20 in float64
    assert f.period < 1e-19
    tr = swarm.simulate(POP, f, 0.0, 5.0, samples=3)
    assert tr.status[0] == 0 and np.all(np.isfinite(tr.x))


BOUNDED = textwrap.dedent("""
    import numpy as np, swarm
    from swarm import engine
    from swarm.fields import Triangle
    pop = swarm.Population(13.2, 17.0, 8.1, 9.8)
    f = Triangle(1.02, 0.55, 0.59)
    s = swarm.Settings().with_(max_steps=2000)
    x0 = np.array([[-6.0, 0.0, 8.0]])
    for t0 in (1e17, 9.2e18 * f.period, 3e300):  # past the host checks, straight to the kernel
        params = {"collapsed": 0, "t0": t0, "t1": t0 * (1 + 1e-15) + 100.0, "sample_t": np.array([t0])}
        c = engine.make_chunks("simulate", pop, [f], s, "cpu", params,
                               {"field_index": np.zeros(1, np.int32), "x0": x0}, [(0, 1)])[0]
        r = engine.run_chunk(c)
        print(int(r["status"][0]), int(r["steps"][0]))
""")


def test_kernel_loops_are_bounded_whatever_the_times():
    """Even at times the host refuses, a launch ends within max_steps with a status."""
    p = subprocess.run([sys.executable, "-c", BOUNDED], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    for line in p.stdout.split("\n")[-4:-1]:
        status, steps = map(int, line.split())
        assert status in tuple(swarm.Status) and steps <= 2000


def test_result_does_not_depend_on_who_shares_the_launch():
    other = Triangle(0.9, 0.45, 0.3)  # another period: the first step used to be the smallest of all
    assert other.period != TRI.period
    pair = swarm.Population.concat([POP, POP])
    alone = swarm.steady_state(POP, TRI)
    mixed = swarm.steady_state(pair, [other, TRI], field_index=[0, 1])
    assert mixed.velocity[1] == alone.velocity[0] and mixed.steps[1] == alone.steps[0]
    np.testing.assert_array_equal(mixed.final_x[1], alone.final_x[0])
    a = swarm.simulate(POP, TRI, 0.0, 7.0, samples=15)
    m = swarm.simulate(pair, [other, TRI], 0.0, 7.0, samples=15, field_index=[0, 1])
    np.testing.assert_array_equal(m.x[:, 1], a.x[:, 0])


@pytest.mark.parametrize("kwargs,match", [
    (dict(max_steps=2**31), "max_steps: must be a whole number from 1 to 2147483647"),
    (dict(max_cycles=2**31), "max_cycles: must be a whole number"),
    (dict(cycle_tol=float("nan")), "cycle_tol: must be a positive finite number, got nan"),
    (dict(dt_max=0.0), "dt_max: must be a positive number, got 0.0"),
    (dict(dt0=float("inf")), "dt0: must be a positive finite number"),
])
def test_out_of_range_settings_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        swarm.steady_state(POP, TRI, **kwargs)
    with pytest.raises(ValueError, match=match):
        Settings().with_(**kwargs)
    if set(kwargs) <= {"max_steps", "dt_max", "dt0"}:
        with pytest.raises(ValueError, match=match):
            PIController(**kwargs)


def test_fast_fields_reach_their_real_steady_state():
    """A field period far below the swimmer's relaxation times used to pass the periodicity test
    trivially (the shape changes little over one tiny period), reporting the collapsed start's
    drift as 'ok'. The cycle is now a whole number of periods lasting at least one tau."""
    import warnings

    pop = swarm.Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        near_constant = swarm.fields.Triangle(hi=0.500000000000002, lo=0.5, dbdt=0.59)
        r = swarm.steady_state(pop, near_constant)
    assert r.status_names == ["ok"] and abs(r.velocity[0]) < 1e-8  # at rest under a constant field
    fast = swarm.fields.Triangle(hi=0.6, lo=0.5, dbdt=0.59)  # period 0.339 tau
    ss = swarm.steady_state(pop, fast, tol=1e-9)
    assert ss.status_names == ["ok"]
    m = 30
    tr = swarm.simulate(pop, fast, float(ss.final_t[0]), float(ss.final_t[0]) + m * fast.period, samples=2,
                        x0=ss.final_x, tol=1e-9)
    assert abs(tr.displacement[0] / (m * fast.period) - ss.velocity[0]) < 1e-7
    assert abs(ss.displacement[0] - ss.velocity[0] * fast.period) < 1e-12  # per field period
