"""Runs with thermal noise (kernels/langevin.py): noisy trajectories and the mean velocity of a
noisy swimmer over many field periods, with its standard error and effective diffusion.

Under noise there is no periodic orbit: `noisy_steady_state` integrates a headstart of whole
periods from the collapsed start, then `cycles` periods, and reports per swimmer the mean
velocity over those periods (mean displacement of the three beads' centre per period / P), its
standard error (the periods' spread / sqrt(cycles); periods are nearly independent when the
swimmer's shape relaxes within one, which tests/test_noise.py checks), and the effective
diffusion coefficient var(displacement per period) / (2 P). Each swimmer's noise is a
counter-based stream keyed by (seed, swimmer index, step): results never depend on threads,
chunks or cluster workers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field as dc_field

import numpy as np

from . import launch as engine
from .device import resolve_device
from .batch import _check_inputs, check_start, resolve_settings
from ..limits import BYTES_PER_SAMPLE, INT32_MAX, check_fits
from ..population import Population
from ..solve import Settings
from .. import frames
from ..status import Status, status_counts, warn_failed
from ..units import DEFAULT_UNITS, Units

#: the default number of noisy steps per field period (docs: explanation/noise.md, the weak convergence study)
STEPS_PER_PERIOD = 800
NEWTON_TOL = 1e-8  # the Newton correction still to come at the default step, relative to (x12, x23) (newton_tol)
NEWTON_FLOOR = 1e-14  # newton_tol's least: above float64's rounding of the state (2.2e-16 of it), which no iterate removes


@dataclass(frozen=True)
class Noise:
    """Thermal noise as a run plays it: the thermal energy kT (energy unit), the seed of the
    swimmers' noise streams, the noisy steps per field period (noise_step) and the largest
    deterministic motion of a substep relative to the shape (max_motion; 0: fixed steps)."""

    kT: float
    seed: int = 0
    steps_per_period: int = STEPS_PER_PERIOD
    max_motion: float = 0.0


@dataclass(repr=False, kw_only=True)
class NoisyTrajectory:
    """Noisy bead positions x (T, N, 3) at the times t (T,); per swimmer its status, final
    positions (N, 3) and the steps taken (refined substeps counted one by one); population:
    the designs run (None for one built by hand)."""

    t: np.ndarray
    x: np.ndarray
    status: np.ndarray
    final_x: np.ndarray
    steps: np.ndarray
    kT: float
    dt: float
    units: Units = dc_field(default=DEFAULT_UNITS)
    population: Population | None = None

    def __repr__(self) -> str:
        return (f"NoisyTrajectory({self.x.shape[1]} swimmers, {self.t.size} samples, kT = {self.kT:.3g}, "
                f"dt = {self.dt:.3g}, {status_counts(self.status)})")

    @property
    def centre(self) -> np.ndarray:
        """The mean of the three beads' positions (T, N)."""
        return self.x.mean(axis=2)

    def as_trajectory(self):
        """The noisy samples as a swarm.Trajectory (what the run's outputs read)."""
        from .batch import Trajectory

        return Trajectory(t=self.t, x=self.x, status=self.status, final_x=self.final_x, steps=self.steps,
                          units=self.units, population=self.population)

    def columns(self) -> dict[str, np.ndarray]:
        """Long format, one row per (sample, swimmer), as swarm.Trajectory.columns."""
        return self.as_trajectory().columns()

    def to_dataframe(self):
        """`columns()` as a pandas DataFrame (pandas: pip install 'swarm-swimmers[notebook]')."""
        return frames.dataframe(self.columns())


