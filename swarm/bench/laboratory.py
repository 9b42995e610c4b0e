"""The laboratory's physics measured (docs/pages/explanation/laboratory.md): `python -m swarm.bench.laboratory`.

- the wall's cost per step: the same steady states with and without a wall (the laboratory's
  kernels against the bulk ones), as time per step taken, interleaved, best of `repeat`; beside
  them the magnetic factors' cost: the same swimmers with their beads' factors spread by 0.1 % and
  no wall (the laboratory's kernels; a spread small enough to leave the orbits, and so the steps
  taken, those of the bulk run);
- the noise's cost: a noisy steady state against the deterministic engine simulating the same
  periods, same swimmers, one core;
- the weak convergence of the noisy mean velocity in the steps per period, and the scheme without
  noise against the deterministic engine;
- the flagship and the cosine optimum on the floor: velocity against the wall's height.

Results go to stdout as tables (--json: one object); progress on stderr."""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from ..engine import simulate, steady_state
from ..engine.noise import noisy_steady_state
from ..fields import Cosine, Triangle
from ..population import Population
from ..units import DEFAULT_UNITS

TRIANGLE = dict(l1=13.2, l2=17.0, c1=8.1, c2=9.8)
COSINE = dict(l1=13.7, l2=17.0, c1=6.63, c2=8.22)
HEIGHTS = (np.inf, 10.0, 5.0, 4.0, 3.0, 2.0, 1.5, 1.2)


def _pop(n, design=TRIANGLE, **lab):
    rng = np.random.default_rng(0)
    spread = {k: v * (1 + rng.uniform(-0.02, 0.02, n)) for k, v in design.items()}
    return Population(**spread, **lab)


def wall_cost(n: int, repeat: int) -> dict:
    f = Triangle(hi=1.02, lo=0.55, dbdt=0.59, phi0=0.3)
    rng = np.random.default_rng(1)
    spread = {m: 1 + rng.uniform(-0.001, 0.001, n) for m in ("m1", "m2", "m3")}
    runs = {"bulk": _pop(n), "wall": _pop(n, height=5.0), "magnetic": _pop(n, **spread)}
    for p in runs.values():  # compile both packages first
        steady_state(p[:2], f, progress=False)
    best = {name: np.inf for name in runs}
    steps = {}
    for _ in range(repeat):
        for name, p in runs.items():
            t = time.perf_counter()
            r = steady_state(p, f, progress=False, threads=1)
            dt = time.perf_counter() - t
            steps[name] = int(r.steps.sum())
            best[name] = min(best[name], dt / steps[name])
    return {"swimmers": n, "s_per_step": best, "steps": steps, "ratio": best["wall"] / best["bulk"],
            "magnetic_ratio": best["magnetic"] / best["bulk"]}


def noise_cost(n: int, cycles: int, repeat: int) -> dict:
    f = Triangle(hi=1.02, lo=0.55, dbdt=0.59, phi0=0.3)
    P, pop, kT = f.period, _pop(n), DEFAULT_UNITS.kT(300)
    headstart = 3
    noisy_steady_state(pop[:2], f, kT=kT, cycles=2, progress=False)
    simulate(pop[:2], f, t0=0.0, t1=P, samples=2, progress=False)
    best = {"deterministic": np.inf, "noisy": np.inf}
    for _ in range(repeat):
        t = time.perf_counter()
        simulate(pop, f, t0=-headstart * P, t1=cycles * P, samples=cycles + headstart + 1, progress=False, threads=1)
        best["deterministic"] = min(best["deterministic"], time.perf_counter() - t)
        t = time.perf_counter()
        noisy_steady_state(pop, f, kT=kT, cycles=cycles, headstart=headstart, progress=False, threads=1)
        best["noisy"] = min(best["noisy"], time.perf_counter() - t)
    return {"swimmers": n, "periods": cycles + headstart, "s": best, "ratio": best["noisy"] / best["deterministic"]}


def convergence(n: int, cycles: int, steps=(100, 200, 400, 800, 1600, 3200)) -> dict:
    f = Triangle(hi=1.02, lo=0.55, dbdt=0.59, phi0=0.3)
    pop = Population(**{k: [v] * n for k, v in TRIANGLE.items()})
    kT = DEFAULT_UNITS.kT(300)
    exact = float(steady_state(pop[:1], f, progress=False, atol=1e-10).velocity[0])
    rows = []
    for spp in steps:
        print(f"weak convergence: {spp} steps per period", file=sys.stderr, flush=True)
        r = noisy_steady_state(pop, f, kT=kT, cycles=cycles, steps_per_period=spp, seed=1, progress=False)
        quiet = noisy_steady_state(pop[:1], f, kT=0.0, cycles=cycles, steps_per_period=spp, progress=False)
        rows.append({"steps_per_period": spp, "mean_velocity": float(np.nanmean(r.velocity)),
                     "error": float(np.nanstd(r.velocity) / np.sqrt(n)), "no_noise": float(quiet.velocity[0])})
    return {"deterministic": exact, "swimmers": n, "cycles": cycles, "rows": rows}


