"""The evolutionary search: an evosax strategy (CMA_ES by default) asks for a population
of points of the unit cube, a fitness function scores them (one engine launch per
generation), and the strategy is told the result. Seeded (jax PRNG key from `seed`), so
a run with the same settings repeats exactly; stops early on stagnation.

evosax minimizes; the fitness functions here are maximized, so the strategy is told
-fitness. Distribution-based strategies start from their mean at the start point with
step size `sigma` (in unit-cube coordinates, i.e. a fraction of each parameter's range);
population-based ones start from a population drawn around the start point.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

DEFAULT_STRATEGY = "CMA_ES"


def strategy_names() -> list[str]:
    """Names of the evosax strategies that can be selected (`strategy = "..."`)."""
    import inspect

    from evosax.algorithms import algorithms

    def simple(cls):  # constructible from (population_size, solution) alone
        ps = inspect.signature(cls.__init__).parameters.values()
        return all(p.default is not inspect.Parameter.empty or p.name in ("self", "population_size", "solution")
                   or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) for p in ps)

    return sorted(n for n, cls in algorithms.items() if simple(cls))


def make_strategy(name: str, population: int, dim: int):
    """The evosax strategy `name` for `population` candidates in `dim` dimensions, with
    its default parameters: (strategy, params, distribution_based)."""
    import jax.numpy as jnp
    from evosax.algorithms import algorithms, distribution_based_algorithms

    if name not in algorithms:
        raise ValueError(f"strategy: unknown evosax strategy {name!r} (known: {', '.join(sorted(algorithms))})")
    try:
        es = algorithms[name](population_size=int(population), solution=jnp.zeros(dim))
    except TypeError as e:
        raise ValueError(f"strategy: {name} needs settings this command does not provide ({e})") from None
    import jax

    # default_params is a chain of small jnp operations: traced as one function it compiles
    # once instead of op by op (seconds saved at start-up)
    try:
        params = jax.jit(lambda: es.default_params)()
    except jax.errors.JAXTypeError:  # a strategy whose defaults need concrete values
        params = es.default_params
    return es, params, name in distribution_based_algorithms


@dataclass
class Generation:
    """What one generation produced: its index (0-based), candidates u (n, dim), fitness
    (n,), the step size (nan when the strategy has none), and the best so far."""

    index: int
    u: np.ndarray
    fitness: np.ndarray
    sigma: float
    best_fitness: float
    best_u: np.ndarray
    info: object = None  # whatever the fitness function returned besides the fitness


@dataclass
class SearchResult:
    best_u: np.ndarray
    best_fitness: float
    best_info: object
    best_index: int  # candidate index within its generation
    best_generation: int
    generations: int
    evaluations: int
    stop: str  # "generations", "stagnation" or "converged"
    history: list[Generation] = field(default_factory=list)
    start_fitness: float = float("nan")  # the start's fitness: the incumbent the search must beat


def search(fitness_fn: Callable, x0, *, population: int = 32, generations: int = 150, seed: int = 0,
           strategy: str = DEFAULT_STRATEGY, sigma: float = 0.1, patience: int = 30, min_improvement: float = 1e-5,
           min_sigma: float = 1e-7, callback: Callable | None = None, start_fitness: float | None = None
           ) -> SearchResult:
    """Maximize `fitness_fn` starting from x0 (dim,) in the unit cube.

    fitness_fn(u) takes all candidates of a generation, u (n, dim), and returns
    (fitness (n,), info); info is kept for the best candidate (what `best_info` holds).
    Stops after `generations`, or when the best fitness has not risen by more than
    `min_improvement` for `patience` generations ("stagnation"), or when the step size of
    a strategy that has one falls below `min_sigma` ("converged"). `callback(Generation)`
    is called after every generation. Elitism: the start x0 is the first incumbent (its
    fitness `start_fitness` when the caller evaluated it, else evaluated here, not counted
    among the generations' evaluations), so the result is never worse than the start.
    The search runs in 32-bit jax types whatever the process-wide jax_enable_x64 setting
    (another module may turn it on), so a seed gives the same run everywhere.
    """
    from ..x64 import enable_x64

    with enable_x64(False):
        return _search(fitness_fn, x0, population, generations, seed, strategy, sigma, patience, min_improvement,
                       min_sigma, callback, start_fitness)


def _search(fitness_fn, x0, population, generations, seed, strategy, sigma, patience, min_improvement, min_sigma,
            callback, start_fitness=None) -> SearchResult:
    import jax
    import jax.numpy as jnp

    x0 = np.asarray(x0, dtype=float)
    es, params, distribution = make_strategy(strategy, population, x0.size)
    if hasattr(params, "std_init"):
        params = params.replace(std_init=jnp.asarray(float(sigma)))
    key = jax.random.key(int(seed))
    key, k_init = jax.random.split(key)
    best = dict(f=-np.inf, u=x0.copy(), info=None, index=-1, gen=-1)
    history: list[Generation] = []
    evaluations = 0

    def score(u, g):
        nonlocal evaluations
        f, info = fitness_fn(np.asarray(u, dtype=float))
        f = np.asarray(f, dtype=float)
        evaluations += f.size
        i = int(np.argmax(f))
        if f[i] > best["f"]:
            best.update(f=float(f[i]), u=np.asarray(u[i], dtype=float).copy(), info=(info, i), index=i, gen=g)
        return f, info

    if start_fitness is not None:  # elitism: the caller's start evaluation is the incumbent
        best.update(f=float(start_fitness), u=x0.copy(), gen=-1)
    if distribution:
        if start_fitness is None:  # elitism: the start is evaluated first and kept as the incumbent
            n = evaluations
            f0, _ = score(x0[None], -1)
            start_fitness, evaluations = float(f0[0]), n
        state = es.init(k_init, jnp.asarray(x0, dtype=jnp.float32), params)
    else:
        k_pop, k_init = jax.random.split(k_init)
        u0 = np.array(x0 + sigma * jax.random.normal(k_pop, (population, x0.size)), dtype=float)
        u0[0] = x0
        f0, _ = score(u0, -1)
        start_fitness = float(f0[0]) if start_fitness is None else start_fitness
        state = es.init(k_init, jnp.asarray(u0, dtype=jnp.float32), jnp.asarray(-f0, dtype=jnp.float32), params)
    # strong dtypes from the start, so that ask and tell compile once, not again after the
    # first generation turned the weakly typed initial values into float32
    state = jax.jit(lambda s: jax.tree.map(lambda x: jnp.asarray(x, dtype=x.dtype), s))(state)
    stop, last_gain, g = "generations", 0, 0
    for g in range(int(generations)):
        key, k_ask, k_tell = jax.random.split(key, 3)
        u, state = es.ask(k_ask, state, params)
        prev = best["f"]
        f, info = score(np.asarray(u), g)
        state, _ = es.tell(k_tell, u, jnp.asarray(-f, dtype=jnp.float32), state, params)
        step = float(np.max(np.asarray(state.std))) if hasattr(state, "std") else float("nan")
        gen = Generation(g, np.asarray(u, dtype=float), f, step, best["f"], best["u"], info)
        history.append(gen)
        if callback is not None:
            callback(gen)
        if best["f"] > prev + min_improvement or g == 0:
            last_gain = g
        if g == int(generations) - 1:
            break
        if g - last_gain >= patience:
            stop = "stagnation"
            break
        if step < min_sigma:
            stop = "converged"
            break
    info, index = best["info"] if best["info"] is not None else (None, -1)
    return SearchResult(best["u"], best["f"], info, index, best["gen"], len(history), evaluations, stop, history,
                        start_fitness)
