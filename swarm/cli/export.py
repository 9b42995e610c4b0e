"""`swarm export RECORDING.rrd --trajectories FILE`: a recording's trajectories as a long
table for pandas or a spreadsheet (the work is in swarm.workflows.export)."""

from __future__ import annotations

from .options import emit


def register(sub) -> None:
    p = sub.add_parser("export", help="write a recording's trajectories as a table (.parquet or .csv)",
                       description="Read a recording written by `swarm run` or `swarm design` and write the "
                       "trajectories of its logged swimmers as one long table: swimmer, group, t (tau), t_s (s), "
                       "x1, x2, x3 (units of a), h (units of Hmax), status.")
    p.add_argument("recording", metavar="RECORDING.rrd", help="the recording to export")
    p.add_argument("--trajectories", metavar="FILE", required=True,
                   help="the table to write: FILE.parquet (needs pyarrow) or FILE.csv")
    p.add_argument("--out", metavar="DIR", help="write the table into DIR (under the name FILE gives)")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..workflows.export import export_recording

    return emit(args, export_recording(args.recording, trajectories=args.trajectories, out_dir=args.out))
