"""`swarm view RECORDING.rrd [--web]`: open a recording in rerun's viewer, or serve the web
viewer for a machine without a display (the work is in swarm.workflows.view)."""

from __future__ import annotations

from .options import emit, whole


def register(sub) -> None:
    p = sub.add_parser("view", help="open a recording (.rrd) in rerun's viewer, or serve it to a browser (--web)",
                       description="Open a recording in rerun's native viewer, or with --web serve rerun's web "
                       "viewer over HTTP (no display needed: open the printed address in a browser, through an "
                       "ssh tunnel from another machine). Serves until Ctrl-C.")
    p.add_argument("recording", metavar="RECORDING.rrd", help="the recording to show")
    p.add_argument("--web", action="store_true", help="serve the web viewer instead of opening a window")
    p.add_argument("--port", type=whole(0, 65535), default=9090,
                   help="web viewer port (default 9090; 0: a free port); the recording's gRPC server takes a free one")
    p.add_argument("--bind", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine "
                   "only; 0.0.0.0 lets other machines connect)")
    p.add_argument("--stop-after", type=float, metavar="SECONDS", help="stop serving after SECONDS (default: never)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..workflows.view import view_recording

    def announce(line: str):
        print(line, flush=True)

    return emit(args, view_recording(args.recording, web=args.web, bind=args.bind, port=args.port,
                                     stop_after=args.stop_after, announce=announce))
