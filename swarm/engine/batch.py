"""The two runs of the engine: `simulate` (trajectories over [t0, t1]) and `steady_state`
(velocity of the periodic state, SPEC section 3). Both integrate every swimmer of a
population under one shared field in one batch of kernel launches."""

from __future__ import annotations

from dataclasses import dataclass, field as dc_field, replace

import numpy as np

from ..limits import BYTES_PER_SAMPLE, INT32_MAX, check_fits

from . import launch as engine
from .device import resolve_device
from ..fields import Field, FieldError
from ..kernels.structs import SIMULATE_OUTPUTS, STEADY_OUTPUTS
from ..model import shape
from ..population import Population
from ..solve import DEFAULT_SETTINGS, Settings
from .. import frames
from ..status import Status, status_counts, status_names, warn_failed
from ..units import DEFAULT_UNITS, Units


def resolve_settings(settings: Settings | None, overrides: dict) -> Settings:
    """The run's settings: `settings` (default Settings()) with keyword overrides applied
    (tol, order, headstart, max_cycles, cycle_tol, device, threads, any controller key)."""
    base = settings if settings is not None else DEFAULT_SETTINGS
    if not isinstance(base, Settings):
        raise TypeError(f"settings: expected swarm.Settings, got {type(base).__name__}")
    return base.with_(**overrides)


RESOLUTION = 4096  # float64 steps of t that the shortest piece of a field must span


def check_resolution(fields: dict, t0: float, t1: float, key: str, value: float):
    """Refuse a run over [t0, t1] where float64 time is too coarse for a field: its
    shortest piece must span RESOLUTION steps of t at the largest |t| (else the knot
    search and the steps would lose the period in rounding). `key` and `value` name the
    setting that put the run at such times; `fields` maps field indices to fields."""
    tmax = max(abs(t0), abs(t1))
    ulp = float(np.spacing(tmax))
    for i, f in fields.items():
        short = f.table.shortest_piece(t0, t1)
        lost = f.table.period > 0 and tmax > 1e300 * f.table.period  # whole periods overflow at such t
        if lost or short < RESOLUTION * ulp:
            what = (f"whose shortest piece lasts {short:.3g} tau" if np.isfinite(short)
                    else f"whose period of {f.table.period:.3g} tau is lost in rounding")
            raise FieldError(f"{key} = {value:.6g}: at |t| = {tmax:.3g} float64 resolves time only to {ulp:.3g} tau, "
                             f"too coarse for field[{i}] {f!r}, {what} (need {RESOLUTION} steps of t per piece); "
                             "move the run closer to t = 0 or use a slower field")


def _check_inputs(population, field, field_index, allow_unsafe):
    """Normalize `field` to a list of fields and a per-swimmer field index (int32)."""
    if not isinstance(population, Population):
        raise TypeError(f"population: expected swarm.Population, got {type(population).__name__}")
    fields = [field] if isinstance(field, Field) else list(field)
    if not fields:
        raise ValueError("field: no field given")
    for i, f in enumerate(fields):
        if not isinstance(f, Field):
            raise TypeError(f"field[{i}]: expected a swarm.fields field, got {type(f).__name__}")
        f.check_safety(allow_unsafe)
    n = population.size
    if field_index is None:
        if len(fields) not in (1, n):
            raise ValueError(f"field_index: required when giving {len(fields)} fields for {n} swimmers")
        field_index = np.zeros(n, np.int32) if len(fields) == 1 else np.arange(n, dtype=np.int32)
    idx = np.asarray(field_index)
    if idx.shape != (n,) or not np.issubdtype(idx.dtype, np.integer):
        raise ValueError(f"field_index: expected {n} integers, got shape {idx.shape} of {idx.dtype}")
    bad = np.flatnonzero((idx < 0) | (idx >= len(fields)))
    if bad.size:
        raise ValueError(f"field_index[{bad[0]}]: {idx[bad[0]]} is not an index into {len(fields)} fields")
    return fields, idx.astype(np.int32)


def output_fields(outputs) -> dict:
    """The dataclass annotations of a result's per-swimmer outputs (kernels/structs.py)."""
    return {o.name: "np.ndarray" for o in outputs}


def results_doc(summary: str, outputs, more: str = "") -> str:
    """A result's docstring: `summary`, then each output and its meaning, then `more`."""
    lines = [summary, ""] + [f"{o.name}: {o.doc};" for o in outputs]
    return "\n".join(lines)[:-1] + "." + (f"\n\n{more}" if more else "")


