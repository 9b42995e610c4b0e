"""Options shared by the commands that read a scenario."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ..limits import MAX_THREADS
from ..scenario.sections import DEVICES

if TYPE_CHECKING:
    from ..workflows.result import WorkflowResult

__all__ = ["DEVICES", "add_cluster", "add_scenario_run", "add_set", "add_threads", "emit", "whole"]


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
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_cluster(p)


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
