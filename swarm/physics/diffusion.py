"""How far thermal noise spreads a swimmer: the short-time diffusion of the centre of a rigid
three-bead rod (Kirkwood), the scale against which a design's bands are judged under noise."""

from __future__ import annotations

import numpy as np
from scipy.special import erf

from ..model import MOBILITY_SCALE


def centre_diffusion(l1, l2, kT: float, height=np.inf, order: int = 6):
    """The short-time diffusion coefficient (a^2/tau) of the centre of a rigid three-bead rod of
    spacings l1, l2: kT mu0 times the mean of its 3x3 mobility (swarm.model.mobility, with the
    wall's terms at `height`). In bulk at order 3 and equal spacings b it is Kirkwood's
    kT mu0 / 3 [1 + 5/(2b) - 17/(12 b^3)]. For a swimmer whose shape changes during its stroke an
    estimate of its diffusion over many strokes, not its measure (a noisy steady state gives that)."""
    from ..model import mobility

    M = mobility(np.asarray(l1, float), np.asarray(l2, float), order, height=height)
    return MOBILITY_SCALE * kT * M.mean(axis=(-2, -1))


def noise_spread(D, t):
    """The standard deviation sqrt(2 D t) of a displacement diffusing with D over a time t."""
    return np.sqrt(2.0 * np.asarray(D) * np.asarray(t))


def noise_share(band, sd):
    """The share of a Gaussian spread of standard deviation sd inside +- band around its mean
    (the best share noise alone leaves, the mean on the target)."""
    return erf(np.asarray(band) / (np.sqrt(2.0) * np.asarray(sd)))


def target_scale(band, sd, share: float) -> float:
    """How many times farther the target (and with it the band and the time) must be for
    `share` of a Gaussian spread to fit inside the band: the band grows with t, the noise as
    sqrt(t), so the factor is (z sd / band)^2 with z the two-sided quantile of `share`."""
    from scipy.special import erfinv

    z = np.sqrt(2.0) * erfinv(share)
    return float(max(1.0, (z * float(sd) / float(band)) ** 2))
