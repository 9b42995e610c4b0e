"""How a swimmer's integration ended. The values are the ones the kernels write."""

from enum import IntEnum

import numpy as np


class Status(IntEnum):
    OK = 0
    MAX_STEPS = 1  # the step budget ran out
    STEP_UNDERFLOW = 2  # the step fell below dt_min (error control) or below the resolution of t
    NEWTON_FAILURE = 3  # the stage equations did not converge even for tiny steps
    LEFT_DOMAIN = 4  # every shrinking step still left the FENE domain
    NOT_PERIODIC = 5  # steady state: no periodic state within max_cycles
    NONFINITE = 6  # a non-finite number appeared where the integrator reported success
    NOT_POSITIVE = 7  # noisy run: the mobility was not positive definite (no noise amplitude B with B B^T = M)
    UNKNOWN_PHASE = 8  # the kernels' machine reached a phase its table does not declare (a defect of the kernels)

    @property
    def label(self) -> str:
        return self.name.lower().replace("_", " ")


def status_labels(codes) -> list[str]:
    """Names of an array of status codes, e.g. ['ok', 'not periodic']."""
    return [Status(int(c)).label for c in np.asarray(codes).ravel()]


def status_names(codes) -> np.ndarray:
    """Names of an array of status codes as an array of the same shape."""
    codes = np.asarray(codes)
    return np.array(status_labels(codes), dtype=object).reshape(codes.shape).astype(str)


def status_counts(codes) -> dict[str, int]:
    """How many swimmers ended in each status, only those that occur."""
    codes = np.asarray(codes).ravel()
    return {Status(int(c)).label: int(np.sum(codes == c)) for c in np.unique(codes)}


class FailedSwimmersWarning(UserWarning):
    """Some swimmers of a result did not finish ok: their numbers are NaN, their status says why."""


def warn_failed(codes, what: str, stacklevel: int = 3, noun: str = "swimmer"):
    """One FailedSwimmersWarning counting the swimmers (or other `noun`s) whose status is not ok,
    for the code that called the public run (`stacklevel` frames up from here). `what` names the
    numbers made NaN.
    Nothing when every swimmer is ok, or when the run was called from within swarm (a workflow
    reports the statuses its own way: summaries, tables, JSON)."""
    import sys

    codes = np.asarray(codes).ravel()
    bad = int(np.sum(codes != Status.OK))
    caller = sys._getframe(stacklevel - 1).f_globals.get("__name__", "")
    if not bad or caller == "swarm" or caller.startswith("swarm."):
        return
    import warnings

    counts = ", ".join(f"{k} {v}" for k, v in status_counts(codes[codes != Status.OK]).items())
    warnings.warn(FailedSwimmersWarning(
        f"{bad} of {codes.size} {noun}{'s' if codes.size != 1 else ''} did not finish ok ({counts}): "
        f"{what} NaN there; their status says which and why"), stacklevel=stacklevel)
