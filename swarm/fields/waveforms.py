"""The driving fields of SPEC section 2. Each builds its piece table once; the table is what
host and kernels evaluate, what knows the kinks, and what the safety check reads."""

from __future__ import annotations

import functools

import numpy as np

from .registry import (LIBRARY, MIN_GAP, SCENARIO, SPACE, Param, gap_violation, one_of_problem, params_for,
                       register)
from .safety import unsafe_message
from .table import COSINE, H_LIMIT, SLEW_LIMIT, FieldError, PieceTable, clip_polyline, linear_table


class UnsafeFieldError(ValueError):
    """The field breaks |h| <= 1 or |dh/dt| <= 0.59; `violations` says where."""

    def __init__(self, field, violations: list[str]):
        self.violations = violations
        super().__init__(unsafe_message(repr(field), violations, "Pass allow_unsafe=True (scenario: "
                                        "field.allow_unsafe = true) to run it anyway"))


class ConstantFieldWarning(UserWarning):
    """A field that, clipped, never changes: the swimmers it drives do not move."""


MAX_TURNING_POINTS = 20_000_000  # in one schedule (each becomes up to two pieces of its table)
MAX_PERIODS = MAX_TURNING_POINTS // 2  # periods in one schedule segment


def _warn_if_constant(field, h, advice: str):
    """Warn (ConstantFieldWarning) when the field's values h are all equal; `advice` says
    what to change, in the field's own keys."""
    h = np.asarray(h, float)
    if h.size and np.all(h == h[0]):
        import warnings

        clip = getattr(field, "clip", None)
        how = f"clipped to [0, {clip:g}]" if clip is not None else "as given"
        warnings.warn(ConstantFieldWarning(
            f"{field!r}: {how} it is constant (h = {h[0]:g}), so the swimmers will not move; {advice}"),
            stacklevel=3)


def _clip_advice(raw, clip, what: str) -> str:
    """The advice for a constant polyline: its own values were equal (up to float64 over the
    period), or the clip range cut every variation away."""
    raw = np.asarray(raw, float)
    if clip is not None and not np.any((raw > 0.0) & (raw < clip)):
        return f"choose {what} so that part of the cycle lies inside the clip range [0, {clip:g}]"
    return f"choose {what} that differ by more than float64 resolves over the period"


