"""What a new user meets in the recordings and figures: each recording opens on the whole run,
is titled by its command and scenario, shows what its command computed (the phase diagram, the
curvature map), labels dimensionless time as such, and uses the one palette; and the recording
writer survives many groups, long runs and long names."""

import contextlib
import io
import json
import re

import numpy as np
import pytest

import swarm
from swarm.analysis.phase import REGIMES
from swarm.cli import main
from swarm.outputs import palette
from swarm.outputs.recording import read_recording, write_recording
from swarm.outputs.recording.timelines import PHYSICAL, tau_scale

FIELD = swarm.Triangle(1.02, 0.55, 0.59, phi0=0.3)


def text_of(rec, entity: str) -> str:
    v = rec.static[entity]["TextDocument:text"]
    return v[0] if isinstance(v, list) else v


def run_cli(*argv) -> dict:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        assert main(list(argv)) == 0, err.getvalue()
    return json.loads(out.getvalue())


@pytest.fixture(scope="module")
def analyses(tmp_path_factory):
    d = tmp_path_factory.mktemp("analyses")
    ph = run_cli("analyze", "phase-diagram", "--resolution", "10", "--out", str(d), "--json")
    cu = run_cli("analyze", "curvature", "--points", "24", "--out", str(d), "--json")
    return d, ph, cu, read_recording(ph["files"]["recording"]), read_recording(cu["files"]["recording"])


@pytest.fixture(scope="module")
def run_recording(tmp_path_factory):
    pop = swarm.Population(l1=[13.2, 13.0], l2=17.0, c1=[8.1, 6.0], c2=[9.8, 6.9])
    traj = swarm.simulate(pop, FIELD, 0.0, 3 * FIELD.period, samples=301)
    path = tmp_path_factory.mktemp("run") / "two.rrd"
    write_recording(path, traj, pop, FIELD, groups=[("A", [0]), ("B", [1])], scenario_name="two-swimmers")
    return read_recording(path)


# --- finding 3: the default view, the title, what the recording shows ---------------------

def test_time_plots_open_on_the_whole_run(analyses, run_recording):
    for rec in (analyses[3], analyses[4], run_recording):
        series = [v for v in rec.views if v["kind"] == "TimeSeries"]
        assert {v["origin"] for v in series} == {"/plots/field", "/plots/displacement"}
        # an unbounded view range: the whole timeline, not a window around the time cursor
        assert all(v.get("time_range") == {"start": None, "end": None} for v in series), series


def test_recordings_are_titled_by_command_and_scenario(analyses, run_recording):
    _, _, _, ph, cu = analyses
    assert ph.title == "swarm analyze phase-diagram"
    assert cu.title == "swarm analyze curvature"
    assert run_recording.title == "swarm run two-swimmers"
    assert text_of(ph, "/run").startswith("# swarm analyze phase-diagram\n")


def test_phase_diagram_recording_shows_the_diagram(analyses):
    d, summary, _, rec, _ = analyses
    cells = rec.static["/diagram/cells"]
    assert len(cells["Boxes3D:centers"]) == 10 * 10
    # hovering a cell gives its coordinates, value and regime; the values are the diagram's
    table = np.genfromtxt(d / "phase-diagram.csv", delimiter=",", names=True, dtype=None, encoding=None)
    got = {(round(float(m[1]), 3), round(float(m[2]), 3)): float(m[3]) for m in
           (re.match(r"c1/c2 = ([\d.e+-]+), l1/l2 = ([\d.e+-]+): Δx2 = ([\d.e+-]+) a per cycle", s)
            for s in cells["Boxes3D:labels"])}
    for row in table:
        assert got[(round(float(f"{row['c_ratio']:.4g}"), 3), round(float(f"{row['l_ratio']:.4g}"), 3))] == \
            pytest.approx(row["displacement"], rel=1e-3, abs=1e-4)
    # colours follow the displacement: the largest displacement has the reddest cell
    colors = np.array([[(c >> 24) & 255, (c >> 16) & 255, (c >> 8) & 255] for c in cells["Boxes3D:colors"]])
    values = np.array(list(got.values()))
    assert colors[np.argmax(values), 0] > colors[np.argmax(values), 2]
    assert colors[np.argmin(values), 2] >= colors[np.argmin(values), 0]
    axes = rec.static["/diagram/frame/names"]["Points3D:labels"]
    assert any("c1/c2" in a for a in axes) and any("l1/l2" in a for a in axes)
    assert "/diagram" in {v["origin"] for v in rec.views}


def test_curvature_recording_shows_the_map_under_the_loops(analyses):
    _, _, summary, _, rec = analyses
    cells = rec.static["/config/curvature/cells"]
    assert len(cells["Boxes3D:centers"]) == 24 * 24
    z = np.array(cells["Boxes3D:centers"])[:, 2]
    assert np.all(z < 0)  # under the loops, which lie in z = 0
    f = [float(re.search(r"f = ([\d.e+-]+) per a", s).group(1)) for s in cells["Boxes3D:labels"]]
    assert min(f) == pytest.approx(summary["map"]["f_min"], rel=1e-3)
    assert max(f) == pytest.approx(summary["map"]["f_max"], rel=1e-3)


# --- finding 4: dimensionless time is not labelled in seconds -----------------------------

