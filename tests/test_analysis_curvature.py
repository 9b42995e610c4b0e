"""Configuration-space curvature (SPEC section 7): f by jax autodiff, area and line integrals,
and the geometric picture: the area integral of f over a loop is the displacement per cycle."""

import numpy as np
import pytest

import swarm
from swarm import model
from swarm.analysis import curvature as cv
from swarm.analysis.loops import DEFAULT_LOOP_SWIMMERS, periodic_cycles, quasi_static_field, refine_cycles


def form_numpy(x12, x23, order=6):
    """-(alpha1, alpha2)/alpha3 from the numpy mobility, independently of the jax path."""
    M = model.mobility(np.float64(x12), np.float64(x23), order)
    a = np.linalg.inv(M).sum(axis=0) @ cv.U_INV  # e^T M^-1 U^-1
    return -a[:2] / a[2]


@pytest.mark.parametrize("order", [1, 4, 6])
def test_autodiff_curvature_matches_finite_differences(order):
    rng = np.random.default_rng(1)
    pts = rng.uniform(4.5, 40.0, size=(6, 2))
    f = cv.curvature(pts[:, 0], pts[:, 1], order)
    h = 1e-5
    for (x, y), fi in zip(pts, f):
        dw2_dx12 = (form_numpy(x + h, y, order)[1] - form_numpy(x - h, y, order)[1]) / (2 * h)
        dw1_dx23 = (form_numpy(x, y + h, order)[0] - form_numpy(x, y - h, order)[0]) / (2 * h)
        # f = -d(a2/a3)/dx12 + d(a1/a3)/dx23 with w = -a/a3
        assert fi == pytest.approx(dw2_dx12 - dw1_dx23, rel=1e-5)


def test_force_balance_form():
    # alpha^T dx_rel = 0: moving along (dx12, dx23, dx2 = w . d) leaves the total force zero
    x12, x23 = 9.0, 14.0
    w = cv.displacement_form(x12, x23)
    a = cv.alpha(x12, x23)
    for d in ([1.0, 0.0], [0.0, 1.0]):
        assert a[0] * d[0] + a[1] * d[1] + a[2] * (w @ d) == pytest.approx(0, abs=1e-12)
    assert w == pytest.approx(form_numpy(x12, x23), rel=1e-12)


def test_mirror_symmetry():
    # swapping the springs mirrors the swimmer: f(x12, x23) = f(x23, x12)
    rng = np.random.default_rng(2)
    p = rng.uniform(4.0, 30.0, size=(20, 2))
    assert cv.curvature(p[:, 0], p[:, 1]) == pytest.approx(cv.curvature(p[:, 1], p[:, 0]), rel=1e-10)


def test_far_field_limit_is_golestanian_ajdari():
    # for long equal arms L, f -> 7 a / (12 L^2) (Golestanian & Ajdari 2008, Oseen order)
    for order in (1, 6):
        L = 2000.0
        assert float(cv.curvature(L, L, order)) * L**2 == pytest.approx(7 / 12, rel=1e-3)


def test_no_curvature_without_hydrodynamic_interaction():
    with pytest.raises(ValueError, match="order"):
        cv.curvature(5.0, 5.0, order=0)


def test_winding_numbers_and_signed_area():
    square = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float) + 5.0
    x = np.array([4.5, 5.5, 6.5, 7.5])
    W = cv.winding_numbers(square, x, x)
    inside = np.zeros((4, 4), int)
    inside[1:3, 1:3] = 1
    assert np.array_equal(W, inside)
    assert np.array_equal(cv.winding_numbers(square[::-1], x, x), -inside)
    assert cv.signed_area(square) == pytest.approx(4.0)
    assert cv.signed_area(square[::-1]) == pytest.approx(-4.0)


def test_stokes_theorem_on_an_ellipse():
    s = np.linspace(0, 2 * np.pi, 1001)[:-1]
    loop = np.c_[12 + 6 * np.cos(s), 15 + 8 * np.sin(s + 0.7)]
    area, line = cv.area_integral(loop), cv.line_integral(loop)
    assert area == pytest.approx(line, rel=2e-3)
    assert cv.area_integral(loop[::-1], columns=200, rows=200) == pytest.approx(-area, rel=1e-2)
    # f > 0 everywhere: the integral lies between the extremes of f times the area
    box = cv.curvature_map((6, 18), (7, 23), points=41).f
    assert box.min() * cv.signed_area(loop) < area < box.max() * cv.signed_area(loop)


def test_curvature_map():
    m = cv.curvature_map((4, 30), (5, 25), points=21)
    assert m.f.shape == (21, 21)
    assert m.f[3, 7] == pytest.approx(float(cv.curvature(m.x12[7], m.x23[3])))
    assert np.all(m.f > 0)
    with pytest.raises(ValueError):
        cv.curvature_map((1, 30), (5, 25))


@pytest.fixture(scope="module")
def quasi_static_loops():
    pop = swarm.Population(**{k: [d[k] for d in DEFAULT_LOOP_SWIMMERS.values()] for k in ("l1", "l2", "c1", "c2")})
    return refine_cycles(periodic_cycles(pop, quasi_static_field(), samples=2001, progress=False))


def test_area_integral_equals_displacement_per_cycle_quasi_static(quasi_static_loops):
    c = quasi_static_loops
    assert np.all(c.ok)
    for i in range(c.x.shape[1]):
        loop = c.loop(i)
        # the sampled loop is closed (periodic state) ...
        assert np.hypot(*(loop[-1] - loop[0])) < 1e-3
        # ... and the centre bead's net displacement over it is the area integral of f
        assert cv.area_integral(loop) == pytest.approx(c.displacement[i], rel=0.03)
        assert cv.line_integral(loop) == pytest.approx(c.x[-1, i, 1] - c.x[0, i, 1], rel=1e-3)
    # the loop with the full sequence of collapses encloses most area and swims farthest
    areas = [cv.signed_area(c.loop(i)) for i in range(3)]
    assert areas[0] == max(areas) and c.displacement[0] == max(c.displacement)


def test_area_integral_reproduces_the_triangle_optimum():
    # SPEC section 9: 0.7691 per cycle, far from quasi-static
    pop = swarm.Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8)
    field = swarm.Triangle(hi=1.02, lo=0.55, dbdt=0.59, phi0=0.3)
    c = refine_cycles(periodic_cycles(pop, field, samples=401, progress=False))
    assert cv.area_integral(c.loop(0)) == pytest.approx(0.7691, rel=0.01)
