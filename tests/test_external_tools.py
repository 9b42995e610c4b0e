"""Programs swarm runs (ptxas, for the static GPU report): a program that never answers, prints
garbage or prints without end is one line and exit 2, never a hang, a traceback or an empty
report. The fake programs are shell scripts; SWARM_TOOL_TIMEOUT keeps the deadline short."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from swarm.bench import static
from swarm.bench.tool import run_tool, tool_timeout
from swarm.errors import DeviceError

ROOT = Path(__file__).resolve().parents[1]
VERSION = 'echo "Cuda compilation tools, release 13.5, V13.5.37"; echo "Build cuda_13.5.r13.5/compiler.0_0"'


def fake(folder: Path, body: str) -> str:
    f = folder / "ptxas"
    f.write_text("#!/bin/sh\n" + body + "\n")
    f.chmod(0o755)
    return str(f)


def bench_static(ptxas: str, timeout_s: str = "1"):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "SWARM_PTXAS": ptxas, "SWARM_TOOL_TIMEOUT": timeout_s}
    return subprocess.run([sys.executable, "-m", "swarm", "bench", "--device", "cuda", "--static"],
                          capture_output=True, text=True, env=env, timeout=300)


def one_line(r) -> str:
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, (r.returncode, r.stderr)
    return lines[0]


def test_a_ptxas_that_never_answers_is_one_line_and_exit_2(tmp_path):
    """The script's `sleep` is a child of its shell: the whole group is killed at the deadline
    (else the child would hold the pipes open long after the shell is gone)."""
    line = one_line(bench_static(fake(tmp_path, "sleep 600; echo late")))
    assert "no answer within 1 s (asked for its version)" in line and "SWARM_TOOL_TIMEOUT" in line


def test_a_ptxas_that_prints_garbage_is_refused_not_reported(tmp_path):
    line = one_line(bench_static(fake(tmp_path, 'echo "hello from somewhere else"')))
    assert "not a ptxas" in line and "hello from somewhere else" in line


def test_garbage_from_ptxas_v_is_no_report(tmp_path):
    """A ptxas that answers its version like ptxas, and anything but a report to -v: an error
    naming what is missing, not an empty table (which would meet no budget, silently)."""
    ptxas = fake(tmp_path, f'case "$1" in --version) {VERSION};; -v) echo "ptxas garbage";; esac; exit 0')
    ptx = tmp_path / "wp_m_0123abc.sm90.ptx"
    ptx.write_text(".version 8.0\n.target sm_90\n.address_size 64\n"
                   ".visible .entry steady_kernel_942e7e7e_cuda_kernel_forward(\n)\n{\n ret;\n}\n")
    with pytest.raises(DeviceError, match="not a ptxas -v report \\(no report of steady_kernel; it printed "
                                          "'ptxas garbage'\\)"):
        static.assemble(ptx, 90, ptxas)
    assert not list(tmp_path.glob("*.json"))  # nothing kept for the next run to reuse


def test_a_failing_ptxas_is_one_line_with_its_last_words(tmp_path):
    ptxas = fake(tmp_path, f'case "$1" in --version) {VERSION};; -v) echo "line 1" >&2; echo "fatal: bad PTX" >&2; '
                           'exit 3;; esac; exit 0')
    ptx = tmp_path / "wp_m_0123abc.sm90.ptx"
    ptx.write_text(".visible .entry k_cuda_kernel_forward(\n)\n")
    with pytest.raises(DeviceError, match=r"failed on wp_m_0123abc.sm90.ptx for sm_90 \(exit 3\): fatal: bad PTX$"):
        static.assemble(ptx, 90, ptxas)


def test_endless_output_and_a_missing_program_are_one_line(tmp_path):
    with pytest.raises(DeviceError, match="printed more than 16 MiB"):
        run_tool([fake(tmp_path, "yes 0123456789abcdef")], "a test", timeout=300)
    with pytest.raises(DeviceError, match="cannot run it"):
        run_tool([str(tmp_path / "none")], "a test", timeout=300)


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "ten", "1e9", "9" * 5000])
def test_the_tool_timeout_is_checked_and_echoed_short(monkeypatch, value):
    monkeypatch.setenv("SWARM_TOOL_TIMEOUT", value)
    with pytest.raises(DeviceError, match="SWARM_TOOL_TIMEOUT: must be seconds in") as e:
        tool_timeout()
    assert len(str(e.value)) < 200