@dataclass(repr=False, kw_only=True)
class NoisySteadyState:
    """Per swimmer (arrays of N): the mean velocity over `cycles` periods (a / tau), its standard
    error, the effective diffusion coefficient (a^2 / tau), the status and final positions; NaN
    numbers where the status is not ok. population: the designs run (None for one built by hand)."""

    velocity: np.ndarray
    velocity_error: np.ndarray
    diffusion: np.ndarray
    displacements: np.ndarray  # (cycles, N): each period's displacement of the centre
    status: np.ndarray
    final_x: np.ndarray
    steps: np.ndarray
    period: float | np.ndarray
    cycles: int
    kT: float
    units: Units = dc_field(default=DEFAULT_UNITS)
    population: Population | None = None

    def __repr__(self) -> str:
        return (f"NoisySteadyState({self.velocity.size} swimmers, {self.cycles} cycles, kT = {self.kT:.3g}, "
                f"{status_counts(self.status)})")

    @property
    def velocity_um_s(self) -> np.ndarray:
        return self.units.velocity_um_s(self.velocity)

    def as_steady(self):
        """The result as a swarm.SteadyState (what the run's outputs read): the mean velocity, the
        mean displacement per period, the periods averaged over as its cycles; no Floquet
        multiplier (no periodic orbit under noise)."""
        from .batch import SteadyState

        n = self.velocity.size
        nan = np.full(n, np.nan)
        return SteadyState(velocity=self.velocity, displacement=self.velocity * self.period,
                           cycles=np.full(n, self.cycles, np.int32), status=self.status,
                           final_t=np.full(n, self.cycles * float(self.period)), final_x=self.final_x, steps=self.steps,
                           rhs_evals=self.steps, jac_evals=self.steps, accelerated=np.zeros(n, bool),
                           refined=np.zeros(n, np.int32), multiplier=nan, period=np.full(n, float(self.period)),
                           units=self.units, population=self.population)

    def columns(self) -> dict[str, np.ndarray]:
        """One row per swimmer: swimmer, (label,) design parameters, status and status_name,
        velocity, velocity_error and diffusion beside velocity_um_s, velocity_error_um_s and
        diffusion_um2_s, period, period_s and frequency_hz, cycles, kT, steps, final_x1..3."""
        n = self.velocity.size
        return {**frames.swimmer_columns(n, self.population), **frames.status_columns(self.status),
                "velocity": self.velocity, "velocity_um_s": self.velocity_um_s,
                "velocity_error": self.velocity_error,
                "velocity_error_um_s": self.units.velocity_um_s(self.velocity_error),
                "diffusion": self.diffusion, "diffusion_um2_s": self.diffusion_um2_s,
                **frames.period_columns(np.full(n, float(self.period)), self.units),
                "cycles": np.full(n, self.cycles), "kT": np.full(n, self.kT), "steps": self.steps,
                **frames.bead_columns("final_x", self.final_x, self.units)}

    def to_dataframe(self):
        """`columns()` as a pandas DataFrame (pandas: pip install 'swarm-swimmers[notebook]')."""
        return frames.dataframe(self.columns())

    @property
    def diffusion_um2_s(self) -> np.ndarray:
        """The effective diffusion coefficient in um^2 / s."""
        return self.units.diffusion_um2_s(self.diffusion)


def check_motion(max_motion) -> float:
    """max_motion as a float: 0 (fixed steps) or a share of the shape in (0, 1)."""
    if isinstance(max_motion, bool) or not isinstance(max_motion, (int, float, np.integer, np.floating)) \
            or not (max_motion == 0 or 0 < max_motion < 1):
        raise ValueError(f"max_motion: must be 0 (fixed steps) or a share of the shape in (0, 1), got {max_motion!r}")
    return float(max_motion)


