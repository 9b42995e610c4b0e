"""The scenario's [units] section (bead radius, viscosity, density, susceptibility, field
scale) and every output that prints a physical value with it. The expected values come from
SPEC section 5's formulas, computed here, never from swarm.Units."""

import csv
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from swarm.errors import ScenarioError
from swarm.scenario import load, loads
from swarm.units import DEFAULT_UNITS, Units
from swarm.workflows.run import run_scenario

ROOT = Path(__file__).resolve().parents[1]
MU0, KB = 4e-7 * math.pi, 1.380649e-23
BASE = """[scenario]
name = "u"
[[swimmers]]
name = "A"
l1 = 13.2
l2 = 17.0
c1 = 8.1
c2 = 9.8
[field]
kind = "triangle"
hi = 1.02
lo = 0.55
dbdt = 0.59
phi0 = 0.3
clip = 1.0
[run]
check_rest = false
"""
# a non-default scale: every key away from its default
SCALE = dict(bead_radius=2.0, viscosity=1.4e-3, density=1200.0, susceptibility=1.5, field_scale=0.2)


def units_table(**keys) -> str:
    return "[units]\n" + "".join(f"{k} = {v!r}\n" for k, v in keys.items())


def tau_s(eta=7e-4, chi_a=3.0, B=0.1) -> float:  # SPEC section 5
    return 9e6 * eta * MU0 / (4 * chi_a**2 * B**2)


def energy_j(a_um=1.0, chi_a=3.0, B=0.1) -> float:  # SPEC section 5
    return 8 * math.pi * chi_a**2 * (a_um * 1e-6) ** 3 * B**2 / (3 * MU0)


TAU = tau_s(SCALE["viscosity"], SCALE["susceptibility"], SCALE["field_scale"])
SPEED = SCALE["bead_radius"] / TAU  # um/s per a/tau


def test_units_default_to_spec_and_are_parsed_once_in_si():
    assert loads(BASE).units == DEFAULT_UNITS
    u = loads(BASE + units_table(**SCALE)).units
    assert isinstance(u, Units)
    assert (u.a, u.eta, u.rho, u.chi_a, u.B) == (2e-6, 1.4e-3, 1200.0, 1.5, 0.2)
    assert u.tau == pytest.approx(TAU, rel=1e-12) and u.energy == pytest.approx(energy_j(2.0, 1.5, 0.2), rel=1e-12)


@pytest.mark.parametrize("body, message", [
    ("bead_radius = 0.0", r"^units\.bead_radius: must be positive, got 0"),
    ("bead_radius = -1.0", r"^units\.bead_radius: must be positive"),
    ("bead_radius = 5000.0", r"^units\.bead_radius: must lie in \[0\.01, 1000\] um, got 5000"),
    ("viscosity = 0.0", r"^units\.viscosity: must be positive"),
    ("viscosity = 1e6", r"^units\.viscosity: must lie in \[1e-05, 10000\] Pa s"),
    ("viscosity = inf", r"^units\.viscosity: must be finite"),
    ("viscosity = '7e-4'", r"^units\.viscosity: expected a number, got string .*a quoted number"),
    ("density = 0.1", r"^units\.density: must lie in \[1, 30000\] kg/m\^3"),
    ("susceptibility = 4.0", r"^units\.susceptibility: must lie in \[1e-06, 3\], got 4"),
    ("field_scale = 50.0", r"^units\.field_scale: must lie in \[1e-06, 10\] T"),
    ("radius = 2.0", r"^units\.radius: unknown key"),
    ("temperature = 300.0", r"^units\.temperature: .*one place, environment\.temperature \(kelvin\)"),
])
def test_a_bad_units_key_is_named(body, message):
    with pytest.raises(ScenarioError, match=message):
        loads(BASE + "[units]\n" + body + "\n")


def test_units_must_be_a_table():
    with pytest.raises(ScenarioError, match=r"^units: expected a table"):
        loads("units = 3\n" + BASE)


def test_units_refuse_values_outside_their_range_from_python_too():
    with pytest.raises(ValueError, match=r"^Units\.chi_a: must lie in"):
        Units(chi_a=5.0)


