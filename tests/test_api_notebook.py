"""The Python API as a notebook uses it: results as tables (columns(), to_dataframe()) with the
designs, status names and physical units joined; failed swimmers as NaN with one warning that
counts them; swarm.optimize(...) and swarm.design(...) from tables, without a scenario file;
a design that replays itself; fields from a frequency and over a sweep; tqdm.auto progress."""

from __future__ import annotations

import doctest
import sys
import warnings

import numpy as np
import pytest

import swarm
from swarm.addressing import addressing_matrix, library, triangle
from swarm.engine.noise import noisy_steady_state
from swarm.model import PARAMS

TRI = dict(hi=1.02, lo=0.55, dbdt=0.59, phi0=0.3)


@pytest.fixture(scope="module")
def pair():
    return swarm.Population(l1=[13.2, 13.0], l2=17.0, c1=[8.1, 6.0], c2=[9.8, 6.9], labels=["A", "B"])


@pytest.fixture(scope="module")
def steady(pair):
    return swarm.steady_state(pair, swarm.Triangle(**TRI), progress=False)


def test_a_steady_state_as_a_dataframe_joins_designs_status_names_and_units(pair, steady):
    df = steady.to_dataframe()
    assert len(df) == 2 and list(df["label"]) == ["A", "B"] and list(df["swimmer"]) == [0, 1]
    for k in PARAMS:
        np.testing.assert_array_equal(df[k], getattr(pair, k))
    assert list(df["status_name"]) == ["ok", "ok"] and list(df["status"]) == [0, 0]
    np.testing.assert_array_equal(df["velocity"], steady.velocity)
    np.testing.assert_allclose(df["velocity_um_s"], steady.units.velocity_um_s(steady.velocity))
    np.testing.assert_allclose(df["frequency_hz"], 1 / (steady.period * steady.units.tau))
    np.testing.assert_array_equal(df[["final_x1", "final_x2", "final_x3"]].to_numpy(), steady.final_x)
    cols = steady.columns()  # the labelled-array form: equal-length 1-D arrays, no pandas needed
    assert {np.shape(v) for v in cols.values()} == {(2,)} and list(cols) == list(df.columns)
    assert steady.period.shape == (2,)  # per swimmer, for one field as for several


def test_a_trajectory_is_a_long_table_one_row_per_sample_and_swimmer(pair):
    tr = swarm.simulate(pair, swarm.Triangle(**TRI), 0.0, 1.0, samples=3, progress=False)
    df = tr.to_dataframe()
    assert len(df) == 6 and list(df["swimmer"]) == [0, 1] * 3 and list(df["label"]) == ["A", "B"] * 3
    np.testing.assert_array_equal(df["t"], np.repeat(tr.t, 2))
    np.testing.assert_allclose(df["t_s"], np.repeat(tr.t, 2) * tr.units.tau)
    np.testing.assert_array_equal(df["x2"], tr.x[:, :, 1].ravel())
    np.testing.assert_allclose(df["x3_um"], tr.x[:, :, 2].ravel() * tr.units.a * 1e6)
    assert set(df["status_name"]) == {"ok"} and df["l1"].tolist() == [13.2, 13.0] * 3


def test_a_noisy_steady_state_and_an_addressing_matrix_are_tables_too(pair):
    noisy = noisy_steady_state(pair, swarm.Triangle(**TRI), kT=1e-4, cycles=2, steps_per_period=100, headstart=1,
                               progress=False)
    df = noisy.to_dataframe()
    assert len(df) == 2 and list(df["label"]) == ["A", "B"]
    np.testing.assert_allclose(df["diffusion_um2_s"], noisy.diffusion_um2_s)
    np.testing.assert_allclose(df["velocity_error_um_s"], noisy.units.velocity_um_s(noisy.velocity_error))
    lib = library([triangle(1.02, 0.55, 0.59), triangle(0.9, 0.45, 0.59)])
    m = addressing_matrix(pair, [("A", slice(0, 1)), ("B", slice(1, 2))], lib, progress=False)
    t = m.to_dataframe()
    assert len(t) == 4 and list(t["group"]) == ["A", "A", "B", "B"] and list(t["waveform"]) == [0, 1, 0, 1]
    np.testing.assert_array_equal(t["velocity"], m.velocity.ravel())
    assert list(t["waveform_label"]) == [w.label for w in lib] * 2 and list(t["c1"]) == [8.1, 8.1, 6.0, 6.0]
    assert repr(m).startswith("AddressingMatrix(2 swimmers in 2 groups (A, B) x 2 waveforms, 4 of 4 runs ok")


