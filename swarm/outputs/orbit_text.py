"""The orbit-from-rest check of a steady run (swarm.orbits) as the JSON and the summary give it."""

from __future__ import annotations

import math

import numpy as np

from ..orbits import FAILED, ORBIT_TOL, OTHER, REST_CYCLES, SETTLE_TOL, UNCHECKED, UNSETTLED, OrbitCheck
from .tables import plural

SHOWN = 5  # flagged swimmers listed by name in the summary


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def orbit_row(check: OrbitCheck, i: int, units) -> dict:
    """Swimmer i's check: verdict, velocity from rest (a/tau and um/s, None where not
    followed), cycles followed, and whether the start-up pulse brings it onto the reported
    orbit (None where it was not tried)."""
    v = float(check.velocity[i])
    tried = bool(check.pulse_tried[i])
    return {"verdict": str(check.verdict[i]), "velocity": _num(v), "velocity_um_s": _num(float(units.velocity_um_s(v))),
            "cycles": int(check.cycles[i]), "pulse_reaches": bool(check.pulse_reaches[i]) if tried else None}


def orbit_summary(check: OrbitCheck) -> dict:
    """The run's check: the criterion, the count of each verdict, the start-up pulse."""
    verdicts, counts = np.unique(check.verdict, return_counts=True)
    out = {"criterion": {"orbit_tol": ORBIT_TOL, "settle_tol": SETTLE_TOL, "max_cycles": REST_CYCLES},
           "counts": {str(v): int(c) for v, c in zip(verdicts, counts)}, "flagged": int(check.flagged.sum()),
           "pulse": None, "elapsed_s": check.elapsed_s}
    if check.pulse is not None:
        out["pulse"] = {**check.pulse.to_json(), "field": check.pulse.snippet(),
                        "tried": int(check.pulse_tried.sum()), "reaches": int(check.pulse_reaches.sum())}
    return out


def orbit_lines(check: OrbitCheck, steady, name) -> list[str]:
    """The summary's lines: one when every swimmer from rest meets the reported orbit, else
    the swimmers that do not (both velocities; name(i) names swimmer i), and the start-up
    pulse that reaches it."""
    u = steady.units
    n = int(np.sum(check.verdict != UNCHECKED))
    flagged = np.flatnonzero(check.flagged)
    failed = int(np.sum(check.verdict == FAILED))
    took = (f"{check.elapsed_s:.2f} s; run.check_rest = false skips it"
            + (f"; the integration from rest failed for {failed} (verdict \"failed\" in the JSON)" if failed else ""))
    if not flagged.size:
        each = "each settles" if not failed else f"{n - failed} settle"
        return [f"orbit from rest: {plural(n, 'swimmer')} checked, {each} on the orbit reported "
                f"(within {ORBIT_TOL:g} a; {took})"]
    lines = [f"orbit from rest: {flagged.size} of {plural(n, 'swimmer')} started from rest "
             f"{'settles' if flagged.size == 1 else 'settle'} on another orbit than the one reported (the collapse "
             "is hysteretic; the reported orbit is the one reached from the collapsed start; shapes compared at "
             f"the same phase within {ORBIT_TOL:g} a; {took}):"]
    for i in flagged[:SHOWN]:
        v, vr = float(steady.velocity[i]), float(check.velocity[i])
        how = (f"after {check.cycles[i]} cycles" if check.verdict[i] == OTHER
               else f"still changing after {check.cycles[i]} cycles, its last cycle")
        lines.append(f"  {name(int(i))}: reported {v:.5g} a/tau ({float(u.velocity_um_s(v)):.4g} um/s), from rest "
                     f"{vr:.5g} a/tau ({float(u.velocity_um_s(vr)):.4g} um/s, {how})")
    if flagged.size > SHOWN:
        lines.append(f"  and {flagged.size - SHOWN} more (orbit_from_rest of each swimmer in the JSON)")
    p = check.pulse
    if p is not None:
        tried, reach = int(check.pulse_tried.sum()), int(check.pulse_reaches.sum())
        down = f", ramp down to {p.h_enter:.4g}" if p.h[-1] != p.h[1] else ""
        unsettled = " (or where it has not settled from rest)" if np.any(check.verdict == UNSETTLED) else ""
        who = (f"the reported orbit is the faster one{unsettled}" if tried == flagged.size else
               f"{tried} of them swim faster on the reported orbit{unsettled}")
        lines.append(f"  {who}: to reach it from rest, play a start-up pulse: from h = 0 ramp to {p.h[1]:g} at "
                     f"dh/dt = 0.59, hold {p.t[2] - p.t[1]:g} tau{down}, then the periodic field from its t = "
                     f"{p.t_enter:.6g} tau (its highest h); simulated, it reaches the reported orbit for {reach} of "
                     f"{plural(tried, 'swimmer')} tried. The pulse as a field:")
        lines += ["    " + ln for ln in p.snippet().splitlines()]
    faster = int(np.sum((check.verdict == OTHER) & (np.abs(check.velocity) > np.abs(steady.velocity))))
    if faster:
        lines.append(f"  {faster} of them swim faster from rest: start from rest, no pulse is needed")
    return lines