def _check_noise(kT, seed, dt):
    if isinstance(kT, bool) or not isinstance(kT, (int, float, np.integer, np.floating)) or not np.isfinite(kT) \
            or kT < 0:
        raise ValueError(f"kT: must be a finite thermal energy >= 0 (in the energy unit), got {kT!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2**64:
        raise ValueError(f"seed: must be a whole number in [0, 2^64), got {seed!r}")
    if not (isinstance(dt, (int, float, np.integer, np.floating)) and np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt: must be a positive step, got {dt!r}")


def noise_step(fields, span: float, steps_per_period: int = STEPS_PER_PERIOD) -> float:
    """The fixed step of a noisy run over `span`: the fields' shortest stroke (swarm.fields.Field.stroke:
    a periodic waveform's period, a schedule's typical waveform) over `steps_per_period`, shortened so
    that the fields' one period (else the span) is a whole number of steps: a run of the same fields
    over whole periods takes the same steps whatever it samples and however many periods it runs;
    fields without a stroke: the span over steps_per_period."""
    strokes = [f.stroke for f in fields if f.stroke]
    base = (min(strokes) if strokes else span) / steps_per_period
    periods = {f.period for f in fields}
    whole = periods.pop() if len(periods) == 1 and None not in periods else span  # steps per period: whole
    return whole / max(1, math.ceil(whole / base - 1e-9))


def newton_tol(fields, span: float, dt: float) -> float:
    """Newton's tolerance on the correction still to come (relative to (x12, x23)) at the step dt:
    NEWTON_TOL at the default step (noise_step at STEPS_PER_PERIOD), where it is about a tenth of the
    trapezoidal step's own local error (docs/pages/explanation/laboratory.md), and shrinking as that
    error does, as dt^3, at smaller steps (never larger than NEWTON_TOL at larger ones, never smaller
    than NEWTON_FLOOR, where the corrections are rounding: below it Newton would never stop)."""
    return max(NEWTON_TOL * min(1.0, dt / noise_step(fields, span, STEPS_PER_PERIOD)) ** 3, NEWTON_FLOOR)


def _launch(population, fields, fidx, settings, t0, dt, sample_steps, kT, seed, x0, streams, progress, executor, desc,
            drift=True, max_motion=0.0):
    nsamples = sample_steps.size
    if nsamples > INT32_MAX:
        raise ValueError(f"samples: at most {INT32_MAX} per run, got {nsamples}")
    if sample_steps[-1] > INT32_MAX:
        raise ValueError(f"dt: the run takes {int(sample_steps[-1])} noisy steps, more than {INT32_MAX}; simulate a "
                         "shorter span or take fewer steps per period")
    check_fits(float(nsamples) * population.size * BYTES_PER_SAMPLE, f"{nsamples} samples of {population.size} "
               "swimmers", "fewer samples")
    collapsed = x0 is None
    x0 = np.zeros((population.size, 3)) if collapsed else check_start(population, x0)
    streams = np.arange(population.size, dtype=np.int64) if streams is None else _check_streams(streams, population.size)
    device = resolve_device(settings.device)
    tol = newton_tol([fields[i] for i in np.unique(fidx)], max(float(sample_steps[-1]), 1.0) * dt, dt)
    params = {"t0": float(t0), "dt": float(dt), "kT": float(kT), "drift": float(bool(drift)), "tol": tol,
              "motion": check_motion(max_motion),
              "seed": int(seed), "collapsed": int(collapsed), "sample_t": np.zeros(nsamples),
              "sample_steps": np.asarray(sample_steps, np.int32)}
    return engine.launch_sharded("langevin", population, fields, settings, params,
                                 {"field_index": fidx, "x0": x0, "stream": streams},
                                 device, progress, desc=desc, executor=executor)


def _check_streams(streams, n: int) -> np.ndarray:
    s = np.asarray(streams)
    if s.shape != (n,) or not np.issubdtype(s.dtype, np.integer) or (s.size and (s.min() < 0)):
        raise ValueError(f"streams: must be {n} whole numbers >= 0 (one noise stream per swimmer), got "
                         f"{'an array of shape ' + str(s.shape) if s.shape != (n,) else 'dtype ' + str(s.dtype)}")
    return s.astype(np.int64)


def _sample_times(samples, t0: float, t1: float) -> np.ndarray:
    if isinstance(samples, (int, np.integer)) and not isinstance(samples, bool):
        if samples < 2:
            raise ValueError(f"samples: must be a whole number >= 2, got {samples!r}")
        return np.linspace(t0, t1, int(samples))
    try:
        ts = np.asarray(samples, float).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"samples: must be a whole number >= 2 or an array of times, got {samples!r}") from None
    tol = 1e-9 * max(1.0, abs(t0), abs(t1))
    if ts.size < 1 or not np.all(np.isfinite(ts)) or np.any(np.diff(ts) < 0) or ts[0] < t0 - tol or ts[-1] > t1 + tol:
        raise ValueError(f"samples: the sample times must be finite, non-decreasing and within [t0, t1] = [{t0:g}, "
                         f"{t1:g}]")
    return ts


def noisy_simulate(population: Population, field, t0: float, t1: float, kT: float, seed: int = 0, dt: float | None = None,
                   samples=201, x0=None, settings: Settings | None = None, *, field_index=None, streams=None,
                   steps_per_period: int = STEPS_PER_PERIOD, progress: bool | None = None, allow_unsafe: bool = False,
                   units: Units = DEFAULT_UNITS, executor=None, thermal_drift: bool = True, max_motion: float = 0.0,
                   **overrides) -> NoisyTrajectory:
    """Noisy trajectories from t0 to t1 at thermal energy kT (units.kT(temperature)). samples: a
    count of evenly spaced times, or an array of times; each is taken at the step nearest to it
    (the trajectory's `t` says when). dt: the noisy step (default noise_step: the fields' shortest
    stroke over `steps_per_period`), shortened so that [t0, t1] is a whole number of steps. x0 as
    for simulate (None: collapsed at t0). streams: the index each swimmer's noise is keyed by
    (default: its index in the run; give one member's copies one stream for common random numbers).
    thermal_drift=False leaves out the drift kT div M, which no physical run may (the check that
    the Boltzmann distribution needs it). max_motion: above 0, a step whose deterministic motion
    would exceed that share of the shape is taken as 2, 4, ... substeps of the same Brownian path
    (refined where the swimmer moves fast: its collapses); 0, the default, fixed steps."""
    settings = resolve_settings(settings, overrides)
    fields, fidx = _check_inputs(population, field, field_index, allow_unsafe)
    t0, t1 = float(t0), float(t1)
    if not (np.isfinite(t0) and np.isfinite(t1)) or t1 <= t0:
        raise ValueError(f"t1: must be finite and > t0, got t0 = {t0!r}, t1 = {t1!r}")
    ts = _sample_times(samples, t0, t1)
    span = t1 - t0
    if dt is None:
        dt = noise_step([fields[i] for i in np.unique(fidx)], span, steps_per_period)
    _check_noise(kT, seed, dt)
    dt = span / max(1, math.ceil(span / dt - 1e-9))
    steps = np.clip(np.rint((ts - t0) / dt), 0, None)
    if steps[-1] > INT32_MAX:
        raise ValueError(f"dt: the run takes {int(steps[-1])} noisy steps, more than {INT32_MAX}; simulate a shorter "
                         "span or take fewer steps per period")
    steps = steps.astype(np.int64)
    r = _launch(population, fields, fidx, settings, t0, dt, steps, kT, seed, x0, streams, progress,
                executor, "noisy simulate", thermal_drift, max_motion)
    warn_failed(r["status"], "samples after the failure are")
    return NoisyTrajectory(t=t0 + dt * steps, x=r["x"], status=r["status"],
                           final_x=r["final_x"], steps=r["steps"], kT=float(kT), dt=float(dt), units=units,
                           population=population)


def noisy_steady_state(population: Population, field, kT: float, cycles: int = 40, seed: int = 0,
                       steps_per_period: int = STEPS_PER_PERIOD, headstart: int = 3, settings: Settings | None = None,
                       *, field_index=None, progress: bool | None = None, allow_unsafe: bool = False,
                       units: Units = DEFAULT_UNITS, executor=None, max_motion: float = 0.0,
                       **overrides) -> NoisySteadyState:
    """The mean velocity of each noisy swimmer over `cycles` field periods after `headstart`
    whole periods from the collapsed start at t = -headstart P, with its standard error and the
    effective diffusion coefficient (module docstring). One periodic field for all swimmers;
    max_motion as for noisy_simulate."""
    settings = resolve_settings(settings, overrides)
    fields, fidx = _check_inputs(population, field, field_index, allow_unsafe)
    periods = {float(fields[i].period) for i in np.unique(fidx)}
    if len(periods) != 1 or not next(iter(periods)) > 0:
        raise ValueError("field: a noisy steady state needs one periodic field for all its swimmers")
    for name, v, lo in (("cycles", cycles, 2), ("steps_per_period", steps_per_period, 1), ("headstart", headstart, 0)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise ValueError(f"{name}: must be a whole number >= {lo}, got {v!r}")
    P = periods.pop()
    dt = P / steps_per_period
    _check_noise(kT, seed, dt)
    r = _launch(population, fields, fidx, settings, -headstart * P, dt,
                steps_per_period * np.arange(headstart + cycles + 1, dtype=np.int64), kT, seed, None, None, progress,
                executor, "noisy steady state", max_motion=max_motion)
    centre = r["x"][headstart:].mean(axis=2)  # (cycles + 1, N), at the periods' starts
    disp = np.diff(centre, axis=0)
    ok = r["status"] == int(Status.OK)
    with np.errstate(invalid="ignore"):
        v = np.where(ok, disp.mean(axis=0) / P, np.nan)
        se = np.where(ok, disp.std(axis=0, ddof=1) / np.sqrt(cycles) / P, np.nan)
        D = np.where(ok, disp.var(axis=0, ddof=1) / (2 * P), np.nan)
    warn_failed(r["status"], "velocity, its error and the diffusion are")
    return NoisySteadyState(velocity=v, velocity_error=se, diffusion=D, displacements=disp, status=r["status"],
                            final_x=r["final_x"], steps=r["steps"], period=P, cycles=int(cycles), kT=float(kT),
                            units=units, population=population)
