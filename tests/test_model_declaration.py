"""The model declared once (swarm/physics/declaration.py): the generated code is what the
declaration generates, every generated derivative is the derivative of its value, and the
laboratory's terms reproduce their published references (Swan and Brady's Rotne-Prager-Blake
wall, the magnetic factors of the dipole forces)."""

import numpy as np
import pytest

import swarm
from swarm import model
from swarm.physics import codegen, declaration, terms
from test_model_kernels import assert_jacobian_matches_differences, evaluate


def test_the_generated_files_are_what_the_declaration_generates():
    stale = codegen.check()
    assert not stale, f"regenerate with `python -m swarm.physics.codegen`: {[str(p) for p in stale]} differ"


def _points(name, rng, n=50):
    """Arguments of term `name` inside its domain: distances 4..60, inverse distances 1/60..1/4,
    weights 1, the wall's u in 0..1, the FENE spring inside its domain."""
    args, _, _ = declaration.TERMS[name]
    vals = {}
    for s in args:
        if s.name in ("a", "b", "c"):
            vals[s.name] = 1.0 / rng.uniform(4, 60, n)
        elif s.name.startswith("w") or s.name.startswith("m"):
            vals[s.name] = np.ones(n)
        elif s.name == "sgn":
            vals[s.name] = rng.choice([-1.0, 1.0], n)
        elif s.name == "u":
            vals[s.name] = rng.uniform(0, 1, n)
        elif s.name == "lmax":
            vals[s.name] = rng.uniform(2, 20, n)
        elif s.name == "l":
            vals[s.name] = rng.uniform(10, 40, n)
        else:
            vals[s.name] = rng.uniform(4, 60, n)
    if "lmax" in vals:
        vals["x"] = vals["l"] + vals["lmax"] * rng.uniform(-0.9, 0.9, n)
    if "h2" in vals:
        vals["h2"] = rng.uniform(0, 1, n)
    return [vals[s.name] for s in args]


@pytest.mark.parametrize("name", [n for n, (_, outs, _) in declaration.TERMS.items()
                                  if any(str(o).startswith("d_") for o, _ in outs)])
def test_each_generated_derivative_is_the_derivative_of_its_value(name):
    rng = np.random.default_rng(3)
    args, outputs, _ = declaration.TERMS[name]
    names = [o for o, _ in outputs if isinstance(o, str)]
    fn = getattr(terms, name)
    x = _points(name, rng)
    got = fn(*x)
    for k, out in enumerate(names):
        if not out.startswith("d_"):
            continue
        i = [s.name for s in args].index(out[2:])
        step = 1e-6 * np.maximum(np.abs(x[i]), 1e-3)
        up, dn = list(x), list(x)
        up[i], dn[i] = x[i] + step, x[i] - step
        fd = (fn(*up)[0] - fn(*dn)[0]) / (2 * step)
        roundoff = 100 * np.finfo(float).eps * np.abs(got[0]) / step  # the difference quotient's own error
        assert np.all(np.abs(got[k] - fd) <= 1e-6 * np.abs(fd) + roundoff + 1e-300), f"{name}: {out}"


# --- the wall (Swan and Brady, Phys. Fluids 19, 113306, 2007), in units of 1/(6 pi eta a) ---------------

def _pair(d, height):
    """The pair mobility along the wall of two beads at one height: bulk (order 6 on a pair
    alone: 1.5/d - 1/d^3) plus the wall's image terms."""
    return 1.5 / d - 1 / d**3 + terms.wall_pair(d, 1.0 / height)[0]


@pytest.mark.parametrize("d, height, expected", [(4, 2.72, 0.209067), (4, 2, 0.172650), (10, 2, 0.027038)])
def test_wall_pair_mobility_along_the_wall(d, height, expected):
    assert _pair(float(d), height) == pytest.approx(expected, abs=5e-7)