def _finite(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise FieldError(f"{name}: must be a number, got {value!r}") from None
    if not np.isfinite(v):
        raise FieldError(f"{name}: must be finite, got {v!r}")
    return v


def _converted(name: str, given, value: float) -> float:
    """`value`, converted from parameter `name` = `given`; FieldError naming `name` when the
    conversion leaves float64 (overflow to inf, underflow to 0)."""
    if not np.isfinite(value) or value == 0.0:
        raise FieldError(f"{name}: {given!r} is beyond what float64 can convert (it gives {value!r})")
    return float(value)


def reduce_angle(x: float) -> float:
    """An angle x (radians) as x - 2 pi n in [-pi, pi], correct to float64 rounding for
    every finite x: the float's exact value is reduced against 2 pi to 360 digits (a float
    has at most 309 integer digits), so phi0 = 1e300 is the phase it is, not noise. An
    angle within [-2 pi, 2 pi] is returned as given."""
    if abs(x) <= 2 * np.pi:
        return x
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = _ANGLE_DIGITS
        two_pi = 2 * _pi_digits()
        d = Decimal(x)  # exact
        return float(d - (d / two_pi).to_integral_value() * two_pi)


_ANGLE_DIGITS = 360


@functools.lru_cache(maxsize=1)
def _pi_digits():
    """pi to _ANGLE_DIGITS + 10 digits (the series of the decimal module's documentation)."""
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = _ANGLE_DIGITS + 10
        lasts, t, s, n, na, d, da = 0, Decimal(3), Decimal(3), 1, 0, 0, 24
        while s != lasts:
            lasts = s
            n, na = n + na, na + 8
            d, da = d + da, da + 32
            t = (t * n) / d
            s += t
        return +s


def _in_own_terms(cls, values: dict, given: tuple[str, ...], units) -> dict:
    """A constructor's keywords `values` with one of the kind's `given` alternatives (a one_of
    group, e.g. dbdt | period | frequency) checked to be given exactly once and converted to
    the constructor's own terms by the kind's `resolve` (units: swarm.Units, default
    DEFAULT_UNITS, for a frequency in Hz): one conversion for Python and scenario files."""
    from ..units import DEFAULT_UNITS

    problem = one_of_problem(cls, {k for k in given if values.get(k) is not None}, SCENARIO)
    if problem:
        raise FieldError(f"{problem[0] or cls.kind}: {problem[1]}")
    return cls.resolve(dict(values), DEFAULT_UNITS if units is None else units)


class Field:
    """Base class: a field h(t) given by its piece table.

    A field kind (swarm.fields.registry) declares on its class: `kind`, its parameters
    `PARAMS`, the groups `ONE_OF` of which exactly one parameter is given, its `USES`
    (scenario [field], design library, optimization space), whether it is `schedulable`
    (joins a turning-point schedule in schedule design), and the class methods below."""

    kind = "field"
    PARAMS: tuple[Param, ...] = ()
    ONE_OF: tuple[tuple[str, ...], ...] = ()
    USES: tuple[str, ...] = (SCENARIO,)
    schedulable = False
    table: PieceTable

    @classmethod
    def from_params(cls, values: dict) -> "Field":
        """The field from all its parameters (absent optional ones are None)."""
        return cls(**values)

    @classmethod
    def check(cls, values: dict, use: str) -> None:
        """Checks of one use beyond the constructor's (FieldError '<key>: ...')."""

    @classmethod
    def resolve(cls, values: dict, units) -> dict:
        """All parameters (absent ones None) with those given in other terms than the
        constructor's (a frequency in Hz, with `units`: swarm.Units) converted to its own."""
        return values

    @classmethod
    def label(cls, params: dict) -> str:
        """A short name of a library waveform, e.g. 'tri 1.02/0.55 @0.59'."""
        return f"{cls.kind} " + " ".join(f"{k} {v:g}" for k, v in params.items())

    @classmethod
    def search_violation(cls, p: dict) -> np.ndarray:
        """Optimization space: repair the (n, K) parameter arrays `p` in place where a
        candidate can be repaired; return how far each is from buildable (0: it is)."""
        return np.zeros(np.shape(next(iter(p.values()))))

    def library_params(self) -> dict:
        """The parameters a design library records of this field (its library parameters)."""
        return {p.name: float(getattr(self, p.name)) for p in params_for(type(self), LIBRARY)}

    @property
    def period(self) -> float | None:
        return self.table.period if self.table.period > 0 else None

    @property
    def stroke(self) -> float | None:
        """The duration of the field's shortest full stroke, the time scale a fixed-step (noisy)
        integration resolves with its steps per period (swarm.engine.noise.noise_step): a periodic
        waveform's period; None for a field without one."""
        return self.period

    def __call__(self, t):
        return self.table(t)

    def slope(self, t):
        return self.table.slope(t)

    def kinks(self, t0: float, t1: float) -> np.ndarray:
        return self.table.kinks(t0, t1)

    def violations(self) -> list[str]:
        return self.table.violations()

    @property
    def is_safe(self) -> bool:
        return not self.violations()

    def check_safety(self, allow_unsafe: bool = False) -> list[str]:
        """Raise UnsafeFieldError unless the field is safe or `allow_unsafe`; returns violations."""
        v = self.violations()
        if v and not allow_unsafe:
            raise UnsafeFieldError(self, v)
        return v

    def params(self) -> dict:
        raise NotImplementedError

    @classmethod
    def sweep(cls, **params):
        """Fields of this kind over a sweep (a kind whose parameters are numbers: Triangle,
        Cosine): every parameter a scalar or a 1-D array, the arrays broadcast against each
        other; a FieldSweep (a list of fields, one per element) that steady_state and simulate
        take as `field=` with one field per swimmer, e.g.
        Triangle.sweep(hi=np.linspace(0.8, 1.02, 5), lo=0.5, dbdt=0.59)."""
        from .sweep import sweep

        return sweep(cls, params)


    def describe(self) -> dict:
        return {"kind": self.kind, "period": self.period, **self.params()}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params().items() if not isinstance(v, list))
        return f"{type(self).__name__}({args})"