def floor() -> dict:
    out = {}
    for name, design, f in (("paper-triangle-optimum", TRIANGLE, Triangle(hi=1.02, lo=0.55, dbdt=0.59, phi0=0.3)),
                            ("paper-cosine-optimum", COSINE, Cosine(hmin=0.52, hmax=0.884, dbdt=0.59, phi0=1.5))):
        pop = Population(**{k: [v] * len(HEIGHTS) for k, v in design.items()}, height=list(HEIGHTS))
        r = steady_state(pop, f, progress=False)
        out[name] = [{"height": float(h), "velocity": float(v), "of_bulk": float(v / r.velocity[0])}
                     for h, v in zip(HEIGHTS, r.velocity)]
    return out


def convergence_figure(c: dict, path: str):
    """The weak convergence plot: the noisy mean velocity (with its 95 % interval) and the scheme
    without noise against the steps per period, the deterministic engine's velocity beside them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..outputs.io import atomic_path

    rows = c["rows"]
    n = np.array([r["steps_per_period"] for r in rows])
    v = np.array([r["mean_velocity"] for r in rows])
    e = np.array([r["error"] for r in rows])
    q = np.array([r["no_noise"] for r in rows])
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    ax.errorbar(n, v, yerr=1.96 * e, fmt="o-", capsize=3, label=f"300 K: mean over {c['swimmers']} swimmers, 95 %")
    ax.plot(n, q, "s--", label="the same scheme without noise")
    ax.axhline(c["deterministic"], color="0.4", lw=1, label="deterministic engine")
    ax.set_xscale("log", base=2)
    ax.set_xticks(n, [str(int(x)) for x in n])
    ax.minorticks_off()
    ax.set_xlabel("noisy steps per field period")
    ax.set_ylabel("mean velocity (a/τ)")
    ax.set_title("Weak convergence of the noisy steady state (triangle optimum)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarm.bench.laboratory", description=__doc__.split("\n\n")[0])
    p.add_argument("--swimmers", type=int, default=256)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", metavar="PNG", help="write the weak convergence plot there")
    a = p.parse_args(argv)
    print("the wall's cost per step", file=sys.stderr, flush=True)
    report = {"wall": wall_cost(a.swimmers, a.repeat)}
    print("the noise's cost", file=sys.stderr, flush=True)
    report["noise"] = noise_cost(a.swimmers, 20, a.repeat)
    report["convergence"] = convergence(4 * a.swimmers, 20)
    report["floor"] = floor()
    if a.plot:
        convergence_figure(report["convergence"], a.plot)
    if a.json:
        print(json.dumps(report, indent=1))
        return 0
    w, nz, c = report["wall"], report["noise"], report["convergence"]
    print(f"wall (H = 5 a) against bulk, {w['swimmers']} swimmers, one core: "
          f"{1e6 * w['s_per_step']['wall']:.3f} against {1e6 * w['s_per_step']['bulk']:.3f} us per swimmer-step, "
          f"ratio {w['ratio']:.2f}")
    print(f"magnetic factors (0.1 % spread, no wall) against bulk: {1e6 * w['s_per_step']['magnetic']:.3f} us per "
          f"swimmer-step, ratio {w['magnetic_ratio']:.2f}")
    print(f"noisy steady state (300 K, {nz['periods']} periods) against the deterministic engine simulating them: "
          f"{nz['s']['noisy']:.2f} s against {nz['s']['deterministic']:.2f} s, ratio {nz['ratio']:.2f}")
    print(f"weak convergence ({c['swimmers']} swimmers, {c['cycles']} cycles, 300 K); deterministic velocity "
          f"{c['deterministic']:.5f}")
    print("steps/period  noisy mean velocity   without noise")
    for r in c["rows"]:
        print(f"{r['steps_per_period']:>12}  {r['mean_velocity']:.5f} +- {r['error']:.5f}   {r['no_noise']:.5f}")
    for name, rows in report["floor"].items():
        print(f"{name} on the floor: " + ", ".join(f"H {r['height']:g}: {r['velocity']:+.4f} ({r['of_bulk']:.3f})"
                                                 for r in rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
