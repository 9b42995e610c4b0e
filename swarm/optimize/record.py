"""The history of an optimization besides the scenario file: one row per generation, as a
table (CSV); its recording is swarm.outputs.recording.optimize."""

from __future__ import annotations


import numpy as np

from ..outputs.tables import write_csv


def history_table(result) -> tuple[list[str], list[list]]:
    """Header and rows of the history: generation, evaluations, best, generation_best, mean,
    sigma, feasible, then the best parameter values so far (physical units)."""
    labels = result.spec.space.labels()
    header = ["generation", "evaluations", "best", "generation_best", "mean", "sigma", "feasible", *labels]
    rows = []
    for r in result.records:
        rows.append([r.generation, r.evaluations, float(r.best), float(r.generation_best), float(r.mean),
                     float(r.sigma), float(r.feasible), *(r.best_params[k] for k in labels)])
    return header, rows


def write_history(path, result):
    """The history table as CSV, written atomically; returns the path."""
    write_csv(path, *history_table(result))
    return path


def read_history(path) -> dict[str, np.ndarray]:
    """A history CSV back as columns."""
    with open(path) as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {h: data[:, i] for i, h in enumerate(header)}
