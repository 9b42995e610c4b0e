"""Parse once, check where formed: the groups are parsed into what draws their members, and
every member a command draws later (fresh members, the envelope's, a stress case's) comes from
there, never from the file's tables; correlations are checked as a matrix; derived seeds and
names stay valid; a cluster run's part paths are checked before the first chunk."""

from __future__ import annotations

import copy
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from swarm.addressing.validate import fresh_members
from swarm.cluster import PartStore
from swarm.errors import ScenarioError
from swarm.outputs.io import OutputError
from swarm.scenario import loads
from swarm.scenario.schema import MAX_NAME, SEED_LIMIT, derived_name, offset_seed
from swarm.scenario.uncertainty import psd_cholesky

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fuzzing import AGREE_DESIGN  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def test_workflows_draw_from_the_parsed_groups_not_from_the_file_tables():
    from swarm.workflows.design import envelope_members

    sc = loads(AGREE_DESIGN)
    cases = list(sc.sections["design"].stress_set)
    before = envelope_members(sc, cases, 3)
    fresh = fresh_members(sc.group_specs, 5, 900)
    for g in sc.raw["swimmers"]:  # whatever the raw tables hold now is never read again
        g.update(seed=-1, l1="not a number", count=0)
    after = envelope_members(sc, cases, 3)
    assert np.array_equal(before[0].c1, after[0].c1) and before[1] == after[1]
    again = fresh_members(sc.group_specs, 5, 900)
    assert np.array_equal(fresh[0].l1, again[0].l1)
    assert fresh[1] == again[1] == [("A", slice(0, 5)), ("B", slice(5, 10))]


def test_fresh_members_of_the_largest_seed_wrap_into_the_seed_range():
    sc = loads(AGREE_DESIGN)
    pop, groups = fresh_members(sc.group_specs, 4, SEED_LIMIT - 1)
    b = sc.group_specs[1].members(0, 4)  # group 1: seed (2^128 - 1) + 1 wraps to 0
    assert np.array_equal(pop.c1[groups[1][1]], b.c1)
    assert offset_seed(SEED_LIMIT - 1, 100003) == 100002
    replay = loads(AGREE_DESIGN, ["swimmers[1].seed=0", "swimmers[1].count=4"])  # what the replay command sets
    assert np.array_equal(replay.population.c1[replay.groups[1].slice], b.c1)


def test_a_zero_pivot_with_a_residual_is_no_correlation_matrix():
    # l1 = l2 (correlation 1) but corr(l1, c1) = 0.5 and corr(l2, c1) = -0.5: eigenvalue -0.37
    r = np.eye(3)
    r[0, 1] = r[1, 0] = 1.0
    r[0, 2] = r[2, 0] = 0.5
    r[1, 2] = r[2, 1] = -0.5
    with pytest.raises(ValueError):
        psd_cholesky(r)
    shared = np.ones((2, 2))  # a shared draw: a zero pivot with nothing left over
    assert np.allclose(psd_cholesky(shared) @ psd_cholesky(shared).T, shared)


def test_a_group_correlation_is_drawn_as_written():
    text = AGREE_DESIGN.replace('spread = { l = 0.01, c = 0.03 }',
                                'spread = { l = 0.01, c = 0.03 }\ncorrelation = { l1-c1 = 0.6, l2-c1 = -0.3 }')
    f = loads(text, ["design.stress_defaults=false"]).uncertainty.draw(3, 40_000)
    assert np.corrcoef(f["l1"], f["c1"])[0, 1] == pytest.approx(0.6, abs=0.02)
    assert np.corrcoef(f["l2"], f["c1"])[0, 1] == pytest.approx(-0.3, abs=0.02)


def test_a_written_scenario_name_stays_within_the_limit():
    name = "n" * MAX_NAME
    assert derived_name(name, "-design") == "n" * (MAX_NAME - 7) + "-design"
    assert len(derived_name("é" * 100, "-best-w2").encode()) <= MAX_NAME
    assert derived_name("short", "-design") == "short-design"
    with pytest.raises(ScenarioError, match="scenario.name: a name of 202 bytes is too long"):
        loads(AGREE_DESIGN, ["scenario.name='" + "é" * 101 + "'"])


def test_part_paths_are_checked_before_the_first_chunk(tmp_path):
    (tmp_path / "file.parts").write_text("")
    with pytest.raises(OutputError, match=f"{tmp_path / 'file.parts'}: is a file, not a folder"):
        PartStore(tmp_path / "file.parts").check()
    store = PartStore(tmp_path / "ok.parts")
    store.check(["a" * 64])  # nothing there yet: fine, and nothing is made
    assert not (tmp_path / "ok.parts").exists()
    store.path("b" * 64).mkdir(parents=True)
    with pytest.raises(OutputError, match=f"{store.path('b' * 64)}: is a folder"):
        store.check(["a" * 64, "b" * 64])


def test_a_file_where_the_parts_folder_belongs_is_refused_before_the_cluster_starts(tmp_path):
    (tmp_path / "paper-triangle-optimum.parts").write_text("not a folder")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "swarm", "run", str(ROOT / "scenarios" / "paper-triangle-optimum.toml"),
                        "--cluster", "local:1", "--out", str(tmp_path), "--no-progress"],
                       capture_output=True, text=True, timeout=300, env=env, cwd=ROOT)
    assert r.returncode == 2
    assert r.stderr.strip() == (f"swarm run: error: {tmp_path / 'paper-triangle-optimum.parts'}: is a file, "
                                "not a folder")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper-triangle-optimum.parts"]


def test_sections_check_every_group_against_every_stress_case():
    # a group's own correlation, valid alone, with the default case's shared draws of l1, l2
    text = AGREE_DESIGN.replace("count = 6\nseed = 2", "count = 6\nseed = 2\nuncertainty = { spread = "
                                "{ l = 0.01, c = 0.03 }, correlation = { l1-c1 = 0.7, l2-c1 = -0.7 } }")
    with pytest.raises(ScenarioError, match=r"^swimmers\[1\]\.uncertainty\.correlation: these coefficients with the "
                                            "shared draws of the default stress case 'correlated'"):
        loads(text)
    assert loads(text, ["design.stress_defaults=false"]).group_specs[1].uncertainty.correlation
    copy.deepcopy(loads(AGREE_DESIGN))  # a parsed scenario is plain data
