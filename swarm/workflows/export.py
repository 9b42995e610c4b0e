"""`swarm export`: the data of a recording already made, as files for other tools (the
trajectories as a long table: swarm.outputs.trajectories).

    result = export_recording("out/run.rrd", trajectories="out/run.parquet")
    print(result.text())
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ScenarioError
from ..outputs.io import Outputs
from ..outputs.tables import plural
from ..outputs.trajectories import TrajectoryTable, check_format, from_recording


@dataclass
class ExportResult:
    """What `swarm export` read (the recording) and wrote ({what: path})."""

    recording: str
    table: TrajectoryTable
    written: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"recording": self.recording, "swimmers": int(self.table.swimmer.size),
                "samples": int(self.table.t.size), "rows": int(self.table.rows), "written": self.written}

    def text(self) -> str:
        lines = [f"recording {self.recording}: {plural(int(self.table.swimmer.size), 'swimmer')} at "
                 f"{plural(int(self.table.t.size), 'sample time')} ({self.table.rows} rows)"]
        return "\n".join(lines + [f"wrote {k}: {v}" for k, v in self.written.items()])

    def write(self, out_dir=None, *, trajectories=None) -> dict:
        """The trajectory table at `trajectories` (a file name: into out_dir when given)."""
        if trajectories is None:
            return self.written
        path = str(Path(out_dir) / Path(trajectories).name) if out_dir is not None else str(trajectories)
        check_format(path, "--trajectories")
        with Outputs([path]):
            self.written["trajectories"] = self.table.write(path, "--trajectories")
        return self.written


def export_recording(path, trajectories=None, out_dir=None) -> ExportResult:
    """Read the recording at `path` and write what is asked (trajectories: .parquet or .csv).
    ScenarioError for a file that is not a readable swarm recording."""
    from ..outputs.recording import read_recording

    if trajectories is not None:  # checked before the recording is read
        check_format(trajectories, "--trajectories")
    p = Path(path)
    if p.suffix != ".rrd":
        raise ScenarioError(f"recording: {str(p)!r} is not a .rrd file")
    try:
        rec = read_recording(p)
        table = from_recording(rec)
    except FileNotFoundError:
        raise ScenarioError(f"recording: {str(p)!r}: no such file") from None
    except (ValueError, OSError) as e:
        raise ScenarioError(f"recording: {e}") from None
    if not rec.complete:
        import warnings

        warnings.warn(f"{p}: incomplete recording: {rec.damage}; exporting what it holds", stacklevel=2)
    result = ExportResult(str(p), table)
    result.write(out_dir, trajectories=trajectories)
    return result
