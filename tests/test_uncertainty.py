"""Uncertainty as data: every kind draws what it says (moments, tails, correlations, bead gaps),
the simple `spread` keeps its members, and every error names its key."""

import numpy as np
import pytest

from swarm.errors import ScenarioError
from swarm.scenario import loads

FIELD = "[field]\nkind = \"triangle\"\nhi = 1.0\nlo = 0.5\ndbdt = 0.59\n"
NOMINAL = {"l1": 13.2, "l2": 17.0, "c1": 8.1, "c2": 9.8}


def group(extra: str, count: int = 20000, seed: int = 3, name: str = "A") -> str:
    return (f"[[swimmers]]\nname = \"{name}\"\nl1 = 13.2\nl2 = 17.0\nc1 = 8.1\nc2 = 9.8\ncount = {count}\n"
            f"seed = {seed}\n{extra}\n")


def members(body: str):
    return loads("[scenario]\nname = \"u\"\n" + body + FIELD).population


def rel(p, k):
    return getattr(p, k) / NOMINAL[k] - 1.0


def test_simple_spread_keeps_its_members_in_every_form():
    # the members of `spread = { l, c }` are 1 + s z with z from the stream (seed, 721), drawn l1, l2, c1, c2
    p = members(group("spread = { l = 0.01, c = 0.03 }", count=500))
    rng = np.random.default_rng([3, 721])
    z = {k: rng.standard_normal(500) for k in ("l1", "l2", "c1", "c2")}
    for k, s in (("l1", 0.01), ("l2", 0.01), ("c1", 0.03), ("c2", 0.03)):
        assert np.allclose(getattr(p, k), NOMINAL[k] * (1 + s * z[k]), rtol=0, atol=1e-12)
    table = members(group("uncertainty = { spread = { l = 0.01, c = 0.03 } }", count=500))
    top = members("[uncertainty]\nspread = { l = 0.01, c = 0.03 }\n" + group("", count=500))
    for q in (table, top):
        for k in ("l1", "l2", "c1", "c2", "lmax1", "lmax2"):
            assert np.array_equal(getattr(q, k), getattr(p, k))


@pytest.mark.parametrize("kind", ["normal", "uniform", "t"])
def test_every_kind_has_the_stated_standard_deviation(kind):
    extra = f"uncertainty = {{ spread = {{ c = 0.03 }}, kind = \"{kind}\"" + (", dof = 5 }" if kind == "t" else " }")
    p = members(group(extra))
    z = rel(p, "c1") / 0.03
    assert abs(z.mean()) < 4 / np.sqrt(z.size)
    assert z.std() == pytest.approx(1.0, rel=0.05 if kind == "t" else 0.03)
    tail = np.mean(np.abs(z) > 3)
    if kind == "uniform":
        assert np.abs(z).max() <= np.sqrt(3) + 1e-9 and np.abs(z).max() > 1.7  # support [-sqrt 3, sqrt 3]
        assert tail == 0
    elif kind == "normal":
        assert tail < 0.006  # 0.27 %
    else:
        assert tail > 0.007  # standardized t(5): 1.2 % beyond 3 sd
    assert np.allclose(p.l1, 13.2) and np.allclose(p.l1 - p.lmax1, 4.0)  # no spread, no change


def test_shared_draws_and_correlations():
    p = members(group("uncertainty = { spread = { l = 0.01, c = 0.03 }, shared = [[\"l1\", \"l2\"], [\"c\"]] }"))
    assert np.allclose(rel(p, "l1"), rel(p, "l2"), atol=1e-12)
    assert np.allclose(rel(p, "c1"), rel(p, "c2"), atol=1e-12)
    assert abs(np.corrcoef(p.l1, p.c1)[0, 1]) < 0.05
    q = members(group("uncertainty = { spread = { l = 0.01, c = 0.03 }, correlation = { l1-c1 = 0.5, c1-c2 = -0.3 } }"))
    assert np.corrcoef(q.l1, q.c1)[0, 1] == pytest.approx(0.5, abs=0.03)
    assert np.corrcoef(q.c1, q.c2)[0, 1] == pytest.approx(-0.3, abs=0.03)
    assert abs(np.corrcoef(q.l1, q.l2)[0, 1]) < 0.03
    assert rel(q, "c2").std() == pytest.approx(0.03, rel=0.03)  # mixing keeps every sd


