"""`swarm cluster job-script SCENARIO`: the batch script dask-jobqueue would submit for the
scenario's [cluster] section (kind = "slurm" or "pbs"), printed, not submitted."""

from __future__ import annotations

import sys

from ..errors import ScenarioError
from .options import add_set


def register(sub):
    p = sub.add_parser("cluster", help="Dask cluster helpers (batch job scripts)",
                       description="Helpers for running on a cluster. Every scenario-running command takes "
                       "--cluster ADDRESS or local:N, or reads the scenario's [cluster] section.")
    csub = p.add_subparsers(dest="cluster_command", metavar="COMMAND")
    p.set_defaults(func=lambda args: (p.print_help(sys.stderr), 2)[1])
    j = csub.add_parser("job-script", help="print the Slurm / PBS job script of a scenario's [cluster] section",
                        description="Print the batch script that dask-jobqueue submits for one job of the "
                        "scenario's [cluster] section (kind, cores, memory, walltime, queue, account), without "
                        "submitting it. The scheduler address is filled in by the run that starts it.")
    j.add_argument("scenario", help="scenario TOML file with a [cluster] section")
    add_set(j, "--set cluster.cores=32")
    j.set_defaults(func=job_script_main)


def job_script_main(args) -> int:
    from ..cluster.connect import job_script
    from ..scenario import load

    sc = load(args.scenario, args.overrides)
    spec = sc.sections.get("cluster")
    if spec is None or not spec.kind:
        raise ScenarioError(f"{args.scenario}: cluster.kind: a job script needs a [cluster] section with "
                            "kind = \"slurm\" or \"pbs\"")
    text = job_script(spec)
    sys.stdout.write(text if text.endswith("\n") else text + "\n")
    print(f"# {spec.jobs} job(s) like this are submitted when the scenario runs", file=sys.stderr)
    return 0