def test_dimensionless_time_is_a_duration_named_in_tau(run_recording, analyses):
    for rec in (run_recording, analyses[3]):
        tau = [n for n in rec.timelines if tau_scale(n)]
        assert tau == ["t [tau]"] and rec.timelines[tau[0]] == "duration"  # a time, not ticks
        assert rec.timelines[PHYSICAL] == "duration"  # seconds stay seconds
        assert "sim_time" not in rec.timelines
        assert rec.time_panel["timeline"] == tau[0]
        t0, t1 = rec.time_span()
        p0, p1 = rec.time_span(PHYSICAL)
        assert p1 == pytest.approx(t1 * swarm.DEFAULT_UNITS.tau, rel=1e-6)


# --- finding 5: one palette, a visible field line -----------------------------------------

def _rgb(packed) -> tuple:
    return ((packed >> 24) & 255, (packed >> 16) & 255, (packed >> 8) & 255)


def _luminance(rgb) -> float:
    c = np.asarray(rgb) / 255.0
    c = np.where(c <= 0.03928, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return float(0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2])


def test_regimes_have_one_colour_in_recordings_and_figures(analyses, tmp_path):
    from swarm.analysis.figures import phase_figure
    from swarm.analysis.phase import phase_diagram

    _, _, _, ph, cu = analyses
    for rec in (ph, cu):
        for name, key in zip(rec.info()["groups"], rec.info()["group_keys"]):
            beads = rec.static[f"/world/{key}/beads"]["Points3D:colors"]
            assert _rgb(beads[0]) == palette.REGIMES[name], name
    fig = phase_figure(phase_diagram(6), tmp_path / "pd.png")
    from matplotlib.colors import to_rgb

    marked = {line.get_label().split(":")[0]: to_rgb(line.get_markerfacecolor()) for line in fig.axes[0].lines
              if line.get_label().split(":")[0] in REGIMES}
    assert marked and all(np.allclose(c, palette.mpl(palette.REGIMES[k]), atol=1e-3) for k, c in marked.items())


def test_field_line_is_visible_on_the_dark_viewer_and_on_paper(run_recording):
    field = _rgb(run_recording.static["/plots/field"]["SeriesLines:colors"][0])
    assert field == palette.FIELD
    on_black = (_luminance(field) + 0.05) / 0.05
    on_white = 1.05 / (_luminance(field) + 0.05)
    assert on_black >= 7.0 and on_white >= 1.8, (on_black, on_white)


# --- the recording writer under load (many groups, long runs, long names) -----------------

def test_more_groups_than_the_swimmer_cap_are_recorded(tmp_path):
    n = 1500
    pop = swarm.Population(l1=np.full(n, 13.2), l2=17.0, c1=8.1, c2=9.8)
    t = np.linspace(0.0, FIELD.period, 5)
    x = np.tile(np.array([-8.0, 0.0, 8.0]), (t.size, n, 1))
    traj = swarm.Trajectory(t=t, x=x, status=np.zeros(n, np.int32), final_x=x[-1], steps=np.zeros(n, np.int32),
                            units=swarm.DEFAULT_UNITS)
    s = write_recording(tmp_path / "many.rrd", traj, pop, FIELD, groups=[(f"g{i}", [i]) for i in range(n)])
    assert s.n_swimmers == 1000  # the default cap: one swimmer of each of 1,000 groups spread over all
    rec = read_recording(tmp_path / "many.rrd")
    assert rec.info()["groups_total"] == n and len(rec.info()["groups"]) == 1000
    assert "1450 more groups" in text_of(rec, "/run") and "(1000 of 1500 groups)" in text_of(rec, "/run")


def test_field_plot_follows_the_samples_not_the_cycles(tmp_path):
    pop = swarm.Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8)
    cycles = 100_000
    t = np.linspace(0.0, cycles * FIELD.period, 200)
    x = np.tile(np.array([-8.0, 0.0, 8.0]), (t.size, 1, 1))
    traj = swarm.Trajectory(t=t, x=x, status=np.zeros(1, np.int32), final_x=x[-1], steps=np.zeros(1, np.int32),
                            units=swarm.DEFAULT_UNITS)
    write_recording(tmp_path / "long.rrd", traj, pop, FIELD, max_samples=200)
    rec = read_recording(tmp_path / "long.rrd")
    h = rec.column("/plots/field", "Scalars:scalars").values
    assert h.size <= 4 * 200 + 4000  # not the 400,000 corners of 100,000 cycles
    assert (tmp_path / "long.rrd").stat().st_size < 2_000_000


def test_a_very_long_group_name_is_shortened_in_figures_and_labels(tmp_path):
    from swarm.outputs.run_figure import write_figure

    pop = swarm.Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8)
    traj = swarm.simulate(pop, FIELD, 0.0, FIELD.period, samples=21)
    name = "x" * 2_000_000
    write_figure(tmp_path / "long.png", traj, FIELD, groups=[(name, [0])], population=pop)
    assert (tmp_path / "long.png").stat().st_size > 0
    write_recording(tmp_path / "long.rrd", traj, pop, FIELD, groups=[(name, [0])])
    rec = read_recording(tmp_path / "long.rrd")
    (key,) = [e.split("/")[2] for e in rec.entities if e.endswith("/label")]
    assert len(key) <= 48
    assert len(rec.static[f"/world/{key}/label"]["Points3D:labels"][0]) < 100
