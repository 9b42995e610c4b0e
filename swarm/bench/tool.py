"""The one way swarm runs another program (ptxas, for the static GPU report): with a deadline
and a bound on what it may print, so that a program that never answers, or one that prints
without end, is one line (a DeviceError: exit 2 on the command line), never a hang or a
traceback.

The program runs in a process group of its own; at the deadline (SWARM_TOOL_TIMEOUT seconds,
default TOOL_TIMEOUT_S), past MAX_OUTPUT_BYTES of output, or on an interrupt, the whole group
is killed (a shell script's children too, which would otherwise hold its pipes open)."""

from __future__ import annotations

import math
import os
import select
import signal
import subprocess
import time

from ..errors import DeviceError

TOOL_TIMEOUT_S = 600.0  # ptxas on the run kernels takes about 20 s on one core
MAX_TIMEOUT_S = 86_400.0
MAX_OUTPUT_BYTES = 16 << 20  # stdout and stderr together
TIMEOUT_ENV = "SWARM_TOOL_TIMEOUT"


def tool_timeout() -> float:
    """$SWARM_TOOL_TIMEOUT in seconds (in (0, 86400]), else TOOL_TIMEOUT_S."""
    raw = os.environ.get(TIMEOUT_ENV)
    if raw is None or not raw.strip():
        return TOOL_TIMEOUT_S
    try:
        t = float(raw)
    except ValueError:
        t = math.nan
    if not 0 < t <= MAX_TIMEOUT_S:
        shown = raw if len(raw) <= 40 else raw[:40] + f"... ({len(raw)} characters)"
        raise DeviceError(f"{TIMEOUT_ENV}: must be seconds in (0, {MAX_TIMEOUT_S:g}], got {shown!r}")
    return t


def run_tool(argv: list[str], what: str, timeout: float | None = None) -> subprocess.CompletedProcess:
    """Run `argv` (its stdout and stderr as text); `what` says in the error what it was asked
    to do. DeviceError when it cannot be started, does not end within `timeout` (default
    tool_timeout()) or prints more than MAX_OUTPUT_BYTES. Its exit status is the caller's to judge."""
    timeout = tool_timeout() if timeout is None else timeout
    name = argv[0]
    try:
        p = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             start_new_session=True)
    except OSError as e:
        raise DeviceError(f"{name}: cannot run it ({e.strerror or e})") from None
    out_fd, err_fd = p.stdout.fileno(), p.stderr.fileno()
    bufs = {out_fd: bytearray(), err_fd: bytearray()}
    open_fds = set(bufs)
    deadline = time.monotonic() + timeout
    try:
        while open_fds:
            left = deadline - time.monotonic()
            if left <= 0:
                raise DeviceError(f"{name}: no answer within {timeout:g} s ({what}); set {TIMEOUT_ENV} to wait "
                                  "longer")
            ready, _, _ = select.select(list(open_fds), [], [], left)
            for fd in ready:
                b = os.read(fd, 1 << 16)
                if not b:
                    open_fds.discard(fd)
                    continue
                bufs[fd] += b
                if sum(map(len, bufs.values())) > MAX_OUTPUT_BYTES:
                    raise DeviceError(f"{name}: printed more than {MAX_OUTPUT_BYTES >> 20} MiB ({what})")
        code = p.wait(timeout=max(deadline - time.monotonic(), 0.1))
    except subprocess.TimeoutExpired:
        _kill(p)
        raise DeviceError(f"{name}: did not exit within {timeout:g} s ({what}); set {TIMEOUT_ENV} to wait "
                          "longer") from None
    except BaseException:
        _kill(p)
        raise
    finally:
        p.stdout.close()
        p.stderr.close()
    return subprocess.CompletedProcess(argv, code, bufs[out_fd].decode(errors="replace"),
                                       bufs[err_fd].decode(errors="replace"))


def _kill(p: subprocess.Popen):
    try:
        os.killpg(p.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    p.wait()
