"""Atomic outputs: a failure while writing leaves the previous file intact and no temporary."""

import pytest

from swarm.outputs.io import atomic_path, write_text
from swarm.outputs.tables import write_csv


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


def test_a_rename_failing_in_the_commit_puts_back_what_it_replaced(tmp_path):
    # the second target becomes a non-empty folder after the checks (another program made
    # it): its rename fails, and the first target, already replaced, gets its old file back
    from swarm.outputs.io import Outputs

    a, b, c = tmp_path / "a.csv", tmp_path / "b.rrd", tmp_path / "c.json"
    write_text(a, "old a\n")
    with pytest.raises(OSError):
        with Outputs([a, c, b]):  # renamed in this order
            write_text(a, "new a\n")
            write_text(c, "new c\n")  # a new file, renamed before b fails: removed again
            write_text(b, "new b\n")
            (b / "inside").mkdir(parents=True)
    assert a.read_text() == "old a\n"
    assert not c.exists() and b.is_dir()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "b.rrd"]  # no temporaries, no links


def test_commit_replaces_every_target_and_keeps_no_links(tmp_path):
    from swarm.outputs.io import Outputs

    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    write_text(a, "old a\n")
    with Outputs([a, b]):
        write_text(a, "new a\n")
        write_text(b, "new b\n")
    assert a.read_text() == "new a\n" and b.read_text() == "new b\n"
    assert a.stat().st_nlink == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "b.csv"]