def test_a_run_prints_every_physical_value_in_the_scenario_units(tmp_path):
    """Summary, JSON, CSV table, trajectories (t_s) and the recording read back by `swarm
    export`: the dimensionless run is the default one; the physical values scale by SPEC's
    factors."""
    plain = run_scenario(loads(BASE), write=False, progress=False)
    sc = loads(BASE + units_table(**SCALE) + f"""[output]
table = "{tmp_path}/u.csv"
json = "{tmp_path}/u.json"
recording = "{tmp_path}/u.rrd"
trajectories = "{tmp_path}/u.csv.traj.csv"
figure = false
""".replace("u.csv.traj.csv", "traj.csv"))
    r = run_scenario(sc, progress=False)
    v = float(r.steady.velocity[0])
    assert v == float(plain.steady.velocity[0])  # the model does not change
    assert float(r.steady.velocity_um_s[0]) == pytest.approx(v * SPEED, rel=1e-12)
    row = next(csv.DictReader(open(tmp_path / "u.csv")))
    assert float(row["velocity_um_s"]) == pytest.approx(v * SPEED, rel=1e-9)
    assert float(row["displacement_um"]) == pytest.approx(float(row["displacement"]) * 2.0, rel=1e-9)
    js = json.loads((tmp_path / "u.json").read_text())
    assert js["units"]["tau_s"] == pytest.approx(TAU, rel=1e-12) and js["units"]["bead_radius_um"] == 2.0
    text = r.text()
    assert re.search(rf"A\s+1\s+{v:.5g}\s+{v * SPEED:.4g}\s", text), text
    period = sc.field.period
    assert f"({period * TAU:.4g} s, {1 / (period * TAU):.4g} Hz)" in text
    assert f"a = 2 um, tau = {TAU:.4g} s" in text
    traj = list(csv.DictReader(open(tmp_path / "traj.csv")))
    assert traj and all(float(t["t_s"]) == pytest.approx(float(t["t"]) * TAU, rel=1e-9, abs=1e-15) for t in traj)
    from swarm.workflows.export import export_recording

    exported = export_recording(tmp_path / "u.rrd", trajectories=str(tmp_path / "back.csv"))
    exported.write()
    back = list(csv.DictReader(open(tmp_path / "back.csv")))
    assert back and all(float(t["t_s"]) == pytest.approx(float(t["t"]) * TAU, rel=1e-6, abs=1e-12) for t in back)


def test_a_frequency_key_follows_the_scenario_tau():
    body = BASE.replace("dbdt = 0.59", "frequency = 10.0")
    sc = loads(body + units_table(viscosity=1.4e-3, field_scale=0.2))
    tau = tau_s(1.4e-3, 3.0, 0.2)
    assert sc.field.period == pytest.approx(1 / (10.0 * tau), rel=1e-12)
    assert loads(body).field.period == pytest.approx(1 / (10.0 * tau_s()), rel=1e-12)


def test_thermal_energy_uses_the_scenario_bead_radius(tmp_path):
    sc = loads(BASE.replace("[run]\n", "[run]\nmode = 'simulate'\nduration = 1.0\n")
               + "[environment]\ntemperature = 300.0\nsteps_per_period = 100\n" + units_table(bead_radius=2.0))
    kT = KB * 300.0 / energy_j(2.0)
    assert sc.environment.kT(sc.units) == pytest.approx(kT, rel=1e-12)
    r = run_scenario(sc, write=False, progress=False)
    assert r.to_json()["environment"]["kT"] == pytest.approx(kT, rel=1e-12)
    assert f"kT = {kT:.3g} energy units" in r.text()


def test_design_lengths_in_um_with_a_non_default_radius(tmp_path):
    """design.units = "um": targets and tolerance_abs converted with the scenario's radius;
    the tables show um first and a beside; the report gives both and says which is which."""
    from swarm.workflows.design import run_design

    sc = load(ROOT / "scenarios" / "design-paper-pair.toml",
              ["units.bead_radius=2", 'design.units="um"', "design.targets.A=20", "design.targets.B=0",
               "design.tolerance_abs=1.0"])
    spec = sc.sections["design"]
    assert spec.targets == {"A": 10.0, "B": 0.0} and spec.band("B") == pytest.approx(0.5)
    d = run_design(sc, out_dir=str(tmp_path), progress=False)
    text, report = d.text(), json.loads(Path(d.written["report"]).read_text())
    for row in csv.DictReader(open(d.written["table"])):  # the matrix table: um/s, um and s beside a/tau, a, tau
        assert float(row["velocity_um_s"]) == pytest.approx(float(row["velocity"]) * 2.0 / tau_s(), rel=1e-9)
        assert float(row["displacement_per_cycle_um"]) == pytest.approx(2 * float(row["displacement_per_cycle"]))
        assert float(row["period_s"]) == pytest.approx(float(row["period"]) * tau_s(), rel=1e-9)
    assert "A -> +20 um (+10 a)" in text and "B -> +0 um (+0 a)" in text
    ach = d.result.final.achieved["A"]
    assert f"{2 * ach:.4g} um (" in text
    assert report["targets"] == {"A": 10.0, "B": 0.0} and report["targets_um"] == {"A": 20.0, "B": 0.0}
    assert report["bands_um"]["B"] == pytest.approx(1.0) and report["bands"]["B"] == pytest.approx(0.5)
    assert report["achieved_um"]["A"] == pytest.approx(2 * ach, rel=1e-12)
    assert report["duration_s"] == pytest.approx(d.result.final.duration * tau_s(), rel=1e-12)
    assert report["units"]["lengths"] == "a" and report["units"]["design_units"] == "um"
    assert report["units"]["bead_radius_um"] == 2.0
    assert load(d.written["scenario_file"]).units.a == 2e-6  # the designed scenario keeps the scale
    plain = run_design(load(ROOT / "scenarios" / "design-paper-pair.toml", ["units.bead_radius=2"]), write=False,
                       progress=False).text()
    assert "A -> +10 a (+20 um)" in plain


