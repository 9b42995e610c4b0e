"""Atomic outputs: a failure while writing leaves the previous file intact and no temporary."""

import pytest

from swarm.outputs.io import atomic_path, write_csv, write_text


def test_failed_write_keeps_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "table.csv"
    write_text(target, "old\n")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half of the new cont")
            raise RuntimeError("interrupted")
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]


def test_csv_full_precision(tmp_path):
    write_csv(tmp_path / "a" / "b.csv", ["x", "y"], [[0.1 + 0.2, "ok"]])
    assert (tmp_path / "a" / "b.csv").read_text() == "x,y\n0.30000000000000004,ok\n"
