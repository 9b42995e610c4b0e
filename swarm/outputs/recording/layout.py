"""What goes into a recording and where: which swimmers and samples are logged, and the
lanes that place thousands of swimmers side by side in the 3-D view."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from ...groups import evenly

# Defaults for large swarms: at most this many swimmers (spread evenly over the groups,
# at least one per group while there are fewer groups than that, else one swimmer from each of
# this many groups spread evenly over them) and this many samples (every k-th sample, the last
# one kept).
DEFAULT_MAX_SWIMMERS = 1000
DEFAULT_MAX_SAMPLES = 1000

LANE_SPACING = 4.0  # bead diameter 2 plus a gap of 2, in units of a
COLUMN_MARGIN = 8.0  # gap between lane columns, in units of a
GROUP_GAP_ROWS = 2  # empty lanes above each group (room for its label)
ASPECT = 1.9  # aimed width / height of the lane grid (that of the 3-D view)


@dataclass
class Group:
    """One group of swimmers as recorded: its name, the entity-safe name, the population
    indices of all its swimmers and of those that are logged."""

    name: str
    key: str
    members: np.ndarray
    logged: np.ndarray


def entity_key(name: str, taken: set[str]) -> str:
    """A name usable as one entity-path part: letters, digits, '-' and '_' only, at most 48
    characters, unique."""
    key = re.sub(r"[^A-Za-z0-9_-]+", "_", str(name)[:200]).strip("_")[:48] or "group"
    base, n = key, 2
    while key in taken:
        key, n = f"{base}_{n}", n + 1
    taken.add(key)
    return key


def resolve_groups(groups, n: int) -> list[tuple[str, np.ndarray]]:
    """[(name, slice | index array)] -> [(name, population indices)]; None means one group."""
    if groups is None:
        return [("swimmers", np.arange(n))]
    out = []
    for name, sel in groups:
        idx = np.arange(n)[sel] if isinstance(sel, slice) else np.asarray(sel, dtype=int).ravel()
        if idx.size == 0:
            raise ValueError(f"groups: group {name!r} has no swimmers")
        if idx.min() < 0 or idx.max() >= n:
            raise ValueError(f"groups: group {name!r} indexes outside the population of {n} swimmers")
        out.append((str(name), idx))
    if not out:
        raise ValueError("groups: at least one group is needed")
    return out


def spread(idx: np.ndarray, m: int) -> np.ndarray:
    """m members of idx, evenly spaced, first and last included."""
    if m >= idx.size:
        return idx
    return idx[evenly(0, idx.size, m)]


def select_swimmers(groups: list[tuple[str, np.ndarray]], max_swimmers: int | None,
                    swimmers=None) -> list[Group]:
    """The logged subset of every group.

    `swimmers` (population indices) picks them explicitly; otherwise at most `max_swimmers`
    in all, shared among the groups in proportion to their size (at least one each) and
    spread evenly through each group; with more groups than `max_swimmers`, one swimmer of
    each of `max_swimmers` groups spread evenly over them (the others are counted, not drawn)."""
    taken: set[str] = set()
    sizes = np.array([idx.size for _, idx in groups])
    if swimmers is not None:
        want = np.asarray(swimmers, dtype=int).ravel()
        picks = [idx[np.isin(idx, want)] for _, idx in groups]
        if sum(p.size for p in picks) == 0:
            raise ValueError("swimmers: none of the requested swimmers is in a group")
    elif max_swimmers is None or sizes.sum() <= max_swimmers:
        picks = [idx for _, idx in groups]
    else:
        if max_swimmers < 1:
            raise ValueError(f"max_swimmers: must be at least 1, got {max_swimmers}")
        if max_swimmers < len(groups):
            quota = np.zeros(len(groups), dtype=int)
            quota[spread(np.arange(len(groups)), max_swimmers)] = 1
        else:
            quota = np.maximum(1, np.floor(max_swimmers * sizes / sizes.sum()).astype(int))
            while quota.sum() > max_swimmers:  # the minimum of one per group overshot
                quota[np.argmax(quota)] -= 1
        picks = [spread(idx, int(q)) if q else idx[:0] for (_, idx), q in zip(groups, quota)]
    return [Group(name, entity_key(name, taken), idx, pick) for (name, idx), pick in zip(groups, picks)]


def select_samples(n: int, max_samples: int | None, decimate: int | None) -> np.ndarray:
    """Indices of the logged samples: every `decimate`-th (default: the smallest stride that
    keeps at most `max_samples`), always including the last sample."""
    if n == 0:
        return np.zeros(0, dtype=int)
    if decimate is None:
        decimate = 1 if max_samples is None or n <= max_samples else math.ceil((n - 1) / max(max_samples - 1, 1))
    if int(decimate) != decimate or decimate < 1:
        raise ValueError(f"decimate: must be a whole number >= 1, got {decimate!r}")
    idx = np.arange(0, n, int(decimate))
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


def clean_positions(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Samples a failed swimmer never reached (non-finite, or left as zeros) are held at the
    last valid sample. Returns (positions, number of valid samples per swimmer)."""
    x = np.array(x, dtype=float)
    bad = ~np.all(np.isfinite(x), axis=2) | ~(np.diff(x, axis=2) > 0).all(axis=2)  # (T, N)
    valid = np.where(bad.any(axis=0), bad.argmax(axis=0), x.shape[0])
    for j in np.flatnonzero(valid < x.shape[0]):
        v = valid[j]
        x[v:, j] = x[v - 1, j] if v > 0 else 0.0
    return x, valid


