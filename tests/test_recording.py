"""Recordings: what write_recording puts in a .rrd is read back and compared with the simulation."""

import importlib.util
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import swarm
from swarm.outputs.recording.timelines import RESOLUTION
from swarm.outputs.recording import read_recording, write_recording
from swarm.outputs.recording import writer as writer_module

SCENARIO = '[scenario]\nname = "test-triangle"\n\n[field]\nkind = "triangle"\nhi = 1.02\n'
FIELD = swarm.Triangle(1.02, 0.55, 0.59, phi0=0.3)
# the triangle optimum, swimmer B of the independent-control figure, and the optimum mirrored
POP = swarm.Population(l1=[13.2, 13.0, 17.0], l2=[17.0, 17.0, 13.2], c1=[8.1, 6.0, 9.8], c2=[9.8, 6.9, 8.1])
GROUPS = [("A", [0, 2]), ("B", [1])]


RERUN_CLI = [sys.executable, "-m", "rerun_cli"]  # the `rerun` binary shipped with rerun-sdk


def rerun_env():
    """No analytics for the rerun CLI (it turns them off where CI is set); nothing here needs the network."""
    return {**os.environ, "CI": "1"}


@pytest.fixture(scope="module")
def traj():
    return swarm.simulate(POP, FIELD, 0.0, 2 * FIELD.period, samples=201)


@pytest.fixture(scope="module")
def written(traj, tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "triangle.rrd"
    summary = write_recording(path, traj, POP, FIELD, groups=GROUPS, scenario_text=SCENARIO,
                              scenario_name="test-triangle")
    return path, summary, read_recording(path)


def test_summary_and_file(written, traj):
    path, summary, _ = written
    assert path.is_file() and summary.path == path
    assert summary.swimmers.tolist() == [0, 2, 1]  # lane order: group A, then B
    assert summary.n_samples == traj.t.size and summary.stride == 1
    assert summary.bytes == path.stat().st_size > 0
    assert not [p for p in path.parent.iterdir() if p.name.startswith(".")]  # no temporary left


def test_bead_positions_equal_the_trajectory(written, traj):
    _, _, rec = written
    for key, idx in GROUPS:
        t, x = rec.beads(key)
        np.testing.assert_allclose(t, traj.t, atol=1e-9)
        np.testing.assert_allclose(x, traj.x[:, idx], atol=2e-5)
    # one swimmer at one time, by hand: swimmer 2 is the second of group A
    raw = rec.column("/world/A/beads", "Points3D:positions").stacked()  # (T, 3 n, 3)
    tab = rec.swimmers("A")
    assert raw[57, 3:6, 0] - tab["lane_x"][1] == pytest.approx(traj.x[57, 2], abs=2e-5)


def test_lanes_keep_swimmers_apart(written):
    _, _, rec = written
    ys = np.concatenate([rec.swimmers(k)["lane_y"] for k, _ in GROUPS])
    assert np.unique(ys).size == 3
    assert np.min(np.diff(np.sort(ys))) >= 2.0  # beads of radius 1 never overlap across lanes
    raw = rec.column("/world/B/beads", "Points3D:positions").stacked()
    assert np.all(raw[..., 1] == rec.swimmers("B")["lane_y"][0]) and np.all(raw[..., 2] == 0)
    assert rec.static["/world/A/beads"]["Points3D:radii"] == [1.0]


def test_springs_join_bead_surfaces(written, traj):
    _, _, rec = written
    col = rec.column("/world/A/springs", "LineStrips3D:strips")
    strips = col.values.reshape(traj.t.size, 2, 2, 2, 3)  # time, swimmer, spring, end, xyz
    lane_x = rec.swimmers("A")["lane_x"]
    k = 120
    for j, i in enumerate([0, 2]):
        x1, x2, x3 = traj.x[k, i]
        got = strips[k, j, :, :, 0] - lane_x[j]
        np.testing.assert_allclose(got, [[x1 + 1, x2 - 1], [x2 + 1, x3 - 1]], atol=2e-5)


def test_field_series_holds_h_and_its_kinks(written):
    _, _, rec = written
    col = rec.column("/plots/field", "Scalars:scalars")
    t = col.times["sim_time"]  # the dimensionless timeline: t to within half a nanosecond of tau
    tick = RESOLUTION
    np.testing.assert_allclose(col.values, FIELD(t), atol=0.6 * tick * FIELD.dbdt)
    kinks = FIELD.kinks(0.0, 2 * FIELD.period)
    assert kinks.size and np.all(np.min(np.abs(t[:, None] - kinks[None, :]), axis=0) <= 0.5 * tick + 1e-12)
    assert col.values.max() == pytest.approx(1.0)  # the clipped plateau


def test_displacement_and_config_space(written, traj):
    _, _, rec = written
    d = rec.column("/plots/displacement/A", "Scalars:scalars").stacked()  # (T, 2)
    xm = traj.x[:, [0, 2]].mean(axis=2)
    np.testing.assert_allclose(d, xm - xm[0], atol=1e-9)
    np.testing.assert_allclose(d[-1], traj.displacement[[0, 2]], atol=1e-9)
    mean = rec.column("/plots/displacement/A/mean", "Scalars:scalars").values
    np.testing.assert_allclose(mean, d.mean(axis=1), atol=1e-9)
    state = rec.column("/config/B/state", "Points3D:positions").stacked()[:, 0]
    x = traj.x[:, 1]
    np.testing.assert_allclose(state[:, :2], np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 1]], axis=1), atol=2e-5)
    loop = np.asarray(rec.static["/config/A/loop"]["LineStrips3D:strips"])
    assert loop.shape == (2, traj.t.size, 3)