def test_without_pandas_to_dataframe_says_how_to_install_it(steady, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # an environment without pandas
    with pytest.raises(ImportError, match=r"pip install 'swarm-swimmers\[notebook\]'.*columns\(\)"):
        steady.to_dataframe()
    assert steady.columns()["velocity"] is steady.velocity


def test_failed_swimmers_are_nan_keep_their_status_and_are_counted_once(pair):
    with pytest.warns(swarm.FailedSwimmersWarning) as said:
        r = swarm.steady_state(pair, swarm.Triangle(**TRI), max_steps=50, progress=False)
    assert len(said) == 1 and str(said[0].message).startswith("2 of 2 swimmers did not finish ok (max steps 2)")
    assert r.status_names.tolist() == ["max steps", "max steps"]
    assert np.isnan(r.velocity).all() and np.isnan(r.displacement).all() and np.isnan(r.velocity_um_s).all()
    with pytest.warns(swarm.FailedSwimmersWarning, match=r"not periodic"):
        q = swarm.steady_state(pair, swarm.Triangle(**TRI), max_cycles=2, accelerate=False, cycle_tol=1e-13,
                               progress=False)
    assert (q.status_names == "not periodic").all() and np.isnan(q.velocity).all()
    with pytest.warns(swarm.FailedSwimmersWarning, match=r"^2 of 2 swimmers .*displacements are NaN"):
        tr = swarm.simulate(pair, swarm.Triangle(**TRI), 0.0, 5.0, samples=2, max_steps=20, progress=False)
    assert np.isnan(tr.displacement).all()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # all ok: no warning
        swarm.steady_state(pair, swarm.Triangle(**TRI), progress=False)


def test_optimize_runs_from_tables_and_its_history_is_in_physical_parameters():
    r = swarm.optimize(optimize={"field_class": "triangle", "objective": "velocity",
                                 "vary": {"l1": [10, 20], "c1": [4, 12]},
                                 "fixed": {"l2": 17.0, "c2": 9.8, "hi": 1.02, "lo": 0.55, "dbdt": 0.59},
                                 "start": {"l1": 13.0, "c1": 6.0}, "population": 4, "generations": 2},
                       solver={"max_cycles": 20}, progress=False)
    h = r.history()
    assert list(h["generation"]) == [0, 1] and {"l1", "c1", "best"} <= set(h)
    assert 10 <= h["l1"][-1] <= 20 and 4 <= h["c1"][-1] <= 12  # physical, not the unit cube
    best = r.best.pairs[0]["swimmer"]
    assert (h["l1"][-1], h["c1"][-1]) == pytest.approx((best["l1"], best["c1"]), rel=1e-12)
    assert r.records[-1].best_params == {"l1": h["l1"][-1], "c1": h["c1"][-1]}
    assert list(r.to_dataframe().columns) == list(h)
    assert swarm.optimize.Space is swarm.optimize.space.Space  # still the package


def test_the_optimize_docstring_example_runs():
    import swarm.optimize as package

    tests = doctest.DocTestFinder().find(package, "swarm.optimize", globs={})
    ran = [doctest.DocTestRunner(optionflags=doctest.ELLIPSIS).run(t, out=lambda s: None) for t in tests
           if t.examples]
    assert ran and sum(r.attempted for r in ran) >= 3 and sum(r.failed for r in ran) == 0


DESIGN = {"waveforms": [{"kind": "triangle", "hi": 1.02, "lo": 0.55, "dbdt": 0.59},
                        {"kind": "triangle", "hi": 0.9, "lo": 0.45, "dbdt": 0.59}],
          "targets": {"A": 3.0, "B": 2.0}, "tolerance": 0.1, "max_rounds": 2}
SWIMMERS = [{"name": "A", "l1": 13.2, "l2": 17.0, "c1": 8.1, "c2": 9.8},
            {"name": "B", "l1": 13.0, "l2": 17.0, "c1": 6.0, "c2": 6.9}]


@pytest.mark.parametrize("start", ["rest", "collapsed"])
def test_a_design_from_tables_replays_itself_exactly(start, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    d = swarm.design(swimmers=SWIMMERS, design={**DESIGN, "start": start}, progress=False)
    assert list(tmp_path.iterdir()) == []  # nothing written without out_dir
    res = d.result
    assert res.start == start and (res.field(0.0) == 0.0) == (start == "rest")  # from rest h ramps up from 0
    tr = res.replay()
    np.testing.assert_allclose(tr.displacement, res.displacement, rtol=1e-12, atol=0)
    assert tr.status.tolist() == res.status.tolist()
    np.testing.assert_allclose(d.reproduced, res.displacement, rtol=1e-12, atol=0)  # as `swarm run` plays it
    assert repr(res).startswith(f"DesignResult({d.result.outcome}: ") and f"from {start}" in repr(res)
    assert repr(d).startswith(f"DesignRun(notebook: {d.outcome}; DesignResult(") and repr(d).endswith("written: -)")


def test_build_schedule_has_no_default_start():
    from swarm.addressing import Segment, build_schedule

    lib = library([triangle(1.02, 0.55, 0.59)])
    with pytest.raises(TypeError):
        build_schedule(lib, [Segment(0, 2)])  # noqa: the start is the swimmers' start, never assumed
    with pytest.raises(ValueError, match=r"^start: 'resting' is not one of rest, collapsed"):
        build_schedule(lib, [Segment(0, 2)], "resting")


def test_fields_from_a_frequency_or_a_period():
    u = swarm.DEFAULT_UNITS
    f = swarm.Triangle(1.02, 0.55, frequency=25.0)
    assert f.period == pytest.approx(1 / (25.0 * u.tau), rel=1e-12)
    assert swarm.Triangle(1.02, 0.55, period=1.6).dbdt == pytest.approx(2 * 0.47 / 1.6, rel=1e-12)
    c = swarm.Cosine(0.52, 0.884, frequency=20.0)
    assert float(u.frequency_hz(c.period)) == pytest.approx(20.0, rel=1e-12)
    slow = swarm.Units(eta=1.4e-3)  # twice the viscosity: twice tau
    assert swarm.Triangle(1.02, 0.55, frequency=25.0, units=slow).period == pytest.approx(f.period / 2, rel=1e-12)
    with pytest.raises(swarm.fields.FieldError, match=r"^period: give one of dbdt, period and frequency, not both"):
        swarm.Triangle(1.02, 0.55, dbdt=0.59, period=1.6)
    with pytest.raises(swarm.fields.FieldError, match=r"^triangle: give exactly one of dbdt, period and frequency"):
        swarm.Triangle(1.02, 0.55)


def test_a_sweep_broadcasts_its_parameters_one_field_per_swimmer(pair):
    sweep = swarm.Triangle.sweep(hi=[1.02, 0.9], lo=[0.55, 0.45], dbdt=0.59, phi0=0.3)
    assert isinstance(sweep, swarm.FieldSweep) and len(sweep) == 2
    assert repr(sweep) == "FieldSweep(2 Triangle fields: hi 0.9..1.02, lo 0.45..0.55, dbdt 0.59, phi0 0.3)"
    np.testing.assert_array_equal(sweep.values["dbdt"], [0.59, 0.59])
    by_sweep = swarm.steady_state(pair, sweep, progress=False)  # swimmer i under field i
    by_hand = swarm.steady_state(pair, [swarm.Triangle(1.02, 0.55, 0.59, 0.3), swarm.Triangle(0.9, 0.45, 0.59, 0.3)],
                                 field_index=[0, 1], progress=False)
    assert by_sweep.equals(by_hand, rtol=0.0)
    with pytest.raises(swarm.fields.FieldError, match=r"^sweep: the array parameters have different lengths "
                                                      r"\(hi 2, lo 3\)"):
        swarm.Triangle.sweep(hi=[1.0, 0.9], lo=[0.1, 0.2, 0.3], dbdt=0.59)
    with pytest.raises(swarm.fields.FieldError, match=r"^sweep element 1: hi: must differ from lo"):
        swarm.Triangle.sweep(hi=[1.0, 0.5], lo=0.5, dbdt=0.59)


def test_progress_is_tqdm_auto():
    import tqdm.auto

    from swarm.progress import Progress

    bar = Progress(3, "test", True)
    try:
        assert type(bar.bar) is tqdm.auto.tqdm  # a widget in a notebook, text elsewhere
    finally:
        bar.close()
    assert Progress(3, "test", False).bar is None


def test_optimize_and_design_name_what_is_missing():
    from swarm.errors import ScenarioError

    with pytest.raises(ScenarioError, match=r"^optimize: missing \(give optimize=\{\.\.\.\}, the \[optimize\] table"):
        swarm.optimize(solver={"max_cycles": 20})
    with pytest.raises(ScenarioError, match=r"^design: missing \(give design=\{\.\.\.\}"):
        swarm.design(swimmers=SWIMMERS)
    with pytest.raises(ScenarioError, match=r"^swimers: unknown key; did you mean 'swimmers'\?"):
        swarm.design(swimers=SWIMMERS, design=DESIGN)
    with pytest.raises(TypeError, match=r"^scenario: expected a Scenario, a path, a shipped scenario's name or a dict"):
        swarm.design(3)