_SLEW = (0.0, SLEW_LIMIT, True)  # a slew rate in an optimization space: (0, 0.59]


class Cosine(Field):
    """h = (hmin + hmax)/2 + (hmax - hmin)/2 cos(omega t + phi0); give omega, the peak slew
    rate dbdt (omega = 2 dbdt / (hmax - hmin)) or the frequency in Hz (`frequency=23.5`,
    converted with `units`, default swarm.DEFAULT_UNITS). `Cosine.sweep(...)`: one field per
    element of array parameters (swarm.fields.FieldSweep)."""

    kind = "cosine"
    PARAMS = (
        Param("hmin", bounds=(0.0, H_LIMIT, False), doc="lowest field value"),
        Param("hmax", bounds=(0.0, H_LIMIT, False), doc="highest field value (above hmin)"),
        Param("dbdt", None, positive=True, bounds=_SLEW, search_default=SLEW_LIMIT,
              doc="peak slew rate; omega = 2 dbdt / (hmax - hmin)"),
        Param("omega", None, positive=True, bounds=(0.0, 1000.0, True), doc="angular frequency (radians per tau)"),
        Param("frequency", None, positive=True, uses=(SCENARIO,),
              doc="frequency in Hz (omega = 2 pi frequency tau, tau in s from the scenario's units)"),
        Param("phi0", 0.0, bounds=(-100.0, 100.0, False), uses=(SCENARIO, SPACE), doc="phase (radians)"),
    )
    ONE_OF = (("dbdt", "omega", "frequency"),)
    USES = (SCENARIO, LIBRARY, SPACE)

    def __init__(self, hmin: float, hmax: float, dbdt: float | None = None, omega: float | None = None,
                 phi0: float = 0.0, *, frequency: float | None = None, units=None):
        if frequency is not None:  # in Hz: omega = 2 pi frequency tau (units: swarm.Units, default DEFAULT_UNITS)
            omega = _in_own_terms(Cosine, {"dbdt": dbdt, "omega": omega, "frequency": frequency},
                                  ("dbdt", "omega", "frequency"), units)["omega"]
        self.hmin, self.hmax = _finite("hmin", hmin), _finite("hmax", hmax)
        self.phi0 = _finite("phi0", phi0)
        if self.hmax <= self.hmin:
            raise FieldError(f"hmax: must exceed hmin ({self.hmax!r} <= {self.hmin!r})")
        given = {k for k, v in (("dbdt", dbdt), ("omega", omega)) if v is not None}
        problem = one_of_problem(Cosine, given, LIBRARY)  # the constructor's own keywords (a frequency is resolved)
        if problem:
            raise FieldError(f"{problem[0] or 'cosine'}: {problem[1]}")
        if omega is None:
            dbdt = _finite("dbdt", dbdt)
            if dbdt <= 0:
                raise FieldError(f"dbdt: must be positive, got {dbdt!r}")
            omega = 2.0 * dbdt / (self.hmax - self.hmin)
        self.omega = _finite("omega", omega)
        if self.omega <= 0:
            raise FieldError(f"omega: must be positive, got {self.omega!r}")
        P = 2 * np.pi / self.omega
        mid, amp = (self.hmin + self.hmax) / 2, (self.hmax - self.hmin) / 2
        self.table = PieceTable(np.array([0.0, P]), np.array([COSINE], np.int32),
                                np.array([[mid, amp, self.omega, reduce_angle(self.phi0)]]), P, 0.0)

    @property
    def dbdt(self) -> float:
        return self.omega * (self.hmax - self.hmin) / 2

    @classmethod
    def resolve(cls, values: dict, units) -> dict:
        """frequency (Hz) -> omega = 2 pi frequency tau."""
        f = values.pop("frequency", None)
        if f is not None:
            values["omega"] = _converted("frequency", f, 2 * np.pi * _finite("frequency", f) * units.tau)
        return values

    def params(self):
        return {"hmin": self.hmin, "hmax": self.hmax, "omega": self.omega, "dbdt": self.dbdt, "phi0": self.phi0}

    @classmethod
    def label(cls, params: dict) -> str:
        return f"cos {params['hmin']:g}-{params['hmax']:g} w{params['omega']:.3g}"

    @classmethod
    def search_violation(cls, p: dict) -> np.ndarray:
        """hmax - hmin below MIN_GAP cannot be built; an omega whose peak slew omega (hmax -
        hmin) / 2 exceeds the slew limit is lowered to it (repair)."""
        gap = p["hmax"] - p["hmin"]
        if "omega" in p:
            p["omega"] = np.minimum(p["omega"], 2 * SLEW_LIMIT / np.maximum(gap, MIN_GAP))
        return gap_violation(gap)


