"""PNG figures: trajectories per group above the field, written atomically."""

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.image import imread

import swarm
from swarm.outputs.run_figure import write_figure
from swarm.units import DEFAULT_UNITS

FIELD = swarm.Triangle(1.02, 0.55, 0.59, phi0=0.3)
POP = swarm.Population(l1=[13.2, 13.0, 13.4], l2=17.0, c1=[8.1, 6.0, 8.0], c2=[9.8, 6.9, 9.0])


@pytest.fixture(scope="module")
def traj():
    return swarm.simulate(POP, FIELD, 0.0, 2 * FIELD.period, samples=161)


def test_png_is_written_and_grows_with_the_groups(traj, tmp_path):
    one = write_figure(tmp_path / "one.png", traj, FIELD, groups=[("A", [0])], population=POP)
    two = write_figure(tmp_path / "two.png", traj, FIELD, groups=[("A", [0]), ("B", [1, 2])], population=POP)
    assert one.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    h1, w1 = imread(one).shape[:2]
    h2, w2 = imread(two).shape[:2]
    assert w1 == w2 and h2 > h1 * 1.3
    assert 20_000 < one.stat().st_size < 300_000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one.png", "two.png"]


def test_many_swimmers_groups_and_a_failed_swimmer(traj, tmp_path):
    x = traj.x.copy()
    x[100:, 1] = 0.0
    bad = swarm.Trajectory(t=traj.t, x=x, status=traj.status, final_x=traj.final_x, steps=traj.steps)
    groups = [(f"g{i}", [i % 3]) for i in range(8)]  # more than the six panels drawn
    path = write_figure(tmp_path / "many.png", bad, FIELD, groups=groups, title="eight groups")
    assert imread(path).shape[0] > 1000


def test_failure_writes_nothing(traj, tmp_path, monkeypatch):
    def boom(self, *a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(Figure, "savefig", boom)
    with pytest.raises(RuntimeError):
        write_figure(tmp_path / "f.png", traj, FIELD)
    assert not list(tmp_path.iterdir())


def test_bad_arguments(traj, tmp_path):
    with pytest.raises(ValueError, match="png"):
        write_figure(tmp_path / "f.pdf", traj, FIELD)
    short = swarm.Trajectory(t=traj.t[:5], x=traj.x, status=traj.status, final_x=traj.final_x, steps=traj.steps)
    with pytest.raises(ValueError, match="trajectory"):
        write_figure(tmp_path / "f.png", short, FIELD)
    assert np.all(traj.ok)


def test_the_run_figure_gives_every_axis_its_unit(traj):
    from swarm.outputs.run_figure import run_figure

    fig = run_figure(traj, FIELD, groups=[("A", [0]), ("B", [1, 2])], population=POP)
    *panels, field_ax = fig.axes[:3]
    for ax in panels:
        assert ax.get_ylabel() == "bead positions $x_i$ / a\n(a = 1 µm)", ax.get_ylabel()
    assert "τ = " in field_ax.get_xlabel() and " s)" in field_ax.get_xlabel()


def _matrix(groups: int, waveforms: int):
    """An addressing matrix of `groups` one-swimmer groups under `waveforms` triangles, with
    velocities of every sign and width (-0.0031, 0.48, ...)."""
    from swarm.addressing.library import library, triangle
    from swarm.addressing.matrix import AddressingMatrix

    lib = library([triangle(1.0 - 0.5 * j / waveforms, 0.3, 0.59) for j in range(waveforms)])
    rng = np.random.default_rng(0)
    v = rng.normal(0, 0.3, (groups, waveforms)) * 10.0 ** rng.integers(-3, 1, (groups, waveforms))
    return AddressingMatrix([f"S{i + 1}" for i in range(groups)], [slice(i, i + 1) for i in range(groups)], lib,
                            v, v * lib.periods, np.zeros(v.shape, dtype=np.int32), np.ones(v.shape), 0.0)


def _cell_texts(fig):
    return [t for ax in fig.axes for t in ax.texts]


def test_the_heatmap_names_its_axes_units_and_star():
    from swarm.addressing.report import heatmap_figure

    fig = heatmap_figure(_matrix(2, 3), DEFAULT_UNITS)
    heat = [ax for ax in fig.axes if ax.get_title()]
    assert len(heat) == 2
    for ax in heat:
        assert ax.get_xlabel() == "waveform (# in the library)" and ax.get_ylabel() == "swimmer group"
    bars = [ax.get_ylabel() for ax in fig.axes if not ax.get_title()]
    assert len(bars) == 2 and all("a/τ; 1 a/τ = " in b and "µm/s" in b for b in bars), bars
    assert any(t.get_text().endswith("*") for t in _cell_texts(fig))
    assert fig.get_supxlabel().startswith("* each group's selective waveform")


def test_the_heatmap_cell_numbers_never_overlap():
    """25 waveforms (the width capped at 24 in): the numbers shrink to fit; far more columns
    than fit leave them out (the colours and the CSV hold them)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from swarm.addressing.report import heatmap_figure

    fig = heatmap_figure(_matrix(2, 25), DEFAULT_UNITS)
    FigureCanvasAgg(fig).draw()
    texts = _cell_texts(fig)
    assert len(texts) == 2 * 2 * 25
    r = fig.canvas.get_renderer()
    boxes = [t.get_window_extent(r) for t in texts]
    overlaps = [(a.get_text(), b.get_text()) for i, (a, ba) in enumerate(zip(texts, boxes))
                for b, bb in zip(texts[i + 1:], boxes[i + 1:]) if ba.overlaps(bb)]
    assert overlaps == []
    assert _cell_texts(heatmap_figure(_matrix(2, 120), DEFAULT_UNITS)) == []
