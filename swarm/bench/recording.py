"""Time writing a recording: `python -m swarm.bench.recording [--swimmers 1000] [--samples 1000]`.

Simulates a heterogeneous swarm (the triangle optimum with a 3-5 % spread in l1 and c1)
under the optimal clipped triangle for three periods, then writes every swimmer and
sample to a recording and prints the simulation and write times."""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    import swarm
    from swarm.outputs.recording import write_recording

    p = argparse.ArgumentParser(prog="python -m swarm.bench.recording", description=__doc__.splitlines()[0])
    p.add_argument("--swimmers", type=int, default=1000)
    p.add_argument("--samples", type=int, default=1000)
    p.add_argument("--out", type=Path, default=None, help="keep the recording here (default: a temporary file)")
    a = p.parse_args(argv)
    rng = np.random.default_rng(0)
    n = a.swimmers
    pop = swarm.Population(l1=13.2 * (1 + 0.03 * rng.standard_normal(n)), l2=17.0,
                           c1=8.1 * (1 + 0.05 * rng.standard_normal(n)), c2=9.8)
    field = swarm.Triangle(1.02, 0.55, 0.59, phi0=0.3)
    t0 = time.perf_counter()
    tr = swarm.simulate(pop, field, 0.0, 3 * field.period, samples=a.samples)
    sim_s = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        path = a.out or Path(d) / "bench.rrd"
        half = n // 2
        groups = [("A", slice(0, half)), ("B", slice(half, n))] if half else None
        s = write_recording(path, tr, pop, field, groups=groups, max_swimmers=None, max_samples=None,
                            scenario_name="bench")
        print(f"{s.n_swimmers} swimmers x {s.n_samples} samples: simulated in {sim_s:.2f} s, "
              f"recording written in {s.elapsed_s:.2f} s ({s.bytes / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
