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
    directives = ["--gres=gpu:1"]  # extra #SBATCH / #PBS lines, each one scheduler option

    [cluster]                     # or: an existing scheduler that speaks TLS
    address = "tls://head:8786"
    security = { ca_file = "ca.pem", cert = "client.pem", key = "client.key" }

Every job-script value is checked against what a scheduler accepts (names of letters,
digits and . _ - + @ ,; sizes; wall times; options), so nothing a scenario says can become
a line of its own in a batch script. Clusters swarm starts itself (local:N, slurm, pbs)
talk TLS with a throwaway certificate.

Where a run happens never changes its results."""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

from ..errors import ScenarioError
from ..limits import TooLargeError, check_processes
from ..scenario.schema import Table, shown
from .tls import SECURITY_KEYS, read_security

KINDS = ("slurm", "pbs")
DEFAULT_CHUNK = 1000  # swimmers per task; see README "Running on a cluster" for the measurement
_LOCAL = re.compile(r"^local:(\d+)$")
# job-script values, matched whole (re.fullmatch: no trailing newline slips through)
_WALLTIME = re.compile(r"(\d+-)?\d{1,3}(:\d\d){0,2}")
_MEMORY = re.compile(r"\d+(\.\d+)? ?([kKmMgGtT]i?[bB]?|[bB])")
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.,@+-]{0,127}")  # a queue / partition / account
_DIRECTIVE = re.compile(r"--?[A-Za-z][A-Za-z0-9_-]{0,63}([= ][A-Za-z0-9_.,:=@%+/-]{1,200})?")
JOB_FIELDS = {"walltime": (_WALLTIME, "a wall time like 04:00:00 or 1-12:00:00"),
              "memory": (_MEMORY, "a size like 16GB or 4GiB"),
              "queue": (_NAME, "a queue name (letters, digits and . _ - + @ ,)"),
              "account": (_NAME, "an account name (letters, digits and . _ - + @ ,)")}
MAX_CORES = 4096  # per job
MAX_JOBS = 10_000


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
    directives: tuple = ()
    security: tuple | None = None  # (ca_file, cert, key) for a tls:// scheduler

    def __post_init__(self):
        check_job(self)

    @property
    def local_workers(self) -> int | None:
        """N for address "local:N", else None."""
        m = _LOCAL.match(self.address or "")
        return int(m.group(1)) if m else None

    def with_address(self, address: str | None) -> "ClusterSpec":
        """This spec pointed at `address` (a --cluster option): it replaces address and kind."""
        if address is None:
            return self
        a = check_address(address, "--cluster")
        if self.security is not None and not _LOCAL.match(a) and not a.startswith("tls://"):
            raise ScenarioError(f"--cluster: {a} is not a tls:// address, and the scenario's [cluster] security "
                                "names certificate files for a TLS scheduler: give that scheduler's tls:// address "
                                "(or a scenario without security for a plain one)")
        return replace(self, address=a, kind=None)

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
        n = int(m.group(1))
        if n < 1:
            raise ScenarioError(f"{path}: local:N needs N >= 1 worker processes, got {address!r}")
        try:
            check_processes(n, f"{path} local:{n}")
        except TooLargeError as e:
            raise ScenarioError(str(e)) from None
        return a
    if a.startswith("local"):
        raise ScenarioError(f"{path}: expected local:N (N worker processes), got {address!r}")
    if not re.match(r"^([a-z]+://)?[^\s:/]+(:\d+)?$", a) and not re.match(r"^[a-z]+://\[[0-9a-fA-F:]+\](:\d+)?$", a):
        raise ScenarioError(f"{path}: expected a scheduler address like tcp://host:8786 or local:N, got {address!r}")
    return a


def check_job(spec: ClusterSpec, path: str = "cluster"):
    """Every value that reaches a batch script or a process count, whatever built the spec
    (a scenario, --set, the Python API): ScenarioError naming the key otherwise."""
    for k, (pattern, what) in JOB_FIELDS.items():
        v = getattr(spec, k)
        if v is not None and not (isinstance(v, str) and pattern.fullmatch(v)):
            raise ScenarioError(f"{path}.{k}: must be {what}, got {shown(v)}")
    for i, d in enumerate(spec.directives):
        if not (isinstance(d, str) and _DIRECTIVE.fullmatch(d)):
            raise ScenarioError(f"{path}.directives[{i}]: must be one scheduler option like --gres=gpu:1 or "
                                f"-l mem=4gb (letters, digits and . _ , : = @ % + / -), got {shown(d)}")
    for k, most in (("cores", MAX_CORES), ("jobs", MAX_JOBS), ("chunk", 2**31 - 1)):
        v = getattr(spec, k)
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= most:
            raise ScenarioError(f"{path}.{k}: must be a whole number in [1, {most}], got {shown(v)}")
    if spec.address is not None:
        check_address(spec.address, f"{path}.address")


def parse_security(data, path: str = "cluster.security") -> tuple:
    """{ca_file, cert, key}: the certificate files of a client of a TLS scheduler, each read
    and checked here (swarm.cluster.tls), so that `swarm validate` refuses what a run would."""
    t = Table(data, path)
    files = tuple(t.take(k, "string", required=True, check=lambda s: s.strip() != "", why="must name a file")
                  for k in SECURITY_KEYS)
    t.done(SECURITY_KEYS)
    read_security(files, ScenarioError, path)
    return files


def parse_cluster(data) -> ClusterSpec:
    t = Table(data or {}, "cluster")
    address = t.take("address", "string", None)
    if address is not None:
        address = check_address(address, "cluster.address")
    chunk = t.take("chunk", "int", DEFAULT_CHUNK, check=lambda n: n >= 1, why="must be >= 1 swimmer per task")
    kind = t.take("kind", "string", None, choices=KINDS)
    job = {}
    if kind is not None:
        job["cores"] = t.count("cores", 1, most=MAX_CORES, why="cores of one job")
        job["memory"] = t.take("memory", "string", "4GB")
        job["walltime"] = t.take("walltime", "string", "01:00:00")
        job["jobs"] = t.count("jobs", 1, most=MAX_JOBS, why="jobs of one run")
        job["queue"] = t.take("queue", "string", None)
        job["account"] = t.take("account", "string", None)
        job["directives"] = tuple(t.take("directives", "array", []))
        if address is not None:
            raise ScenarioError("cluster.address: give cluster.address or cluster.kind, not both "
                                "(with kind, the scheduler is started by the run itself)")
    else:
        for k in JOB_KEYS:
            if t.has(k):
                raise ScenarioError(f"cluster.{k}: only meaningful with cluster.kind = \"slurm\" or \"pbs\"")
    security = parse_security(t.take("security", "table")) if t.has("security") else None
    if security is not None and not (address or "").startswith("tls://"):
        raise ScenarioError("cluster.security: certificate files are for a tls:// scheduler address "
                            "(clusters swarm starts make their own)")
    t.done(("address", "chunk", "kind", *JOB_KEYS, "security"))
    return ClusterSpec(address=address, chunk=chunk, kind=kind, security=security, **job)


JOB_KEYS = ("cores", "memory", "walltime", "jobs", "queue", "account", "directives")
