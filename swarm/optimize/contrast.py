"""The selective co-design objective: K swimmer designs and K waveforms optimized together
so that waveform i moves swimmer i and leaves the other swimmers still.

Addressing matrix: V[i, j] is the steady-state velocity of swimmer j under waveform i
(rows: waveforms, columns: swimmers). The contrast of waveform i is how much faster its own
swimmer moves forward than the fastest other swimmer moves in either direction, and the
score of the whole set is the worst of them:

    contrast_i = V[i, i] - max_{j != i} |V[i, j]|,        score = min_i contrast_i

A score s > 0 means: under every waveform, its swimmer advances at least s faster than any
other swimmer drifts. The paper's hand-made pair (SPEC section 9: A under triangle(1.02,
0.55), B under triangle(0.9, 0.45), dbdt = 0.59) has V = [[0.4827, -0.0135], [0.0039,
0.4705]] and scores min(0.4827 - 0.0135, 0.4705 - 0.0039) = 0.4666.

The contrast is the selectivity margin of swarm.selectivity (the quantity swarm design
reports per group) with the swimmer's own velocity signed: contrast_i = margin[i, i] of
V transposed (V keeps its waveform-row layout here: it is the `matrix` of the JSON output).
"""

from __future__ import annotations

import numpy as np

from ..selectivity import margin


def contrast_scores(V) -> np.ndarray:
    """Per-waveform contrasts V[..., i, i] - max_{j != i} |V[..., i, j]| of matrices (..., K, K).

    For K = 1 the contrast is the velocity itself (there is no other swimmer)."""
    V = np.asarray(V, dtype=float)
    k = V.shape[-1]
    if V.shape[-2] != k:
        raise ValueError(f"addressing matrix: expected square (..., K, K), got shape {V.shape}")
    by_swimmer = np.swapaxes(V, -1, -2)  # rows swimmers, columns waveforms: the orientation of swarm.selectivity
    m = margin(by_swimmer, np.abs(by_swimmer), missing=np.nan)  # signed own velocity: forward only
    return np.diagonal(m, axis1=-2, axis2=-1).copy()


def contrast_score(V) -> np.ndarray | float:
    """The selectivity score min_i (V[i, i] - max_{j != i} |V[i, j]|) of one matrix (K, K)
    or of a stack of them (..., K, K)."""
    s = contrast_scores(V).min(axis=-1)
    return float(s) if np.ndim(s) == 0 else s


def pair_layout(k: int) -> tuple[np.ndarray, np.ndarray]:
    """For one candidate: (swimmer index j, waveform index i) of each of its K * K runs,
    row-major over (i, j), so that velocities reshape to V[i, j]."""
    i, j = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    return j.ravel(), i.ravel()
