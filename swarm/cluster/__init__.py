"""Running the engine's batches on a Dask cluster.

`executor(target)` builds a DaskExecutor from a distributed.Client, a scheduler address
("tcp://host:8786"), "local:N" (N single-threaded worker processes here) or a ClusterSpec
(the [cluster] section, which can also start Slurm / PBS jobs through dask-jobqueue); pass
it as `executor=` to steady_state / simulate. Finished chunks can be kept as Parquet parts
(checkpoints) and reused by a resumed run. Results never depend on where they ran.

Dask is imported only when an executor is built (install swarm-swimmers[cluster])."""

from .parts import PartStore, chunk_key, parts_folder
from .spec import DEFAULT_CHUNK, ClusterSpec, parse_cluster


def executor(target, chunk=None, parts=None, resume=False):
    from .executor import executor as build

    return build(target, chunk=chunk, parts=parts, resume=resume)


executor.__doc__ = """A DaskExecutor from a Client, an address, "local:N" or a ClusterSpec; see
swarm.cluster.executor.executor."""

__all__ = ["DEFAULT_CHUNK", "ClusterSpec", "PartStore", "chunk_key", "executor", "parse_cluster", "parts_folder"]