class Triangle(Field):
    """The clipped triangle ("bang-bang") field: from hi down to lo and back at slew rate
    dbdt, period 2 |hi - lo| / dbdt, phase phi0 (in periods), clipped to [0, clip]. Give the
    period (in tau: `period=1.6`) or the frequency (in Hz: `frequency=25.0`, converted with
    `units`, default swarm.DEFAULT_UNITS) instead of dbdt, in Python as in a scenario.
    `Triangle.sweep(...)`: one field per element of array parameters (swarm.fields.FieldSweep)."""

    kind = "triangle"
    PARAMS = (
        Param("hi", bounds=(0.0, 3.0, False), doc="upper turning point (may exceed clip)"),
        Param("lo", bounds=(0.0, 1.0, False), doc="lower turning point (design library: below hi)"),
        Param("dbdt", None, positive=True, bounds=_SLEW, search_default=SLEW_LIMIT, doc="slew rate of every ramp"),
        Param("period", None, positive=True, uses=(SCENARIO,),
              doc="period in units of tau (dbdt = 2 abs(hi - lo) / period)"),
        Param("frequency", None, positive=True, uses=(SCENARIO,),
              doc="frequency in Hz (period = 1 / (frequency tau), tau in s from the scenario's units)"),
        Param("phi0", 0.0, bounds=(-100.0, 100.0, False), uses=(SCENARIO, SPACE), doc="phase (periods)"),
        Param("clip", 1.0, positive=True, bounds=(0.0, H_LIMIT, True), doc="the field is clipped to [0, clip]"),
    )
    ONE_OF = (("dbdt", "period", "frequency"),)
    USES = (SCENARIO, LIBRARY, SPACE)
    schedulable = True

    def __init__(self, hi: float, lo: float, dbdt: float | None = None, phi0: float = 0.0, clip: float | None = 1.0,
                 *, period: float | None = None, frequency: float | None = None, units=None):
        if dbdt is None or period is not None or frequency is not None:  # one of them, in tau or Hz (units)
            dbdt = _in_own_terms(Triangle, {"hi": hi, "lo": lo, "dbdt": dbdt, "period": period,
                                            "frequency": frequency}, ("dbdt", "period", "frequency"), units)["dbdt"]
        self.hi, self.lo = _finite("hi", hi), _finite("lo", lo)
        self.dbdt, self.phi0 = _finite("dbdt", dbdt), _finite("phi0", phi0)
        self.clip = None if clip is None else _finite("clip", clip)
        if self.hi == self.lo:
            raise FieldError(f"hi: must differ from lo (both {self.hi!r})")
        if self.dbdt <= 0:
            raise FieldError(f"dbdt: must be positive, got {self.dbdt!r}")
        if self.clip is not None and self.clip <= 0:
            raise FieldError(f"clip: must be positive, got {self.clip!r}")
        P = 2 * abs(self.hi - self.lo) / self.dbdt
        t, h = np.array([0.0, P / 2, P]), np.array([self.hi, self.lo, self.hi])
        raw = h
        if self.clip is not None:
            t, h = clip_polyline(t, h, 0.0, self.clip)
        _warn_if_constant(self, h, _clip_advice(raw, self.clip, "hi and lo"))
        self.table = linear_table(t, h, period=P, shift=(self.phi0 % 1.0) * P)

    def params(self):
        return {"hi": self.hi, "lo": self.lo, "dbdt": self.dbdt, "phi0": self.phi0, "clip": self.clip}

    @classmethod
    def resolve(cls, values: dict, units) -> dict:
        """frequency (Hz) -> period = 1 / (frequency tau) -> dbdt = 2 abs(hi - lo) / period."""
        f, period = values.pop("frequency", None), values.pop("period", None)
        given = "frequency" if f is not None else "period"
        if f is not None:
            period = _converted("frequency", f, 1.0 / (_finite("frequency", f) * units.tau))
        if period is not None:
            gap = abs(_finite("hi", values["hi"]) - _finite("lo", values["lo"]))
            values["dbdt"] = _converted(given, f if f is not None else period, 2 * gap / _finite("period", period))
        return values

    @classmethod
    def check(cls, values: dict, use: str) -> None:
        """A library triangle starts at its upper turning point: hi > lo."""
        if use == LIBRARY:
            hi, lo = float(values["hi"]), float(values["lo"])
            if not hi > lo:
                raise FieldError(f"lo: must be below hi ({lo!r} >= {hi!r})")

    @classmethod
    def label(cls, params: dict) -> str:
        clip = "" if params["clip"] == 1.0 else f", clip {params['clip']:g}"
        return f"tri {params['hi']:g}/{params['lo']:g} @{params['dbdt']:g}{clip}"

    @classmethod
    def search_violation(cls, p: dict) -> np.ndarray:
        """|hi - lo| below MIN_GAP cannot be built."""
        return gap_violation(np.abs(p["hi"] - p["lo"]))