def _close(a, b, rtol: float, atol: float) -> bool:
    """One field of two results: arrays (and numbers) of floats within the tolerance, the rest equal."""
    if a is None or b is None:
        return a is b
    if isinstance(a, Population) or isinstance(b, Population):
        return (isinstance(a, Population) and isinstance(b, Population)
                and all(np.array_equal(x, y) for x, y in zip(a.arrays().values(), b.arrays().values())))
    if isinstance(a, (np.ndarray, float, np.floating)) or isinstance(b, (np.ndarray, float, np.floating)):
        a, b = np.asarray(a), np.asarray(b)
        if a.shape != b.shape:
            return False
        if np.issubdtype(a.dtype, np.inexact) or np.issubdtype(b.dtype, np.inexact):
            return bool(np.allclose(a, b, rtol=rtol, atol=atol, equal_nan=True))
        return bool(np.array_equal(a, b))
    return a == b


class _Results:
    """What steady-state and simulate results share: statuses as codes (`status`, int32,
    what tables and JSON use) and as names, a repr that shows the names, `subset`, and the
    results as a table (`columns()`, `to_dataframe()`: swarm.frames). A subclass names its
    outputs (`_outputs`, kernels/structs.py) and any other per-swimmer field (`_per_swimmer`,
    swimmer on the first axis where it is an array). Two results compare with a tolerance
    (`equals`); `==` says so instead of numpy's ambiguous truth value."""

    status: np.ndarray
    population = None  # a subclass's field: the designs run
    _outputs: tuple = ()
    _per_swimmer: tuple = ()

    def columns(self) -> dict[str, np.ndarray]:
        """The result as equal-length 1-D arrays by column name (swarm.frames)."""
        raise NotImplementedError

    def to_dataframe(self):
        """`columns()` as a pandas DataFrame (pandas: pip install 'swarm-swimmers[notebook]')."""
        return frames.dataframe(self.columns())

    @property
    def ok(self) -> np.ndarray:
        return self.status == Status.OK

    @property
    def status_names(self) -> np.ndarray:
        """The status of every swimmer by name, e.g. array(['ok', 'max steps'])."""
        return status_names(self.status)

    def status_counts(self) -> dict[str, int]:
        return status_counts(self.status)

    def subset(self, index):
        """The results of the swimmers `index` (indices, a slice or a boolean mask), in that
        order: every per-swimmer field taken along its swimmer axis, the rest kept."""
        if not isinstance(index, slice):
            index = np.asarray(index)
            if index.ndim == 0:
                index = index.reshape(1)
        changes = {}
        for o in self._outputs:
            v = getattr(self, o.name)
            if v is not None:
                changes[o.name] = np.asarray(v)[(slice(None),) * o.swimmer_axis + (index,)]
        for name in self._per_swimmer:
            v = getattr(self, name)
            if isinstance(v, np.ndarray):
                changes[name] = v[index]
        if self.population is not None:
            changes["population"] = self.population[index]
        return replace(self, **changes)

    def equals(self, other, rtol: float = 1e-9, atol: float = 0.0) -> bool:
        """True when `other` is a result of the same kind whose every field matches: arrays of
        numbers within `rtol` and `atol` (np.allclose, NaN equal to NaN), statuses, flags and
        the rest exactly, every shape the same."""
        if type(other) is not type(self):
            return False
        return all(_close(getattr(self, f), getattr(other, f), rtol, atol) for f in self.__dataclass_fields__)

    def __eq__(self, other):
        raise TypeError(f"{type(self).__name__} == ...: results hold arrays of floating-point numbers; compare "
                        f"them with a tolerance, a.equals(b, rtol=1e-9, atol=0.0), or field by field with "
                        "np.allclose(a.velocity, b.velocity)")

    __hash__ = None  # mutable, compared by equals

    def __repr__(self) -> str:
        def short(v):
            if isinstance(v, np.ndarray) and v.ndim > 1:
                return f"<array {'x'.join(map(str, v.shape))}>"
            if isinstance(v, np.ndarray):
                return np.array2string(v, threshold=6, edgeitems=2, precision=6, separator=", ")
            return repr(v)

        n = int(np.size(self.status))
        counts = ", ".join(f"{k} {v}" for k, v in self.status_counts().items())
        fields = [f"{name}={short(getattr(self, name))}" for name in self.__dataclass_fields__
                  if name not in ("status", "units", "population")]
        return (f"{type(self).__name__}({n} swimmers: {counts}; status={short(self.status_names)}, "
                + ", ".join(fields) + ")")


