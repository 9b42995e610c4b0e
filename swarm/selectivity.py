"""Selectivity: how much faster a swimmer (or group) moves under a waveform than every other.

One quantity, used by the addressing matrix (swarm design: "margin") and by the selective
co-design objective (swarm optimize: "contrast"). Matrices are oriented as the addressing
matrix: rows are swimmers (or groups) g, columns waveforms w.

    leak[g, w]   = max over the other rows h of others[h, w]      (0 with a single row)
    margin[g, w] = own[g, w] - leak[g, w]

With own = |V| and others = |V| (V the group-mean velocity) this is the design margin; with
own = the slowest member of g and others = the fastest member of every other group, the
robust margin; with own = V (signed: the swimmer must move forward) and others = |V|, the
diagonal margin[i, i] is the contrast of waveform i for swimmer i.
"""

from __future__ import annotations

import numpy as np


def leak(others, missing: float = 0.0) -> np.ndarray:
    """(..., G, W): the largest value of the other rows in each column. NaN entries (no
    periodic state) count as `missing` (0: as if still; nan: the leak is unknown)."""
    o = np.asarray(others, dtype=float)
    if not np.isnan(missing):
        o = np.where(np.isnan(o), missing, o)
    g = o.shape[-2]
    out = np.zeros_like(o)
    for i in range(g):
        rest = np.delete(o, i, axis=-2)
        if rest.shape[-2]:
            out[..., i, :] = rest.max(axis=-2)
    return out


def margin(own, others, missing: float = 0.0) -> np.ndarray:
    """(..., G, W): own[g, w] minus the leak of the other rows (see the module docstring)."""
    return np.asarray(own, dtype=float) - leak(others, missing)
