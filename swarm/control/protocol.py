"""The line protocol of `swarm control`: one JSON object per line, observations in (stdin),
commands out (stdout); docs/pages/how-to/closed-loop.md documents every field.

In:   {"type": "observe", "round": k, "units": "um", "tracks": [{"id": "a7", "family": "S1", "x": 12.5}, ...]}
      round 0 is the start (before any field), round k the state after the k-th `play`;
      x: the member's centre along the swimming axis, in "um" (default) or "a".
Out:  {"type": "hello", ...}  once, first: the families, the round length, what to send first
      {"type": "play", "round": k, "turning_points": [...], "dbdt": ..., "clip": ...,
       "duration": ..., "duration_s": ..., "segments": [...], "decision": ..., "estimate": ...}
      {"type": "error", "error": "...", "next": {...}}   the observation was not used; `next`
       is the safe step: "hold" (keep h where it is and send again) or "safe" (ramp h to 0)
      {"type": "done", ...}   the schedule is played; the last estimate and decision.

An observation that is not JSON, not an observe object, names an unknown family, holds a
position that is no finite number, repeats a member, or carries another round than the one
awaited gets an error and the hold step; none within control.timeout_s, or the end of the
input, gets the safe step (the field ramped to 0 at the slew rate) and the controller waits
again (end of input: it stops). Every field sent is checked against the safety limits first."""

from __future__ import annotations

import json
import math
import queue
import threading

from ..fields import Schedule

UNITS = ("um", "a")


class ProtocolError(ValueError):
    """An observation the controller cannot use (its message says why)."""


def parse(line: str, expected: int, families: list[str], others=(), um_per_a: float = 1.0) -> dict:
    """{member id: (family index, x in a)} from one observation line of round `expected`;
    tracks of the scenario's untargeted groups (`others`) are left out."""
    try:
        msg = json.loads(line)
    except (json.JSONDecodeError, RecursionError) as e:
        raise ProtocolError(f"not JSON ({e.msg if hasattr(e, 'msg') else e}): {line.strip()[:80]!r}") from None
    if not isinstance(msg, dict) or msg.get("type") != "observe":
        raise ProtocolError('expected an object {"type": "observe", "round": ..., "tracks": [...]}')
    rnd = msg.get("round")
    if isinstance(rnd, bool) or not isinstance(rnd, int):
        raise ProtocolError(f"round: expected a whole number, got {rnd!r}")
    if rnd < expected:
        raise ProtocolError(f"round: late observation of round {rnd}; the controller awaits round {expected}")
    if rnd > expected:
        raise ProtocolError(f"round: observation of round {rnd}, but round {expected} is the one played")
    units = msg.get("units", "um")
    if units not in UNITS:
        raise ProtocolError(f"units: must be one of {', '.join(map(repr, UNITS))}, got {units!r}")
    tracks = msg.get("tracks")
    if not isinstance(tracks, list):
        raise ProtocolError("tracks: expected an array of {\"id\", \"family\", \"x\"} objects")
    scale = 1.0 / um_per_a if units == "um" else 1.0
    out = {}
    for i, t in enumerate(tracks):
        if not isinstance(t, dict):
            raise ProtocolError(f"tracks[{i}]: expected an object with id, family and x")
        who, fam, x = t.get("id"), t.get("family"), t.get("x")
        if isinstance(who, bool) or not isinstance(who, (str, int)):
            raise ProtocolError(f"tracks[{i}].id: expected a string or a whole number, got {who!r}")
        if fam in others:
            continue
        if fam not in families:
            raise ProtocolError(f"tracks[{i}].family: {fam!r} is no family of the scenario ({', '.join(families)})")
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise ProtocolError(f"tracks[{i}].x: expected a finite number, got {x!r}")
        if who in out:
            raise ProtocolError(f"tracks[{i}].id: member {who!r} is tracked twice")
        out[who] = (families.index(fam), float(x) * scale)
    return out


def check_safe(msg: dict) -> None:
    """A command's field must keep the safety limits (|h| <= 1, |dh/dt| <= 0.59)."""
    if len(msg.get("turning_points", ())) >= 2:
        v = Schedule(msg["turning_points"], msg["dbdt"], msg["clip"], periodic=False).violations()
        if v:
            raise RuntimeError(f"the controller refused its own command: {v[0]}")


class Lines:
    """Lines of a text stream read on a thread, so that a wait can time out."""

    def __init__(self, stream):
        self.q: queue.Queue = queue.Queue()
        threading.Thread(target=self._read, args=(stream,), daemon=True).start()

    def _read(self, stream):
        for line in stream:
            self.q.put(line)
        self.q.put(None)

    def get(self, timeout: float):
        """The next line; None at the end of the input; raises queue.Empty after `timeout` s."""
        return self.q.get(timeout=timeout)


def send(out, msg: dict, tau_s: float) -> dict:
    """Write one message as a JSON line (durations also in seconds) and flush it."""
    check_safe(msg)
    if "duration" in msg:
        msg = {**msg, "duration_s": msg["duration"] * tau_s}
    out.write(json.dumps(msg, default=float) + "\n")
    out.flush()
    return msg


def serve(ctl, instream, outstream, *, families, others=(), um_per_a: float, tau_s: float, timeout_s: float,
          hello: dict, log=None) -> list[dict]:
    """Drive the controller `ctl` over the line protocol until `done` or the end of the input;
    returns every message exchanged (in order, each with its direction)."""
    lines, record = Lines(instream), []

    def emit(msg):
        msg = send(outstream, msg, tau_s)
        record.append({"out": msg})
        if log is not None:
            log(record[-1])

    emit({"type": "hello", **hello, "expect": {"type": "observe", "round": 0}})
    expected = 0
    while True:
        try:
            line = lines.get(timeout_s)
        except queue.Empty:
            emit({"type": "error", "error": f"no observation of round {expected} within {timeout_s:g} s",
                  "next": ctl.safe("missing observation")})
            continue
        if line is None:
            emit({"type": "error", "error": f"the input ended before the observation of round {expected}",
                  "next": ctl.safe("end of input")})
            return record
        if not line.strip():
            continue
        record.append({"in": line.strip()})
        if log is not None:
            log(record[-1])
        try:
            positions = parse(line, expected, families, others, um_per_a)
        except ProtocolError as e:
            emit({"type": "error", "error": f"observation not used: {e}",
                  "next": {"type": "hold", "h": ctl.h, "then": f"send the observation of round {expected}"}})
            continue
        msg = ctl.start(positions) if expected == 0 else ctl.observe(positions)
        emit(msg)
        if msg["type"] == "done":
            return record
        expected = msg["round"]
