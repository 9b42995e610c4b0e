"""Cost and accuracy of the samples of a simulation (README, "The engine", Samples).

    python -m swarm.bench.sample_cost

For swarm-1000 and the triangle optimum: steps per swimmer of the steady state and of one
period from the periodic state with 2 and with 201 samples (what `swarm run` records);
for 300 wide-box designs under five fields: ok simulations with a sample outside the FENE
domain, and the largest difference between a sample and integrating to its time.
(tests/test_samples.py checks the same wide box and fields.)
"""

from __future__ import annotations

import numpy as np

import swarm
from swarm.fields import Cosine, Schedule, Triangle

FIELDS = [Triangle(1.02, 0.55, 0.59, phi0=0.3), Cosine(0.52, 0.884, dbdt=0.59), Triangle(1.0, 0.0, 0.59),
          Schedule([1.0, 0.2, 0.9, 0.45], dbdt=0.59), Cosine(0.0, 1.0, dbdt=0.5)]


def wide_box(n: int, seed: int):
    """n designs of a very wide box (l in [4.5, 40], c in [0.01, 100], lmax up to l - 2.01),
    each under one of FIELDS: (population, field index, the generator for what follows)."""
    rng = np.random.default_rng(seed)
    l1, l2 = rng.uniform(4.5, 40, n), rng.uniform(4.5, 40, n)
    c1, c2 = np.exp(rng.uniform(np.log(0.01), np.log(100), (2, n)))
    lmax1, lmax2 = rng.uniform(0.01, 1, n) * (l1 - 2.01), rng.uniform(0.01, 1, n) * (l2 - 2.01)
    pop = swarm.Population(l1, l2, c1, c2, lmax1, lmax2)
    return pop, rng.integers(0, len(FIELDS), n).astype(np.int32), rng


def main() -> int:
    from swarm.scenario import load

    for name in ("swarm-1000", "paper-triangle-optimum"):
        sc = load(name)
        pop, f = sc.population, sc.field
        ss = swarm.steady_state(pop, f, settings=sc.settings)
        steps = {s: swarm.simulate(pop, f, 0.0, f.period, samples=s, x0=ss.final_x, settings=sc.settings).steps.mean()
                 for s in (2, 201)}
        print(f"{name}: steady state {ss.steps.mean():.1f} steps/swimmer; one period from the periodic state: "
              f"{steps[2]:.1f} steps/swimmer with 2 samples, {steps[201]:.1f} with 201")

    pop, fidx, rng = wide_box(300, seed=0)
    tr = swarm.simulate(pop, FIELDS, 0.0, 6.0, samples=401, field_index=fidx)
    ok = tr.status == 0
    x12, x23 = tr.x[:, :, 1] - tr.x[:, :, 0], tr.x[:, :, 2] - tr.x[:, :, 1]
    outside = ok & ~((np.abs(x12 - pop.l1) < pop.lmax1) & (np.abs(x23 - pop.l2) < pop.lmax2)).all(axis=0)
    worst = 0.0
    for k in rng.choice(np.arange(1, 400), 5, replace=False):
        to = swarm.simulate(pop, FIELDS, 0.0, tr.t[k], samples=[tr.t[k]], field_index=fidx)
        both = ok & (to.status == 0)
        worst = max(worst, float(np.max(np.abs(tr.x[k][both] - to.x[0][both]))))
    print(f"wide box, 300 designs x 5 fields, 401 samples over 6 tau: {ok.sum()} ok, {outside.sum()} of them with a "
          f"sample outside the FENE domain; largest sample - integrate-to-its-time difference {worst:.3g} (tol 1e-6)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
