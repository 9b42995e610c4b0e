"""Learning the chamber's systematic parameters from tracked displacements: a Bayesian grid
posterior over the unknowns a scenario declares (control.unknowns).

Unknowns (each a prior normal(mean, sd)):
  gain      g, the coils' field gain (h played = g x h commanded): mean 1, sd the [uncertainty]
            field amplitude error (swarm.control.setup.gain_sd);
  height    delta, an offset of every member's centre height above the wall (a, the floor's
            height error): mean 0, sd [uncertainty] environment.height;
  magnetic  s_f, one factor on the magnetic moment of every bead of family f (a fabrication
            batch), one per targeted family: mean 1, sd [uncertainty] batch.m.
The pair forces are dipole forces h^2 m_i m_j plus the springs, so scaling every bead of a
family by s_f is playing the field at gain s_f: family f moves as under the effective gain
e_f = g s_f at height H + delta. The data tell e_f, not g and s_f apart: with both declared
their split comes from the priors alone (the planner uses e_f, which the data do tell).

Reference: the reference members (the first reference_members design members of each family)
are simulated without noise through every field actually commanded on a product grid of
reference axes (`Axes`): effective gains e_1..e_G = 1 + sd_e (-3 .. 3) (sd_e the gain's sd,
the batch sd, or sqrt of the sum of their squares with both) and height offsets delta_1..delta_D
= sd_h (-3 .. 3), those that keep every member's centre MIN_HEIGHT above the floor (the prior
truncated there; refused unless they reach one sd below the nominal floor), an axis of one
point (e = 1 or delta = 0) where nothing on it is unknown. Per family f and observation
interval k (from one observation to the next) they give the mean increment mu_fk(e, delta) of the
centre and the covariance R_f(e, delta) of the increments over the reference members,
interpolated bilinearly between the reference points.

Data: per family, the n_f members tracked at every observation so far; y_f (k values) the mean
of their increments, S_f the sample covariance of the increments (the members' spread, the
thermal noise and the tracking error in it). Likelihood of one family (a normal in its k
increments), the families independent given the unknowns:

    log L_f(e, delta) = -1/2 (y_f - mu_f)' E_f^-1 (y_f - mu_f) - 1/2 log det E0_f
    E0_f(e, delta) = S_f / n_f + R_f / n_ref + C / n_f + diag((1e-3 y_fk)^2)
    E_f(e, delta) = E0_f + diag(d_fk^2)
    posterior(g, delta, s_1..s_K) ~ prior(g) prior(delta) prod_f prior(s_f) L_f(g s_f, delta)

C is the tracking error's covariance of increments (2 sigma_track^2 on the diagonal,
-sigma_track^2 beside it: neighbouring increments share an observation), n_ref the reference
members (their mean's own sampling error), d_fk the interpolation's error and 1e-3 |y_fk| a
model floor (the noise-free reference's mean standing for the noisy mean). A displacement need
not be smooth in e or delta (a turning point crossing a member's collapse threshold makes a kink
or a step), so d_fk is, per reference axis, on the interval between two reference values half
the largest second difference of mu_fk along that axis around it (the larger of the two
neighbouring lines of the other axis), the two axes' errors added in quadrature (for a smooth mu
about 4 x the linear interpolation's error mu'' de^2 / 8; for a step J inside the interval about
J, which the interpolation may miss by J / 2). d widens the fit but stays out of the
determinant: it bounds a deterministic error of the reference, and there it would pull the
estimate toward wherever the reference happens to be smooth (a floor offset of +0.3 a read for
a true 0 with gain, height and magnetic declared and no error at all).

The posterior is evaluated on a product grid of FINE[number of unknowns] points per unknown
over the reference range (g, s_f: mean +- 3 sd; delta: the reference offsets' range; the
estimate cannot leave it), pairs (g, s_f) whose product leaves the reference gains excluded; the
likelihood of a family with a magnetic unknown is evaluated on a grid of e and read at g s_f by
linear interpolation of log L_f. Per unknown: the marginal mean is the estimate, the marginal's
2.5 % and 97.5 % quantiles the 95 % interval. The planner takes the posterior means of e_f and
delta."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..engine import simulate
from ..engine.noise import Noise, noisy_simulate
from ..errors import ScenarioError
from ..fields import Schedule
from ..population import Population
from ..scenario.schema import offset_seed

SPAN = 3.0  # the reference values span the prior mean +- SPAN prior sd
FINE = {1: 1201, 2: 121, 3: 61}  # points per unknown of the posterior grid, by the number of unknowns
MODEL_FLOOR = 1e-3  # relative model error of a predicted family mean
MIN_HEIGHT = 1.1  # a: the lowest reference centre height (the bead 0.1 a above the floor)
CHUNK = 4_000_000  # numbers per block of the likelihood's covariance matrices (memory)


def reference_count(axes: int, grid: int | None) -> int:
    """Reference values per reference axis: control.grid, else 13 on one axis, 7 on two."""
    return int(grid) if grid else (13 if axes <= 1 else 7)


def reference_gains(sd: float, count: int) -> np.ndarray:
    return 1.0 + sd * np.linspace(-SPAN, SPAN, count)


@dataclass(frozen=True)
class Prior:
    mean: float
    sd: float

    def grid(self, count: int) -> np.ndarray:
        return self.mean + self.sd * np.linspace(-SPAN, SPAN, count)

    def log(self, x: np.ndarray) -> np.ndarray:
        return -0.5 * ((x - self.mean) / self.sd) ** 2


@dataclass(frozen=True)
class Axes:
    """The reference points: effective gains (G,) x height offsets (D,) (a), gain major."""

    gains: np.ndarray
    heights: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.gains.size, self.heights.size

    def points(self) -> list[tuple[float, float]]:
        return [(float(e), float(d)) for e in self.gains for d in self.heights]

    def placed(self, pop: Population) -> Population:
        """`pop` once per reference point, in the order of points()."""
        at = [pop if not d else _raised(pop, d) for d in self.heights]
        return Population.concat(at * self.gains.size)

    def at(self, values: np.ndarray, e: np.ndarray, delta: float) -> np.ndarray:
        """values (G, D, ...) at effective gains e (n,) and offset delta: (n, ...), bilinear."""
        we, wd = interp_matrix(self.gains, np.atleast_1d(e)), interp_matrix(self.heights, np.array([delta]))[0]
        return np.einsum("na,b,ab...->n...", we, wd, values)


def build_axes(unknowns, priors: dict, grid: int | None, heights: np.ndarray) -> Axes:
    """The reference axes (module docstring), reference_count(axes, grid) values on each;
    heights: every member's centre height (a)."""
    count = reference_count(int("height" in unknowns) + int(bool({"gain", "magnetic"} & set(unknowns))), grid)
    sd = [priors[u].sd for u in ("gain", "magnetic") if u in unknowns]
    gains = reference_gains(float(np.hypot(*sd)) if len(sd) == 2 else sd[0], count) if sd else np.ones(1)
    offsets = np.zeros(1)
    if "height" in unknowns:
        offsets = priors["height"].grid(count)
        low = float(np.min(heights))
        offsets = offsets[low + offsets >= MIN_HEIGHT - 1e-12]
        if offsets.size < 3 or offsets[0] > -priors["height"].sd + 1e-12:
            raise ScenarioError(f"control.unknowns: 'height' on a floor at {low:g} a: the reference heights must reach "
                                f"one prior sd (uncertainty.environment.height, {priors['height'].sd:g} a) below it "
                                f"and keep every centre {MIN_HEIGHT:g} a above the floor; raise the floor or lower "
                                "its error")
    return Axes(gains, offsets)


