"""Periodic cycles of swimmers: the steady state of each swimmer, then one field period
sampled densely from it, as bead positions and as the loop (x12, x23) in configuration
space. Shared by the phase diagram (its representative swimmers) and the curvature map."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fields import Field, Triangle
from ..model import shape
from ..population import Population
from ..engine import simulate, simulate_reduced, steady_state
from ..solve import Settings
from ..status import Status

#: the quasi-static field of the paper's phase diagram: 0 -> 1 -> 0 at dh/dt = 1e-3
QUASI_STATIC = dict(hi=1.0, lo=0.0, dbdt=1e-3)


def quasi_static_field() -> Triangle:
    """triangle(hi = 1, lo = 0, dbdt = 1e-3): period 2000, the swimmer stays close to equilibrium."""
    return Triangle(**QUASI_STATIC)


@dataclass
class Cycles:
    """One field period of the periodic state of each swimmer.

    t (T,): times from 0 to the period; h (T,): the field; x (T, N, 3): bead positions;
    displacement (N,): per cycle from the steady-state run; status (N,): the worse of the
    steady-state and the sampling run (Status codes)."""

    population: Population
    field: Field
    t: np.ndarray
    h: np.ndarray
    x: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    status: np.ndarray

    @property
    def x12(self) -> np.ndarray:
        return shape(self.x)[0]

    @property
    def x23(self) -> np.ndarray:
        return shape(self.x)[1]

    @property
    def ok(self) -> np.ndarray:
        return self.status == Status.OK

    def loop(self, i: int) -> np.ndarray:
        """(T, 2) loop of swimmer i in configuration space (x12, x23)."""
        return np.stack([self.x12[:, i], self.x23[:, i]], axis=-1)


def _check_cycle_inputs(field: Field, samples):
    if field.period is None:
        raise ValueError(f"field: a periodic field is needed, {field!r} has none")
    if int(samples) != samples or samples < 3:
        raise ValueError(f"samples: need a whole number >= 3 per period, got {samples!r}")


def iter_cycles(population: Population, field: Field, samples: int = 4001, *, chunk: int | None = None,
                settings: Settings | None = None, progress=None, allow_unsafe: bool = False, **overrides):
    """Steady state of every swimmer (one batch), then one period sampled from each final
    state, `chunk` swimmers at a time (memory is samples x chunk x 3 doubles). `settings`
    (swarm.Settings, default Settings()) and keyword overrides (tol=, hydro_order=, ...) are
    passed unchanged to both engine runs.

    Returns (steady, chunks): the SteadyState of the whole population and an iterator of
    (slice, Cycles) for consecutive slices of it."""
    _check_cycle_inputs(field, samples)
    engine = dict(progress=progress, allow_unsafe=allow_unsafe, **overrides)
    ss = steady_state(population, field, settings, **engine)
    P, n = float(field.period), population.size
    chunk = n if chunk is None else max(1, int(chunk))

    def chunks():
        for lo in range(0, n, chunk):
            sl = slice(lo, min(n, lo + chunk))
            tr = simulate(population[sl], field, 0.0, P, samples=int(samples), x0=ss.final_x[sl], settings=settings,
                          **engine)
            status = np.where(ss.status[sl] != Status.OK, ss.status[sl], tr.status)
            yield sl, Cycles(population[sl], field, tr.t, np.asarray(field(tr.t), dtype=float), tr.x,
                             ss.displacement[sl], ss.velocity[sl], status)

    return ss, chunks()


def periodic_cycles(population: Population, field: Field, samples: int = 4001, **options) -> Cycles:
    """The periodic cycle of every swimmer, `samples` evenly spaced times per period (first
    and last included); options as for `iter_cycles`."""
    _, parts = iter_cycles(population, field, samples, **options)
    parts = [c for _, c in parts]
    first = parts[0]
    return Cycles(population, field, first.t, first.h, np.concatenate([c.x for c in parts], axis=1),
                  *(np.concatenate([getattr(c, k) for c in parts]) for k in ("displacement", "velocity", "status")))


def cycle_events(cycles: Cycles) -> dict[str, np.ndarray]:
    """When each spring separates and collapses during the cycle (arrays of length N).

    A spring "separates" when its length rises through the middle of its range over the
    cycle and "collapses" when it falls through it (linear interpolation between samples).
    Times are measured from the time of the field maximum, so along a single up-down
    field cycle separations come first. Returns t_ and h_ (field at the event) for
    separate12, separate23, collapse12, collapse23, and range12, range23 (max - min)."""
    return sampled_events(cycles.t, cycles.h, cycles.x, cycles.field.table, float(cycles.field.period))


def sampled_events(t, h, x, table, P: float) -> dict[str, np.ndarray]:
    """`cycle_events` of sampled bead positions x (T x N x 3) at times t with field values
    h, `table` the field's piece table (evaluated at the event times) and P its period.
    Every swimmer's events come from its own column alone."""
    t_top = t[int(np.argmax(h))]
    x12, x23 = shape(x)
    out = {}
    for name, y in (("12", x12), ("23", x23)):
        lo, hi = y.min(axis=0), y.max(axis=0)
        mid = 0.5 * (lo + hi)
        out["range" + name] = hi - lo
        above = y > mid
        for kind, edge in (("separate", ~above[:-1] & above[1:]), ("collapse", above[:-1] & ~above[1:])):
            # several crossings (chatter at a jump): the first after the field maximum
            i = np.arange(y.shape[1])
            k = np.where(edge, np.arange(1, y.shape[0])[:, None], -1)
            rel = np.where(k >= 0, (t[np.maximum(k, 0)] - t_top) % P, np.inf)
            kk = np.where(np.isfinite(rel.min(axis=0)), k[np.argmin(rel, axis=0), i], 1)
            y0, y1 = y[kk - 1, i], y[kk, i]
            w = np.clip(np.divide(mid - y0, y1 - y0, out=np.zeros_like(mid), where=y1 != y0), 0.0, 1.0)
            te = t[kk - 1] + w * (t[kk] - t[kk - 1])
            found = np.isfinite(rel.min(axis=0))
            out["t_" + kind + name] = np.where(found, (te - t_top) % P, np.nan)
            out["h_" + kind + name] = np.where(found, table(te), np.nan)
    return out


