"""Connecting to where the chunks run: a `distributed.Client` given by the caller, a
scheduler address, a LocalCluster of N worker processes ("local:N"), or a Slurm / PBS
cluster through dask-jobqueue. Every way in fails within seconds with a ClusterError
(exit 2 on the command line) when the scheduler cannot be reached, is no Dask scheduler
(an address is asked who it is, with a deadline, before a client connects), has no
workers, or its workers cannot import swarm.

Clusters swarm starts (local:N, slurm, pbs) talk TLS with a throwaway certificate
(distributed.security.Security.temporary()); a tls:// address uses the certificate files
of [cluster] security (or the Dask configuration); a plain tcp:// address of another host
is used with a warning that the link is unauthenticated."""

from __future__ import annotations

import contextlib
import ipaddress
import logging
import re
import sys
import threading
import warnings

from ..errors import ClusterError
from .spec import ClusterSpec, check_address
from .tls import read_security

CONNECT_TIMEOUT_S = 5.0  # reaching a scheduler
WORKER_TIMEOUT_S = 10.0  # a reached scheduler with no worker after this long is an error
CLOSE_TIMEOUT_S = 5.0  # closing a client
HANDSHAKE_GRACE_S = 2.0  # beyond the connect timeout, for the thread that asks to wind down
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
            with contextlib.suppress(Exception):  # a scheduler that is gone cannot be told goodbye
                self.client.close(timeout=CLOSE_TIMEOUT_S)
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
                                               dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL,
                                               protocol="tls://", security=temporary_security())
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
    return _address(distributed, spec.address, connect_timeout, worker_timeout, client_security(spec))


@contextlib.contextmanager
def quiet_dask(restore: bool = True):
    """Dask's own log lines (a lost connection, a closing cluster, a refused handshake) off
    stderr inside the block (and after it, with restore=False: a client whose scheduler is
    gone goes on logging while it winds down): swarm says what happened in one line."""
    _dask()  # its import sets the levels of its loggers: import it first
    names = ["distributed"] + [n for n in logging.root.manager.loggerDict if n.startswith("distributed.")]
    loggers = [logging.getLogger(n) for n in names]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels):
            if restore:
                lg.setLevel(level)


class UnauthenticatedLinkWarning(UserWarning):
    """A plain tcp:// link to a scheduler on another host."""


def temporary_security():
    """TLS with a throwaway self-signed certificate, for a cluster swarm starts itself."""
    from distributed.security import Security

    return Security.temporary()


def client_security(spec: ClusterSpec):
    """The Security of a client of spec.address: the [cluster] security files for tls://,
    else None (the Dask configuration's, which is empty unless it names certificates)."""
    from distributed.security import Security

    if spec.security is None:
        if not (spec.address or "").startswith("tls://"):
            return None
        sec = Security()  # the Dask configuration (distributed.comm.tls.*)
        if sec.tls_client_cert is None and sec.tls_ca_file is None:
            raise ClusterError(f"cluster: {spec.address} speaks TLS, and this client has no certificate: give "
                               "[cluster] security = {ca_file, cert, key} (or the Dask configuration's "
                               "distributed.comm.tls)")
        return sec

    ca, cert, key = read_security(spec.security, ClusterError)  # the checked contents, not the paths again
    return Security(tls_ca_file=ca, tls_client_cert=cert, tls_client_key=key, require_encryption=True)


def _host(address: str) -> str:
    m = re.match(r"^(?:[a-z]+://)?\[?([^\]/]*?)\]?(?::\d+)?$", address)
    return m.group(1) if m else address


def is_loopback(address: str) -> bool:
    host = _host(address)
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def warn_if_unauthenticated(address: str):
    if not address.startswith("tls://") and not is_loopback(address):
        warnings.warn(UnauthenticatedLinkWarning(
            f"cluster: the link to {address} is plain TCP, unauthenticated and unencrypted: whoever reaches that "
            "port can run code on its workers; use a tls:// scheduler with [cluster] security = "
            "{ca_file, cert, key}"), stacklevel=3)


