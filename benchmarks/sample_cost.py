"""Cost and accuracy of the samples of a simulation (README, "The engine", Samples).

    PYTHONPATH=$PWD python benchmarks/sample_cost.py

For swarm-1000 and the triangle optimum: steps per swimmer of the steady state and of one
period from the periodic state with 2 and with 201 samples (what `swarm run` records);
for 300 wide-box designs under five fields: ok simulations with a sample outside the FENE
domain, and the largest difference between a sample and integrating to its time.
"""

import sys
from pathlib import Path

import numpy as np

import swarm
from swarm.scenario import load

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from test_samples import FIELDS, wide_box  # noqa: E402

for name in ("swarm-1000", "paper-triangle-optimum"):
    sc = load(ROOT / "scenarios" / f"{name}.toml")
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