class Schedule(Field):
    """One continuous piecewise-linear field through a list of turning points, every ramp
    at slew rate dbdt, clipped to [0, clip], starting at t = 0 on the first point.

    periodic=True closes the loop with the ramp from the last point back to the first
    (SPEC section 2); otherwise the field holds its end values outside [0, duration]."""

    kind = "schedule"
    PARAMS = (
        Param("dbdt", positive=True, doc="slew rate of every ramp"),
        Param("clip", 1.0, positive=True, doc="the field is clipped to [0, clip]"),
        Param("periodic", True, type="bool", doc="close the loop from the last point back to the first"),
        Param("segments", None, type="array", doc="triangle segments played back to back, each "
              "{hi, lo, periods}", items=(Param("hi"), Param("lo"), Param(
                  "periods", type="count", most=MAX_PERIODS, why="periods of one schedule"))),
        Param("turning_points", None, type="array", doc="the turning points h_0, h_1, ..."),
        Param("gain", 1.0, positive=True, doc="played by coils with a calibration error: the turning points, dbdt "
              "and clip times gain (a stress case's field amplitude error: 1.02 for +2 %)"),
        Param("slew", 1.0, positive=True, doc="the slew rate once more times slew (a stress case's slew-rate error)"),
    )
    ONE_OF = (("segments", "turning_points"),)

    def __init__(self, turning_points, dbdt: float, clip: float | None = 1.0, periodic: bool = True,
                 gain: float = 1.0, slew: float = 1.0):
        try:
            pts = np.asarray(turning_points, dtype=float).ravel()
        except (TypeError, ValueError):
            raise FieldError("turning_points: must be a list of numbers") from None
        if pts.size > MAX_TURNING_POINTS:
            raise FieldError(f"turning_points: {pts.size} points; a schedule holds at most {MAX_TURNING_POINTS}")
        if pts.size < 2:
            raise FieldError("turning_points: need at least two")
        for i, p in enumerate(pts):
            _finite(f"turning_points[{i}]", p)
        if np.all(pts == pts[0]):
            raise FieldError(f"turning_points: all equal ({float(pts[0])!r}); a schedule needs ramps")
        for name, v in (("gain", gain), ("slew", slew)):
            if _finite(name, v) <= 0:
                raise FieldError(f"{name}: must be positive, got {v!r}")
        if _finite("dbdt", dbdt) <= 0:
            raise FieldError(f"dbdt: must be positive, got {dbdt!r}")
        clip = None if clip is None else _finite("clip", clip)
        with np.errstate(over="ignore", under="ignore"):  # what the coils play, checked next
            played = pts * gain, float(dbdt) * gain * slew, None if clip is None else clip * gain
        self.turning_points, self.dbdt, self.clip = played
        tp = self.turning_points
        if not np.all(np.isfinite(tp)) or np.all(tp == tp[0]) or (clip is not None and not 0 < self.clip < np.inf):
            raise FieldError(f"gain: the turning points and clip times {gain!r} are no field the coils can play "
                             "(beyond float64 range, or rounded to 0)")
        if not 0 < self.dbdt < np.inf:
            raise FieldError(f"gain, slew: the slew rate played, dbdt x gain x slew = {float(dbdt)!r} x {gain!r} x "
                             f"{slew!r}, is {self.dbdt!r}: beyond float64 range or 0")
        pts = self.turning_points
        self.periodic = bool(periodic)
        self.segments = None
        loop = np.append(pts, pts[0]) if self.periodic and pts[-1] != pts[0] else pts
        with np.errstate(over="ignore", invalid="ignore"):
            t = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(loop)) / self.dbdt)])
        if not np.all(np.isfinite(t)):
            who = "dbdt" if gain == 1 and slew == 1 else "gain, slew"
            raise FieldError(f"{who}: at the slew rate played ({self.dbdt!r}) the ramps last beyond float64 range")
        self.turn_times = t[: pts.size]
        self.duration = float(t[-1])
        ramps = np.diff(t)
        self._stroke = 2.0 * float(np.median(ramps[ramps > 0]))  # its typical ramp there and back
        keep = np.concatenate([[True], np.diff(t) > 0])  # a repeated point is a ramp of length 0
        t, h = t[keep], loop[keep]
        raw = h
        if self.clip is not None:
            t, h = clip_polyline(t, h, 0.0, self.clip)
        _warn_if_constant(self, h, _clip_advice(raw, self.clip, "turning points"))
        self.table = linear_table(t, h, period=self.duration if self.periodic else 0.0)

    @property
    def stroke(self) -> float:
        """Twice the schedule's median ramp: the period of its typical waveform (the joins between
        its segments and the ramps from and back to rest are few beside the waveforms' ramps)."""
        return self._stroke

    @classmethod
    def from_params(cls, values: dict) -> Schedule:
        gain, slew = values.get("gain", 1.0), values.get("slew", 1.0)
        if values["segments"] is not None:
            return cls.from_segments(values["segments"], values["dbdt"], values["clip"], values["periodic"], gain, slew)
        return cls(values["turning_points"], values["dbdt"], values["clip"], values["periodic"], gain, slew)

    @classmethod
    def from_segments(cls, segments, dbdt: float, clip: float | None = 1.0, periodic: bool = True,
                      gain: float = 1.0, slew: float = 1.0) -> Schedule:
        """Triangle segments played back to back: each (hi, lo, periods) or a dict with
        those keys contributes the turning points [hi, lo] repeated `periods` times."""
        pts, spans = [], []
        for i, seg in enumerate(segments):
            if isinstance(seg, dict):
                unknown = set(seg) - {"hi", "lo", "periods"}
                if unknown:
                    raise FieldError(f"segments[{i}]: unknown key {sorted(unknown)[0]!r}")
                try:
                    hi, lo, n = seg["hi"], seg["lo"], seg["periods"]
                except KeyError as e:
                    raise FieldError(f"segments[{i}].{e.args[0]}: missing") from None
            else:
                hi, lo, n = seg
            if isinstance(n, bool) or not isinstance(n, (int, float, np.integer, np.floating)) \
                    or not np.isfinite(n) or int(n) != n or n < 1:
                raise FieldError(f"segments[{i}].periods: must be a whole number >= 1, got {n!r}")
            if len(pts) + 2 * int(n) > MAX_TURNING_POINTS:
                raise FieldError(f"segments[{i}].periods: {int(n):g} periods make the schedule longer than "
                                 f"{MAX_TURNING_POINTS // 2} periods; split the run or use fewer periods")
            _finite(f"segments[{i}].hi", hi), _finite(f"segments[{i}].lo", lo)
            spans.append((len(pts), len(pts) + 2 * int(n)))
            pts += [float(hi), float(lo)] * int(n)
        if not pts:
            raise FieldError("segments: need at least one")
        s = cls(pts, dbdt, clip, periodic, gain, slew)
        s.segments = [(float(s.turning_points[a]), float(s.turning_points[a + 1]), (b - a) // 2) for a, b in spans]
        s.segment_starts = np.array([s.turn_times[a] for a, _ in spans])
        return s

    def params(self):
        p = {"dbdt": self.dbdt, "clip": self.clip, "periodic": self.periodic, "duration": self.duration}
        if self.segments is not None:
            p["segments"] = [{"hi": hi, "lo": lo, "periods": n} for hi, lo, n in self.segments]
        else:
            p["turning_points"] = self.turning_points.tolist()
        return p


class Samples(Field):
    """h given at times t (strictly increasing), linear in between; held constant outside
    [t_0, t_end]. periodic=True repeats it with period t_end - t_0 (then h_0 must equal h_end)."""

    kind = "samples"
    PARAMS = (
        Param("t", type="array", doc="sample times, strictly increasing"),
        Param("h", type="array", doc="field values at the times t"),
        Param("periodic", False, type="bool", doc="repeat with period t_end - t_0 (h must end where it starts)"),
    )

    def __init__(self, t, h, periodic: bool = False):
        t = np.asarray(t, dtype=float).ravel()
        h = np.asarray(h, dtype=float).ravel()
        if t.size != h.size:
            raise FieldError(f"samples: t has {t.size} values but h has {h.size}")
        if t.size < 2:
            raise FieldError("samples: need at least two points")
        for name, a in (("t", t), ("h", h)):
            bad = np.flatnonzero(~np.isfinite(a))
            if bad.size:
                raise FieldError(f"{name}[{bad[0]}]: must be finite, got {float(a[bad[0]])!r}")
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            raise FieldError(f"t[{bad[0] + 1}]: times must increase strictly ({float(t[bad[0] + 1])!r} after {float(t[bad[0]])!r})")
        self.t, self.h, self.periodic = t, h, bool(periodic)
        _warn_if_constant(self, h, "give samples h that change")
        if self.periodic:
            if not np.isclose(h[0], h[-1], rtol=0, atol=1e-12):
                raise FieldError(f"h[{h.size - 1}]: a periodic samples field must end where it starts ({float(h[-1])!r} != {float(h[0])!r})")
            self.table = linear_table(t - t[0], h, period=t[-1] - t[0], shift=-t[0])
        else:
            self.table = linear_table(t, h)

    def params(self):
        return {"t": self.t.tolist(), "h": self.h.tolist(), "periodic": self.periodic}


for _kind in (Triangle, Cosine, Schedule, Samples):  # in this order in every list of kinds
    register(_kind)