def test_timelines(written):
    _, _, rec = written
    col = rec.column("/world/A/beads", "Points3D:positions")
    assert set(col.times) == {"sim_time", "physical_time"}
    tick = RESOLUTION
    np.testing.assert_allclose(col.times["physical_time"], col.times["sim_time"] * swarm.DEFAULT_UNITS.tau,
                               atol=0.5 * tick * swarm.DEFAULT_UNITS.tau + 2e-9)
    assert rec.time_span() == pytest.approx((0.0, 2 * FIELD.period), abs=1e-8)


def test_parameters_scenario_and_run_info(written):
    _, _, rec = written
    a = rec.swimmers("A")
    assert a["index"].tolist() == [0, 2]
    np.testing.assert_allclose(a["l1"], [13.2, 17.0])
    np.testing.assert_allclose(a["lmax2"], [13.0, 9.2])
    assert list(a["status"]) == ["ok", "ok"]
    assert rec.static["/scenario/source"]["text"] == [SCENARIO]
    assert 'name = "test-triangle"' in rec.static["/scenario"]["TextDocument:text"][0]
    info = rec.info()
    assert info["population"] == 3 and info["logged"] == 3 and info["mode"] == "simulate"
    assert info["groups"] == ["A", "B"] and json.loads(info["field"])["kind"] == "triangle"
    assert "test-triangle" in rec.static["/run"]["TextDocument:text"][0]


def test_blueprint_lays_out_the_views(written):
    _, _, rec = written
    assert rec.has_blueprint
    views = {(v["kind"], v["origin"]) for v in rec.views}
    assert {("3D", "/world"), ("3D", "/config"), ("TimeSeries", "/plots/field"),
            ("TimeSeries", "/plots/displacement"), ("TextDocument", "/scenario")} <= views


