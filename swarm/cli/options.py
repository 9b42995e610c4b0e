"""Options shared by the commands: those of a scenario run, the cluster block of a command, and
the check of every output path named on the command line before any work."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ..limits import MAX_THREADS
from ..scenario.sections import DEVICES

if TYPE_CHECKING:
    from ..workflows.result import WorkflowResult

__all__ = ["DEVICES", "NO_PROGRESS", "add_cluster", "add_scenario_run", "add_set", "add_threads", "check_output_options", "emit",
           "execution_of", "whole"]

NO_PROGRESS = "no progress on stderr (warnings and errors still go there)"  # what --no-progress promises, every command


def whole(least: int = 1, most: int | None = None):
    """An argparse type: a whole number in [least, most]."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if v < least:
            raise argparse.ArgumentTypeError(f"must be at least {least}, got {v}")
        if most is not None and v > most:
            raise argparse.ArgumentTypeError(f"must be at most {most}, got {v}")
        return v

    return parse


def add_threads(p, help: str = "CPU threads"):
    p.add_argument("--threads", type=whole(1, MAX_THREADS), default=None, help=help)


def add_set(p, example: str = "--set solver.order=4 --set swimmers[0].c1=7.5"):
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help=f"override a scenario key before validation, e.g. {example} (repeatable)")


def add_scenario_run(p, out_help: str, set_example: str = "--set solver.order=4 --set swimmers[0].c1=7.5",
                     out_default=None):
    """--json, --out, --device, --set, --no-progress, --cluster and --resume, as every
    scenario-running command has them."""
    p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")
    p.add_argument("--out", metavar="DIR", default=out_default, help=out_help)
    p.add_argument("--device", choices=DEVICES, help="where to integrate; overrides solver.device (default: solver.device, else $SWARM_DEVICE, else cpu)")
    add_set(p, set_example)
    p.add_argument("--no-progress", action="store_true", help=NO_PROGRESS)
    add_cluster(p)


def execution_of(args, sc, name: str | None = None):
    """The cluster block of a command (swarm.cluster.session.execution) from its --cluster,
    --out and --resume options and its own arguments."""
    from ..cluster.session import execution

    return execution(sc, args.cluster, args.out, args.resume, name=name, argv=getattr(args, "argv", None))


def add_cluster(p):
    """--cluster and --resume: where the engine batches run, and reuse of finished chunks."""
    p.add_argument("--cluster", metavar="ADDRESS", help="run the engine batches on a Dask cluster: a scheduler "
                   "address (tcp://host:8786) or local:N (N worker processes on this machine); overrides "
                   "[cluster].address. Results are the same as a local run")
    p.add_argument("--resume", action="store_true", help="with a cluster: reuse the finished chunks in "
                   "DIR/NAME.parts/ whose inputs match, compute only the rest")


def emit(args, result: WorkflowResult, code: int = 0) -> int:
    """Print a workflow result: one JSON object with --json, else its text; return `code`."""
    import json
    import sys

    if getattr(args, "json", False):
        json.dump(result.to_json(), sys.stdout, default=float)
        sys.stdout.write("\n")
    else:
        print(result.text())
    return code


FILE_OPTIONS = ("png", "csv", "rrd", "save", "trajectories")  # options that name one output file ('-' or 'none': no file)


def check_output_options(args):
    """Every output file or folder named on the command line, checked before any work:
    OutputError (exit 2) names the first that cannot be written."""
    from ..outputs.io import check_folder, check_path

    for k in FILE_OPTIONS:
        v = getattr(args, k, None)
        if v is not None and str(v).lower() not in ("-", "none"):
            check_path(v)
    out = getattr(args, "out", None)
    if out is None and hasattr(args, "out") and any(hasattr(args, k) and getattr(args, k) is None
                                                    for k in FILE_OPTIONS):
        out = "out"  # files named by default go to out/ (swarm analyze)
    if out is not None:
        check_folder(out)
