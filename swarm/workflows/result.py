"""What every workflow returns: a result that the CLI prints (`text()`, or `to_json()` with
--json) and whose files it writes (`write(out_dir)`)."""

from __future__ import annotations

from typing import Protocol, runtime_checkable


@runtime_checkable
class WorkflowResult(Protocol):
    """The interface of every workflow result (RunResult, DesignRun, OptimizeResult, the
    analyses, RecordingSummary). `write` takes the output folder (None: the scenario's own
    output keys or the current folder) and returns {what: path} of the files written;
    further keyword arguments of a result's `write` have defaults."""

    def to_json(self) -> dict:
        """The one JSON object the command prints with --json."""
        ...

    def text(self) -> str:
        """The summary the command prints."""
        ...

    def write(self, out_dir) -> dict:
        """Write the result's files into out_dir; {what: path} of each."""
        ...