@pytest.mark.skipif(importlib.util.find_spec("rerun_cli") is None, reason="the rerun CLI is not installed")
def test_rerun_cli_verifies_and_prints(written):
    path = written[0]
    v = subprocess.run(RERUN_CLI + ["rrd", "verify", str(path)], capture_output=True, text=True, env=rerun_env(),
                       timeout=120)
    assert v.returncode == 0, v.stderr
    p = subprocess.run(RERUN_CLI + ["rrd", "print", str(path)], capture_output=True, text=True, env=rerun_env(),
                       timeout=120)
    assert p.returncode == 0 and "/world/A/beads" in p.stdout + p.stderr


def test_subset_and_decimation(tmp_path):
    pop = swarm.Population(l1=np.linspace(12.8, 13.6, 30), l2=17.0, c1=8.1, c2=9.8)
    tr = swarm.simulate(pop, FIELD, 0.0, FIELD.period, samples=101)
    groups = [("many", slice(0, 20)), ("few", slice(20, 30))]
    s = write_recording(tmp_path / "sub.rrd", tr, pop, FIELD, groups=groups, max_swimmers=7, decimate=3)
    rec = read_recording(s.path)
    many, few = rec.swimmers("many")["index"], rec.swimmers("few")["index"]
    assert 1 <= few.size < many.size and many.size + few.size <= 7
    assert many[0] == 0 and many[-1] == 19 and few[0] == 20 and few[-1] == 29  # spread to both ends
    assert s.stride == 3 and s.samples.tolist() == list(range(0, 101, 3)) + [100]
    t, x = rec.beads("many")
    np.testing.assert_allclose(t, tr.t[s.samples], atol=1e-9)
    np.testing.assert_allclose(x, tr.x[s.samples][:, many], atol=2e-5)
    info = rec.info()
    assert (info["population"], info["logged"], info["samples_logged"]) == (30, many.size + few.size, s.n_samples)
    # explicit swimmers and an automatic stride from max_samples
    s2 = write_recording(tmp_path / "pick.rrd", tr, pop, FIELD, groups=groups, swimmers=[3, 25], max_samples=20)
    assert s2.swimmers.tolist() == [3, 25] and s2.n_samples <= 20 and s2.samples[-1] == 100


def test_steady_mode_records_the_periodic_cycle(tmp_path):
    pop = POP[[0]]
    ss = swarm.steady_state(pop, FIELD)
    cycle = swarm.simulate(pop, FIELD, float(ss.final_t[0]), float(ss.final_t[0]) + FIELD.period, samples=81,
                           x0=ss.final_x)
    s = write_recording(tmp_path / "steady.rrd", cycle, pop, FIELD, mode="steady", steady=ss)
    rec = read_recording(s.path)
    tab = rec.swimmers("swimmers")
    assert tab["velocity"][0] == pytest.approx(0.48274, abs=5e-4)
    assert tab["velocity_um_s"][0] == pytest.approx(ss.velocity_um_s[0])
    assert tab["displacement"][0] == pytest.approx(tab["displacement_per_cycle"][0], abs=1e-4)
    assert rec.info()["mode"] == "steady"
    assert "mean velocity" in rec.static["/run"]["TextDocument:text"][0]


def test_failure_leaves_no_file_and_keeps_the_old_one(traj, tmp_path, monkeypatch):
    path = tmp_path / "keep.rrd"
    write_recording(path, traj, POP, FIELD)
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise RuntimeError("interrupted")

    monkeypatch.setattr(writer_module, "_log_group", boom)
    with pytest.raises(RuntimeError):
        write_recording(path, traj, POP, FIELD)
    with pytest.raises(RuntimeError):
        write_recording(tmp_path / "new.rrd", traj, POP, FIELD)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.rrd"]


def test_bad_arguments(traj, tmp_path):
    with pytest.raises(ValueError, match=r"\.rrd"):
        write_recording(tmp_path / "x.txt", traj, POP, FIELD)
    with pytest.raises(ValueError, match="trajectory"):
        write_recording(tmp_path / "x.rrd", traj, POP[[0, 1]], FIELD)
    with pytest.raises(ValueError, match="decimate"):
        write_recording(tmp_path / "x.rrd", traj, POP, FIELD, decimate=0)
    with pytest.raises(ValueError, match="groups"):
        write_recording(tmp_path / "x.rrd", traj, POP, FIELD, groups=[("A", [0, 7])])
    assert not list(tmp_path.iterdir())