def _raised(pop: Population, dh: float) -> Population:
    from ..addressing.stress import Case

    return Case("reference height", height=float(dh), where="uncertainty.environment.height").placed(pop)


@dataclass
class Estimate:
    value: float
    ci95: tuple[float, float]
    prior: Prior | None  # None: not learned (taken as its nominal value)
    observed: int  # members in the likelihood
    um_per_a: float | None = None  # a length (the height offset): also in um

    def to_json(self) -> dict:
        out = {"value": self.value, "ci95": list(self.ci95),
               "prior": {"mean": self.prior.mean if self.prior else self.value,
                         "sd": self.prior.sd if self.prior else 0.0}, "members": self.observed}
        if self.um_per_a is not None:
            out.update(value_um=self.value * self.um_per_a, ci95_um=[c * self.um_per_a for c in self.ci95])
        return out


@dataclass
class Estimates:
    """One posterior: per declared unknown its Estimate (magnetic: per family), and what the
    planner takes (each family's effective gain, the height offset)."""

    unknowns: dict  # {"gain": Estimate, "height": Estimate, "magnetic": {family: Estimate}}
    effective: np.ndarray  # (K,) posterior mean of e_f = g s_f
    height: float  # posterior mean of delta (0: not learned)

    @property
    def gain(self) -> Estimate:
        return self.unknowns["gain"]

    def to_json(self) -> dict:
        return {k: ({f: e.to_json() for f, e in v.items()} if isinstance(v, dict) else v.to_json())
                for k, v in self.unknowns.items()}


