"""Open a recording in rerun's viewer: the native window (needs a display), or rerun's web
viewer served over HTTP, which works on a headless machine (a cluster node, a container, a
server reached over ssh): the recording is held by a local gRPC server and the page at
`http://BIND:PORT/?url=...` streams it into any browser that can reach that address.

    serve = WebViewer("out/run.rrd", port=9090)   # bind 127.0.0.1: this machine only
    with serve:                                   # returns once the page answers
        print(serve.url)                          # ssh -L 9090:127.0.0.1:9090 ... then open it
        serve.wait(stop_after=None)               # until Ctrl-C (or the viewer stops)

Both run the `rerun` program that ships with rerun-sdk (`python -m rerun_cli`)."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from urllib.parse import quote

RERUN = [sys.executable, "-m", "rerun_cli"]
READY_TIMEOUT_S = 60.0  # the web viewer must answer within this long after it starts


class ViewerError(RuntimeError):
    """The viewer could not be started (the message says why and what to do instead)."""


def free_port(bind: str) -> int:
    """A TCP port on `bind` that no one listens on now."""
    with socket.socket(socket.AF_INET6 if ":" in bind else socket.AF_INET) as s:
        s.bind((bind, 0))
        return s.getsockname()[1]


def check_free(bind: str, port: int, what: str):
    """ViewerError unless `port` on `bind` can be listened on now."""
    with socket.socket(socket.AF_INET6 if ":" in bind else socket.AF_INET) as s:
        try:
            s.bind((bind, port))
        except OSError as e:
            raise ViewerError(f"{what} {bind}:{port} cannot be used ({e.strerror or e}); choose another with "
                              "--port, or --port 0 for a free one") from None


def has_display() -> bool:
    """Whether a native window can open here (macOS and Windows: always; elsewhere an X11 or
    Wayland display must be set)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def open_native(path) -> int:
    """The native viewer on `path`; its exit code. ViewerError without a display."""
    if not has_display():
        raise ViewerError(f"{path}: no display here (neither DISPLAY nor WAYLAND_DISPLAY is set), so the native "
                          "viewer cannot open; serve the web viewer instead: swarm view FILE.rrd --web")
    return subprocess.call([*RERUN, str(path)])


class WebViewer:
    """rerun's web viewer on `bind`:`port` (0: a free port) serving the recording at `path`
    from a gRPC server on `grpc_port` (None: a free port)."""

    def __init__(self, path, bind: str = "127.0.0.1", port: int = 9090, grpc_port: int | None = None):
        self.path, self.bind = Path(path), bind
        self.port = port or free_port(bind)
        self.grpc_port = grpc_port or free_port(bind)
        self.process: subprocess.Popen | None = None
        self._log = None

    @property
    def url(self) -> str:
        host = f"[{self.bind}]" if ":" in self.bind else self.bind
        relay = f"rerun+http://{host}:{self.grpc_port}/relay"
        return f"http://{host}:{self.port}/?url={quote(relay, safe='')}"

    def __enter__(self) -> "WebViewer":
        check_free(self.bind, self.port, "web viewer port")  # else the page that answers is another program's
        check_free(self.bind, self.grpc_port, "gRPC port")
        self._log = tempfile.TemporaryFile()
        self.process = subprocess.Popen(
            [*RERUN, "--serve-web", "--bind", self.bind, "--web-viewer-port", str(self.port),
             "--port", str(self.grpc_port), str(self.path)],
            stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT,
            env={**os.environ, "RERUN_ANALYTICS": "0"},
            start_new_session=True)  # its own process group: rerun_cli runs the viewer binary as a child
        self._wait_ready()
        return self

    def _wait_ready(self):
        """Return once the web server accepts a connection; ViewerError if rerun exits first
        or does not answer within READY_TIMEOUT_S."""
        end = time.monotonic() + READY_TIMEOUT_S
        while True:
            if self.process.poll() is not None:
                raise ViewerError(f"{self.path}: the web viewer stopped at once: {self._tail()}")
            try:
                with socket.create_connection((self.bind, self.port), timeout=1.0):
                    return
            except OSError:
                if time.monotonic() > end:
                    self.stop()
                    raise ViewerError(f"{self.path}: the web viewer did not answer on {self.bind}:{self.port} "
                                      f"within {READY_TIMEOUT_S:g} s: {self._tail()}") from None
                time.sleep(0.1)

    def _tail(self) -> str:
        self._log.seek(0)
        lines = [ln for ln in self._log.read().decode(errors="replace").splitlines() if ln.strip()]
        return lines[-1].strip() if lines else "(it printed nothing)"

    def wait(self, stop_after: float | None = None) -> int:
        """Serve until the viewer stops, or for `stop_after` seconds (None: no limit); 0
        when it was stopped here."""
        try:
            code = self.process.wait(timeout=stop_after)
        except subprocess.TimeoutExpired:
            return 0
        if code:
            raise ViewerError(f"{self.path}: the web viewer stopped with exit code {code}: {self._tail()}")
        return code

    def stop(self):
        """End the viewer and the binary it runs (their process group, which it leads)."""
        if self.process is None:
            return
        for sig in (signal.SIGTERM, signal.SIGKILL):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.process.pid, sig)
            try:
                self.process.wait(timeout=10)
                break
            except subprocess.TimeoutExpired:
                continue

    def __exit__(self, *exc):
        self.stop()
        if self._log is not None:
            self._log.close()
        return False
