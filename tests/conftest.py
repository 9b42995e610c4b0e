"""Shared fixtures: the paper's designs and fields (SPEC section 9) and the reference CSVs.

The published reference trajectories ship in tests/data/, so a fresh clone checks them.
A test run leaves nothing in the checkout: hypothesis keeps its files in the temporary folder,
and a session that adds a file or folder to the checkout fails, naming it."""

import os
import subprocess
import tempfile
from pathlib import Path

os.environ.setdefault("HYPOTHESIS_STORAGE_DIRECTORY", str(Path(tempfile.gettempdir()) / "swarm-tests-hypothesis"))

import numpy as np
import pytest

import swarm

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
LEFT_ALONE = ("__pycache__", ".pytest_cache")  # what Python and pytest themselves keep


def _checkout_files():
    """Untracked and ignored paths of the checkout (None outside a git checkout)."""
    try:
        r = subprocess.run(["git", "status", "--porcelain", "--ignored"], cwd=ROOT, capture_output=True, text=True,
                           timeout=60)
    except (OSError, subprocess.SubprocessError):
        return None
    if r.returncode != 0:
        return None
    paths = {line[3:].strip() for line in r.stdout.splitlines() if line[:2] in ("??", "!!")}
    return {p for p in paths if not any(part in LEFT_ALONE for part in Path(p).parts)}


def pytest_sessionstart(session):
    session.config._swarm_files_before = _checkout_files()


def pytest_sessionfinish(session, exitstatus):
    before = getattr(session.config, "_swarm_files_before", None)
    after = _checkout_files()
    if before is None or after is None:
        return
    new = sorted(after - before)
    if new:
        print(f"\nthe tests left files in the checkout: {', '.join(new)}")
        session.exitstatus = 1


@pytest.fixture(scope="session")
def reference():
    """Loader of tests/data/NAME.csv (the paper's published trajectories) as columns t, x1, x2, x3, h."""
    def load(name):
        d = np.loadtxt(DATA / name, delimiter=",", skiprows=1)
        return {k: d[:, i] for i, k in enumerate(("t", "x1", "x2", "x3", "h"))}
    return load


@pytest.fixture(scope="session")
def triangle_optimum():
    return swarm.Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8)


@pytest.fixture(scope="session")
def swimmer_b():
    return swarm.Population(l1=13.0, l2=17.0, c1=6.0, c2=6.9)


@pytest.fixture(scope="session")
def triangle_field():
    return swarm.fields.Triangle(hi=1.02, lo=0.55, dbdt=0.59, phi0=0.3)


@pytest.fixture(scope="session")
def paper_schedule():
    return swarm.fields.Schedule.from_segments([(1.02, 0.55, 15), (0.9, 0.45, 20)], dbdt=0.59, clip=1.0)


@pytest.fixture(scope="session")
def mixed_batch():
    """Factory of a heterogeneous batch: (population, three fields of different kinds and
    periods, a random field index per swimmer), seeded."""
    from swarm.fields import Cosine, Schedule, Triangle

    def make(seed: int, n: int):
        rng = np.random.default_rng(seed)
        pop = swarm.Population(rng.uniform(8, 30, n), rng.uniform(8, 30, n), rng.uniform(1, 20, n),
                               rng.uniform(1, 20, n))
        fields = [Triangle(1.02, 0.55, 0.59, phi0=0.3), Cosine(0.5, 0.9, dbdt=0.59),
                  Schedule([1.0, 0.5, 0.9, 0.45], dbdt=0.59)]
        return pop, fields, rng.integers(0, 3, n).astype(np.int32)
    return make
