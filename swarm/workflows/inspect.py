"""`swarm inspect`: what a recording holds (swimmers, time span, views, entities)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from ..errors import ScenarioError


@dataclass
class RecordingSummary:
    """The summary of one recording; `data` is the JSON object `swarm inspect --json` prints."""

    data: dict

    def to_json(self) -> dict:
        return self.data

    def write(self, out_dir=None) -> dict:
        """Nothing to write: the recording is the input."""
        return {}

    def text(self) -> str:
        s = self.data
        out = [f"recording   {s['path']} ({s['bytes'] / 1e6:.1f} MB, app {s['application_id']})"]
        out.append("complete    " + ("yes" if s["complete"] else f"no: {s['damage']}"))
        if s.get("title"):
            out.append(f"title       {s['title']}")
        if s["scenario"]:
            out.append(f"scenario    {s['scenario']} ({s['mode']})")
        pop = f" of {s['population']}" if s["population"] is not None else ""
        out.append(f"swimmers    {s['swimmers']}{pop} logged")
        for g in s["groups"]:
            status = ", ".join(f"{k}: {v}" for k, v in g["status"].items())
            line = f"  {g['name']:<18} {g['logged']:>6} logged   {status}"
            if g.get("swimmers") is not None:
                whole = ", ".join(f"{k}: {v}" for k, v in g["group_status"].items())
                v = g.get("group_velocity_um_s")
                line += (f"   | whole group: {g['swimmers']} swimmers, {whole}"
                         + ("" if v is None else f", mean velocity {v:.4g} um/s (ok members)"))
            out.append(line)
        if s["samples"] is not None:
            out.append(f"samples     {s['samples']} of {s['samples_total']}")
        tau = next((n for n, kind in s.get("timelines", {}).items() if kind == "sequence" and n.startswith("t [")), None)
        out.append(f"time        {_fmt_span(s['time']['sim_time'])} (units of tau"
                   + (f"; timeline {tau})" if tau else ")"))
        out.append(f"physical    {_fmt_span(s['time']['physical_time_s'], ' s')}")
        out.append(f"blueprint   {'yes' if s['has_blueprint'] else 'no'}")
        for v in s["views"]:
            out.append(f"  {v.get('kind', '?'):<13} {v.get('origin', ''):<22} {v.get('name', '')}")
        out.append(f"entities    ({len(s['entities'])})")
        out += [f"  {e}" for e in s["entities"]]
        return "\n".join(out)


def summarize(path) -> dict:
    """The summary `swarm inspect` prints, as a dict. Raises ScenarioError for a missing,
    misnamed or unreadable file."""
    from ..outputs.recording import read_recording

    path = Path(path)
    if path.suffix != ".rrd":
        raise ScenarioError(f"recording: {str(path)!r} is not a .rrd file")
    try:
        rec = read_recording(path)
    except FileNotFoundError:
        raise ScenarioError(f"recording: {str(path)!r}: no such file") from None
    except (ValueError, OSError) as e:
        raise ScenarioError(f"recording: {e}") from None
    if not rec.complete:
        import warnings

        warnings.warn(f"{path}: incomplete recording: {rec.damage}; what it holds is listed as read", stacklevel=2)
    info = rec.info()
    keys = info.get("group_keys", [])
    keys = [keys] if isinstance(keys, str) else list(keys)
    names = info.get("groups", keys)
    names = [names] if isinstance(names, str) else list(names)
    whole = {}
    if info.get("whole_groups"):
        whole = {g["name"]: g for g in json.loads(info["whole_groups"])}
    groups = []
    for name, key in zip(names, keys):
        tab = rec.swimmers(key)
        idx = tab.get("index")
        g = {"name": name, "logged": 0 if idx is None else int(idx.size), "status": _counts(tab.get("status"))}
        if name in whole:  # the whole group in the run, beside its logged members
            g.update(swimmers=whole[name]["swimmers"], group_status=whole[name]["statuses"],
                     group_velocity_um_s=whole[name].get("velocity_um_s"))
        groups.append(g)
    sim, phys = rec.time_span("sim_time"), rec.time_span("physical_time")
    return {
        "path": str(path), "complete": rec.complete, "damage": rec.damage, "application_id": rec.application_id, "recording_id": rec.recording_id,
        "title": rec.title, "timelines": rec.timelines,
        "scenario": info.get("scenario") or None, "mode": info.get("mode"),
        "swimmers": sum(g["logged"] for g in groups), "population": info.get("population"),
        "groups": groups, "samples": info.get("samples_logged"), "samples_total": info.get("samples_total"),
        "time": {"sim_time": list(sim) if sim else None, "physical_time_s": list(phys) if phys else None},
        "has_blueprint": rec.has_blueprint, "views": rec.views, "bytes": path.stat().st_size, "entities": rec.entities,
    }


def _counts(labels) -> dict[str, int]:
    out: dict[str, int] = {}
    for s in [] if labels is None else list(labels):
        out[str(s)] = out.get(str(s), 0) + 1
    return out


def _fmt_span(span, unit="") -> str:
    return "-" if not span else f"{span[0]:.6g} ... {span[1]:.6g}{unit}"




def inspect_recording(path) -> RecordingSummary:
    """The RecordingSummary of the recording at `path` (ScenarioError if it cannot be read)."""
    return RecordingSummary(summarize(path))
