"""Read a recording back (rerun.chunk.RrdReader): its entities, time span, the stored run
information and swimmer tables, and the logged positions as numpy arrays."""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa

NS = 1e-9


@dataclass
class Column:
    """One temporal component of one entity: timeline values (seconds for durations) and the
    per-row batches, flattened (`values`) with row boundaries (`offsets`)."""

    times: dict[str, np.ndarray]
    values: np.ndarray
    offsets: np.ndarray

    def rows(self) -> list[np.ndarray]:
        return [self.values[a:b] for a, b in zip(self.offsets[:-1], self.offsets[1:])]

    def stacked(self) -> np.ndarray:
        """Rows of equal length as one array (rows, length, ...)."""
        lengths = np.diff(self.offsets)
        if lengths.size and np.any(lengths != lengths[0]):
            raise ValueError("rows have different lengths")
        n = int(lengths[0]) if lengths.size else 0
        return self.values.reshape((lengths.size, n) + self.values.shape[1:])


@dataclass
class Recording:
    """Everything in one .rrd file that swarm needs: static components by entity and
    component name, temporal columns, the application and recording ids."""

    path: Path
    application_id: str
    recording_id: str
    has_blueprint: bool
    static: dict[str, dict[str, list]] = field(default_factory=dict)
    temporal: dict[str, dict[str, Column]] = field(default_factory=dict)
    views: list[dict[str, str]] = field(default_factory=list)  # the default blueprint's views
    timelines: dict[str, str] = field(default_factory=dict)  # timeline name -> "sequence" | "duration" | ...
    time_panel: dict = field(default_factory=dict)  # the blueprint's time panel (timeline, play state, ...)
    damage: str | None = None  # why the file is not complete (it ends early, no footer), or None

    @property
    def complete(self) -> bool:
        return self.damage is None

    @property
    def title(self) -> str | None:
        """The recording's name as the viewer shows it."""
        v = self.static.get("/__properties", {}).get("RecordingInfo:name")
        return _scalar(v) if v is not None else None

    @property
    def entities(self) -> list[str]:
        return sorted((set(self.static) | set(self.temporal)) - {"/__properties"})

    def info(self) -> dict:
        """The run information written to /run/info (empty if it is not a swarm recording)."""
        return {k: _scalar(v) for k, v in self.static.get("/run/info", {}).items()}

    def swimmers(self, key: str) -> dict[str, np.ndarray]:
        """The swimmer table of one group (/swimmers/<key>): index, l1..lmax2, status, lanes..."""
        return {k: (v if k == "group" else np.asarray(v)) for k, v in self.static.get(f"/swimmers/{key}", {}).items()}

    def times(self) -> np.ndarray | None:
        """The logged sample times t (units of tau, exact), if the recording stores them."""
        col = self.temporal.get("/run/time", {}).get("Scalars:scalars")
        return None if col is None else col.values.astype(float).ravel()

    def time_span(self, timeline: str = "sim_time") -> tuple[float, float] | None:
        exact = self.times() if timeline == "sim_time" else None
        if exact is not None and exact.size:
            return float(exact.min()), float(exact.max())
        values = [c.times[timeline] for comps in self.temporal.values() for c in comps.values()
                  if timeline in c.times and c.times[timeline].size]
        if not values:
            return None
        return float(min(v.min() for v in values)), float(max(v.max() for v in values))

    def column(self, entity: str, component: str) -> Column:
        try:
            return self.temporal[entity][component]
        except KeyError:
            raise KeyError(f"{self.path}: no temporal {component!r} on {entity!r}") from None

    def beads(self, key: str) -> tuple[np.ndarray, np.ndarray]:
        """(t, x): logged times and bead positions x1, x2, x3 (T, n, 3) of one group, in the
        simulation's coordinates (lane offsets removed)."""
        col = self.column(f"/world/{key}/beads", "Points3D:positions")
        tab = self.swimmers(key)
        n = tab["index"].size
        p = col.values.reshape(-1, n, 3, 3)
        exact = self.times()
        t = exact if exact is not None and exact.size == p.shape[0] else col.times["sim_time"]
        return t, p[..., 0].astype(float) - np.asarray(tab["lane_x"])[None, :, None]


def _scalar(v):
    return v[0] if isinstance(v, list) and len(v) == 1 else v