def test_wall_pair_mobility_far_field_is_9_h2_over_d3():
    for d in (200.0, 400.0, 800.0):
        assert _pair(d, 2.0) == pytest.approx(9 * 2.0**2 / d**3, rel=5 * (2 * 2.0 / d) ** 2)


@pytest.mark.parametrize("height, expected", [(1.5, 0.6538), (2.0, 0.7324), (5.0, 0.8885)])
def test_wall_self_mobility_parallel(height, expected):
    assert 1 + terms.wall_self(1.0 / height) == pytest.approx(expected, abs=5e-5)


def test_wall_self_term_against_the_faxen_series_of_faucheux_and_libchaber():
    """Faucheux and Libchaber's series 1 - 9/16 u + 1/8 u^3 - 45/256 u^4 - 1/16 u^5 differs from
    the Rotne-Prager-Blake self term by its u^4 term alone: 0.18 at contact (u = 1), 0.035 at
    H = 1.5, 0.011 at H = 2, below 1e-3 from H = 3.7 on (the model page's statement)."""
    u = 1.0 / np.array([1.0, 1.5, 3.7, 2.0])
    faxen = 1 - 9 / 16 * u + u**3 / 8 - 45 / 256 * u**4 - u**5 / 16
    diff = (1 + terms.wall_self(u)) - faxen
    np.testing.assert_allclose(diff, 45 / 256 * u**4, rtol=1e-12)
    assert diff[2] < 1e-3 and 0.17 < diff[0] < 0.18 and 0.034 < diff[1] < 0.036 and 0.010 < diff[3] < 0.012


def test_no_wall_gives_exactly_zero():
    x = np.linspace(4, 80, 50)
    assert np.all(terms.wall_pair(x, 0.0)[0] == 0) and np.all(terms.wall_pair(x, 0.0)[1] == 0)
    assert terms.wall_self(0.0) == 0
    assert all(c == 0 for c in terms.wall_constants(0.0))  # what the kernels' Model holds without a wall


def test_the_kernels_wall_series_is_the_wall_to_rounding():
    """The kernels evaluate the wall from its constants of the height alone (wall_constants, once per
    swimmer) and a series in q per pair (wall_pair_series): Swan and Brady's terms to a few ulp."""
    rng = np.random.default_rng(7)
    x, u = rng.uniform(2, 200, 20000), 1 / rng.uniform(1.01, 100, 20000)
    c = terms.wall_constants(u)
    assert len(c) == 2 + len(declaration.WALL_SERIES)
    np.testing.assert_array_equal(c[0], terms.wall_self(u))
    np.testing.assert_array_equal(c[1], u * u)
    exact, series = terms.wall_pair(x, u), terms.wall_pair_series(x, *c[1:])
    for k in range(2):
        np.testing.assert_allclose(series[k], exact[k], rtol=1e-14, atol=0)


def test_the_wall_approaches_the_bulk_as_it_recedes():
    M0 = model.mobility(13.0, 17.0, 6)
    gaps = [np.max(np.abs(model.mobility(13.0, 17.0, 6, height=H) - M0)) for H in (5.0, 50.0, 500.0, 5000.0)]
    assert all(b < a / 5 for a, b in zip(gaps, gaps[1:])) and gaps[-1] < 1e-3


# --- the kernels with the laboratory's terms against the host reference --------------------------------

@pytest.fixture(scope="module")
def lab_states():
    rng = np.random.default_rng(11)
    n = 48
    pop = swarm.Population(l1=rng.uniform(6, 30, n), l2=rng.uniform(6, 30, n), c1=rng.uniform(1, 20, n),
                           c2=rng.uniform(1, 20, n), m1=rng.uniform(0.8, 1.2, n), m2=rng.uniform(0.8, 1.2, n),
                           m3=rng.uniform(0.8, 1.2, n), height=rng.uniform(1.2, 6.0, n))
    x12 = pop.l1 + pop.lmax1 * rng.uniform(-0.95, 0.95, n)
    x23 = pop.l2 + pop.lmax2 * rng.uniform(-0.95, 0.95, n)
    return pop, x12, x23, rng.uniform(0, 1, n)


