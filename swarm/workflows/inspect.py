"""`swarm inspect`: what a recording holds (swimmers, time span, views, entities)."""

from __future__ import annotations

import json
import os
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
        if s.get("search"):
            out += _search_text(s["search"])
        pop = f" of {s['population']}" if s["population"] is not None else ""
        if s["groups"] or s["population"] is not None:  # a recording of swimmers (an optimize one holds none)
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
        if s["time"]["sim_time"] or not s.get("sequences"):
            out.append(f"time        {_fmt_span(s['time']['sim_time'])} (units of tau"
                       + (f"; timeline {tau})" if tau else ")"))
            out.append(f"physical    {_fmt_span(s['time']['physical_time_s'], ' s')}")
        for name, span in s.get("sequences", {}).items():
            if name != tau:
                out.append(f"{name:<11} {_fmt_span(span)} (timeline {name})")
        out.append(f"blueprint   {'yes' if s['has_blueprint'] else 'no'}")
        for v in s["views"]:
            out.append(f"  {v.get('kind', '?'):<13} {v.get('origin', ''):<22} {v.get('name', '')}")
        out.append(f"entities    ({len(s['entities'])})")
        out += [f"  {e}" for e in s["entities"]]
        return "\n".join(out)


READ_TIMEOUT_S = 600.0  # reading one recording in its own process


def summarize(path) -> dict:
    """The summary `swarm inspect` prints, as a dict. Raises ScenarioError for a missing,
    misnamed or unreadable file; warns of an incomplete one (`complete` false, `damage` why).

    The file is read in a process of its own (`summarize_here` there): the viewer library
    aborts its process on some damaged bytes (a panic in its Rust code), which would
    otherwise end this one without a word."""
    import subprocess
    import sys
    import warnings

    import swarm

    path = Path(path)
    if path.suffix != ".rrd":
        raise ScenarioError(f"recording: {str(path)!r} is not a .rrd file")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(swarm.__file__).resolve().parents[1]),
                                                        os.environ.get("PYTHONPATH", "")])}
    try:
        r = subprocess.run([sys.executable, "-m", __name__], input=os.fspath(path), capture_output=True, text=True,
                           env=env, timeout=READ_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        raise ScenarioError(f"recording: {path}: not read within {READ_TIMEOUT_S:g} s; a damaged file?") from None
    if r.returncode < 0:
        raise ScenarioError(f"recording: {path}: damaged: the viewer library stopped on it ("
                            f"{_signal_name(-r.returncode)}); not a readable rerun recording")
    try:
        out = json.loads(r.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        tail = (r.stderr.strip().splitlines() or ["no output"])[-1]
        raise ScenarioError(f"recording: {path}: could not be read ({tail[:200]})") from None
    if "error" in out:
        raise ScenarioError(out["error"])
    if not out["complete"]:
        warnings.warn(f"{path}: incomplete recording: {out['damage']}; what it holds is listed as read", stacklevel=2)
    return out


def _signal_name(n: int) -> str:
    import signal

    try:
        return signal.Signals(n).name
    except ValueError:
        return f"signal {n}"


def summarize_here(path) -> dict:
    """summarize's work, in this process: the summary of the recording at `path`."""
    from ..outputs.recording import read_recording

    path = Path(path)
    try:
        rec = read_recording(path)
    except FileNotFoundError:
        raise ScenarioError(f"recording: {str(path)!r}: no such file") from None
    except (ValueError, OSError) as e:
        raise ScenarioError(f"recording: {e}") from None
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
        "sequences": {n: list(span) for n, kind in rec.timelines.items()
                      if kind == "sequence" and (span := rec.time_span(n)) is not None},
        "search": _search(rec),
    }


def _search(rec) -> dict | None:
    """What an optimize recording says of its search (/optimize/info), or None for another recording."""
    raw = rec.static.get("/optimize/info", {}).get("summary")
    if raw is None:
        return None
    try:
        summary = json.loads(raw[0] if isinstance(raw, (list, tuple)) else raw)
    except (ValueError, TypeError, IndexError):
        return None
    keys = ("objective", "field_class", "k", "generations", "best_generation", "evaluations", "stop", "strategy", "seed")
    out = {k: summary.get(k) for k in keys}
    best = summary.get("best") or {}
    out["best"] = next((float(best[k]) for k in (summary.get("objective"), "score", "velocity")
                        if isinstance(best.get(k), (int, float))), None)
    return out


def _search_text(s: dict) -> list[str]:
    best = "" if s["best"] is None else f"best {s['objective']} {s['best']:.6g} in generation {s['best_generation']}, "
    return [f"search      {s['objective']} over {s['field_class']} fields (K = {s['k']}), {s['strategy']}, seed {s['seed']}",
            f"            {best}{s['generations']} generations, {s['evaluations']} evaluations (stopped: {s['stop']})"]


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


def _main(path: str) -> int:
    """`python -m swarm.workflows.inspect` with the recording's path on stdin: the summary (or
    {"error": ...}) as one JSON line (the path comes on stdin: no module below the commands reads argv)."""
    import warnings

    warnings.simplefilter("ignore")  # the parent says what matters
    try:
        out = summarize_here(path)
    except ScenarioError as e:
        out = {"error": str(e)}
    print(json.dumps(out, default=float))
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(_main(sys.stdin.read()))
