"""scipy's mixed-integer solver (HiGHS) as the planners call it: silent. scipy keeps the
solver's log off (`disp=False`), but HiGHS writes some diagnostics from C straight to file
descriptor 1 whatever its options (e.g. `HighsMipSolverData::transformNewIntegerFeasibleSolution
tmpSolver.run();`), which would land among a command's results (and break `--json`) or, sent to
standard error, read as an error; inside `milp` descriptor 1 writes to the null device. The
solver reports its outcome in its result (status, message), which the planners read."""

from __future__ import annotations

import contextlib
import os
import sys
import threading

from scipy.optimize import milp as _milp

_LOCK = threading.Lock()  # descriptor 1 is the process's: one redirection at a time


def _fd(stream) -> int | None:
    try:
        return stream.fileno()
    except (AttributeError, ValueError, OSError):  # no file descriptor (a captured or replaced stream)
        return None


@contextlib.contextmanager
def silenced_stdout():
    """Inside the block, file descriptor 1 writes to the null device (what C code prints there
    included); Python's sys.stdout is flushed before and after. Standard error is untouched."""
    out = _fd(sys.stdout)
    if out is None:
        yield
        return
    with _LOCK, open(os.devnull, "wb") as null:
        sys.stdout.flush()
        saved = os.dup(out)
        try:
            os.dup2(null.fileno(), out)
            yield
        finally:
            sys.stdout.flush()
            os.dup2(saved, out)
            os.close(saved)


def milp(*args, **kwargs):
    """scipy.optimize.milp with nothing of the solver's printed (its result says how it ended)."""
    kwargs["options"] = {**kwargs.get("options", {}), "disp": False}
    with silenced_stdout():
        return _milp(*args, **kwargs)
