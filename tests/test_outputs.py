"""Outputs are all-or-nothing: checked before the work, written together at the end,
never mixed between concurrent runs, nothing left behind on an error or an interrupt, a full
disk is an error. The commands run in real child processes."""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from swarm.outputs.io import OutputError, Outputs, atomic_path, check_path, remove_stale, write_text

ROOT = Path(__file__).resolve().parents[1]
SC = ROOT / "scenarios"
TRI = SC / "paper-triangle-optimum.toml"
OUTPUTS = [f"paper-triangle-optimum.{k}" for k in ("csv", "png", "rrd")]  # its [output] names, with --out


def swarm(*args, timeout=300, **kw):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "swarm", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=ROOT, **kw)


def one_error_line(r, command="run"):
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    assert len(lines) == 1 and lines[0].startswith(f"swarm {command}: error: "), r.stderr
    return lines[0]


def listing(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir()) if d.exists() else []


# --- paths checked before the work ----------------------------------------------------------

@pytest.mark.parametrize("make, why", [
    (lambda d: "/proc/swarm-out/x.csv", "is under /proc"),
    (lambda d: str(d / "file") + "/x.csv", "is a file, not a folder"),
    (lambda d: str(d / "folder.csv"), "is a folder"),
    (lambda d: str(d / ("n" * 300 + ".csv")), "this file system allows"),
])
def test_output_path_refused_naming_it(tmp_path, make, why):
    (tmp_path / "file").write_text("x")
    (tmp_path / "folder.csv").mkdir()
    with pytest.raises(OutputError, match=why):
        check_path(make(tmp_path))


def test_bad_output_path_is_one_line_before_any_work(tmp_path):
    """The table path is fine, the recording path is not: exit 2 with one line naming the
    recording, and the table is not written either (nothing was run)."""
    (tmp_path / "file").write_text("x")
    r = swarm("run", TRI, "--no-progress", "--set", f"output.table='{tmp_path}/t.csv'",
              "--set", f"output.recording='{tmp_path}/file/r.rrd'")
    line = one_error_line(r)
    assert f"{tmp_path}/file/r.rrd" in line and "is a file, not a folder" in line
    assert listing(tmp_path) == ["file"]


@pytest.mark.parametrize("args, command", [
    (("run", TRI, "--out", "/proc/swarm"), "run"),
    (("optimize", SC / "optimize-triangle.toml", "--out", "{d}/file"), "optimize"),
    (("design", SC / "design-paper-pair.toml", "--out", "{d}/file/sub"), "design"),
    (("analyze", "bifurcation", "--eps", "0.5", "--png", "{d}/png-folder"), "analyze bifurcation"),
    (("analyze", "phase-diagram", "--resolution", "3", "--out", "{d}/file"), "analyze phase-diagram"),
])
def test_every_command_checks_its_outputs_first(tmp_path, args, command):
    (tmp_path / "file").write_text("x")
    (tmp_path / "png-folder").mkdir()
    r = swarm(*[str(a).format(d=tmp_path) for a in args], timeout=120)
    one_error_line(r, command)
    assert listing(tmp_path) == ["file", "png-folder"]


def test_read_only_folder_is_refused(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    if os.geteuid() == 0:  # root writes anywhere; a read-only mount is the real thing
        if subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(ro)],
                          capture_output=True).returncode != 0:
            pytest.skip("running as root without permission to mount a read-only file system")
    else:
        ro.chmod(0o555)
    try:
        r = swarm("run", TRI, "--no-progress", "--out", ro)
        assert "cannot write in" in one_error_line(r)
    finally:
        if os.geteuid() == 0:
            subprocess.run(["umount", str(ro)])
        ro.chmod(0o755)


def test_unknown_option_prints_the_subcommands_usage():
    r = swarm("run", TRI, "--bogus")
    assert r.returncode == 2 and r.stderr.startswith("usage: swarm run ")
    assert "unrecognized arguments: --bogus" in r.stderr


# --- all or nothing ---------------------------------------------------------------------

