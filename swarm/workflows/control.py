"""`swarm control`: a [design] section's schedule played in rounds and re-planned from tracked
positions (swarm.control), either over the line protocol (a laboratory's tracker on stdin and
stdout) or against simulated swimmers in every stress case, open loop beside closed loop."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..control.controller import Setup
from ..control.loop import run_loop, truths
from ..control.protocol import serve
from ..control.setup import build_setup
from ..outputs.io import Outputs, write_json
from ..scenario import Scenario


def output_paths(sc: Scenario, out_dir: str | None, what: str) -> dict:
    """{"report": JSON, "recording": .rrd}: control.report (the recording beside it) unless --out,
    else NAME-WHAT.json and NAME-WHAT.rrd in out_dir (default: the current folder)."""
    spec = sc.sections["control"]
    report = Path(spec.report) if out_dir is None and spec.report else Path(out_dir or ".") / f"{sc.name}-{what}.json"
    return {"report": report, "recording": report.with_suffix(".rrd")}


def write_outputs(sc: Scenario, paths: dict, report: dict, experiments: dict, summary: str) -> dict:
    """The JSON report and the recording (swarm.outputs.recording.control), each atomically."""
    from ..outputs.recording.control import write_control_recording

    with Outputs(paths):  # both files or neither
        write_json(paths["report"], {**report, "written": {k: str(v) for k, v in paths.items()}})
        write_control_recording(paths["recording"], sc.name, experiments, summary, sc.text)
    return {k: str(v) for k, v in paths.items()}


def estimates_text(est: dict, truth: dict | None = None) -> str:
    """Every estimate of a message's `estimate` ({"gain": ..., "height": ..., "magnetic": {family:
    ...}}) as `name [truth: ]est [95 % lo, hi]`, joined by "; " (the hidden truths with --simulate)."""
    truth = truth or {}

    def one(label, e, t, fmt):
        head = f"{label} {fmt(t)}: est" if t is not None else label
        return f"{head} {fmt(e['value'])} [95 % {fmt(e['ci95'][0])}, {fmt(e['ci95'][1])}]"

    parts = []
    if "gain" in est:
        parts.append(one("field gain", est["gain"], truth.get("gain"), lambda x: f"{x:.4f}"))
    if "height" in est:
        parts.append(one("height offset", est["height"], truth.get("height"), lambda x: f"{x:+.3f} a"))
    for fam, e in est.get("magnetic", {}).items():
        parts.append(one(f"{fam} magnetic", e, truth.get("magnetic", {}).get(fam), lambda x: f"{x:.4f}"))
    return "; ".join(parts)


@dataclass
class ControlRun:
    """One experiment over the line protocol: every message in and out, in order."""

    scenario: Scenario
    setup: Setup
    record: list
    elapsed_s: float
    written: dict = field(default_factory=dict)

    @property
    def outcome(self) -> str:
        last = [r["out"] for r in self.record if "out" in r][-1]
        return "done" if last["type"] == "done" else "stopped"

    def to_json(self) -> dict:
        return {"scenario": self.scenario.name, "outcome": self.outcome, "open_loop": [s.to_json() for s in
                                                                                      self.setup.plan0],
                "messages": self.record, "elapsed_s": self.elapsed_s, "written": self.written}

    def text(self) -> str:
        outs = [r["out"] for r in self.record if "out" in r]
        plays = [m for m in outs if m["type"] == "play"]
        errors = [m for m in outs if m["type"] == "error"]
        est = next((m["estimate"] for m in reversed(outs) if "estimate" in m), None)
        line = f"swarm control {self.scenario.name}: {self.outcome} after {len(plays)} round(s), {len(errors)} error(s)"
        if est:
            line += "; " + estimates_text(est)
        return line

    def write(self, out_dir: str | None = None) -> dict:
        msgs = [r["out"] for r in self.record if "out" in r]
        self.written = write_outputs(self.scenario, output_paths(self.scenario, out_dir, "control"), self.to_json(),
                                     {"experiment": msgs}, self.text())
        return self.written


def run_control(sc: Scenario, instream=None, outstream=None, device: str | None = None, out_dir: str | None = None,
                write: bool = True) -> ControlRun:
    """Serve the line protocol (swarm.control.protocol) until the schedule is played."""
    from ..control.controller import Controller

    t0 = time.perf_counter()
    setup = build_setup(sc, device)
    if write:
        Outputs(output_paths(sc, out_dir, "control"))  # every path checked before the experiment
    spec = sc.sections["control"]
    others = [g.name for g in sc.groups if g.name not in setup.names]
    um = float(sc.units.length_um(1.0))
    hello = {"scenario": sc.name, "families": setup.names, "targets_um": [float(t * um) for t in setup.targets],
             "bands_um": [float(b * um) for b in setup.bands], "round_periods": spec.round_periods,
             "open_loop": [s.to_json() for s in setup.plan0], "waveforms": setup.lib.describe(),
             "unknowns": list(spec.unknowns), "tau_s": float(sc.units.time_s(1.0))}
    record = serve(Controller(setup), instream or sys.stdin, outstream or sys.stdout, families=setup.names,
                   others=others, um_per_a=um, tau_s=float(sc.units.time_s(1.0)), timeout_s=spec.timeout_s,
                   hello=hello)
    out = ControlRun(sc, setup, record, time.perf_counter() - t0)
    if write:
        out.write(out_dir)
    return out


@dataclass
class SimulatedControl:
    """Open and closed loop on the same members and truths (swarm.control.loop), per case."""

    scenario: Scenario
    setup: Setup
    cases: list  # per truth: {"name", "what", "gain", "truth", "estimate", "open": shares, "closed": shares, ...}
    elapsed_s: float
    written: dict = field(default_factory=dict)

    def failed_open(self, row) -> bool:
        return min(s["share"] for s in row["open"]) < self.setup.fraction

    def held_closed(self, row) -> bool:
        return min(s["share"] for s in row["closed"]) >= self.setup.fraction

    def to_json(self) -> dict:
        decide = [c["decide_s_max"] for c in self.cases]
        return {"scenario": self.scenario.name, "fraction": self.setup.fraction, "open_loop": [
            s.to_json() for s in self.setup.plan0], "cases": self.cases, "elapsed_s": self.elapsed_s,
            "decide_s_max": max(decide) if decide else None, "written": self.written,
            "closed_loop_holds_where_open_fails": all(self.held_closed(c) for c in self.cases if self.failed_open(c))}

    def text(self) -> str:
        f = self.setup.fraction
        out = [f"swarm control {self.scenario.name} --simulate: share of each family inside its band, open loop -> "
               f"closed loop [95 % Wilson interval], requested {100 * f:g} % ({self.elapsed_s:.1f} s)"]
        for c in self.cases:
            cells = []
            for o, k in zip(c["open"], c["closed"]):
                cells.append(f"{o['family']} {100 * o['share']:5.1f}% [{100 * o['ci95'][0]:.1f}, {100 * o['ci95'][1]:.1f}]"
                             f" -> {100 * k['share']:5.1f}% [{100 * k['ci95'][0]:.1f}, {100 * k['ci95'][1]:.1f}]"
                             + ("" if k["share"] >= f else "!"))
            out.append(f"  {c['name']:<22} " + "   ".join(cells) + "   " + estimates_text(c["estimate"], c["truth"])
                       + f", {c['replans']} re-plan(s), {c['rounds']} rounds")
        worst = max(c["decide_s_max"] for c in self.cases) if self.cases else 0.0
        med = float(np.median([d for c in self.cases for d in c["decide_s"]])) if self.cases else 0.0
        full = max(c["round_s"] for c in self.cases) if self.cases else 0.0
        out.append(f"  decisions after a round: median {med:.2f} s, slowest {worst:.2f} s; a full round "
                   f"({self.setup.control.round_periods} periods) lasts {full:.2f} s in the laboratory")
        lab = [d for c in self.cases for d in c.get("lab_wait_s", [])]
        if lab:
            ref = float(np.median([d for c in self.cases for d in c["reference_s"]]))
            plan = float(np.median([d for c in self.cases for d in c["plan_s"]]))
            out.append(f"  in the laboratory (the reference running while a round plays) the field would wait "
                       f"after a round: median {np.median(lab):.2f} s, slowest {max(lab):.2f} s (the reference's "
                       f"runs through a round: median {ref:.2f} s; the estimate and the plan after the observation: "
                       f"median {plan:.2f} s)")
        bad = [c["name"] for c in self.cases if self.failed_open(c) and not self.held_closed(c)]
        fails = [c["name"] for c in self.cases if self.failed_open(c)]
        out.append("  open loop below the requested share in: " + (", ".join(fails) or "no case")
                   + ("; the closed loop holds every family there" if fails and not bad else "")
                   + (f"; the closed loop too in: {', '.join(bad)}" if bad else ""))
        return "\n".join(out)

    def write(self, out_dir: str | None = None) -> dict:
        self.written = write_outputs(self.scenario, output_paths(self.scenario, out_dir, "control-simulated"),
                                     self.to_json(), {c["name"]: c["messages"] for c in self.cases}, self.text())
        return self.written


def laboratory_wait(msgs: list, tau: float) -> dict:
    """What a laboratory would wait for the command after each round, where the reference's runs
    start as the round is sent and the round lasts its duration: max(0, reference_s - the round's
    duration) + the decision's own time after the observation (decide_s - wait_s). In --simulate
    the simulated swimmers' runs stand for the round and may last longer or shorter than it."""
    ref, plan, lab = [], [], []
    for prev, m in zip(msgs, msgs[1:]):
        if "reference_s" in m and prev["type"] == "play":
            ref.append(m["reference_s"])
            plan.append(max(0.0, m["decide_s"] - m["wait_s"]))
            lab.append(max(0.0, m["reference_s"] - prev["duration"] * tau) + plan[-1])
    return {"reference_s": ref, "plan_s": plan, "lab_wait_s": lab} if lab else {}


