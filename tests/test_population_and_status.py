"""Designs are validated on construction; every swimmer ends with a status."""

import dataclasses

import numpy as np
import pytest

import swarm
from swarm import DesignError, Population, Status


@pytest.mark.parametrize("kwargs,match", [
    (dict(l1=[13, np.nan], l2=17, c1=8, c2=9), r"swimmer 1: l1 = nan is not finite"),
    (dict(l1=13, l2=17, c1=[8, 8, -1], c2=9), r"swimmer 2: c1 = -1.0 must be positive"),
    (dict(l1=13, l2=17, c1=8, c2=np.inf), r"swimmer 0: c2 = inf is not finite"),
    (dict(l1=13, l2=[17, 17], c1=8, c2=9, lmax2=[10, 16]), r"swimmer 1: lmax2 = 16.0 leaves l2 - lmax2 = 1"),
    (dict(l1=13, l2=17, c1=8, c2=9, lmax1=-2), r"lmax1 = -2.0 must be positive"),
])
def test_invalid_designs_name_swimmer_and_parameter(kwargs, match):
    with pytest.raises(DesignError, match=match):
        Population(**kwargs)


def test_population_broadcasts_and_defaults_lmax():
    p = Population(l1=[13.2, 14.0], l2=17.0, c1=8.1, c2=9.8)
    assert p.size == 2
    np.testing.assert_array_equal(p.lmax1, [9.2, 10.0])
    np.testing.assert_array_equal(p.lmax2, [13.0, 13.0])
    np.testing.assert_allclose(p.k1, 8.1 / np.array([13.2, 14.0]) ** 5)
    with pytest.raises(ValueError, match="incompatible lengths"):
        Population(l1=[1, 2, 3], l2=[1, 2], c1=1, c2=1)


def test_labels_appear_in_errors():
    with pytest.raises(DesignError, match="group A #1"):
        Population(l1=[13, 13], l2=17, c1=[8, 0], c2=9, labels=["group A #0", "group A #1"])


def test_statuses_are_reported_never_nan(triangle_optimum, triangle_field):
    r = swarm.steady_state(triangle_optimum, triangle_field, max_steps=20)
    assert r.status[0] == Status.MAX_STEPS
    r = swarm.steady_state(triangle_optimum, triangle_field, max_cycles=1, cycle_tol=1e-14)
    assert r.status[0] == Status.NOT_PERIODIC and r.cycles[0] == 1
    r = swarm.steady_state(triangle_optimum, triangle_field, dt_min=0.5)
    assert r.status[0] in (Status.STEP_UNDERFLOW, Status.NEWTON_FAILURE, Status.LEFT_DOMAIN)
    assert np.all(np.isfinite(r.final_x))
    assert r.status_counts() == {Status(r.status[0]).label: 1}


def test_simulate_start_validation(triangle_optimum, triangle_field):
    with pytest.raises(ValueError, match=r"x0\[0\]: x12 = 25 is outside the FENE domain \(4, 22.4\)"):
        swarm.simulate(triangle_optimum, triangle_field, 0, 1, x0=[-25.0, 0.0, 5.0])
    with pytest.raises(ValueError, match="samples"):
        swarm.simulate(triangle_optimum, triangle_field, 0, 1, samples=[0.5, 2.0])
    tr = swarm.simulate(triangle_optimum, triangle_field, 0, 1, samples=[0.0, 0.25, 1.0])
    assert tr.x.shape == (3, 1, 3) and tr.t_seconds[-1] == pytest.approx(swarm.DEFAULT_UNITS.tau)


def test_method_is_data_kvaerno3_agrees(triangle_optimum, triangle_field):
    r5 = swarm.steady_state(triangle_optimum, triangle_field)
    r3 = swarm.steady_state(triangle_optimum, triangle_field, method="kvaerno3", atol=1e-8)
    assert abs(r3.velocity[0] - r5.velocity[0]) < 1e-4
    assert r3.steps[0] > r5.steps[0]  # lower order, smaller steps


