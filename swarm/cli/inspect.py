"""`swarm inspect RECORDING.rrd [--json]`: what a recording holds (swimmers, time span, entities)
(the work is in swarm.workflows.inspect). Exit 2 when the recording is not complete (cut short
or damaged): what it holds is still listed."""

from __future__ import annotations

from .options import emit


def register(sub) -> None:
    p = sub.add_parser("inspect", help="summarize a recording (.rrd): swimmers, time span, entity paths",
                       description="Summarize a rerun recording written by `swarm run`: the swimmers it holds "
                       "(logged and in the population), the time span on both timelines, and its entity paths.")
    p.add_argument("recording", metavar="RECORDING.rrd", help="the recording to inspect")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..workflows.inspect import inspect_recording

    summary = inspect_recording(args.recording)
    return emit(args, summary, 0 if summary.data["complete"] else 2)  # a damaged or cut recording: exit 2
