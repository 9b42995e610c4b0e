"""The settings of one engine run, as one frozen value built once (from a scenario's [solver]
and [run] sections, or in Python) and passed unchanged from the command to the kernel.

Like diffrax, the method (`solver`), the step-size controller and the root finder are
separate small objects; the hydrodynamic order belongs to the model; the cycle settings
say when a steady state is periodic; device and threads say where it runs (results never
depend on them).

    from swarm.solve import Settings, PIController
    s = Settings(method="kvaerno5", controller=PIController(atol=1e-8), hydro_order=6)
    swarm.steady_state(pop, field, settings=s)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

from ..limits import MAX_THREADS
from .rosenbrock import RODAS5P, RosenbrockTableau
from .tableaux import MAX_STAGES, METHOD_KINDS, METHODS, ButcherTableau

HYDRODYNAMIC_ORDERS = (0, 1, 3, 4, 6)
INT32_MAX = 2**31 - 1


def _positive(owner: str, name: str, v, allow_zero: bool = False, allow_inf: bool = False):
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name}: must be a number, got {v!r}") from None
    if math.isnan(v) or (math.isinf(v) and not allow_inf) or v < 0 or (v == 0 and not allow_zero):
        kind = "a non-negative" if allow_zero else "a positive"
        raise ValueError(f"{owner}.{name}: must be {kind} {'number' if allow_inf else 'finite number'}, got {v!r}")
    return v


def _count(owner: str, name: str, v, lo: int = 1, hi: int = INT32_MAX):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or v != int(v) or not lo <= v <= hi:
        raise ValueError(f"{owner}.{name}: must be a whole number from {lo} to {hi}, got {v!r}")
    return int(v)


@dataclass(frozen=True)
class PIController:
    """Adaptive step-size control (Gustafsson PI).

    atol/rtol: local error tolerance on (x12, x23, x2) in an RMS norm (the paper: 1e-6, 0).
    After an accepted step dt *= clip(safety * err^(-beta1/k) * err_prev^(beta2/k), fac_min,
    fac_max), k = q + 1 with q the embedded order, and after two full steps in a row at most
    Gustafsson's predictive factor safety * (dt / dt_prev) * (err_prev / err^2)^(1/k) (a
    growing error, as in a collapse, shrinks dt before it causes a rejection); after a
    rejection dt *= safety * err^(-1/k) (on a second rejection at the same time, with the
    error's observed order in dt instead of q, and a hundredfold cut where the error did not
    fall: a boundary layer after a kink of the field). dt0 is the first step, dt_min the smallest step before a swimmer is given up
    (status step underflow), dt_max the largest, max_steps the step budget per swimmer."""

    atol: float = 1e-6
    rtol: float = 0.0
    safety: float = 0.9
    fac_min: float = 0.2
    fac_max: float = 10.0
    beta1: float = 0.6
    beta2: float = 0.2
    dt0: float = 1e-4
    dt_min: float = 1e-12
    dt_max: float = math.inf
    max_steps: int = 2_000_000

    def __post_init__(self):
        o = "solver"
        for name in ("atol", "dt0", "dt_min", "safety", "fac_min", "fac_max"):
            object.__setattr__(self, name, _positive(o, name, getattr(self, name)))
        object.__setattr__(self, "rtol", _positive(o, "rtol", self.rtol, allow_zero=True))
        object.__setattr__(self, "dt_max", _positive(o, "dt_max", self.dt_max, allow_inf=True))
        for name in ("beta1", "beta2"):
            object.__setattr__(self, name, _positive(o, name, getattr(self, name), allow_zero=True))
        object.__setattr__(self, "max_steps", _count(o, "max_steps", self.max_steps))
        if self.atol == 0 and self.rtol == 0:
            raise ValueError("solver: atol and rtol cannot both be zero")
        if self.dt_min > self.dt_max:
            raise ValueError(f"solver.dt_min: {self.dt_min!r} exceeds solver.dt_max = {self.dt_max!r}")
        if not self.fac_min <= 1.0 <= self.fac_max:
            raise ValueError(f"solver: need fac_min <= 1 <= fac_max, got {self.fac_min!r}, {self.fac_max!r}")


@dataclass(frozen=True)
class Newton:
    """The root finder of the implicit stages: simplified Newton with one iteration matrix
    per step, stopped when the estimated remaining correction is below tol (in units of
    the error tolerance), at most max_iter iterations."""

    tol: float = 0.03
    max_iter: int = 10

    def __post_init__(self):
        object.__setattr__(self, "tol", _positive("solver", "newton_tol", self.tol))
        object.__setattr__(self, "max_iter", _count("solver", "max_newton", self.max_iter, 1, 1000))


def check_method(m):
    """Refuse a method the kernels cannot step with: an unknown kind, or more stages than a
    kernel step holds (MAX_STAGES)."""
    kind, name = getattr(m, "kind", None), getattr(m, "name", type(m).__name__)
    if kind not in METHOD_KINDS:
        raise ValueError(f"solver.method: {name!r} is of kind {kind!r}; the kernels step with "
                         + " or ".join(METHOD_KINDS) + " tableaux (swarm.solve.ButcherTableau, RosenbrockTableau)")
    if m.stages > MAX_STAGES:
        raise ValueError(f"solver.method: {name!r} has {m.stages} stages; the kernels hold at most {MAX_STAGES}")


@dataclass(frozen=True)
class Settings:
    """Everything that decides how a run is integrated.

    method: a tableau or its name (see swarm.solve.METHODS); controller: step-size control;
    newton: the stage root finder; hydro_order: hydrodynamic order of the mobility (0, 1, 3,
    4, 6; the scenario key solver.order; not the method's order of accuracy, method.order);
    headstart: periods integrated before t = 0 in a steady state; max_cycles, cycle_tol:
    a steady state is periodic when (x12, x23) change by less than cycle_tol (default: the
    controller's atol) over one period, within max_cycles periods; accelerate: Newton steps
    on the period map, with its monodromy from the variational equations, once a slowly
    converging swimmer's iterates are in the linear regime of a stable orbit (each result
    verified by a plain cycle; False: plain cycle iteration only); device: 'cpu', 'cuda',
    'cuda:N' or 'auto' (None: $SWARM_DEVICE or cpu); threads: CPU threads (None: all cores).

    These defaults are the only home of the defaults of a scenario's [solver] section."""

    method: ButcherTableau | RosenbrockTableau = RODAS5P
    controller: PIController = field(default_factory=PIController)
    newton: Newton = field(default_factory=Newton)
    hydro_order: int = 6
    headstart: float = 0.3
    max_cycles: int = 50
    cycle_tol: float | None = None
    accelerate: bool = True
    device: str | None = None
    threads: int | None = None

    def __post_init__(self):
        if isinstance(self.method, str):
            if self.method not in METHODS:
                raise ValueError(f"solver.method: unknown method {self.method!r}; choose from {sorted(METHODS)}")
            object.__setattr__(self, "method", METHODS[self.method])
        check_method(self.method)
        if not isinstance(self.controller, PIController):
            raise TypeError(f"controller: expected PIController, got {type(self.controller).__name__}")
        if not isinstance(self.newton, Newton):
            raise TypeError(f"newton: expected Newton, got {type(self.newton).__name__}")
        if isinstance(self.hydro_order, bool) or self.hydro_order not in HYDRODYNAMIC_ORDERS:
            raise ValueError(f"solver.order: must be 0, 1, 3, 4 or 6, got {self.hydro_order!r}")
        object.__setattr__(self, "headstart", _positive("run", "headstart", self.headstart, allow_zero=True))
        object.__setattr__(self, "max_cycles", _count("solver", "max_cycles", self.max_cycles, 1, 1_000_000))
        if self.cycle_tol is not None:
            object.__setattr__(self, "cycle_tol", _positive("solver", "cycle_tol", self.cycle_tol))
        if not isinstance(self.accelerate, bool):
            raise ValueError(f"solver.accelerate: must be true or false, got {self.accelerate!r}")
        if self.threads is not None:
            object.__setattr__(self, "threads", _count("solver", "threads", self.threads, 1, MAX_THREADS))

    def __repr__(self) -> str:
        """The fields, the method by its name (what `Settings(method=...)` takes) rather than its
        tableau's matrices; a tableau not in swarm.solve.METHODS by its kind, name and stages."""
        m = self.method
        method = repr(m.name) if METHODS.get(m.name) is m else f"<{type(m).__name__} {m.name!r}, {m.stages} stages>"
        rest = ", ".join(f"{f.name}={getattr(self, f.name)!r}" for f in fields(self) if f.name != "method")
        return f"Settings(method={method}, {rest})"

    @property
    def order(self) -> int:
        """Read-only alias of hydro_order (the engine's chunk builder reads it by this name)."""
        return self.hydro_order

    @property
    def atol(self) -> float:
        return self.controller.atol

    @property
    def periodic_tol(self) -> float:
        """The cycle tolerance in force: cycle_tol, or atol when not set."""
        return self.controller.atol if self.cycle_tol is None else self.cycle_tol

    def with_(self, **changes) -> "Settings":
        """A copy with some settings changed. Keys are Settings fields, controller fields
        (atol, rtol, dt0, max_steps, ...), `tol` (= atol), `order` (= hydro_order, the
        scenario key's name) and newton_tol / max_newton;
        None values are ignored, so optional keyword arguments can be passed straight on."""
        changes = {k: v for k, v in changes.items() if v is not None}
        if "tol" in changes:
            changes["atol"] = changes.pop("tol")
        if "order" in changes:
            changes["hydro_order"] = changes.pop("order")
        ctl = {k: changes.pop(k) for k in list(changes) if k in _CONTROLLER_KEYS}
        newton = {}
        if "newton_tol" in changes:
            newton["tol"] = changes.pop("newton_tol")
        if "max_newton" in changes:
            newton["max_iter"] = changes.pop("max_newton")
        unknown = set(changes) - _SETTINGS_KEYS
        if unknown:
            raise TypeError(f"settings: unknown setting(s) {sorted(unknown)}")
        out = self
        if ctl:
            changes["controller"] = replace(self.controller, **ctl)
        if newton:
            changes["newton"] = replace(self.newton, **newton)
        return replace(out, **changes) if changes else out


_CONTROLLER_KEYS = {f.name for f in fields(PIController)}
_SETTINGS_KEYS = {f.name for f in fields(Settings)}
DEFAULT_SETTINGS = Settings()