def handshake(address: str, timeout: float, security=None) -> dict:
    """Open a comm to `address` within `timeout` s (retrying while it refuses) and ask the
    peer who it is, all within twice that (plus a grace for the asking thread); the peer's identity, or ClusterError naming the address
    for a peer that refuses, never answers, answers garbage or is not a Dask scheduler."""
    import asyncio

    from distributed.comm import connect as comm_connect

    args = security.get_connection_args("client") if security is not None else {}
    out = {}

    async def ask():
        comm = await comm_connect(address, timeout=timeout, **args)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    def run():
        try:
            out["identity"] = asyncio.run(asyncio.wait_for(ask(), 2 * timeout))  # connect, then the answer
        except BaseException as e:  # noqa: BLE001 - reported below as one line
            out["error"] = e

    with quiet_dask():  # the one-line error below says it
        th = threading.Thread(target=run, name="swarm-handshake", daemon=True)
        th.start()
        th.join(2 * timeout + HANDSHAKE_GRACE_S)
    where = f"cluster: cannot reach a Dask scheduler at {address} within {timeout:g} s"
    if "identity" not in out and "error" not in out:
        raise ClusterError(f"{where} (it does not answer)")
    e = out.get("error")
    if isinstance(e, (TimeoutError, asyncio.TimeoutError)):
        first = str(e).splitlines()[0] if str(e) else ""
        why = "no answer: is it a Dask scheduler's port?" if not first or "handshake" in first.lower() else first
        raise ClusterError(f"{where} ({why[:200]})")
    if isinstance(e, OSError):
        raise ClusterError(f"{where} ({(str(e).splitlines() or [type(e).__name__])[0][:200]})")
    if e is not None:
        raise ClusterError(f"{where} (it answered, but not as a Dask scheduler: {type(e).__name__}"
                           f"{': ' + str(e).splitlines()[0][:120] if str(e) else ''})")
    ident = out["identity"]
    if not isinstance(ident, dict) or ident.get("type") != "Scheduler":
        raise ClusterError(f"{where} (the peer there is not a Dask scheduler: {str(ident)[:80]})")
    return ident


def _address(distributed, address: str, connect_timeout: float, worker_timeout: float,
             security=None) -> Connection:
    warn_if_unauthenticated(address)
    handshake(address, connect_timeout, security)
    try:
        with quiet_dask():  # the one-line error below says it
            client = distributed.Client(address, timeout=connect_timeout, set_as_default=False, security=security)
    except (OSError, TimeoutError) as e:
        reason = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ClusterError(f"cluster: cannot reach a Dask scheduler at {address} within {connect_timeout:g} s "
                           f"({reason[:160]})") from None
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
    import os

    cluster = cluster_cls(**job_options(spec), security=temporary_security(), protocol="tls://",
                          shared_temp_directory=os.getcwd())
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
    if spec.directives:
        opts["job_extra_directives"] = list(spec.directives)
    return opts


def job_script(spec: ClusterSpec, scheduler: str = "tls://SCHEDULER:8786") -> str:
    """The batch script dask-jobqueue submits for one job of `spec`, without starting a
    scheduler or submitting anything (the real run fills in its scheduler's address)."""
    if not spec.kind:
        raise ClusterError("cluster.kind: a job script needs cluster.kind = \"slurm\" or \"pbs\"")
    import dask_jobqueue.pbs
    import dask_jobqueue.slurm

    from distributed.security import Security

    job_cls = {"slurm": dask_jobqueue.slurm.SLURMJob, "pbs": dask_jobqueue.pbs.PBSJob}[spec.kind]
    tls = Security(tls_ca_file="TMP/ca.pem", tls_worker_cert="TMP/worker.pem", tls_worker_key="TMP/worker.pem",
                   require_encryption=True)  # the run writes its throwaway certificate to TMP (its working folder)
    text = job_cls(scheduler=scheduler, name="swarm-0", security=tls, **job_options(spec)).job_script()
    check_script(text, spec)
    return text


_SAFE_LINE = re.compile(r"(#!.*|#(SBATCH|PBS) .*|\s*|.*\bdistributed\.cli\.dask_(spec|worker)\b.*|"
                        r"(export |set )?[A-Za-z_][A-Za-z0-9_]*=.*)")


def check_script(text: str, spec: ClusterSpec):
    """A last guard that no value of `spec` became a line of its own: every line of the
    script is a shebang, a scheduler directive, blank, or the worker command."""
    for i, line in enumerate(text.splitlines()):
        if not _SAFE_LINE.fullmatch(line):
            raise ClusterError(f"cluster: line {i + 1} of the {spec.kind} job script is not a directive or the "
                               f"worker command ({line[:80]!r}); check the [cluster] values")
