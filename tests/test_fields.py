"""Fields (SPEC section 2): formulas, one encoding for host and kernels, kinks, safety."""

import numpy as np
import pytest
import warp as wp

import swarm
from swarm import engine
from swarm.fields import Cosine, FieldError, Samples, Schedule, Triangle, UnsafeFieldError
from swarm.kernels.field import FieldTable, find_piece, find_piece_near


def device_values(field, t):
    from swarm.kernels.runs import field_kernel

    engine.init()
    fs = engine.field_struct([field], "cpu")
    h = wp.zeros(len(t), dtype=wp.float64)
    wp.launch(field_kernel, dim=len(t), inputs=[fs, 0, wp.array(t, dtype=wp.float64), h], device="cpu")
    return h.numpy()


def spec_triangle(t, hi, lo, dbdt, phi0, clip):
    P = 2 * abs(hi - lo) / dbdt
    s = np.mod(t + phi0 * P, P)
    h = np.where(s < P / 2, hi + (lo - hi) * s / (P / 2), lo + (hi - lo) * (s - P / 2) / (P / 2))
    return np.clip(h, 0, clip)


def test_triangle_matches_spec_formula():
    f = Triangle(1.02, 0.55, 0.59, phi0=0.3)
    t = np.linspace(-5, 20, 5001)
    np.testing.assert_allclose(f(t), spec_triangle(t, 1.02, 0.55, 0.59, 0.3, 1.0), atol=1e-12)
    assert f.period == pytest.approx(2 * 0.47 / 0.59)


def test_cosine_matches_formula_and_dbdt():
    f = Cosine(0.52, 0.884, dbdt=0.59, phi0=1.5)
    t = np.linspace(-3, 7, 1001)
    omega = 2 * 0.59 / (0.884 - 0.52)
    np.testing.assert_allclose(f(t), 0.702 + 0.182 * np.cos(omega * t + 1.5), atol=1e-12)
    assert f.omega == pytest.approx(omega)
    assert Cosine(0.52, 0.884, omega=3.24).period == pytest.approx(2 * np.pi / 3.24)


@pytest.mark.parametrize("field", [
    Triangle(1.02, 0.55, 0.59, phi0=0.3), Triangle(0.9, 0.45, 0.59), Cosine(0.52, 0.884, dbdt=0.59, phi0=1.5),
    Schedule.from_segments([(1.02, 0.55, 3), (0.9, 0.45, 2)], 0.59),
    Samples([0.0, 1.0, 2.5, 4.0], [0.2, 0.9, 0.4, 0.6]),
    Samples([1.0, 2.0, 3.0], [0.3, 0.8, 0.3], periodic=True)])
def test_host_and_device_evaluate_the_same_table(field):
    t = np.concatenate([np.linspace(-4, 12, 3001), field.kinks(-4, 12)])
    np.testing.assert_allclose(device_values(field, t), field(t), rtol=0, atol=1e-13)


def test_paper_schedule_is_continuous_with_slew_ramps(paper_schedule):
    s = paper_schedule
    assert s.period == pytest.approx(54.4068, abs=1e-4)
    t = np.linspace(0, s.period, 200001)
    h = s(t)
    assert h[0] == 1.0 and np.max(h) <= 1.0 and np.min(h) >= 0.45 - 1e-12
    assert np.max(np.abs(np.diff(h))) <= 0.59 * (t[1] - t[0]) * (1 + 1e-9)  # never jumps
    slopes = s.slope(t)
    assert set(np.round(np.unique(np.abs(slopes)), 9)) <= {0.0, 0.59}
    # the joining ramp runs straight from 0.55 to 0.9 at t = 15 periods of the first triangle
    t_join = 29 * 0.47 / 0.59
    assert s(t_join) == pytest.approx(0.55) and s(t_join + 0.35 / 0.59) == pytest.approx(0.9)
    assert s.segment_starts[1] == pytest.approx((29 * 0.47 + 0.35) / 0.59)  # on its first turning point


def test_kinks_are_the_corners_and_clip_points():
    f = Triangle(1.02, 0.55, 0.59, phi0=0.0)
    P = f.period
    k = f.kinks(0, P)
    clip_leave = (0.02 / 0.59)
    expected = np.array([0.0, clip_leave, P / 2, P - clip_leave, P])
    np.testing.assert_allclose(k, expected, atol=1e-12)
    assert Cosine(0.5, 0.9, omega=2.0).kinks(0, 10).size == 0


def test_safety_limits_reported_with_location():
    assert Triangle(1.02, 0.55, 0.59).is_safe  # clipped at 1
    f = Triangle(1.3, 0.2, 0.8, clip=1.2)
    v = f.violations()
    assert any("|dh/dt| = 0.8" in s for s in v) and any("|h| reaches 1.2" in s for s in v)
    with pytest.raises(UnsafeFieldError, match="allow_unsafe"):
        f.check_safety()
    assert f.check_safety(allow_unsafe=True) == v
    assert Cosine(0.2, 0.9, omega=2.0).violations()  # slew 0.7 > 0.59
    s = Samples([0, 1, 2], [0.0, 0.9, 0.2])
    v = s.violations()
    assert len(v) == 2 and "t in [0, 1]" in v[0]