@dataclass(repr=False, eq=False, kw_only=True)
class SteadyState(_Results):
    __doc__ = results_doc(
        "Per-swimmer results of a steady-state run (arrays of length N, final_x N x 3).", STEADY_OUTPUTS,
        "period: each swimmer's field period (N,); units: the physical units of velocity_um_s and "
        "displacement_um; population: the designs run (what columns() joins), None for a result built "
        "by hand. A swimmer whose status is not ok has NaN as its velocity and displacement (FAILED).")
    __annotations__ = output_fields(STEADY_OUTPUTS)
    period: np.ndarray  # (N,) each swimmer's field period
    units: Units = dc_field(default=DEFAULT_UNITS)
    population: Population | None = None

    #: the outputs that mean nothing for a swimmer that did not finish ok: NaN there
    FAILED = ("velocity", "displacement")

    _outputs = STEADY_OUTPUTS
    _per_swimmer = ("period",)

    @classmethod
    def from_outputs(cls, outputs: dict, **rest) -> "SteadyState":
        """The result of a steady-state batch's assembled outputs (flags as bool)."""
        return cls(**{o.name: outputs[o.name].astype(bool) if o.flag else outputs[o.name] for o in cls._outputs},
                   **rest)

    @property
    def velocity_um_s(self) -> np.ndarray:
        return self.units.velocity_um_s(self.velocity)

    @property
    def displacement_um(self) -> np.ndarray:
        return self.units.length_um(self.displacement)

    def columns(self) -> dict[str, np.ndarray]:
        """One row per swimmer: swimmer, (label,) design parameters, status and status_name,
        velocity and velocity_um_s, displacement and displacement_um, period, period_s and
        frequency_hz, then every other output (final_x as final_x1..3 and in um)."""
        n = self.status.size
        out = {**frames.swimmer_columns(n, self.population), **frames.status_columns(self.status),
               "velocity": self.velocity, "velocity_um_s": self.velocity_um_s,
               "displacement": self.displacement, "displacement_um": self.displacement_um,
               **frames.period_columns(np.broadcast_to(self.period, (n,)), self.units)}
        for o in self._outputs:
            v = getattr(self, o.name)
            if o.name == "final_x":
                out.update(frames.bead_columns("final_x", v, self.units))
            elif o.name not in out:
                out[o.name] = v
        return out


@dataclass(repr=False, eq=False, kw_only=True)
class Trajectory(_Results):
    __doc__ = results_doc("Samples of a simulation at the sample times t (T,); N swimmers.", SIMULATE_OUTPUTS,
                          "rhs_evals and jac_evals are None in a trajectory built by hand; population: the "
                          "designs run (what columns() joins), None for one built by hand.")
    t: np.ndarray
    __annotations__.update(output_fields(SIMULATE_OUTPUTS))
    rhs_evals: np.ndarray | None = None
    jac_evals: np.ndarray | None = None
    units: Units = dc_field(default=DEFAULT_UNITS)
    population: Population | None = None

    _outputs = SIMULATE_OUTPUTS

    @property
    def displacement(self) -> np.ndarray:
        """Mean bead displacement from the first sample to the last, per swimmer; NaN for a
        swimmer whose status is not ok."""
        d = self.x[-1].mean(axis=1) - self.x[0].mean(axis=1)
        return np.where(self.status == Status.OK, d, np.nan)

    @property
    def t_seconds(self) -> np.ndarray:
        """The sample times in s, on the clock of t (the field's own: t = 0 where its phase is
        0), so a run that starts at t0 starts at t0 * tau s, not at 0; t_seconds - t_seconds[0]
        is the time since the first sample."""
        return self.units.time_s(self.t)

    def columns(self) -> dict[str, np.ndarray]:
        """Long format, one row per (sample, swimmer), sample-major: swimmer, (label,) design
        parameters, t and t_s, x1, x2, x3 and x1_um, x2_um, x3_um, status and status_name (how
        the swimmer's run ended, on each of its rows)."""
        T, n = self.x.shape[0], self.x.shape[1]
        swimmer = np.tile(np.arange(n), T)
        out = frames.swimmer_columns(n, self.population, swimmer)
        t = np.repeat(np.asarray(self.t, float), n)
        out.update({"t": t, "t_s": self.units.time_s(t)})
        out.update(frames.bead_columns("x", self.x.reshape(T * n, 3), self.units))
        out.update(frames.status_columns(np.asarray(self.status)[swimmer]))
        return out