class Posterior:
    """The reference members at every reference point, carried through the rounds played."""

    def __init__(self, ref: Population, family: np.ndarray, names: list, unknowns, priors: dict, axes: Axes,
                 settings=None, tracking_error: float = 0.0, um_per_a: float = 1.0, noise: Noise | None = None):
        """ref: the reference members, family: their family indices (into names), unknowns:
        the declared ones (UNKNOWNS), priors: {unknown: Prior}, axes: the reference points,
        tracking_error: the tracker's sd in units of a, noise: the chamber's thermal noise, which
        the reference members play under (None: without)."""
        self.noise = noise
        self.ref, self.family, self.names = ref, np.asarray(family), list(names)
        self.k = len(self.names)
        self.unknowns = tuple(unknowns)
        self.priors, self.axes = {u: priors[u] for u in self.unknowns}, axes
        self.settings, self.track, self.um = settings, float(tracking_error), float(um_per_a)
        fine = FINE.get(len(self.unknowns), FINE[3])
        self.g = self.priors["gain"].grid(fine) if "gain" in self.unknowns else np.ones(1)
        self.s = self.priors["magnetic"].grid(fine) if "magnetic" in self.unknowns else np.ones(1)
        self.d = np.linspace(axes.heights[0], axes.heights[-1], fine) if "height" in self.unknowns else np.zeros(1)
        # the likelihood's effective gains: g itself, or a grid of e read at g s
        self.e = np.linspace(axes.gains[0], axes.gains[-1], 2 * fine + 1) if "magnetic" in self.unknowns else self.g
        self.lp = {u: (self.priors[u].log(x) if u in self.unknowns else np.zeros(1))
                   for u, x in (("gain", self.g), ("height", self.d), ("magnetic", self.s))}
        self.pop = axes.placed(ref)
        self.reset()

    def reset(self) -> "Posterior":
        """Back to the prior, the reference members at rest (a new experiment)."""
        self.x = self.pop.rest_positions()  # (P nref, 3)
        self.steps: list[np.ndarray] = []  # per observation interval: (P, nref) increments
        self.open = None  # the increment of the interval still open (fields played since the last observation)
        self.played = 0  # fields played so far (each one's noise seeded by its count)
        self.current = self._estimates(np.zeros((self.k, self.e.size, self.d.size)), 0)
        return self

    def play(self, pts, dbdt: float, clip) -> None:
        """Play one commanded field (turning points, dbdt, clip: a round, or a safe ramp) on the
        reference members at every reference point, one engine call; its increment adds to the
        observation interval still open (close() ends it)."""
        ne, nd = self.axes.shape
        fields = [Schedule(pts, dbdt, clip, periodic=False, gain=float(e)) for e in self.axes.gains]
        idx = np.repeat(np.arange(ne), nd * self.ref.size).astype(np.int32)
        t1 = float(fields[0].duration)  # the gain scales h and dh/dt alike: every ramp lasts as commanded
        samples = np.array([0.0, t1])
        if self.noise is None:
            tr = simulate(self.pop, fields, 0.0, t1, samples=samples, x0=self.x, field_index=idx,
                          settings=self.settings, progress=False, allow_unsafe=True)
        else:  # one stream per reference member, the same at every reference point (common random numbers)
            nz = self.noise
            tr = noisy_simulate(self.pop, fields, 0.0, t1, nz.kT, seed=offset_seed(nz.seed, self.played),
                                samples=samples, x0=self.x, field_index=idx, settings=self.settings,
                                streams=np.tile(np.arange(self.ref.size), ne * nd), steps_per_period=nz.steps_per_period,
                                max_motion=nz.max_motion, progress=False, allow_unsafe=True)
        self.played += 1
        self.x = np.asarray(tr.final_x)
        step = (self.x.mean(axis=1) - tr.x[0].mean(axis=1)).reshape(ne * nd, self.ref.size)
        self.open = step if self.open is None else self.open + step

    def close(self) -> None:
        """End the observation interval: its increment (the fields played since the last
        observation; none: zero) is the next of the likelihood's."""
        self.steps.append(np.zeros((self.axes.shape[0] * self.axes.shape[1], self.ref.size))
                          if self.open is None else self.open)
        self.open = None

    def update(self, positions: np.ndarray, family: np.ndarray) -> Estimates:
        """The posterior given every tracked member's centre at every observation so far
        (positions (n, k + 1), NaN where a track was lost; family (n,))."""
        k = len(self.steps)
        ne, nd = self.axes.shape
        logl = np.zeros((self.k, self.e.size, self.d.size))
        used = 0
        if not k:
            self.current = self._estimates(logl, 0)
            return self.current
        ref_all = np.stack(self.steps, axis=-1).reshape(ne, nd, self.ref.size, k)
        cov_t = self.track ** 2 * (2 * np.eye(k) - np.eye(k, k=1) - np.eye(k, k=-1))
        for f in range(self.k):
            full = (family == f) & np.all(np.isfinite(positions), axis=1)
            n = int(full.sum())
            if not n:
                continue
            used += n
            inc = np.diff(positions[full], axis=1)  # (n, k)
            y = inc.mean(axis=0)
            S = np.cov(inc.T, ddof=1).reshape(k, k) if n > 1 else np.zeros((k, k))
            ref = ref_all[:, :, self.family == f, :]  # (G, D, m, k)
            logl[f] = self._family(ref, y, (S + cov_t) / n)
        self.current = self._estimates(logl, used)
        return self.current

    def _family(self, ref: np.ndarray, y: np.ndarray, data_cov: np.ndarray) -> np.ndarray:
        """log L_f on the grid (e, d) (module docstring); ref (G, D, m, k)."""
        m, k = ref.shape[2], ref.shape[3]
        mean = ref.mean(axis=2)  # (G, D, k)
        dev = ref - mean[:, :, None, :]
        rcov = np.einsum("abmi,abmj->abij", dev, dev) / max(1, m - 1)  # (G, D, k, k)
        we, wd = interp_matrix(self.axes.gains, self.e), interp_matrix(self.axes.heights, self.d)
        gap2 = _lines(interpolation_error(self.axes.gains, mean, self.e) ** 2, self.axes.heights, self.d)  # along e
        gd = interpolation_error(self.axes.heights, np.moveaxis(mean, 1, 0), self.d) ** 2  # (Dfine, G, k) along d
        gap2 = gap2 + np.moveaxis(_lines(gd, self.axes.gains, self.e), 0, 1)
        mu = np.einsum("xa,yb,abk->xyk", we, wd, mean)  # (E, Dfine, k)
        rcov_d = np.einsum("yb,abij->ayij", wd, rcov)  # (G, Dfine, k, k)
        out = np.empty((self.e.size, self.d.size))
        rows = max(1, CHUNK // max(1, self.d.size * k * k))
        for lo in range(0, self.e.size, rows):
            sl = slice(lo, lo + rows)
            R = np.tensordot(we[sl], rcov_d, axes=(1, 0))  # (e, Dfine, k, k)
            E0 = data_cov + R / m + np.einsum("i,ij->ij", (MODEL_FLOOR * y) ** 2 + 1e-12, np.eye(k))
            E = E0 + np.einsum("xyi,ij->xyij", gap2[sl], np.eye(k))
            r = y - mu[sl]
            _, logdet = np.linalg.slogdet(E0)
            out[sl] = -0.5 * np.einsum("xyi,xyi->xy", r, np.linalg.solve(E, r[..., None])[..., 0]) - 0.5 * logdet
        return out

    def _estimates(self, logl: np.ndarray, used: int) -> Estimates:
        """The marginals of the posterior (module docstring) given log L_f on (e, d) per family."""
        lp_g, lp_d, lp_s = self.lp["gain"], self.lp["height"], self.lp["magnetic"]
        base = lp_g[:, None] + lp_d[None, :]  # (g, d)
        # per family A_f(g, d, s) = log prior(s) + log L_f(g s, d)
        A = [self._at_products(logl[f]) + lp_s[None, None, :] for f in range(self.k)]
        M = [_lse(a, axis=2) for a in A]  # s_f marginalised: (g, d)
        logp = base + sum(M)
        others = [base + sum(M[j] for j in range(self.k) if j != f) for f in range(self.k)]
        out: dict = {}
        prod = self.g[:, None, None] * self.s[None, None, :]
        effective = np.empty(self.k)
        mag = {}
        for f in range(self.k):
            joint = others[f][:, :, None] + A[f]  # (g, d, s): every other family marginalised
            w = np.exp(joint - joint.max())
            effective[f] = float(np.sum(w * prod) / np.sum(w))
            if "magnetic" in self.unknowns:
                mag[self.names[f]] = self._estimate(self.s, _lse(joint, axis=(0, 1)), "magnetic", used)
        gain_lp = _lse(logp, axis=1)
        out["gain"] = self._estimate(self.g, gain_lp, "gain", used) if "gain" in self.unknowns else \
            Estimate(1.0, (1.0, 1.0), None, 0)
        height = 0.0
        if "height" in self.unknowns:
            out["height"] = self._estimate(self.d, _lse(logp, axis=0), "height", used, self.um)
            height = out["height"].value
        if mag:
            out["magnetic"] = mag
        return Estimates(out, effective, height)

    def _estimate(self, grid, logp, name, used, um=None) -> Estimate:
        w = np.exp(logp - logp.max())
        return Estimate(float(np.sum(w * grid) / np.sum(w)), _quantiles(grid, logp), self.priors[name], used, um)

    def _at_products(self, logl: np.ndarray) -> np.ndarray:
        """log L_f (e, d) read at e = g s: (g, d, s); -inf where g s leaves the reference gains."""
        if "magnetic" not in self.unknowns:
            return logl[:, :, None]
        gs = self.g[:, None] * self.s[None, :]  # (g, s)
        t = (gs - self.e[0]) / (self.e[1] - self.e[0])
        inside = (t >= -1e-9) & (t <= self.e.size - 1 + 1e-9)
        i = np.clip(np.floor(t).astype(int), 0, self.e.size - 2)
        w = np.clip(t - i, 0.0, 1.0)
        v = (1 - w)[..., None] * logl[i] + w[..., None] * logl[i + 1]  # (g, s, d)
        v = np.where(inside[..., None], v, -np.inf)
        return np.moveaxis(v, 2, 1)


def _lse(a: np.ndarray, axis) -> np.ndarray:
    m = np.max(a, axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        return np.squeeze(np.log(np.sum(np.exp(a - m), axis=axis, keepdims=True)) + m, axis=axis)


def interp_matrix(x: np.ndarray, at: np.ndarray) -> np.ndarray:
    """(len(at), len(x)) linear interpolation weights (clamped at the ends; one point: 1)."""
    out = np.zeros((at.size, x.size))
    if x.size == 1:
        out[:] = 1.0
        return out
    w, i = _weights(x, at)
    rows = np.arange(at.size)
    out[rows, i] = 1 - w
    out[rows, i + 1] += w
    return out


def _weights(x: np.ndarray, at: np.ndarray):
    """Linear interpolation weights: (w, i) with value = (1 - w) v[i] + w v[i + 1]."""
    i = np.clip(np.searchsorted(x, at, side="right") - 1, 0, x.size - 2)
    return np.clip((at - x[i]) / (x[i + 1] - x[i]), 0.0, 1.0), i


def _lines(values: np.ndarray, x: np.ndarray, at: np.ndarray) -> np.ndarray:
    """values (F, n, ...) on n lines at x read at `at` (F, len(at), ...): the larger of the two
    lines around each point (one line: itself)."""
    if x.size == 1:
        return np.repeat(values, at.size, axis=1)
    _, i = _weights(x, at)
    return np.maximum(values[:, i], values[:, i + 1])


def interpolation_error(x: np.ndarray, y: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The bound d of the module docstring along axis 0 of y (n, ...) at the points `at`
    (len(at), ...): per interval of x, half the largest |second difference| of y at its two
    ends and their neighbours; 0 on an axis of one point."""
    if x.size < 3:
        return np.zeros((at.size, *y.shape[1:]))
    d2 = np.zeros_like(y)
    d2[1:-1] = np.abs(y[2:] - 2 * y[1:-1] + y[:-2])
    d2[0], d2[-1] = d2[1], d2[-2]
    pad = np.concatenate([d2[:1], d2, d2[-1:]])
    per = 0.5 * np.max([pad[:-3], pad[1:-2], pad[2:-1], pad[3:]], axis=0)  # interval i: x[i-1] .. x[i+2]
    i = np.clip(np.searchsorted(x, at, side="right") - 1, 0, x.size - 2)
    return per[i]


def _quantiles(grid: np.ndarray, logp: np.ndarray) -> tuple[float, float]:
    if grid.size == 1:
        return float(grid[0]), float(grid[0])
    w = np.exp(logp - logp.max())
    cdf = np.cumsum(w)
    cdf = (cdf - 0.5 * w) / cdf[-1]  # the mass of each point centred on it
    return float(np.interp(0.025, cdf, grid)), float(np.interp(0.975, cdf, grid))
