"""Two-sphere hysteresis (SPEC section 6): equilibria, stability, saddle-node bifurcations."""

import numpy as np
import pytest

from swarm.analysis import bifurcation as bif


def cubic_discriminant(a, b, c, d):
    return 18 * a * b * c * d - 4 * b**3 * d + b**2 * c**2 - 4 * a * c**3 - 27 * a**2 * d**2


@pytest.mark.parametrize("eps", np.linspace(0.05, 0.99, 25))
def test_discriminant_closed_form_matches_the_cubic(eps):
    assert bif.discriminant(eps) == pytest.approx(cubic_discriminant(*bif.cubic(eps)), rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("eps", np.linspace(0.05, bif.CUSP_EPS - 1e-4, 20))
def test_no_bifurcation_below_critical_extensibility(eps):
    b = bif.saddle_nodes(eps)
    assert not b.hysteretic and b.collapse is None and b.detach is None
    # independently: beta grows monotonically as r falls along the whole branch, so every
    # field has exactly one equilibrium and it is stable
    r = np.linspace(1 - eps + 1e-6, 1.0, 5000)
    beta = bif.beta_on_branch(r, eps)
    assert np.all(np.diff(beta) < 0)
    for beta in (0.1, 0.3, 1.0, 3.0):
        eq = bif.equilibria(eps, beta)
        assert len(eq) == 1 and eq[0].stable


@pytest.mark.parametrize("eps", [0.6, 0.75, 0.9])
def test_above_critical_extensibility_the_branch_folds(eps):
    b = bif.saddle_nodes(eps)
    assert b.hysteretic
    assert 1 - eps < b.detach.r < b.collapse.r < 1
    assert b.detach.beta < b.collapse.beta
    # the saddle nodes are where beta(r) turns: a local maximum (collapse) and minimum (detach)
    for sn, sign in ((b.collapse, 1), (b.detach, -1)):
        h = 1e-4
        side = bif.beta_on_branch(np.array([sn.r - h, sn.r + h]), eps)
        assert np.all(sign * (sn.beta - side) > 0)


def test_cusp():
    eps = bif.CUSP_EPS
    c = bif.cubic(eps)
    # a double root at r = 2/3 at the critical extensibility
    assert np.polyval(c, 2 / 3) == pytest.approx(0, abs=1e-12)
    assert np.polyval(np.polyder(c), 2 / 3) == pytest.approx(0, abs=1e-12)
    assert bif.beta_on_branch(2 / 3, eps) == pytest.approx(2 * np.sqrt(2) / 9, rel=1e-12)
    # just above it the two bifurcations are born together at the cusp
    b = bif.saddle_nodes(eps * (1 + 1e-8))
    assert b.hysteretic
    for sn in (b.collapse, b.detach):
        assert sn.r == pytest.approx(2 / 3, abs=2e-3)
        assert sn.beta == pytest.approx(2 * np.sqrt(2) / 9, abs=1e-6)


def test_detaching_position_tends_to_four_thirds_of_one_minus_eps():
    errors = []
    for eps in (0.99, 0.999, 0.9999):
        r = bif.saddle_nodes(eps).detach.r
        errors.append(abs(r / (4 * (1 - eps) / 3) - 1))
    assert errors[0] > errors[1] > errors[2]
    assert errors[-1] < 1e-4


def test_collapse_field_is_about_0_3():
    loc = bif.bifurcation_locations(np.linspace(0.6, 0.99, 40))
    assert np.all((loc.beta_collapse > 0.28) & (loc.beta_collapse < 0.32))
    assert np.all(np.diff(loc.beta_detach) < 0)  # detaching needs a lower field as eps grows
    assert np.all(np.isnan(bif.bifurcation_locations([0.3, 0.5]).r_collapse))


def test_paper_figure_2_minima_at_eps_075():
    one = bif.minima(0.75, 0.15)
    assert len(one) == 1 and one[0] > 0.9  # near the rest length
    two = bif.minima(0.75, 0.25)
    assert len(two) == 2 and two[0] < 0.4 < 0.8 < two[1]  # compressed and extended
    collapsed = bif.minima(0.75, 0.3)
    assert len(collapsed) == 1 and collapsed[0] < 0.4


@pytest.mark.parametrize("eps,beta", [(0.75, 0.25), (0.65, 0.29), (0.9, 0.2), (0.5, 0.4)])
def test_equilibria_are_stationary_points_with_the_right_stability(eps, beta):
    eqs = bif.equilibria(eps, beta)
    assert eqs
    for e in eqs:
        assert 1 - eps < e.r < 1 + eps
        assert bif.dpotential(e.r, eps, beta) == pytest.approx(0, abs=1e-8)
        h = 1e-5
        u0, um, up = bif.potential([e.r, e.r - h, e.r + h], eps, beta)
        assert (um > u0 and up > u0) == e.stable


def test_hysteresis_window_between_the_saddle_nodes():
    eps = 0.75
    b = bif.saddle_nodes(eps)
    d = 1e-4
    assert len(bif.minima(eps, b.detach.beta - d)) == 1  # below: only the extended state
    assert len(bif.minima(eps, b.detach.beta + d)) == 2
    assert len(bif.minima(eps, b.collapse.beta - d)) == 2
    high = bif.minima(eps, b.collapse.beta + d)  # above: only the collapsed state
    assert len(high) == 1 and high[0] < b.detach.r


def test_bifurcation_diagram_stability_changes_at_the_saddle_nodes():
    dg = bif.bifurcation_diagram(0.75)
    b = dg.bifurcations
    unstable = dg.r[~dg.stable]
    assert unstable.size > 0
    assert unstable.min() >= b.detach.r - 1e-3 and unstable.max() <= b.collapse.r + 1e-3
    assert np.all(dg.stable[(dg.r < b.detach.r - 1e-3) | (dg.r > b.collapse.r + 1e-3)])


def test_spring_fields_in_swimmer_units():
    h = bif.spring_fields(l=25.0, c=10.0, lmax=21.0)
    b = bif.saddle_nodes(21.0 / 25.0)
    assert h == pytest.approx((b.collapse.beta * np.sqrt(10), b.detach.beta * np.sqrt(10)))
    assert bif.spring_fields(l=8.0, c=10.0, lmax=4.0) is None  # eps = 0.5: no hysteresis


@pytest.mark.parametrize("eps", [0.0, 1.0, -0.2, float("nan")])
def test_invalid_eps(eps):
    with pytest.raises(ValueError, match="eps"):
        bif.saddle_nodes(eps)
