"""An optional second baseline: diffrax's Kvaerno5, vmapped over the swimmers in JAX (the
method the project started from). Used only when diffrax is installed; it is not a
dependency of swarm (``pip install diffrax`` adds it).

Same model (`swarm.model.shape_rate` with ``xp=jax.numpy``), variables (x12, x23, x2),
tolerance (atol = tol, rtol = 0, RMS norm, like the engine), field (the piece table,
evaluated in jnp) and algorithm as the engine: collapsed start at -headstart P, then
cycle by cycle until (x12, x23) change by less than tol over one period. The field's
kinks are given to the step-size controller as jump times. One cycle of the whole batch
is one jitted, vmapped ``diffeqsolve``; the cycle loop runs on the host and stops when
every swimmer is periodic (a swimmer's velocity is the one of its first periodic cycle).
"""

from __future__ import annotations

import importlib.util
import time

import numpy as np

from .. import model
from ..fields import Field
from ..population import Population
from .baseline import BaselineResult


def available() -> bool:
    return importlib.util.find_spec("diffrax") is not None


class Kvaerno5Anchor:
    """The compiled pieces for one field, population size and tolerance."""

    def __init__(self, population: Population, field: Field, tol: float = 1e-6, order: int = 6,
                 headstart: float = 0.3, max_steps: int = 100_000):
        import jax

        jax.config.update("jax_enable_x64", True)
        import diffrax
        import jax.numpy as jnp

        self.P = P = float(field.period)
        self.headstart = headstart
        self.tol = tol
        tab = field.table
        knots, kind, coef = jnp.asarray(tab.knots), jnp.asarray(tab.kind), jnp.asarray(tab.coef)
        n_pieces, shift = tab.n, float(tab.shift)

        def h_of_t(t):
            s = t + shift
            u = t - (jnp.floor(s / P) * P - shift)
            j = jnp.clip(jnp.searchsorted(knots, u, side="right") - 1, 0, n_pieces - 1)
            c = coef[j]
            lin = c[0] + c[1] * (u - knots[j])
            cos = c[0] + c[1] * jnp.cos(c[2] * u + c[3])
            return jnp.where(kind[j] == 1, cos, lin)

        designs = {k: jnp.asarray(getattr(population, k)) for k in ("l1", "l2", "k1", "k2", "lmax1", "lmax2")}

        def rhs(t, y, d):
            a, b, c = model.shape_rate(y[0], y[1], h_of_t(t), d, order, xp=jnp)
            return jnp.stack([a, b, c])

        term = diffrax.ODETerm(rhs)
        solver = diffrax.Kvaerno5()

        def controller(jumps):
            if hasattr(diffrax, "ClipStepSizeController"):
                return diffrax.ClipStepSizeController(diffrax.PIDController(rtol=0.0, atol=tol), jump_ts=jumps)
            return diffrax.PIDController(rtol=0.0, atol=tol, jump_ts=jumps)  # older diffrax

        def kinks(t0, t1):
            return jnp.asarray(np.asarray(field.kinks(t0, t1), float))

        def solve_one(t0, t1, ctl, y0, d):
            sol = diffrax.diffeqsolve(term, solver, t0, t1, dt0=min(1e-4, P / 10), y0=y0, args=d,
                                      stepsize_controller=ctl, max_steps=max_steps, throw=False,
                                      saveat=diffrax.SaveAt(t1=True))
            return sol.ys[-1], sol.result == diffrax.RESULTS.successful, sol.stats["num_steps"]

        t_start = -headstart * P
        head_ctl = controller(kinks(t_start, 0.0))
        cycle_kinks = kinks(0.0, P)  # the field is periodic: the kinks of [nP, (n+1)P] are these shifted
        self._head = jax.jit(jax.vmap(lambda y0, d: solve_one(t_start, 0.0, head_ctl, y0, d)))

        def cycle(n, y0, d):
            sh = n * P
            return solve_one(sh, sh + P, controller(cycle_kinks + sh), y0, d)

        self._cycle = jax.jit(jax.vmap(cycle, in_axes=(None, 0, 0)))
        h0 = float(field(t_start))
        x = np.stack([model.collapsed_state(h0, **model.design_of(population, i)) for i in range(population.size)])
        self.y0 = jnp.asarray(np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 1], x[:, 1]], axis=1))
        self.designs = designs

    def compile(self):
        """Trace and compile both solves (no result kept)."""
        y, _, _ = self._head(self.y0, self.designs)
        self._cycle(0.0, y, self.designs)[0].block_until_ready()

    def run(self, max_cycles: int = 20) -> BaselineResult:
        start = time.perf_counter()
        y, ok, steps = self._head(self.y0, self.designs)
        y, ok, steps = np.array(y), np.array(ok), np.array(steps, np.int64)
        n = y.shape[0]
        disp = np.full(n, np.nan)
        cycles = np.zeros(n, np.int32)
        done = ~ok
        for k in range(max_cycles):
            if done.all():
                break
            y1, ok1, st = self._cycle(float(k), y, self.designs)
            y1, ok1 = np.array(y1), np.array(ok1)
            live = ~done
            steps[live] += np.asarray(st, np.int64)[live]
            cycles[live] += 1
            d = y1 - y
            dd = d[:, 2] + (d[:, 1] - d[:, 0]) / 3.0
            disp[live], ok[live] = dd[live], ok1[live]
            periodic = np.maximum(np.abs(d[:, 0]), np.abs(d[:, 1])) < self.tol
            done = done | (live & (periodic | ~ok1))
            y = np.where(live[:, None], y1, y)
        status = ["ok" if o and d else ("not periodic" if o else "failed: diffrax") for o, d in zip(ok, done)]
        seconds = np.full(n, (time.perf_counter() - start) / n)
        return BaselineResult(velocity=disp / self.P, displacement=disp, cycles=cycles, status=status, nfev=None,
                              seconds=seconds, period=self.P, steps=steps)