@pytest.mark.parametrize("order", [0, 1, 4, 6])
def test_laboratory_kernels_match_the_host_reference(lab_states, order):
    pop, x12, x23, h = lab_states
    F, M, rates, J = evaluate(pop, x12, x23, h, order, laboratory=True)
    design = {k: v for k, v in zip(("l1", "l2", "k1", "k2", "lmax1", "lmax2"), (pop.l1, pop.l2, pop.k1, pop.k2,
                                                                                 pop.lmax1, pop.lmax2))}
    design.update(m1=pop.m1, m2=pop.m2, m3=pop.m3, height=pop.height)
    np.testing.assert_allclose(F, np.stack(model.bead_forces(x12, x23, h, **design), -1), rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(M, model.mobility(x12, x23, order, height=pop.height), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(rates, np.stack(model.shape_rate(x12, x23, h, design, order), -1), rtol=1e-10,
                               atol=1e-12)
    assert_jacobian_matches_differences(J, x12, x23, h, design, order)


def test_the_wall_slows_the_beads_and_screens_their_coupling(lab_states):
    pop, x12, x23, h = lab_states
    _, M, _, _ = evaluate(pop, x12, x23, h, 6, laboratory=True)
    bulk = model.mobility(x12, x23, 6)
    assert np.all(np.diagonal(M, axis1=1, axis2=2) < np.diagonal(bulk, axis1=1, axis2=2))
    assert np.all(M[:, 0, 1] < bulk[:, 0, 1]) and np.all(M[:, 0, 2] < bulk[:, 0, 2])


def test_magnetic_factors_scale_each_pair_force_by_the_product_of_its_beads():
    pop = swarm.Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8, m1=1.1, m2=0.9, m3=1.05)
    nominal = swarm.Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8)
    x12, x23, h = np.array([9.0]), np.array([30.0]), np.array([0.8])
    F, _, _, _ = evaluate(pop, x12, x23, h, 6, laboratory=True)
    F0, _, _, _ = evaluate(nominal, x12, x23, h, 6, laboratory=False)
    d = {"l1": 13.2, "l2": 17.0, "k1": float(nominal.k1[0]), "k2": float(nominal.k2[0]), "lmax1": 9.2, "lmax2": 13.0}
    spring1 = model.fene_force(x12, 13.2, d["k1"], 9.2)
    spring2 = model.fene_force(x23, 17.0, d["k2"], 13.0)
    dip = lambda x, mm: mm * h**2 / x**4  # noqa: E731
    F12, F23, F13 = dip(x12, 1.1 * 0.9) + spring1, dip(x23, 0.9 * 1.05) + spring2, dip(x12 + x23, 1.1 * 1.05)
    np.testing.assert_allclose(F[0], [F12[0] + F13[0], F23[0] - F12[0], -F23[0] - F13[0]], rtol=1e-13)
    assert not np.allclose(F, F0)


def test_laboratory_kernels_at_nominal_values_are_the_bulk_kernels_bit_for_bit():
    rng = np.random.default_rng(5)
    n = 16
    pop = swarm.Population(l1=rng.uniform(8, 20, n), l2=rng.uniform(8, 20, n), c1=rng.uniform(2, 15, n),
                           c2=rng.uniform(2, 15, n))
    x12 = pop.l1 + pop.lmax1 * rng.uniform(-0.9, 0.9, n)
    x23 = pop.l2 + pop.lmax2 * rng.uniform(-0.9, 0.9, n)
    h = rng.uniform(0, 1, n)
    for order in (1, 4, 6):
        for a, b in zip(evaluate(pop, x12, x23, h, order, True), evaluate(pop, x12, x23, h, order, False)):
            np.testing.assert_array_equal(a, b)
