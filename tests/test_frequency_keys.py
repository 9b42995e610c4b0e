"""A field's rate as a frequency: a triangle's `period` (tau) or `frequency` (Hz), a cosine's
`frequency` (Hz), converted with the scenario's units, through the registry's one-of groups."""

import math

import pytest

import swarm
from swarm.errors import ScenarioError
from swarm.scenario.sections import parse_field
from swarm.units import DEFAULT_UNITS, Units

TRI = {"kind": "triangle", "hi": 1.02, "lo": 0.55}
COS = {"kind": "cosine", "hmin": 0.2, "hmax": 0.9}


def field(**keys):
    return parse_field(keys)[0]


def test_triangle_period_is_the_field_of_its_dbdt():
    ref = swarm.Triangle(1.02, 0.55, 0.5)
    f = field(**TRI, period=ref.period)
    assert f.period == pytest.approx(ref.period, rel=1e-15) and f.dbdt == pytest.approx(0.5, rel=1e-15)


def test_triangle_frequency_in_hz():
    f = field(**TRI, frequency=20.0)
    assert float(DEFAULT_UNITS.frequency_hz(f.period)) == pytest.approx(20.0, rel=1e-12)
    assert f.dbdt == pytest.approx(2 * 0.47 * 20.0 * DEFAULT_UNITS.tau, rel=1e-12)


def test_cosine_frequency_in_hz():
    f = field(**COS, frequency=10.0)
    assert f.omega == pytest.approx(2 * math.pi * 10.0 * DEFAULT_UNITS.tau, rel=1e-12)
    assert float(DEFAULT_UNITS.frequency_hz(f.period)) == pytest.approx(10.0, rel=1e-12)


def test_frequency_follows_the_units_handed_in():
    slow = Units(eta=2 * DEFAULT_UNITS.eta)  # twice the viscosity: tau twice as long
    f, _ = parse_field({**TRI, "frequency": 10.0}, units=slow)
    assert slow.tau == pytest.approx(2 * DEFAULT_UNITS.tau)
    assert float(slow.frequency_hz(f.period)) == pytest.approx(10.0, rel=1e-12)
    assert f.period == pytest.approx(field(**TRI, frequency=10.0).period / 2, rel=1e-12)


@pytest.mark.parametrize("keys, message", [
    ({**TRI}, r"^field: give exactly one of dbdt, period and frequency \(neither is given\)"),
    ({**TRI, "dbdt": 0.5, "frequency": 10.0}, r"^field\.frequency: give one of dbdt, period and frequency, not both"),
    ({**TRI, "period": 4.0, "frequency": 10.0}, r"^field\.frequency: give one of"),
    ({**COS, "omega": 1.0, "frequency": 10.0}, r"^field\.frequency: give one of dbdt, omega and frequency"),
    ({**TRI, "frequency": 0.0}, r"^field\.frequency: must be positive"),
    ({**TRI, "period": -1.0}, r"^field\.period: must be positive"),
    ({**TRI, "frequency": 1e-320}, r"^field\.frequency: 1e-320 is beyond what float64 can convert"),
    ({**COS, "frequency": 1e308}, r"^field\.frequency: 1e\+308 is beyond what float64 can convert"),
    ({**TRI, "frequency": 300.0}, r"^field: exceeds the in-vivo safety limits"),  # 300 Hz: too fast a ramp
])
def test_bad_frequency_keys_name_the_key(keys, message):
    with pytest.raises(ScenarioError, match=message):
        parse_field(keys)


def test_frequency_only_where_the_kind_allows_it():
    """A triangle and a cosine take it in a scenario; a schedule does not, nor does a design
    library (there the rate stays dbdt)."""
    from swarm.addressing.spec import parse_design

    assert field(**TRI, frequency=10.0).kind == "triangle" and field(**COS, frequency=10.0).kind == "cosine"
    with pytest.raises(ScenarioError, match=r"^field\.frequency: unknown key"):
        parse_field({"kind": "schedule", "turning_points": [1.0, 0.5], "dbdt": 0.5, "frequency": 10.0})
    with pytest.raises(ScenarioError, match=r"^design\.waveforms\[0\]\.dbdt: missing \(required\)"):
        parse_design({"waveforms": [{"hi": 1.0, "lo": 0.5}], "targets": {"A": 1.0}})