def test_engine_refuses_unsafe_fields_unless_allowed(triangle_optimum):
    f = Triangle(1.3, 0.2, 0.8, clip=1.2)
    with pytest.raises(UnsafeFieldError):
        swarm.steady_state(triangle_optimum, f)
    r = swarm.steady_state(triangle_optimum, f, allow_unsafe=True)
    assert r.status[0] in (swarm.Status.OK, swarm.Status.NOT_PERIODIC)


@pytest.mark.parametrize("make,match", [
    (lambda: Cosine(0.9, 0.5, omega=1), "hmax"),
    (lambda: Cosine(0.5, 0.9), "exactly one"),
    (lambda: Cosine(0.5, 0.9, dbdt=float("nan")), "dbdt"),
    (lambda: Triangle(0.5, 0.5, 0.59), "hi"),
    (lambda: Triangle(1.0, 0.5, -1), "dbdt"),
    (lambda: Schedule([0.5], 0.59), "turning_points"),
    (lambda: Schedule([0.5, 0.5, 0.5], 0.59), r"turning_points: all equal"),
    (lambda: Schedule.from_segments([(1.0, 0.5, 1.5)], 0.59), r"segments\[0\].periods"),
    (lambda: Samples([0, 2, 1], [0, 0, 0]), r"t\[2\]"),
    (lambda: Samples([0, 1], [0, float("inf")]), r"h\[1\]"),
])
def test_bad_fields_name_the_parameter(make, match):
    with pytest.raises(FieldError, match=match):
        make()


def test_repeated_turning_points_are_zero_length_ramps():
    a = Schedule.from_segments([(1.0, 0.5, 2), (0.5, 0.3, 1)], 0.59)  # 0.5 repeated at the join
    b = Schedule([1.0, 0.5, 1.0, 0.5, 0.3], 0.59)
    assert a.period == pytest.approx(b.period)
    t = np.linspace(0, a.period, 1001)
    np.testing.assert_allclose(a(t), b(t), atol=1e-12)


def test_aperiodic_samples_hold_end_values():
    s = Samples([1.0, 2.0], [0.2, 0.8])
    assert s.period is None
    np.testing.assert_allclose(s([-5.0, 1.5, 9.0]), [0.2, 0.5, 0.8])
    with pytest.raises(ValueError, match="periodic"):
        swarm.steady_state(swarm.Population(13.2, 17.0, 8.1, 9.8), s)


@wp.kernel
def _piece_near_kernel(field: FieldTable, t: wp.array(dtype=wp.float64), hint: wp.array(dtype=wp.int32),
                       out: wp.array2d(dtype=wp.float64)):
    i = wp.tid()
    p = find_piece(field, 0, t[i])
    q = find_piece_near(field, 0, t[i], hint[i])
    out[i, 0] = wp.float64(p.j)
    out[i, 1] = wp.float64(q.j)
    out[i, 2] = p.origin - q.origin
    out[i, 3] = p.end - q.end


@pytest.mark.parametrize("field", [
    Triangle(1.02, 0.55, 0.59, phi0=0.3), Schedule.from_segments([(1.02, 0.55, 3), (0.9, 0.45, 2)], 0.59),
    Samples([0.0, 1.0, 2.5, 4.0], [0.2, 0.9, 0.4, 0.6]), Samples([1.0, 2.0, 3.0], [0.3, 0.8, 0.3], periodic=True)])
def test_a_piece_looked_for_from_a_hint_is_the_piece_found_without_one(field):
    """The noise kernel looks for the field's piece from the last step's (find_piece_near): whatever
    the hint (the right piece, its neighbours, any other, none, outside the table), the piece, its
    origin and its end are find_piece's, at knots and between them."""
    engine.init()
    fs = engine.field_struct([field], "cpu")
    n_pieces = int(field.table.n)
    t = np.concatenate([np.linspace(-4, 12, 1201), field.kinks(-4, 12), field.kinks(-4, 12) + 1e-13])
    t = np.repeat(t, 7)
    rng = np.random.default_rng(0)
    out = wp.zeros((t.size, 4), dtype=wp.float64)
    right = None
    for attempt in range(2):  # first the hints off the right piece, then around it (known after the first pass)
        if right is None:
            hint = rng.integers(-2, n_pieces + 2, t.size)
        else:
            hint = right + np.tile([-2, -1, 0, 0, 1, 2, 5], t.size // 7)
        wp.launch(_piece_near_kernel, dim=t.size, inputs=[fs, wp.array(t, dtype=wp.float64),
                                                         wp.array(hint.astype(np.int32), dtype=wp.int32), out],
                  device="cpu")
        r = out.numpy()
        np.testing.assert_array_equal(r[:, 1], r[:, 0])
        np.testing.assert_array_equal(r[:, 2:], 0.0)
        right = r[:, 0].astype(np.int64)