def test_threads_do_not_change_results(triangle_field):
    rng = np.random.default_rng(11)
    pop = Population(rng.uniform(11, 15, 40), rng.uniform(15, 19, 40), rng.uniform(6, 10, 40), rng.uniform(8, 12, 40))
    a = swarm.steady_state(pop, triangle_field, threads=1)
    b = swarm.steady_state(pop, triangle_field, threads=2)
    np.testing.assert_array_equal(a.velocity, b.velocity)


def test_units_match_spec():
    u = swarm.DEFAULT_UNITS
    assert u.tau == pytest.approx(0.0220, abs=1e-4)
    assert u.velocity * 1e6 == pytest.approx(45.5, abs=0.1)
    assert u.energy == pytest.approx(6.0e-13, rel=0.01)
    assert u.spring == pytest.approx(0.60, abs=0.01)
    assert u.slew_t_per_s(0.59) == pytest.approx(2.7, abs=0.05)


def test_progress_bar_on_stderr_results_untouched(capsys, triangle_field):
    pop = Population([13.2] * 8, 17.0, 8.1, 9.8)
    quiet = swarm.steady_state(pop, triangle_field, progress=False)
    assert capsys.readouterr().err == ""
    loud = swarm.steady_state(pop, triangle_field, progress=True)
    err = capsys.readouterr()
    assert "steady state" in err.err and "swimmer/s" in err.err and "8/8" in err.err
    assert err.out == ""
    np.testing.assert_array_equal(quiet.velocity, loud.velocity)


def test_results_show_status_names_and_keep_int_codes(triangle_optimum, triangle_field):
    pop = swarm.Population.concat([triangle_optimum, triangle_optimum])
    r = swarm.steady_state(pop, triangle_field, max_steps=300)
    assert r.status.dtype == np.int32 and r.status.tolist() == [Status.MAX_STEPS] * 2
    assert r.status_names.tolist() == ["max steps", "max steps"]
    text = repr(r)
    assert text.startswith("SteadyState(2 swimmers: max steps 2; status=['max steps', 'max steps']")
    assert "velocity=" in text and "final_x=<array 2x3>" in text
    tr = swarm.simulate(pop, triangle_field, 0.0, 1.0, samples=5)
    assert tr.status_names.tolist() == ["ok", "ok"] and tr.ok.all()
    assert "Trajectory(2 swimmers: ok 2; status=['ok', 'ok']" in repr(tr) and "x=<array 5x2x3>" in repr(tr)


def test_results_compare_with_a_tolerance_not_with_eq(triangle_optimum, triangle_field):
    """`==` on two results says how to compare them, instead of numpy's ambiguous truth value;
    `equals` compares every field within the tolerance."""
    pop = swarm.Population.concat([triangle_optimum, triangle_optimum])
    a = swarm.steady_state(pop, triangle_field, max_steps=300)
    b = swarm.steady_state(pop, triangle_field, max_steps=300)
    with pytest.raises(TypeError, match=r"^SteadyState == \.\.\.: .* a\.equals\(b, rtol=1e-9, atol=0\.0\)"):
        a == b  # noqa: B015
    assert a.equals(b) and not a.equals(a.subset([0]))
    nudged = dataclasses.replace(b, final_t=b.final_t * (1 + 1e-7))  # (a failed swimmer's velocity is NaN)
    assert not a.equals(nudged) and a.equals(nudged, rtol=1e-6)
    assert not a.equals(dataclasses.replace(b, status=b.status + 1), rtol=1.0)  # codes exactly
    tr = swarm.simulate(pop, triangle_field, 0.0, 1.0, samples=5)
    with pytest.raises(TypeError, match=r"^Trajectory == "):
        tr == tr  # noqa: B015
    assert tr.equals(tr) and not tr.equals(a) and not a.equals(tr)


@pytest.mark.parametrize("value", ["a", [13.2, "x"], {"l": 1}, [[13.2], [13.2, 14.0]]])
def test_a_parameter_that_is_not_numbers_is_named(value):
    with pytest.raises(ValueError, match=r"^population: l1 must be numbers, got "):
        Population(l1=value, l2=17.0, c1=8.1, c2=9.8)
