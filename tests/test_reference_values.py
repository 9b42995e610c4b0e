"""The published velocities and the trajectories of the paper's code (SPEC section 9)."""

import numpy as np
import pytest

import swarm


def test_triangle_optimum_order6(triangle_optimum, triangle_field):
    r = swarm.steady_state(triangle_optimum, triangle_field, hydro_order=6)
    assert r.status[0] == swarm.Status.OK
    assert abs(r.velocity[0] - 0.48274) < 1e-4
    assert abs(r.displacement[0] - 0.7691) < 2e-4
    assert abs(triangle_field.period - 1.5932) < 1e-4


def test_triangle_optimum_order4(triangle_optimum, triangle_field):
    r = swarm.steady_state(triangle_optimum, triangle_field, hydro_order=4)
    assert abs(r.velocity[0] - 0.48007) < 1e-4


def test_cosine_optimum():
    pop = swarm.Population(l1=13.7, l2=17.0, c1=6.63, c2=8.22)
    field = swarm.fields.Cosine(hmin=0.52, hmax=0.884, dbdt=0.59, phi0=1.5)
    r = swarm.steady_state(pop, field)
    assert abs(r.velocity[0] - 0.408) < 1e-3
    assert abs(r.displacement[0] - 0.791) < 1e-3
    # physical units: 18.6 um/s at about 23.5 Hz
    assert abs(r.velocity_um_s[0] - 18.6) < 0.2
    assert abs(swarm.DEFAULT_UNITS.frequency_hz(field.period) - 23.5) < 0.3


def test_bang_bang_trajectory_matches_reference(reference, triangle_optimum, triangle_field):
    ref = reference("trajectory_bang_bang_opt.csv")
    r = swarm.steady_state(triangle_optimum, triangle_field)
    x0 = r.final_x[0] - r.final_x[0, 1]  # periodic state at t = 0 (mod P), translated to x2 = 0
    tr = swarm.simulate(triangle_optimum, triangle_field, 0.0, ref["t"][-1], samples=ref["t"], x0=x0)
    assert tr.status[0] == swarm.Status.OK
    # the CSV carries the paper code's own error (atol 1e-6): up to about 1e-3 during the fast
    # collapses, far less on average and at the end of the three cycles
    for i, k in enumerate(("x1", "x2", "x3")):
        err = tr.x[:, 0, i] - ref[k]
        assert np.max(np.abs(err)) < 1.5e-3, (k, np.max(np.abs(err)))
        assert np.sqrt(np.mean(err**2)) < 3e-4, (k, np.sqrt(np.mean(err**2)))
        assert abs(err[-1]) < 1e-5, (k, err[-1])
    assert np.max(np.abs(triangle_field(ref["t"]) - ref["h"])) < 1e-5


@pytest.mark.parametrize("name,design", [("trajectory_individual_control_1.csv", "A"),
                                         ("trajectory_individual_control_2.csv", "B")])
def test_independent_control_matches_reference(reference, paper_schedule, triangle_optimum, swimmer_b, name, design):
    ref = reference(name)
    pop = triangle_optimum if design == "A" else swimmer_b
    tr = swarm.simulate(pop, paper_schedule, 0.0, paper_schedule.period, samples=ref["t"])
    assert tr.status[0] == swarm.Status.OK
    for i, k in enumerate(("x1", "x2", "x3")):
        err = tr.x[:, 0, i] - ref[k]
        assert np.max(np.abs(err)) < 5e-3, (k, np.max(np.abs(err)))
        assert np.sqrt(np.mean(err**2)) < 1.5e-3, (k, np.sqrt(np.mean(err**2)))
    assert np.max(np.abs(paper_schedule(ref["t"]) - ref["h"])) < 1e-6
    if design == "A":
        assert abs(tr.x[-1, 0, 1] - 7.536) < 2e-3


def test_paper_pair_selectivity(triangle_optimum, swimmer_b, triangle_field):
    """A swims under the first waveform and barely under the second; B the opposite."""
    second = swarm.fields.Triangle(hi=0.9, lo=0.45, dbdt=0.59, phi0=0.3)
    pair = swarm.Population.concat([triangle_optimum, swimmer_b])
    v = swarm.steady_state(pair.repeat(2), [triangle_field, second], field_index=[0, 1, 0, 1]).velocity
    vA1, vA2, vB1, vB2 = v
    assert vA1 > 0.45 and abs(vA2) < 0.02
    assert vB2 > 0.45 and abs(vB1) < 0.03


def test_reference_trajectories_ship_inside_the_checkout():
    """The README's test command checks the accuracy table in a fresh clone: the published
    trajectories live in tests/data/ (not beside the checkout), so none of the tests above skip."""
    from pathlib import Path

    data = Path(__file__).resolve().parent / "data"
    for name in ("trajectory_bang_bang_opt.csv", "trajectory_individual_control_1.csv",
                 "trajectory_individual_control_2.csv"):
        d = np.loadtxt(data / name, delimiter=",", skiprows=1)
        assert d.ndim == 2 and d.shape[1] == 5 and d.shape[0] > 100, name
        assert np.all(np.diff(d[:, 0]) > 0), name  # t increases