def events_reducer(chunk, outputs: dict) -> dict:
    """The `simulate_reduced` reduction of one sampled period: its cycle events in place of
    the samples (chunk.params: sample_t, sample_h, events_table, period), beside the
    status, final state and counters of the chunk's swimmers."""
    p = chunk.params
    events = sampled_events(p["sample_t"], p["sample_h"], outputs["x"], p["events_table"], float(p["period"]))
    return {**{k: v for k, v in outputs.items() if k != "x"}, **events}


def iter_cycle_events(population: Population, field: Field, samples: int = 4001, *, chunk: int | None = None,
                      settings: Settings | None = None, progress=None, allow_unsafe: bool = False, **overrides):
    """Steady state of every swimmer, then one period sampled from each final state and
    reduced to its cycle events where it is integrated (a cluster worker keeps and returns
    only those), `chunk` swimmers per sampling batch (memory: samples x chunk x 3 doubles
    in flight at most): (steady, events dict, status: the worse of the two runs). The
    events equal `cycle_events` of `iter_cycles`' cycles, swimmer by swimmer."""
    _check_cycle_inputs(field, samples)
    engine = dict(progress=progress, allow_unsafe=allow_unsafe, **overrides)
    ss = steady_state(population, field, settings, **engine)
    P, n = float(field.period), population.size
    t = np.linspace(0.0, P, int(samples))
    extra = {"sample_h": np.asarray(field(t), dtype=float), "events_table": field.table, "period": P}
    step = n if chunk is None else max(1, int(chunk))
    status, events = np.array(ss.status), {}
    for lo in range(0, n, step):
        sl = slice(lo, min(n, lo + step))
        r = simulate_reduced(population[sl], field, 0.0, P, t, ss.final_x[sl], events_reducer, extra, settings,
                             **engine)
        status[sl] = np.where(ss.status[sl] != Status.OK, ss.status[sl], r["status"])
        for k in r:
            if k.startswith(("t_", "h_", "range")):
                events.setdefault(k, np.full(n, np.nan))[sl] = r[k]
    return ss, events, status


def refine_cycles(cycles: Cycles, max_step: float = 0.05, rounds: int = 6, max_samples: int = 200_000, *,
                  settings: Settings | None = None, allow_unsafe: bool = False, **overrides) -> Cycles:
    """Resample the cycles until consecutive points of every loop lie at most `max_step`
    apart in (x12, x23): collapses and detachments take a tiny fraction of a slow period,
    and a loop sampled evenly in time cuts straight across them. Each round adds evenly
    spaced times inside the intervals that are too long and integrates again from the
    same periodic start (the integration itself does not depend on the sample times).
    `settings` and keyword overrides as for `iter_cycles` (use the same as for the cycles)."""
    pop, field, P = cycles.population, cycles.field, float(cycles.field.period)
    t, x, status = cycles.t, cycles.x, cycles.status
    for _ in range(int(rounds)):
        d = np.hypot(*(np.diff(s, axis=0) for s in shape(x)))
        longest = np.max(np.where(np.isfinite(d), d, 0.0), axis=1)
        add = np.minimum(np.ceil(longest / max_step).astype(int) - 1, 2000)
        if not np.any(add > 0) or t.size + add.sum() > max_samples:
            break
        extra = [t[i] + (t[i + 1] - t[i]) * np.arange(1, k + 1) / (k + 1) for i, k in enumerate(add) if k > 0]
        t = np.unique(np.concatenate([t, *extra]))
        tr = simulate(pop, field, 0.0, P, samples=t, x0=x[0], settings=settings, progress=False,
                      allow_unsafe=allow_unsafe, **overrides)
        x = tr.x
        status = np.where(status != Status.OK, status, tr.status)
    return Cycles(pop, field, t, np.asarray(field(t), dtype=float), x, cycles.displacement, cycles.velocity, status)


#: one swimmer of each of the paper's three regimes under the quasi-static field (l2 = 25,
#: c2 = 10; the markers of paper Fig. 3a): from the full loop, a softer first spring gives
#: late detachment and a shorter one early collapse
DEFAULT_LOOP_SWIMMERS = {
    "full loop": dict(l1=18.75, l2=25.0, c1=7.5, c2=10.0),
    "late detachment": dict(l1=18.75, l2=25.0, c1=3.5, c2=10.0),
    "early collapse": dict(l1=11.25, l2=25.0, c1=9.0, c2=10.0),
}
