"""The rerun recording of `swarm control`: per experiment the controller's messages on the
timeline `round`, so the estimate and its interval can be read beside every decision.

Recording layout (timeline `round`; EXP: `experiment`, or the stress case's name with --simulate):
  /EXP/gain, /EXP/gain/ci95_lo, /EXP/gain/ci95_hi      the gain estimate and its 95 % interval (Scalars)
  /EXP/height, .../ci95_lo, .../ci95_hi                 the height offset's estimate (a), where learned
  /EXP/magnetic/<family>, .../ci95_lo, .../ci95_hi      a family's magnetic factor, where learned
  /EXP/tracked/<family>                                members tracked per family (Scalars)
  /EXP/decisions                                       the decision after every round (TextLog)
  /EXP/messages                                        every message as one JSON line (TextLog)
  /control (text), /scenario                            the summary and the scenario text

Callers pass plain dicts (the protocol's messages), so this module knows rerun and nothing of
the controller."""

from __future__ import annotations

import json

import rerun as rr
import rerun.blueprint as rrb

from .blueprint import whole_run
from .compat import time_panel
from .stream import markdown, open_stream, scenario_document, title


TITLES = {"gain": "field gain", "height": "height offset (a)", "magnetic": "magnetic factors"}


def _estimates(est: dict):
    """(entity path below the experiment, estimate) of every estimate of one message."""
    for k, v in est.items():
        if k == "magnetic":
            yield from ((f"magnetic{_path(fam)}", e) for fam, e in v.items())
        else:
            yield k, v


def _path(name: str) -> str:
    return "/" + "".join(c if c.isalnum() or c in "-_" else "_" for c in name)


def write_control_recording(path, scenario_name: str, experiments: dict, summary: str, scenario_text: str = ""):
    """Write `experiments` ({name: [messages]}) atomically as the layout above."""
    views = []
    for name, messages in experiments.items():
        p = _path(name)
        learned = {k for m in messages for k in m.get("estimate", {})}
        plots = [rrb.TimeSeriesView(origin=f"{p}/{k}", name=f"{name}: {TITLES[k]}", axis_x=whole_run())
                 for k in TITLES if k in learned or k == "gain"]
        views.append(rrb.Vertical(*plots, rrb.TextLogView(origin=f"{p}/decisions", name=f"{name}: decisions"),
                                  name=name))
    blueprint = rrb.Blueprint(rrb.Horizontal(rrb.Tabs(*views), rrb.Tabs(
        rrb.TextDocumentView(origin="/control", name="Summary"), rrb.TextDocumentView(origin="/scenario", name="Scenario"))),
        time_panel("round"), collapse_panels=True)
    with open_stream(path, title("control", scenario_name), blueprint, app_id="swarm-control") as rec:
        for name, messages in experiments.items():
            p = _path(name)
            rnd = 0
            for m in messages:
                rnd = int(m.get("round", rnd + (m.get("type") == "done")))
                rec.set_time("round", sequence=rnd)
                for where, e in _estimates(m.get("estimate", {})):
                    rec.log(f"{p}/{where}", rr.Scalars(e["value"]))
                    rec.log(f"{p}/{where}/ci95_lo", rr.Scalars(e["ci95"][0]))
                    rec.log(f"{p}/{where}/ci95_hi", rr.Scalars(e["ci95"][1]))
                for fam, n in m.get("tracked", {}).items():
                    rec.log(f"{p}/tracked/{fam}", rr.Scalars(float(n)))
                if m.get("decision") or m.get("type") in ("error", "done"):
                    text = m.get("decision") or m.get("error") or "done"
                    rec.log(f"{p}/decisions", rr.TextLog(f"round {rnd}: {text}"))
                rec.log(f"{p}/messages", rr.TextLog(json.dumps(m, default=float)))
        rec.log("/control", markdown(f"```\n{summary}\n```\n"), static=True)
        if scenario_text:
            rec.log("/scenario", scenario_document(scenario_text), static=True)
    return path
