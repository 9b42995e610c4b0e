"""Connecting to where the chunks run: a `distributed.Client` given by the caller, a
scheduler address, a LocalCluster of N worker processes ("local:N"), or a Slurm / PBS
cluster through dask-jobqueue. Every way in fails within seconds with a ClusterError
(exit 2 on the command line) when the scheduler cannot be reached, has no workers, or its
workers cannot import swarm."""

from __future__ import annotations

import logging
import sys

from ..errors import ClusterError
from .spec import ClusterSpec, check_address

CONNECT_TIMEOUT_S = 5.0  # reaching a scheduler
WORKER_TIMEOUT_S = 10.0  # a reached scheduler with no worker after this long is an error
SWARM_CHECK = "__import__('swarm.engine', fromlist=['_']) and __import__('swarm').__version__"


def _dask():
    try:
        import distributed
    except ModuleNotFoundError:
        raise ClusterError("cluster: Dask is not installed here; install swarm-swimmers[cluster] "
                           "(dask[distributed], dask-jobqueue, pyarrow)") from None
    return distributed


class Connection:
    """A client and, when this connection started it, the cluster behind it (closed with it)."""

    def __init__(self, client, cluster=None, owned: bool = True, where: str = ""):
        self.client, self.cluster, self.owned, self.where = client, cluster, owned, where

    def close(self):
        if not self.owned:
            return
        try:
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def connect(target, connect_timeout: float = CONNECT_TIMEOUT_S,
            worker_timeout: float = WORKER_TIMEOUT_S) -> Connection:
    """`target`: a distributed.Client (used as is, not closed), a ClusterSpec, an address
    ("tcp://host:8786", "host:8786") or "local:N"."""
    distributed = _dask()
    if isinstance(target, distributed.Client):
        check_workers(target, str(target.scheduler.address), worker_timeout)
        return Connection(target, owned=False, where=str(target.scheduler.address))
    spec = target if isinstance(target, ClusterSpec) else ClusterSpec(address=check_address(target, "cluster"))
    if spec.kind:
        return _jobqueue(spec)
    n = spec.local_workers
    if n:
        try:
            cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                               dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
        except Exception as e:
            raise ClusterError(f"cluster: could not start {n} local worker process(es) ({type(e).__name__}: "
                               f"{str(e)[:160]}); a script that uses local:N needs `if __name__ == "
                               "'__main__':`") from None
        client = distributed.Client(cluster)
        conn = Connection(client, cluster, where=spec.address)
        try:
            check_workers(client, spec.address, worker_timeout)
        except BaseException:
            conn.close()
            raise
        return conn
    return _address(distributed, spec.address, connect_timeout, worker_timeout)


def _address(distributed, address: str, connect_timeout: float, worker_timeout: float) -> Connection:
    logging.getLogger("distributed").setLevel(logging.CRITICAL)  # the one-line error below says it
    try:
        client = distributed.Client(address, timeout=connect_timeout, set_as_default=False)
    except (OSError, TimeoutError) as e:
        reason = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ClusterError(f"cluster: cannot reach a Dask scheduler at {address} within {connect_timeout:g} s "
                           f"({reason[:160]})") from None
    finally:
        logging.getLogger("distributed").setLevel(logging.WARNING)
    conn = Connection(client, where=address)
    try:
        check_workers(client, address, worker_timeout)
    except BaseException:
        conn.close()
        raise
    return conn


def check_workers(client, where: str, timeout: float):
    """At least one worker within `timeout` s, and every worker imports this swarm."""
    try:
        client.wait_for_workers(1, timeout=timeout)
    except TimeoutError:
        raise ClusterError(f"cluster: the Dask scheduler at {where} has no workers "
                           f"(none joined within {timeout:g} s)") from None
    try:
        versions = client.run(eval, SWARM_CHECK)
    except Exception as e:  # raised on a worker: swarm (or a dependency) is not importable there
        raise ClusterError(f"cluster: the workers of {where} cannot run swarm ({type(e).__name__}: "
                           f"{str(e)[:160]}); install swarm-swimmers on the workers") from None
    from .. import __version__

    other = sorted({v for v in versions.values() if v != __version__})
    if other:
        print(f"swarm: warning: workers of {where} run swarm {', '.join(other)}, this is {__version__}",
              file=sys.stderr)


def _jobqueue(spec: ClusterSpec) -> Connection:
    distributed = _dask()
    cluster_cls = job_cluster_class(spec.kind)
    cluster = cluster_cls(**job_options(spec))
    cluster.scale(jobs=spec.jobs)
    client = distributed.Client(cluster)
    print(f"swarm: submitted {spec.jobs} {spec.kind} job(s); chunks run as their workers join", file=sys.stderr)
    return Connection(client, cluster, where=spec.describe())


def job_cluster_class(kind: str):
    try:
        import dask_jobqueue
    except ModuleNotFoundError:
        raise ClusterError("cluster.kind: dask-jobqueue is not installed here; install swarm-swimmers[cluster]") from None
    return {"slurm": dask_jobqueue.SLURMCluster, "pbs": dask_jobqueue.PBSCluster}[kind]


def job_options(spec: ClusterSpec) -> dict:
    """dask-jobqueue keyword arguments of one job: one worker process with `cores` threads
    (each thread runs one chunk; Warp launches release the GIL), this Python."""
    opts = dict(cores=spec.cores, processes=1, memory=spec.memory, walltime=spec.walltime,
                python=sys.executable, job_name="swarm")
    if spec.queue:
        opts["queue"] = spec.queue
    if spec.account:
        opts["account"] = spec.account
    return opts


def job_script(spec: ClusterSpec, scheduler: str = "tcp://SCHEDULER:8786") -> str:
    """The batch script dask-jobqueue submits for one job of `spec`, without starting a
    scheduler or submitting anything (the real run fills in its scheduler's address)."""
    if not spec.kind:
        raise ClusterError("cluster.kind: a job script needs cluster.kind = \"slurm\" or \"pbs\"")
    import dask_jobqueue.pbs
    import dask_jobqueue.slurm

    job_cls = {"slurm": dask_jobqueue.slurm.SLURMJob, "pbs": dask_jobqueue.pbs.PBSJob}[spec.kind]
    return job_cls(scheduler=scheduler, name="swarm-0", **job_options(spec)).job_script()