def test_bead_gap_spread_moves_lmax_independently_of_l():
    p = members(group("uncertainty = { spread = { l = 0.01, g = 0.03 } }"))
    for s in ("1", "2"):
        gap = getattr(p, "l" + s) - getattr(p, "lmax" + s)
        assert gap.mean() == pytest.approx(4.0, abs=4 * 0.12 / np.sqrt(gap.size))
        assert gap.std() == pytest.approx(0.12, rel=0.03)
        assert abs(np.corrcoef(gap, getattr(p, "l" + s))[0, 1]) < 0.03
    lmax = members(group("lmax1 = 8.0\nuncertainty = { spread = { g1 = 0.02 } }"))
    assert (lmax.l1 - lmax.lmax1).mean() == pytest.approx(13.2 - 8.0, rel=0.01)  # the gap of an explicit lmax


def test_scale_draws_at_the_first_value_of_the_envelope():
    base = members(group("uncertainty = { spread = { c = 0.03 } }", count=300))
    scaled = members("[uncertainty]\nscale = 1.5\n" + group("uncertainty = { spread = { c = 0.03 } }", count=300))
    env = members("[uncertainty]\nscale = [1.0, 2.0]\n" + group("uncertainty = { spread = { c = 0.03 } }", count=300))
    assert np.allclose(rel(scaled, "c1"), 1.5 * rel(base, "c1"))
    assert np.array_equal(env.c1, base.c1)


@pytest.mark.parametrize("body, msg", [
    (group("uncertainty = { kind = \"t\" }"), "swimmers[0].uncertainty.dof: missing"),
    (group("uncertainty = { dof = 3 }"), "swimmers[0].uncertainty.dof: only for kind = 't'"),
    (group("uncertainty = { kind = \"t\", dof = 2 }"), "swimmers[0].uncertainty.dof: must exceed 2"),
    (group("uncertainty = { kind = \"lognormal\" }"), "swimmers[0].uncertainty.kind: must be one of"),
    (group("uncertainty = { spread = { q = 0.1 } }"), "swimmers[0].uncertainty.spread.q: unknown key"),
    (group("uncertainty = { spread = { g = 0.6 } }"), "swimmers[0].uncertainty.spread.g: must be a relative"),
    (group("uncertainty = { correlation = { l1-l2-c1 = 0.5 } }"), "swimmers[0].uncertainty.correlation.l1-l2-c1"),
    (group("uncertainty = { correlation = { l1-c1 = 1.5 } }"), "swimmers[0].uncertainty.correlation.l1-c1: a corr"),
    (group("uncertainty = { correlation = { l1-l2 = 0.9, l1-c1 = 0.9, l2-c1 = -0.9 } }"),
     "swimmers[0].uncertainty.correlation: these coefficients are no correlation matrix"),
    (group("uncertainty = { shared = [[\"l1\"]] }"), "swimmers[0].uncertainty.shared[0]: expected a list of two"),
    (group("uncertainty = { scale = 2 }"), "swimmers[0].uncertainty.scale: unknown key"),
    (group("spread = { c = 0.03 }\nuncertainty = { kind = \"uniform\" }"), "swimmers[0].spread: give spread or"),
    ("[uncertainty]\nfield = { amplitude = -0.1 }\n" + group(""), "uncertainty.field.amplitude: must be a relative"),
    ("[uncertainty]\nscale = [1.0, \"x\"]\n" + group(""), "uncertainty.scale: a number or a list"),
    ("[uncertainty]\nspred = {}\n" + group(""), "uncertainty.spred: unknown key; did you mean 'spread'"),
])
def test_uncertainty_errors_name_the_key(body, msg):
    with pytest.raises(ScenarioError, match=msg.replace("[", r"\[").replace("]", r"\]")):
        members(body)