@dataclass
class Lanes:
    """Offsets (per logged swimmer) that place the swimmers in a grid of lanes: lane_x moves a
    swimmer along the swimming axis (into its column, its middle bead starting at the
    column's origin), lane_y is the lane's height."""

    lane_x: np.ndarray
    lane_y: np.ndarray
    columns: int
    column_width: float
    group_label_y: list[float]
    label_x: float  # group labels sit in the empty lanes above each group, centred
    bounds: tuple[float, float, float, float]  # xmin, xmax, ymin, ymax of all beads


def lay_out(x: np.ndarray, group_sizes: list[int]) -> Lanes:
    """Lanes for the logged swimmers (x: (T, n, 3) positions, in group order)."""
    n = x.shape[1]
    shift = -x[0, :, 1]  # every lane starts with its middle bead at x = 0
    lo, hi = float(np.min(x[:, :, 0] + shift)) - 1.0, float(np.max(x[:, :, 2] + shift)) + 1.0
    width = hi - lo + COLUMN_MARGIN
    rows_needed = n + GROUP_GAP_ROWS * (len(group_sizes) - 1)
    cols = max(1, min(n, math.ceil(math.sqrt(ASPECT * rows_needed * LANE_SPACING / width) - 0.25)))
    # gaps between groups (room for the group's label) grow with the scene
    gap = max(GROUP_GAP_ROWS, math.ceil(0.1 * sum(math.ceil(s / cols) for s in group_sizes)))
    lane_x, lane_y, label_y = np.zeros(n), np.zeros(n), []
    row, k = 0, 0
    for size in group_sizes:
        label_y.append(-(row - gap + 0.25) * LANE_SPACING)  # rerun draws a point label below the point
        for j in range(size):
            lane_x[k] = (j % cols) * width + shift[k]
            lane_y[k] = -(row + j // cols) * LANE_SPACING
            k += 1
        row += math.ceil(size / cols) + gap
    bounds = (lo, lo + (cols - 1) * width + (hi - lo), float(lane_y.min()) - 1.0, max(label_y) + 1.0)
    return Lanes(lane_x, lane_y, cols, width, label_y, (bounds[0] + bounds[1]) / 2, bounds)