def steady_state(population: Population, field, settings: Settings | None = None, *, field_index=None,
                 progress: bool | None = None, allow_unsafe: bool = False, units: Units = DEFAULT_UNITS,
                 executor=None, **overrides) -> SteadyState:
    """Steady-state velocity of every swimmer under a periodic field.

    Each swimmer starts collapsed at t0 = -headstart * P, is integrated to t = 0 and then
    cycle by cycle until the change of (x12, x23) over one period is below the cycle
    tolerance, at most max_cycles cycles; all inside the kernel. A field period shorter than
    1 tau (far below the swimmer's relaxation times) is checked over the smallest whole number
    of periods lasting 1 tau instead, so a fast or nearly constant field is not declared
    periodic before the swimmer has relaxed; displacement stays per field period. With settings.accelerate
    (default) a slowly converging swimmer takes Newton steps on its period map once its
    iterates are in the linear regime of the orbit (kernels/periodic.py), each result
    verified by one more plain cycle. How it is integrated is
    `settings` (swarm.Settings); keyword overrides change single settings, e.g. tol=1e-8
    (absolute local error tolerance), order=4 (hydrodynamic order), max_cycles=50.

    `field` is one field shared by all swimmers, or a list of fields with `field_index`
    (swimmer i runs under fields[field_index[i]]; omitted: one field per swimmer) so that
    swimmers x waveforms run as one batch. `executor` runs the chunks of the batch (None:
    threads of this process; see swarm.engine.executors for the interface).

    A swimmer that does not finish ok (no periodic state within max_cycles, the step budget
    spent, ...) keeps its status and has NaN as its velocity and displacement; one
    FailedSwimmersWarning counts them (swarm.status.warn_failed). `progress`: a progress bar
    (tqdm.auto: a widget in a notebook) when True, none when False; None shows one when stderr
    is a terminal or in a Jupyter notebook (swarm.progress).
    """
    settings = resolve_settings(settings, overrides)
    fields, fidx = _check_inputs(population, field, field_index, allow_unsafe)
    for i, f in enumerate(fields):
        if f.period is None:
            raise ValueError(f"field[{i}]: steady_state needs a periodic field, {f!r} has no period")
    periods = np.array([f.period for f in fields])
    key, value = max(("headstart", settings.headstart), ("max_cycles", settings.max_cycles), key=lambda kv: kv[1])
    for i in np.unique(fidx):
        f = fields[i]
        check_resolution({int(i): f}, -settings.headstart * f.period, settings.max_cycles * f.period, key, value)
    device = resolve_device(settings.device)
    params = {"headstart": float(settings.headstart), "max_cycles": int(settings.max_cycles),
              "cycle_tol": float(settings.periodic_tol), "accelerate": int(settings.accelerate)}
    r = engine.launch_sharded("steady", population, fields, settings, params, {"field_index": fidx}, device,
                              progress, desc="steady state", executor=executor)
    failed = r["status"] != Status.OK
    for name in SteadyState.FAILED:
        r[name] = np.where(failed, np.nan, r[name])
    warn_failed(r["status"], "velocity and displacement are")
    return SteadyState.from_outputs(r, period=periods[fidx], units=units, population=population)


def sample_times(t0: float, t1: float, samples) -> np.ndarray:
    """`samples` as an int (that many evenly spaced times from t0 to t1) or explicit times."""
    if np.isscalar(samples):
        if isinstance(samples, (bool, np.bool_)) or not isinstance(samples, (int, float, np.integer, np.floating)) \
                or not np.isfinite(samples) or int(samples) != samples or samples < 1:
            raise ValueError(f"samples: must be a whole number >= 1 or an array of times, got {samples!r}")
        return np.linspace(t0, t1, int(samples)) if samples > 1 else np.array([t1])
    t = np.asarray(samples, dtype=float).ravel()
    if t.size and (np.any(~np.isfinite(t)) or np.any(np.diff(t) < 0)):
        raise ValueError("samples: times must be finite and non-decreasing")
    if t.size and (t[0] < t0 or t[-1] > t1):
        raise ValueError(f"samples: times must lie in [t0, t1] = [{t0:g}, {t1:g}]")
    return t