def _values(arr: pa.Array) -> np.ndarray:
    """Arrow values -> numpy: fixed-size lists become a trailing axis; variable lists of equal
    length do too, otherwise they become an object array of arrays."""
    if pa.types.is_fixed_size_list(arr.type):
        width = arr.type.list_size
        inner = _values(arr.flatten())
        return inner.reshape((len(arr), width) + inner.shape[1:])
    if pa.types.is_list(arr.type) or pa.types.is_large_list(arr.type):
        offsets = arr.offsets.to_numpy()
        inner = _values(arr.values)[offsets[0]:offsets[-1]]
        lengths = np.diff(offsets)
        if not lengths.size:
            return inner.reshape((0, 0) + inner.shape[1:])
        if np.all(lengths == lengths[0]):
            return inner.reshape((lengths.size, int(lengths[0])) + inner.shape[1:])
        out = np.empty(lengths.size, dtype=object)
        out[:] = np.split(inner, np.cumsum(lengths)[:-1])
        return out
    if pa.types.is_string(arr.type) or pa.types.is_large_string(arr.type):
        return np.asarray(arr.to_pylist(), dtype=object)
    return arr.to_numpy(zero_copy_only=False)


def _to_numpy(arr: pa.Array):
    """A list array (one entry per row) -> (flat values, row offsets)."""
    arr = arr.combine_chunks() if isinstance(arr, pa.ChunkedArray) else arr
    offsets = arr.offsets.to_numpy()
    values = _values(arr.values)[offsets[0]:offsets[-1]]
    return values, offsets - offsets[0]


def _times(rb: pa.RecordBatch, names: list[str]) -> dict[str, np.ndarray]:
    """Timeline values by name; the dimensionless timeline (`t [tau]`, a duration of t
    seconds, or an older recording's `t [tau/N]` ticks) is returned as `sim_time` in units of
    tau, other durations in seconds."""
    from .timelines import SIM, tau_scale

    out = {}
    for name in names:
        col = rb.column(name)
        scale = tau_scale(name)
        if scale is not None:
            ticks = col.cast(pa.int64()).to_numpy() * NS if pa.types.is_duration(col.type) else col.to_numpy()
            out[SIM] = np.asarray(ticks, dtype=float) / scale
        elif pa.types.is_duration(col.type):
            out[name] = col.cast(pa.int64()).to_numpy() * NS
        else:
            out[name] = col.to_numpy()
    return out


def _merge(a: Column, b: Column) -> Column:
    times = {k: np.concatenate([a.times[k], b.times[k]]) for k in a.times if k in b.times}
    offsets = np.concatenate([a.offsets, b.offsets[1:] + a.offsets[-1]])
    return Column(times, np.concatenate([a.values, b.values]), offsets)


def _views(chunks) -> tuple[list[dict], dict]:
    """Kind ("3D", "TimeSeries", ...), name, origin and time axis (`time_range`: the view range
    of a time series, {"start": None, "end": None} when it shows the whole timeline) of every
    view in a blueprint, and the time panel's settings."""
    fields = {"ViewBlueprint:class_identifier": "kind", "ViewBlueprint:display_name": "name",
              "ViewBlueprint:space_origin": "origin"}
    by_path: dict[str, dict] = {}
    for chunk in chunks:
        rb = chunk.to_record_batch()
        store = by_path.setdefault(chunk.entity_path, {})
        for col in rb.schema.names:
            if ":" in col:
                v = rb.column(col)[rb.num_rows - 1].as_py()
                store[col] = v[0] if isinstance(v, list) and len(v) == 1 else v
    views = []
    for path, comps in by_path.items():
        if "ViewBlueprint:class_identifier" not in comps:
            continue
        view = {key: comps[col] for col, key in fields.items() if col in comps}
        axis = by_path.get(f"{path}/TimeAxis", {})
        if "TimeAxis:view_range" in axis:
            view["time_range"] = axis["TimeAxis:view_range"]
        views.append(view)
    panel = {k.split(":", 1)[1]: v for k, v in by_path.get("/time_panel", {}).items()
             if k.startswith("TimePanelBlueprint:")}
    return sorted(views, key=lambda v: (str(v.get("origin")), str(v.get("name")))), panel


_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")
_LOG_LEVEL = re.compile(r"\b(ERROR|WARN)\b")
_LOG_PREFIX = re.compile(r"^\S+\s+(ERROR|WARN)\s+[\w:]+:\s*")  # time, level, module
MAX_LOG_BYTES = 1 << 20  # of the viewer library's log lines kept while a recording is read


def _plain(text: str) -> str:
    return " ".join(_ANSI.sub("", text).split())


@contextlib.contextmanager
def _library_log():
    """The lines the viewer library (rerun, in Rust) writes to stderr inside the block, as
    plain text (colours removed), instead of on the user's terminal: a damaged stream is
    logged there, not raised. The list is filled when the block ends."""
    lines: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            text = sink.read(MAX_LOG_BYTES).decode(errors="replace")
            lines.extend(p for p in (_plain(line) for line in text.splitlines()) if p)


