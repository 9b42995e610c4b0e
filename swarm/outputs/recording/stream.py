"""Opening a recording: the one place that writes .rrd files. Every command's recording (run,
design, analyze, optimize) goes through `open_stream`, which checks the name, writes to a
temporary sibling that is renamed into place only when everything is logged, saves the default
blueprint and titles the recording by its command and scenario ("swarm run paper-triangle-optimum")."""

from __future__ import annotations

import contextlib
import uuid
from pathlib import Path

import rerun as rr

from .rrd import RrdFile


def title(command: str, scenario: str | None = None) -> str:
    """The recording's title as the viewer shows it: the command and the scenario."""
    return " ".join(p for p in ("swarm", command, scenario or "") if p)


@contextlib.contextmanager
def open_stream(path, name: str, blueprint, app_id: str = "swarm", recording_id: str | None = None):
    """A recording stream that writes `path` (.rrd) atomically, named `name`, opening in `blueprint`."""
    path = Path(path)
    if path.suffix != ".rrd":
        raise ValueError(f"recording: {str(path)!r} must end in .rrd")
    with RrdFile(path, app_id, blueprint, recording_id or str(uuid.uuid4())) as rec:  # a full disk: an error
        rec.send_recording_name(name)
        yield rec


def markdown(text: str) -> rr.TextDocument:
    return rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN)


def scenario_document(text: str) -> rr.TextDocument:
    """The scenario file as the Scenario tab shows it."""
    return markdown(f"```toml\n{text.rstrip()}\n```\n")