def test_transaction_renames_together_or_not_at_all(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "sub" / "b.json"
    write_text(a, "old a\n")
    with pytest.raises(ZeroDivisionError):
        with Outputs([a, b]):
            write_text(a, "new a\n")
            write_text(b, "new b\n")
            assert a.read_text() == "old a\n" and not b.exists()  # nothing renamed before the end
            1 / 0
    assert a.read_text() == "old a\n"
    assert listing(tmp_path) == ["a.csv"]  # no temporaries, and the folder made for b is gone
    with Outputs([a, b]):
        write_text(a, "new a\n")
        write_text(b, "new b\n")
    assert a.read_text() == "new a\n" and b.read_text() == "new b\n"
    assert listing(tmp_path) == ["a.csv", "sub"] and listing(tmp_path / "sub") == ["b.json"]


def test_same_output_twice_is_refused(tmp_path):
    with pytest.raises(OutputError, match="named twice"):
        Outputs([tmp_path / "x.csv", str(tmp_path / "x.csv")])


def test_stale_temporaries_of_dead_runs_are_removed(tmp_path):
    target = tmp_path / "run.rrd"
    dead = tmp_path / ".run.rrd.4194999-0123abcd.tmp.rrd"  # above the kernel's largest pid
    legacy = tmp_path / ".run.rrd.k2j4h5g6.tmp.rrd"  # the temporaries of earlier versions
    alive = tmp_path / f".run.rrd.{os.getppid()}-0123abcd.tmp.rrd"  # a run still writing
    other = tmp_path / ".other.rrd.4194999-0123abcd.tmp.rrd"
    for p in (dead, legacy, alive, other):
        p.write_bytes(b"partial")
    assert sorted(remove_stale(target)) == sorted([dead, legacy])
    assert listing(tmp_path) == sorted(p.name for p in (alive, other))


def test_next_run_removes_stale_temporaries(tmp_path):
    stale = tmp_path / ".paper-triangle-optimum.rrd.4194999-0123abcd.tmp.rrd"
    stale.write_bytes(b"left by a killed run")
    r = swarm("run", TRI, "--no-progress", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    assert listing(tmp_path) == OUTPUTS


def _waits_for_a_lock(pid: int) -> bool:
    """True once process `pid` is blocked waiting for a file lock (a "->" line of /proc/locks)."""
    return any("->" in parts and str(pid) in parts
               for parts in (line.split() for line in Path("/proc/locks").read_text().splitlines()))


@pytest.mark.skipif(not Path("/proc/locks").exists(), reason="needs /proc/locks to see the run wait for the lock")
def test_concurrent_commit_waits_for_the_folder_lock(tmp_path):
    """While another run holds the lock on the output folder, a finished run does not rename
    its files into it; it does as soon as the lock is released."""
    fd = os.open(tmp_path, os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.Popen([sys.executable, "-m", "swarm", "run", str(TRI), "--no-progress", "--out", str(tmp_path)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)
    try:
        while p.poll() is None and not _waits_for_a_lock(p.pid):  # the event: it is blocked on the lock
            time.sleep(0.05)
        names = listing(tmp_path)
        assert p.poll() is None and not [n for n in names if ".tmp." not in n], names
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    assert listing(tmp_path) == OUTPUTS


def test_concurrent_runs_never_mix_outputs(tmp_path):
    """Two runs of different populations on the same table and JSON: the table and the JSON
    at the end come from the same run."""
    sc = tmp_path / "sc.toml"
    sc.write_text(TRI.read_text().replace("c1 = 8.1", "c1 = {uniform = [7.0, 9.0]}\ncount = 8\nseed = 0"))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for _ in range(2):
        procs = [subprocess.Popen([sys.executable, "-m", "swarm", "run", str(sc), "--no-progress", "--out",
                                   str(tmp_path / "out"), "--set", f"swimmers[0].seed={seed}", "--set",
                                   "output={table='t.csv', json='t.json'}"], env=env, cwd=ROOT,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for seed in (1, 2)]
        assert all(p.wait(timeout=300) == 0 for p in procs)
        import json

        table = np.genfromtxt(tmp_path / "out" / "t.csv", delimiter=",", names=True, dtype=None, encoding=None)
        js = json.loads((tmp_path / "out" / "t.json").read_text())
        assert np.array_equal(np.atleast_1d(table["c1"]), [s["c1"] for s in js["swimmers"]])


# --- interrupts and a full disk -------------------------------------------------------

BIG = """[scenario]
name = "big"
[[swimmers]]
name = "A"
l1 = {uniform = [12.0, 14.0]}
l2 = 17.0
c1 = 8.1
c2 = 9.8
count = 200
[field]
kind = "triangle"
hi = 1.02
lo = 0.55
dbdt = 0.59
[run]
mode = "simulate"
cycles = 10
samples_per_period = 400
[output]
recording = "big.rrd"
table = "big.csv"
figure = "big.png"
record_swimmers = 200
record_samples = 4000
"""


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interrupt_while_writing_leaves_the_old_outputs(tmp_path, sig, code):
    """The signal arrives once the recording's temporary exists (the table's is written
    already): exit 130 / 143, the old files byte-identical, no temporaries."""
    sc = tmp_path / "big.toml"
    sc.write_text(BIG)
    out = tmp_path / "out"
    out.mkdir()
    for name in ("big.csv", "big.rrd"):
        (out / name).write_bytes(b"old " + name.encode())
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.Popen([sys.executable, "-m", "swarm", "run", str(sc), "--no-progress", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)
    while p.poll() is None and not any(n.endswith(".tmp.rrd") for n in listing(out)):
        time.sleep(0.002)
    assert p.poll() is None, "the run ended before its recording's temporary was seen: the case was not exercised"
    p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    assert p.returncode == code, err
    assert "no partial output was written" in err and "Traceback" not in err
    assert listing(out) == ["big.csv", "big.rrd"]
    assert (out / "big.csv").read_bytes() == b"old big.csv" and (out / "big.rrd").read_bytes() == b"old big.rrd"


# the limit is set by a fresh interpreter that then becomes `python -m swarm` (os.execv keeps
# it): a preexec_fn would fork this multithreaded test process (jax's threads), which can deadlock
LIMITED = ("import os, resource, sys; resource.setrlimit(resource.RLIMIT_FSIZE, (65536, 65536)); "
           "os.execv(sys.executable, [sys.executable, '-m', 'swarm', *sys.argv[1:]])")


def test_file_size_limit_is_an_error_not_a_hang(tmp_path):
    """A write that fails (here: RLIMIT_FSIZE, EFBIG) ends the run with one line naming the
    file, exit 2, within the time-out; nothing is left behind."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-c", LIMITED, "run", str(TRI), "--no-progress", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=240, env=env, cwd=ROOT)
    line = one_error_line(r)
    assert "paper-triangle-optimum.rrd" in line and "too large" in line.lower()
    assert listing(tmp_path) == []


def test_full_disk_is_an_error_not_a_hang(tmp_path):
    disk = tmp_path / "disk"
    disk.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(disk)],
                      capture_output=True).returncode != 0:
        pytest.skip("no permission to mount a small tmpfs")
    try:
        r = swarm("run", TRI, "--no-progress", "--out", disk, timeout=240)
        assert "No space left on device" in one_error_line(r)
        assert listing(disk) == []
    finally:
        subprocess.run(["umount", str(disk)])


def test_atomic_path_names_the_file_of_a_failed_write(tmp_path):
    target = tmp_path / "x.bin"
    with pytest.raises(OSError) as e:
        with atomic_path(target):
            raise OSError(28, "No space left on device")
    assert e.value.filename == str(target) and listing(tmp_path) == []


def test_analyze_checks_its_default_out_folder_before_the_work(tmp_path):
    """Without --out, swarm analyze writes to out/: a file standing there is refused up front."""
    import subprocess
    import sys

    (tmp_path / "out").write_text("not a folder")
    r = subprocess.run([sys.executable, "-m", "swarm", "analyze", "bifurcation", "--eps", "0.75"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "out" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert (tmp_path / "out").read_text() == "not a folder"