def test_failed_swimmer_is_held_at_its_last_valid_sample(traj, tmp_path):
    x = traj.x.copy()
    x[150:, 1] = 0.0  # what the engine leaves where a failed swimmer never got to
    status = traj.status.copy()
    status[1] = swarm.Status.LEFT_DOMAIN
    bad = swarm.Trajectory(t=traj.t, x=x, status=status, final_x=traj.final_x, steps=traj.steps)
    rec = read_recording(write_recording(tmp_path / "fail.rrd", bad, POP, FIELD, groups=GROUPS).path)
    tab = rec.swimmers("B")
    assert tab["valid_samples"].tolist() == [150] and list(tab["status"]) == ["left domain"]
    _, xb = rec.beads("B")
    np.testing.assert_allclose(xb[150:, 0], np.broadcast_to(traj.x[149, 1], (51, 3)), atol=2e-5)
    colors = np.asarray(rec.static["/world/B/beads"]["Points3D:colors"])
    assert colors.size == 3 and np.unique(colors).size == 1  # drawn grey, unlike group A
    assert np.unique(np.asarray(rec.static["/world/A/beads"]["Points3D:colors"])).size == 1
    assert colors[0] != rec.static["/world/A/beads"]["Points3D:colors"][0]


@pytest.mark.slow
def test_thousand_swimmers_by_thousand_samples_in_seconds(tmp_path):
    rng = np.random.default_rng(1)
    n = 1000
    pop = swarm.Population(l1=13.2 * (1 + 0.03 * rng.standard_normal(n)), l2=17.0,
                           c1=8.1 * (1 + 0.05 * rng.standard_normal(n)), c2=9.8)
    tr = swarm.simulate(pop, FIELD, 0.0, 3 * FIELD.period, samples=1000)
    s = write_recording(tmp_path / "big.rrd", tr, pop, FIELD, groups=[("A", slice(0, 500)), ("B", slice(500, None))])
    assert (s.n_swimmers, s.n_samples) == (1000, 1000)
    assert s.elapsed_s < 10.0, f"writing took {s.elapsed_s:.1f} s"
    rec = read_recording(s.path)
    _, x = rec.beads("B")
    np.testing.assert_allclose(x[::97], tr.x[::97, 500:], atol=1e-4)
    # (`rerun rrd verify` is checked on the small recordings: on this 70 MB file it takes minutes)


def test_subset_of_a_larger_run_keeps_the_original_indices(traj, tmp_path):
    sub = swarm.Trajectory(t=traj.t, x=traj.x[:, [1, 2]], status=traj.status[[1, 2]], final_x=traj.final_x[[1, 2]],
                           steps=traj.steps[[1, 2]])
    s = write_recording(tmp_path / "sub.rrd", sub, POP[[1, 2]], FIELD, population_index=[41, 97], population_size=120)
    rec = read_recording(s.path)
    assert rec.swimmers("swimmers")["index"].tolist() == [41, 97]
    assert rec.info()["population"] == 120 and rec.info()["logged"] == 2
    assert "2 of 120 swimmers" in rec.static["/run"]["TextDocument:text"][0]
    assert rec.static["/plots/displacement/swimmers"]["SeriesLines:names"] == ["swimmers[41]", "swimmers[97]"]
    with pytest.raises(ValueError, match="population_index"):
        write_recording(tmp_path / "bad.rrd", sub, POP[[1, 2]], FIELD, population_index=[1])
    with pytest.raises(ValueError, match="steady"):
        ss = swarm.steady_state(POP, FIELD)
        write_recording(tmp_path / "bad.rrd", sub, POP[[1, 2]], FIELD, mode="steady", steady=ss)


