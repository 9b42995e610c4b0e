"""The cluster of one command: from --cluster / --resume and the scenario's [cluster]
section to an executor (None: local threads), its part folder, and what it says on stderr."""

from __future__ import annotations

import contextlib
import sys

from ..errors import ClusterError, ScenarioError
from .parts import parts_folder
from .spec import ClusterSpec

DEFAULT_OUT = "out"


def cluster_spec(sc, address: str | None = None) -> ClusterSpec | None:
    """The scenario's [cluster] section with --cluster applied; None: run locally."""
    spec = sc.sections.get("cluster") if sc is not None else None
    if address is not None:
        spec = (spec or ClusterSpec()).with_address(address)
    if spec is None or (spec.address is None and spec.kind is None):
        return None
    return spec


@contextlib.contextmanager
def execution(sc, address: str | None = None, out_dir=None, resume: bool = False, name: str | None = None,
              log=None, argv: list | None = None):
    """Yield the executor of a command (None when it runs locally) and make it the default
    of every engine batch inside the block. A distributed run keeps each finished chunk in
    OUT/NAME.parts/ (OUT: out_dir, default out); `resume` reuses the matching ones. `argv`:
    the arguments of the `swarm` command that runs it (None from the library), for the
    command that resumes it; the command line keeps Dask quiet to its end."""
    from ..engine import executing

    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    spec = cluster_spec(sc, address)
    if spec is None:
        if resume:
            raise ScenarioError("--resume: needs a cluster (--cluster ADDRESS or local:N, or a [cluster] section); "
                                "only distributed runs keep their finished chunks")
        yield None
        return
    from .connect import quiet_dask
    from .executor import SchedulerLost, executor

    name = name or sc.name
    from ..outputs.io import check_folder

    folder = parts_folder(out_dir or DEFAULT_OUT, name)
    check_folder(folder)  # before any work: a file where the folder belongs is refused now
    with quiet_dask(restore=argv is None):  # the command line: quiet to the end
        ex = executor(spec, parts=folder, resume=resume)
        try:
            log(f"cluster: {spec.describe()}, {ex.workers()} worker thread(s), at most {ex.chunk} swimmers per "
                f"task; finished chunks kept in {folder}")
            with executing(ex):
                try:
                    yield ex
                except SchedulerLost as e:
                    kept = len(list(folder.glob("*.parquet"))) if folder.is_dir() else 0
                    again = resume_command(argv)
                    raise ClusterError(f"{e}; the {kept} finished chunk(s) are kept in {folder}"
                                       + (f"; resume with: {again}" if again else "")) from None
            log(f"cluster: {ex.submitted} chunk(s) computed, {ex.parts.reused} reused from {folder}"
                + (f", {ex.parts.damaged} damaged part(s) recomputed" if ex.parts.damaged else ""))
        finally:
            ex.close()


def resume_command(argv: list | None) -> str | None:
    """The command line that resumes the command of arguments `argv` (its own arguments plus
    --resume); None outside the command line (argv None)."""
    import shlex

    if argv is None:
        return None
    return shlex.join(["swarm", *argv, *([] if "--resume" in argv else ["--resume"])])
