"""`swarm view`: a recording in rerun's viewer, the native window or (`web=True`, for a
machine without a display) the web viewer served on `bind`:`port` until stopped.

    view_recording("out/run.rrd", web=True, port=9090, announce=print)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import ScenarioError


@dataclass
class ViewResult:
    """The recording shown, where (the web viewer's address, None for the native window) and
    how the viewer ended (its exit code)."""

    path: str
    url: str | None
    code: int

    def to_json(self) -> dict:
        return {"recording": self.path, "url": self.url, "exit_code": self.code}

    def text(self) -> str:
        return f"stopped serving {self.path}" if self.url else f"viewer closed: {self.path}"

    def write(self, out_dir=None) -> dict:
        """Nothing to write: the recording is the input."""
        return {}


def view_recording(path, web: bool = False, bind: str = "127.0.0.1", port: int = 9090,
                   stop_after: float | None = None, announce=print) -> ViewResult:
    """Show the recording at `path`; with `web`, serve it and call `announce(line)` with the
    address once the page answers, then serve until the viewer stops or `stop_after` s pass.
    ScenarioError for a missing file, one that is not a .rrd, or a viewer that cannot start."""
    from ..outputs.recording.viewer import ViewerError, WebViewer, open_native

    p = Path(path)
    if p.suffix != ".rrd":
        raise ScenarioError(f"recording: {str(p)!r} is not a .rrd file")
    if not p.is_file():
        raise ScenarioError(f"recording: {str(p)!r}: no such file")
    try:
        if not web:
            return ViewResult(str(p), None, open_native(p))
        with WebViewer(p, bind=bind, port=port) as viewer:
            try:  # from the first line that gives the address on, Ctrl-C is how serving ends
                announce(f"serving {p} at {viewer.url}")
                announce("open it in a browser on this machine, or from another one through "
                         f"`ssh -L {viewer.port}:127.0.0.1:{viewer.port} -L {viewer.grpc_port}:127.0.0.1:"
                         f"{viewer.grpc_port} HOST`; Ctrl-C stops")
                code = viewer.wait(stop_after)
            except KeyboardInterrupt:
                code = 0
            return ViewResult(str(p), viewer.url, code)
    except (ViewerError, OSError) as e:
        raise ScenarioError(f"recording: {e}") from None