def run_simulated(sc: Scenario, device: str | None = None, out_dir: str | None = None, write: bool = True,
                  log=None) -> SimulatedControl:
    """Play the loop against simulated swimmers in every truth, open and closed (swarm.control.loop)."""
    t0 = time.perf_counter()
    setup = build_setup(sc, device)
    if write:
        Outputs(output_paths(sc, out_dir, "control-simulated"))  # every path checked before the work
    spec = sc.sections["control"]
    kw = dict(track_sd=spec.tracking_error_um / float(sc.units.length_um(1.0)), missing=spec.missing, seed=spec.seed,
              noise_seed=sc.environment.seed, settings=setup.posterior.settings,
              steps_per_period=sc.environment.steps_per_period, max_motion=sc.environment.max_motion, units=sc.units)
    tau = float(sc.units.time_s(1.0))
    rows = []
    for truth in truths(sc, setup, spec.members, spec.seed, spec.cases):
        if log:
            log(f"case {truth.name!r}: {truth.pop.size} members, open loop then closed loop")
        runs = {k: run_loop(setup, truth, k == "closed", **kw) for k in ("open", "closed")}
        msgs = runs["closed"].messages
        decide = [m["decide_s"] for m in msgs if "decide_s" in m]
        rows.append({"name": truth.name, "what": truth.what, "gain": truth.gain,
                     "truth": truth.truth(spec.unknowns),
                     "open": runs["open"].shares(setup, truth.family),
                     "closed": runs["closed"].shares(setup, truth.family),
                     "estimate": msgs[-1]["estimate"], "rounds": sum(m["type"] == "play" for m in msgs),
                     "replans": sum(m.get("decision") == "re-plan" for m in msgs),
                     "schedule": {k: [m["segments"] for m in r.messages if m["type"] == "play"] for k, r in runs.items()},
                     "messages": msgs,
                     "decide_s_max": max(decide) if decide else 0.0, "decide_s": decide, **laboratory_wait(msgs, tau),
                     "round_s": max(m["duration"] * tau for m in msgs if m["type"] == "play"),
                     "elapsed_s": {k: r.elapsed_s for k, r in runs.items()}})
    out = SimulatedControl(sc, setup, rows, time.perf_counter() - t0)
    if write:
        out.write(out_dir)
    return out
