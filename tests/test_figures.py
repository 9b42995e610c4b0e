"""PNG figures: trajectories per group above the field, written atomically."""

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.image import imread

import swarm
from swarm.outputs.run_figure import write_figure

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