def check_start(population: Population, x0) -> np.ndarray:
    """Initial bead positions (N, 3) or (3,), checked to be ordered and inside the FENE domain."""
    x0 = np.asarray(x0, dtype=float)
    if x0.shape == (3,):
        x0 = np.broadcast_to(x0, (population.size, 3))
    if x0.shape != (population.size, 3):
        raise ValueError(f"x0: expected shape ({population.size}, 3) or (3,), got {x0.shape}")
    x12, x23 = shape(x0)
    for i in range(population.size):
        if not np.all(np.isfinite(x0[i])):
            raise ValueError(f"x0[{i}]: positions must be finite, got {x0[i].tolist()}")
        for name, x, l, lmax in (("x12", x12[i], population.l1[i], population.lmax1[i]),
                                 ("x23", x23[i], population.l2[i], population.lmax2[i])):
            if not abs(x - l) < lmax:
                raise ValueError(f"x0[{i}]: {name} = {x:g} is outside the FENE domain "
                                 f"({l - lmax:g}, {l + lmax:g}) of swimmer {i}")
    return np.ascontiguousarray(x0)


def _simulate_batch(population, field, t0, t1, samples, x0, settings, field_index, progress, allow_unsafe,
                    executor, overrides, reduce=None, reduce_params=None):
    """Check a simulation's inputs and run it: (sample times, assembled chunk outputs)."""
    settings = resolve_settings(settings, overrides)
    fields, fidx = _check_inputs(population, field, field_index, allow_unsafe)
    t0, t1 = float(t0), float(t1)
    if not (np.isfinite(t0) and np.isfinite(t1)) or t1 < t0:
        raise ValueError(f"t1: must be finite and >= t0, got t0 = {t0!r}, t1 = {t1!r}")
    check_resolution({int(i): fields[i] for i in np.unique(fidx)}, t0, t1, *max((("t0", t0), ("t1", t1)), key=lambda kv: abs(kv[1])))
    if np.isscalar(samples) and isinstance(samples, (int, float, np.integer, np.floating)) and np.isfinite(samples):
        if samples > INT32_MAX:
            raise ValueError(f"samples: at most {INT32_MAX} sample times, got {samples!r}")
        check_fits(float(samples) * (8 + population.size * BYTES_PER_SAMPLE), f"{int(samples)} samples of "
                   f"{population.size} swimmers", "fewer samples")  # refused before any array is made
    ts = sample_times(t0, t1, samples)
    collapsed = x0 is None
    x0 = np.zeros((population.size, 3)) if collapsed else check_start(population, x0)
    device = resolve_device(settings.device)
    params = {"collapsed": int(collapsed), "t0": t0, "t1": t1, "sample_t": ts, **(reduce_params or {})}
    r = engine.launch_sharded("simulate", population, fields, settings, params, {"field_index": fidx, "x0": x0},
                              device, progress, desc="simulate", executor=executor, reduce=reduce)
    return ts, r


def simulate(population: Population, field, t0: float, t1: float, samples=201, x0=None,
             settings: Settings | None = None, *, field_index=None, progress: bool | None = None,
             allow_unsafe: bool = False, units: Units = DEFAULT_UNITS, executor=None, **overrides) -> Trajectory:
    """Integrate every swimmer from t0 to t1 under the shared field.

    x0: bead positions (N, 3) or (3,); None starts each swimmer collapsed at t0 (SPEC
    section 3). samples: a count of evenly spaced times or an array of times in [t0, t1];
    each is integrated to exactly (controlled steps from the start of the step that holds
    it). Only the samples are stored: memory is O(T N). `field` may be a list of fields with
    `field_index`, as for steady_state; `settings`, `executor` and keyword overrides as
    for steady_state. A swimmer that does not finish ok keeps its status, its displacement is
    NaN, and one FailedSwimmersWarning counts them."""
    ts, r = _simulate_batch(population, field, t0, t1, samples, x0, settings, field_index, progress, allow_unsafe,
                            executor, overrides)
    warn_failed(r["status"], "displacements are")
    return Trajectory(t=ts, units=units, population=population, **r)


def simulate_reduced(population: Population, field, t0: float, t1: float, samples, x0, reduce, reduce_params: dict,
                     settings: Settings | None = None, *, field_index=None, progress: bool | None = None,
                     allow_unsafe: bool = False, executor=None, **overrides) -> dict[str, np.ndarray]:
    """A simulation whose samples are reduced where each chunk runs: `reduce(chunk, outputs)`
    (a module-level function; chunk.params holds the run's values and `reduce_params`)
    turns a chunk's outputs (x: T x m x 3 samples, status, final_x, ...) into per-swimmer
    arrays, and only those are assembled (and kept as parts on a cluster). Inputs as for
    `simulate`; returns the assembled arrays by name."""
    if reduce is None:
        raise ValueError("reduce: a function (chunk, outputs) -> outputs is needed")
    return _simulate_batch(population, field, t0, t1, samples, x0, settings, field_index, progress, allow_unsafe,
                           executor, overrides, reduce, reduce_params)[1]