def _damage(line: str) -> str:
    """The damage of a file from the viewer library's log line about it."""
    where = re.search(r"\bposition=(\d+)", line)
    why = re.sub(r"\s+\w+=\S+", "", _LOG_PREFIX.sub("", line)).strip()  # without its key=value fields
    return (f"damaged{f' at byte {where.group(1)}' if where else ''}: what follows cannot be read "
            f"(rerun: {why[:160]})")


def _listed_chunks(reader, store) -> int | None:
    """How many chunks the file's index (its footer's manifest) lists for `store`; None for a
    file without one (the caller then knows it from the missing footer)."""
    try:
        return len(reader.store(store=store).summary().splitlines())
    except Exception:  # noqa: BLE001 - no footer, or one that cannot be read
        return None


def read_recording(path) -> Recording:
    """Load a recording written by swarm (or any .rrd file with one recording store).
    `damage` says why it is not complete: no footer (truncated), a stream the viewer
    library stopped reading at damaged bytes (its log line, which never reaches stderr), or
    fewer chunks read than the file's index lists.

    Raises FileNotFoundError for a missing file and ValueError for one rerun cannot read."""
    from rerun.chunk import RrdReader

    import warnings

    path = Path(path)
    if not path.is_file():
        if path.exists():
            from ..io import kind_of

            raise ValueError(f"{path}: is {kind_of(path.stat().st_mode)}, not a recording file")
        raise FileNotFoundError(f"{path}: no such file")
    try:
        with warnings.catch_warnings(record=True) as said, _library_log() as logged:  # rerun warns of a file without
            warnings.simplefilter("always")  # its footer, and logs a damaged stream on stderr: both are read here
            reader = RrdReader(path)
            stores = reader.recordings()
            if not stores:
                raise ValueError(f"{path}: holds no recording")
            rec = Recording(path, stores[0].application_id, stores[0].recording_id, bool(reader.blueprints()))
            chunks = list(reader.stream(store=stores[0]))
            blueprint_chunks = [c for b in reader.blueprints()[:1] for c in reader.stream(store=b)]
            listed = _listed_chunks(reader, stores[0])
    except ValueError:
        raise
    except Exception as e:  # the reader raises assorted errors on a damaged or foreign file
        raise ValueError(f"{path}: not a readable rerun recording ({_plain(str(e))[:200]})") from None
    for w in said:
        text = str(w.message)
        if "footer" in text or "truncated" in text:
            rec.damage = "the file ends early or lacks its footer (truncated or still being written?)"
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    errors = [line for line in logged if _LOG_LEVEL.search(line)]
    if rec.damage is not None:  # cut short: the library's log line says the same
        pass
    elif errors:  # the stream stopped at damaged bytes (a changed header, a damaged chunk)
        rec.damage = _damage(errors[0])
    elif listed is not None and listed != len(chunks):
        rec.damage = f"damaged: {len(chunks)} of the {listed} chunks its index lists could be read"
    for chunk in chunks:
        rb = chunk.to_record_batch()
        comps = [f.name for f in rb.schema if (f.metadata or {}).get(b"rerun:kind") == b"data"]
        entity = chunk.entity_path
        if chunk.is_static:
            store = rec.static.setdefault(entity, {})
            for name in comps:
                store[name] = rb.column(name)[rb.num_rows - 1].as_py()
            continue
        for name in chunk.timeline_names:
            typ = rb.column(name).type
            rec.timelines[name] = ("duration" if pa.types.is_duration(typ) else
                                   "timestamp" if pa.types.is_timestamp(typ) else "sequence")
        times = _times(rb, chunk.timeline_names)
        for name in comps:
            values, offsets = _to_numpy(rb.column(name))
            col = Column(times, values, offsets)
            prev = rec.temporal.setdefault(entity, {}).get(name)
            rec.temporal[entity][name] = col if prev is None else _merge(prev, col)
    rec.views, rec.time_panel = _views(blueprint_chunks)
    for comps in rec.temporal.values():  # chunks may arrive out of order: sort rows by sim_time
        for name, col in comps.items():
            key = "sim_time" if "sim_time" in col.times else next(iter(col.times), None)
            if key is None or np.all(np.diff(col.times[key]) >= 0):
                continue
            perm = np.argsort(col.times[key], kind="stable")
            rows = col.rows()
            lengths = np.diff(col.offsets)[perm]
            comps[name] = Column({k: v[perm] for k, v in col.times.items()},
                                 np.concatenate([rows[i] for i in perm]), np.concatenate([[0], np.cumsum(lengths)]))
    return rec
