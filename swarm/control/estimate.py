"""Learning the field gain from tracked displacements: a Bayesian grid posterior.

Unknown: the gain g of the coils (h played = g x h commanded), prior normal(1, sigma) with
sigma the [uncertainty] field amplitude error. Reference members (a few of each family's
design members) are simulated without noise through every round actually played, at each
of G reference gains g_1..g_G = 1 + sigma (-3 .. 3); they give mu_f(g), the mean cumulative
displacement of family f since the start, and v_f(g), its variance over the reference
members, both cubic splines in g between the reference gains.

Observation after a round: per family f, the mean y_f of the cumulative displacement of the
n_f members tracked at the start and now, and its sample variance s_f^2 (which holds the
members' spread, the thermal noise and the tracking error). Likelihood (families independent):

    log L(g) = - sum_f (y_f - mu_f(g))^2 / (2 e_f^2(g)),
    e_f^2(g) = s_f^2 / n_f + v_f(g) / n_ref + 2 sigma_track^2 / n_f + (1e-3 |y_f|)^2

(the reference's own sampling error of the family mean, the tracking error of a start and an
end, and a model floor of 0.1 % for the spline and the mean of the noise-free reference
standing for the noisy mean). The posterior on a fine grid over [1 - 3 sigma, 1 + 3 sigma]
(the estimate cannot leave it): its mean is the estimate, its 2.5 % and 97.5 % quantiles the
95 % interval."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from ..addressing.library import Library
from ..engine import simulate
from ..fields import Schedule
from ..population import Population

SPAN = 3.0  # the reference gains span the prior mean +- SPAN prior sd
FINE = 1201  # points of the posterior grid
MODEL_FLOOR = 1e-3  # relative model error of a predicted family mean


def reference_gains(sd: float, count: int) -> np.ndarray:
    return 1.0 + sd * np.linspace(-SPAN, SPAN, count)


@dataclass
class Estimate:
    value: float
    ci95: tuple[float, float]
    prior_sd: float
    observed: int  # members in the likelihood

    def to_json(self) -> dict:
        return {"value": self.value, "ci95": list(self.ci95), "prior": {"mean": 1.0, "sd": self.prior_sd},
                "members": self.observed}


class GainPosterior:
    """The reference members at every reference gain, carried through the rounds played."""

    def __init__(self, ref: Population, family: np.ndarray, k: int, lib: Library, sd: float, count: int,
                 settings=None, tracking_error: float = 0.0):
        self.ref, self.family, self.k, self.lib, self.sd = ref, np.asarray(family), k, lib, float(sd)
        self.gains = reference_gains(sd, count)
        self.settings, self.track = settings, float(tracking_error)
        self.fine = np.linspace(self.gains[0], self.gains[-1], FINE)
        self.log_prior = -0.5 * ((self.fine - 1.0) / self.sd) ** 2
        self.reset()

    def reset(self) -> "GainPosterior":
        """Back to the prior, the reference members at rest (a new experiment)."""
        self.x = np.tile(self.ref.rest_positions(), (self.gains.size, 1))  # (G nref, 3)
        self.cum = np.zeros((self.gains.size, self.ref.size))
        self.current = Estimate(1.0, _quantiles(self.fine, self.log_prior), self.sd, 0)
        return self

    def advance(self, played: list) -> None:
        """Play the fields commanded since the last observation (each (turning points, dbdt,
        clip): a round, or a safe ramp) on the reference members at every reference gain, one
        engine call per field."""
        for pts, dbdt, clip in played:
            fields = [Schedule(pts, dbdt, clip, periodic=False, gain=g) for g in self.gains]
            pop = Population.concat([self.ref] * self.gains.size)
            idx = np.repeat(np.arange(self.gains.size), self.ref.size).astype(np.int32)
            t1 = float(fields[0].duration)  # the gain scales h and dh/dt alike: every ramp lasts as commanded
            tr = simulate(pop, fields, 0.0, t1, samples=np.array([0.0, t1]), x0=self.x, field_index=idx,
                          settings=self.settings, progress=False, allow_unsafe=True)
            self.x = np.asarray(tr.final_x)
            self.cum += (self.x.mean(axis=1) - tr.x[0].mean(axis=1)).reshape(self.cum.shape)

    def update(self, displacement: np.ndarray, family: np.ndarray) -> Estimate:
        """The posterior given every tracked member's cumulative displacement (NaN: unknown)."""
        logp = self.log_prior.copy()
        n_used = 0
        for f in range(self.k):
            d = displacement[(family == f) & np.isfinite(displacement)]
            if not d.size:
                continue
            n_used += d.size
            ref = self.cum[:, self.family == f]
            mu = CubicSpline(self.gains, ref.mean(axis=1))(self.fine)
            v = np.maximum(CubicSpline(self.gains, ref.var(axis=1))(self.fine), 0.0)
            y = float(d.mean())
            s2 = float(d.var(ddof=1)) if d.size > 1 else 0.0
            e2 = s2 / d.size + v / ref.shape[1] + 2 * self.track ** 2 / d.size + (MODEL_FLOOR * abs(y)) ** 2 + 1e-12
            logp += -0.5 * (y - mu) ** 2 / e2
        w = np.exp(logp - logp.max())
        value = float(np.sum(w * self.fine) / np.sum(w))
        self.current = Estimate(value, _quantiles(self.fine, logp), self.sd, n_used)
        return self.current


def _quantiles(grid: np.ndarray, logp: np.ndarray) -> tuple[float, float]:
    w = np.exp(logp - logp.max())
    cdf = np.cumsum(w)
    cdf = (cdf - 0.5 * w) / cdf[-1]  # the mass of each point centred on it
    return float(np.interp(0.025, cdf, grid)), float(np.interp(0.975, cdf, grid))
