"""The [cluster] section of a scenario: where the engine batches run.

    [cluster]
    address = "tcp://head:8786"   # an existing Dask scheduler, or "local:4" (4 worker processes here)
    chunk = 1000                  # at most this many swimmers per task

    [cluster]                     # or: a batch scheduler, through dask-jobqueue
    kind = "slurm"                # or "pbs"
    cores = 16                    # per job (one worker process with that many threads)
    memory = "32GB"               # per job
    walltime = "04:00:00"
    jobs = 4                      # jobs submitted
    queue = "normal"
    account = "lab"

Where a run happens never changes its results."""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

from ..errors import ScenarioError
from ..scenario.schema import Table

KINDS = ("slurm", "pbs")
DEFAULT_CHUNK = 1000  # swimmers per task; see README "Running on a cluster" for the measurement
_LOCAL = re.compile(r"^local:(\d+)$")
_WALLTIME = re.compile(r"^(\d+-)?\d{1,3}(:\d\d){0,2}$")
_MEMORY = re.compile(r"^\d+(\.\d+)?\s*([kKmMgGtT]i?[bB]?|[bB])$")


@dataclass(frozen=True)
class ClusterSpec:
    """address: "tcp://host:port" / "host:port" (a running scheduler) or "local:N"; or kind
    ("slurm", "pbs") with the job settings. chunk: swimmers per task."""

    address: str | None = None
    chunk: int = DEFAULT_CHUNK
    kind: str | None = None
    cores: int = 1
    memory: str = "4GB"
    walltime: str = "01:00:00"
    jobs: int = 1
    queue: str | None = None
    account: str | None = None

    @property
    def local_workers(self) -> int | None:
        """N for address "local:N", else None."""
        m = _LOCAL.match(self.address or "")
        return int(m.group(1)) if m else None

    def with_address(self, address: str | None) -> "ClusterSpec":
        """This spec pointed at `address` (a --cluster option): it replaces address and kind."""
        if address is None:
            return self
        return replace(self, address=check_address(address, "--cluster"), kind=None)

    def describe(self) -> str:
        if self.kind:
            return f"{self.kind} ({self.jobs} job(s) of {self.cores} core(s), {self.memory}, {self.walltime})"
        n = self.local_workers
        return f"{n} local worker process(es)" if n else f"the Dask scheduler at {self.address}"


def check_address(address: str, path: str) -> str:
    """A scheduler address ("tcp://host:port", "host:port", "tls://...") or "local:N"."""
    a = str(address).strip()
    m = _LOCAL.match(a)
    if m:
        if int(m.group(1)) < 1:
            raise ScenarioError(f"{path}: local:N needs N >= 1 worker processes, got {address!r}")
        return a
    if a.startswith("local"):
        raise ScenarioError(f"{path}: expected local:N (N worker processes), got {address!r}")
    if not re.match(r"^([a-z]+://)?[^\s:/]+(:\d+)?$", a) and not re.match(r"^[a-z]+://\[[0-9a-fA-F:]+\](:\d+)?$", a):
        raise ScenarioError(f"{path}: expected a scheduler address like tcp://host:8786 or local:N, got {address!r}")
    return a


def parse_cluster(data) -> ClusterSpec:
    t = Table(data or {}, "cluster")
    address = t.take("address", "string", None)
    if address is not None:
        address = check_address(address, "cluster.address")
    chunk = t.take("chunk", "int", DEFAULT_CHUNK, check=lambda n: n >= 1, why="must be >= 1 swimmer per task")
    kind = t.take("kind", "string", None, choices=KINDS)
    job = {}
    if kind is not None:
        job["cores"] = t.take("cores", "int", 1, check=lambda n: n >= 1, why="must be >= 1")
        job["memory"] = t.take("memory", "string", "4GB", check=lambda s: bool(_MEMORY.match(s.strip())),
                               why="must be a size like 16GB or 4GiB")
        job["walltime"] = t.take("walltime", "string", "01:00:00", check=lambda s: bool(_WALLTIME.match(s)),
                                 why="must be a wall time like 04:00:00 or 1-12:00:00")
        job["jobs"] = t.take("jobs", "int", 1, check=lambda n: n >= 1, why="must be >= 1")
        job["queue"] = t.take("queue", "string", None)
        job["account"] = t.take("account", "string", None)
        if address is not None:
            raise ScenarioError("cluster.address: give cluster.address or cluster.kind, not both "
                                "(with kind, the scheduler is started by the run itself)")
    else:
        for k in ("cores", "memory", "walltime", "jobs", "queue", "account"):
            if t.has(k):
                raise ScenarioError(f"cluster.{k}: only meaningful with cluster.kind = \"slurm\" or \"pbs\"")
    t.done(("address", "chunk", "kind", "cores", "memory", "walltime", "jobs", "queue", "account"))
    return ClusterSpec(address=address, chunk=chunk, kind=kind, **job)