def test_reader_merges_chunks_and_sorts_by_time(tmp_path):
    import uuid

    import rerun as rr

    path = tmp_path / "two.rrd"
    with rr.RecordingStream("swarm", recording_id=str(uuid.uuid4())) as rec:
        rec.save(path)
        rec.send_columns("/e", [rr.TimeColumn("sim_time", duration=[2.0, 3.0])], rr.Scalars.columns(scalars=[20., 30.]))
        rec.send_columns("/e", [rr.TimeColumn("sim_time", duration=[0.0, 1.0])], rr.Scalars.columns(scalars=[0., 10.]))
    r = read_recording(path)
    c = r.column("/e", "Scalars:scalars")
    assert c.times["sim_time"].tolist() == [0.0, 1.0, 2.0, 3.0] and c.values.tolist() == [0.0, 10.0, 20.0, 30.0]
    assert r.info() == {} and not r.has_blueprint and r.entities == ["/e"]


def test_text_labels_are_dark_on_the_light_views(written):
    # the viewer draws a label in its entity's colour on a grey box: names are logged in
    # near-black ink (the gold field arrow carries no label of its own)
    _, _, rec = written

    def rgb(packed):
        return [(packed >> s) & 0xFF for s in (24, 16, 8)]

    label = rec.static["/world/field_label"]
    assert label["Points3D:labels"] == ["field h"] and max(rgb(label["Points3D:colors"][0])) < 60
    assert "Arrows3D:labels" not in rec.static["/world/field"]
    axes, names = rec.static["/config/axes"], rec.static["/config/names"]
    assert names["Points3D:labels"] == ["x12 (a)", "x23 (a)"] and max(rgb(axes["Arrows3D:colors"][0])) < 60
    assert max(rgb(names["Points3D:colors"][0])) < 60
    names = [v for k, v in rec.static.items() if k.startswith("/world/") and k.endswith("/label")]
    assert [v["Points3D:labels"][0].split(" (")[0] for v in names] == ["A", "B"]
    assert all(max(rgb(v["Points3D:colors"][0])) < 60 for v in names)  # the group's colour is its beads'


def test_older_recordings_with_tick_timelines_still_read(tmp_path):
    # recordings written before the t [tau] duration held dimensionless time as ticks of 1/N tau
    import rerun as rr

    path = tmp_path / "old.rrd"
    rec = rr.RecordingStream("swarm-old")
    rec.save(str(path))
    ticks = np.array([0, 250, 1593])
    rec.send_columns("/plots/field", [rr.TimeColumn("t [tau/1000]", sequence=ticks)],
                     rr.Scalars.columns(scalars=[0.0, 0.5, 1.0]))
    rec.flush()
    del rec
    col = read_recording(path).column("/plots/field", "Scalars:scalars")
    np.testing.assert_allclose(col.times["sim_time"], [0.0, 0.25, 1.593])


def test_a_field_of_gain_1e300_is_recorded_without_numpy_warnings(tmp_path):
    """The field arrow is float32: h = 1e300 (a schedule's gain, with allow_unsafe) printed
    "overflow encountered in cast"; the arrow is drawn at most ARROW_H long, the series keeps h."""
    import warnings

    from swarm.fields import Schedule

    f = Schedule([0.0, 0.5], dbdt=0.59, clip=None, gain=1e300)
    pop = swarm.Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8)
    tr = swarm.simulate(pop, swarm.Triangle(1.02, 0.55, 0.59), 0.0, 1.0, samples=5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        write_recording(tmp_path / "g.rrd", tr, pop, f, groups=[("A", [0])])
    rec = read_recording(tmp_path / "g.rrd")
    assert np.nanmax(np.abs(rec.column("/plots/field", "Scalars:scalars").values)) == pytest.approx(0.5e300, rel=1e-6)
    assert np.abs(rec.column("/world/field", "Arrows3D:vectors").values).max() < 1e10
