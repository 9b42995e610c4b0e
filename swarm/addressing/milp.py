"""scipy's mixed-integer solver (HiGHS) as the planners call it: with what the solver itself
prints kept off standard output. HiGHS writes some diagnostics from C straight to file
descriptor 1 (e.g. `HighsMipSolverData::transformNewIntegerFeasibleSolution tmpSolver.run();`),
which would land among a command's results (and break `--json`); inside `milp` they go to
standard error."""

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
def stdout_to_stderr():
    """Inside the block, file descriptor 1 writes to standard error (what C code prints there
    included); Python's sys.stdout is flushed before and after."""
    out, err = _fd(sys.stdout), _fd(sys.stderr)
    if out is None or err is None:
        yield
        return
    with _LOCK:
        sys.stdout.flush()
        saved = os.dup(out)
        try:
            os.dup2(err, out)
            yield
        finally:
            sys.stdout.flush()
            os.dup2(saved, out)
            os.close(saved)


def milp(*args, **kwargs):
    """scipy.optimize.milp with the solver's prints on standard error."""
    with stdout_to_stderr():
        return _milp(*args, **kwargs)
