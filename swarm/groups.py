"""Swimmer groups (consecutive swimmers of a population under one name) and their subsets.

A scenario's [[swimmers]] tables are groups; a recording draws an evenly spread subset of
each, the designer searches segment orders on a few swimmers of each, and per-group
results are means over the swimmers that finished ok. All of that is here, once."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .status import Status


@dataclass(frozen=True)
class Group:
    """A named group of swimmers: population[start:stop]."""

    name: str
    start: int
    stop: int

    @property
    def slice(self) -> slice:
        return slice(self.start, self.stop)

    @property
    def count(self) -> int:
        return self.stop - self.start


def named_slices(groups: list[Group]) -> list[tuple[str, slice]]:
    """[(name, slice)] as the engine-level functions take groups."""
    return [(g.name, g.slice) for g in groups]


def evenly(start: int, stop: int, m: int) -> np.ndarray:
    """At most m indices from start to stop - 1, evenly spaced, first and last included."""
    return np.unique(np.round(np.linspace(start, stop - 1, min(m, stop - start))).astype(int))


def per_group(slices: list[slice], m: int) -> np.ndarray:
    """At most `m` evenly spread swimmer indices of every group (given as slices)."""
    return np.concatenate([evenly(sl.start, sl.stop, m) for sl in slices])


def proportional(groups: list[Group], limit: int) -> np.ndarray:
    """At most about `limit` swimmer indices in all, each group's share in proportion to its
    size (at least one per group), evenly spread over it; every swimmer if they fit."""
    total = sum(g.count for g in groups)
    if total <= limit:
        return np.arange(total)
    return np.concatenate([evenly(g.start, g.stop, max(1, int(round(limit * g.count / total)))) for g in groups])


def regroup(groups: list[Group], idx: np.ndarray) -> list[Group]:
    """The groups of the sub-population population[idx] (idx sorted): empty ones dropped."""
    out, start = [], 0
    for g in groups:
        n = int(np.sum((idx >= g.start) & (idx < g.stop)))
        if n:
            out.append(Group(g.name, start, start + n))
            start += n
    return out


def group_means(values: np.ndarray, status: np.ndarray, slices: list[slice]) -> np.ndarray:
    """Per group mean over the swimmers that finished ok (NaN where none did)."""
    out = np.full(len(slices), np.nan)
    for g, sl in enumerate(slices):
        ok = status[sl] == Status.OK
        if ok.any():
            out[g] = values[sl][ok].mean()
    return out