def test_a_sweep_speaks_the_scenario_units_and_sweeps_them():
    from swarm.analysis.sweep import run_sweep
    from swarm.scenario import from_dict

    sc = loads(BASE + units_table(**SCALE))
    s = run_sweep(sc, "field.dbdt", [0.3, 0.59], from_dict, progress=False)
    for row in s.rows():
        assert row["velocity_um_s"] == pytest.approx(row["velocity"] * SPEED, rel=1e-12)
        assert row["period_s"] == pytest.approx(row["period"] * TAU, rel=1e-12)
    swept = run_sweep(loads(BASE), "units.bead_radius", [1.0, 3.0], from_dict, progress=False).rows()
    assert swept[1]["velocity_um_s"] == pytest.approx(3 * swept[0]["velocity_um_s"], rel=1e-12)


# Modules that may use DEFAULT_UNITS: the one home (swarm/units.py), the defaults of the Python
# API's functions and results (a caller without a scenario), the scenario's own default and the
# benchmarks (no scenario). Everything that prints for a scenario takes scenario.units.
API_DEFAULTS = {"units.py", "__init__.py", "engine/batch.py", "engine/noise.py", "analysis/phase.py",
                "outputs/recording/analysis.py", "fields/registry.py", "scenario/__init__.py",
                "scenario/units_section.py", "addressing/spec.py", "bench/laboratory.py",
                "addressing/matrix.py", "fields/waveforms.py"}  # the Python API's defaults (no scenario)


def test_nothing_that_prints_for_a_scenario_falls_back_to_the_default_units():
    pkg = ROOT / "swarm"
    users = {str(p.relative_to(pkg)) for p in pkg.rglob("*.py") if "DEFAULT_UNITS" in p.read_text()}
    assert users <= API_DEFAULTS, sorted(users - API_DEFAULTS)
    for p in (pkg / "workflows").glob("*.py"):
        assert "DEFAULT_UNITS" not in p.read_text() and "Units()" not in p.read_text(), p


def test_a_phase_diagram_of_a_scenario_uses_its_units():
    import swarm.workflows.analyze as wf

    sc = loads(BASE + units_table(bead_radius=2.0))
    a = wf.phase_diagram(sc, resolution=(2, 2), samples=201, log=lambda m: None, progress=False)
    assert a.diagram.units == sc.units
    for kind in ("max", "min"):
        e = a.to_json()[kind]
        assert e["displacement_um"] == pytest.approx(2.0 * e["displacement"], rel=1e-12)


def test_the_validation_table_speaks_the_design_units():
    from swarm.addressing.report import Lengths
    from swarm.addressing.validate import Validation, judge
    import numpy as np

    from swarm.units import Units

    d = np.array([9.5, 10.2, 10.9, 12.0])
    groups = judge(d, np.zeros(4, np.int32), [("A", slice(0, 4))], {"A": 10.0}, {"A": 1.0}, {"A": 0.75})
    v = Validation(1000, 4, groups, d, [("A", slice(0, 4))], 0.0)
    plain, um = v.text(), v.text(Lengths(Units(a=2e-6), "um"))
    assert "A -> +10 +/- 1: 75.0%" in plain[1] and "units of a" in plain[0]
    assert "A -> +20 um (+10 a) +/- 2 um: 75.0%" in um[1] and "q95, um)" in um[0]
    assert f"{2 * np.quantile(d, 0.05):+.3f}" in um[1]


def test_a_designs_matrix_carries_the_scenario_units():
    from swarm.workflows.design import run_design

    d = run_design(load(ROOT / "scenarios" / "design-paper-pair.toml", ["units.bead_radius=2"]), write=False,
                   progress=False)
    assert d.matrix.units == d.scenario.units and d.matrix.units.a == 2e-6
    cols = d.matrix.columns()
    assert np.allclose(cols["displacement_um"], 2.0 * cols["displacement"])
