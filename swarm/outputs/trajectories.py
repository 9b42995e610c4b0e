"""Trajectory tables: the bead positions of a run as one long table, a row per swimmer and
sample time, for pandas, polars or a spreadsheet.

    table = TrajectoryTable.from_run(trajectory, field, index, groups)
    table.write("out/run.parquet")          # or "out/run.csv"

    import pandas as pd
    df = pd.read_parquet("out/run.parquet")  # swimmer, group, t, t_s, x1, x2, x3, h, status

Columns (COLUMNS): the swimmer's index in the run's population, its group, the sample time
t in units of tau and t_s in seconds, the bead positions x1 < x2 < x3 in units of a, the
field h at t (units of Hmax) and the swimmer's status. Rows are ordered by swimmer, then
time. A table is written atomically (swarm.outputs.io): Parquet (needs pyarrow) or CSV."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .io import OutputError

COLUMNS = ("swimmer", "group", "t", "t_s", "x1", "x2", "x3", "h", "status")
FORMATS = (".parquet", ".csv")


class TrajectoryFormatError(OutputError):
    """A trajectory table's path that names no format swarm writes, or a format it cannot
    write here; the message names the path (and the key that gave it)."""


@dataclass(frozen=True)
class TrajectoryTable:
    """The sampled run of n swimmers at T times: swimmer (n,) population indices, group and
    status (n,) names, t (T,) in tau, tau_s the time unit in s, x (T, n, 3), h (T,)."""

    swimmer: np.ndarray
    group: np.ndarray
    status: np.ndarray
    t: np.ndarray
    tau_s: float
    x: np.ndarray
    h: np.ndarray

    @classmethod
    def from_run(cls, trajectory, field, index, group, status=None) -> "TrajectoryTable":
        """The table of a swarm.Trajectory under `field`: `index` the population index and
        `group` the group name of each of its swimmers; `status` (default: the
        trajectory's) their status codes (a steady run: the steady state's)."""
        from ..status import status_labels

        codes = trajectory.status if status is None else status
        t = np.asarray(trajectory.t, float)
        return cls(np.asarray(index, np.int64), np.asarray(group, object), np.asarray(status_labels(codes), object),
                   t, float(trajectory.units.tau), np.asarray(trajectory.x, float), np.asarray(field(t), float))

    @property
    def rows(self) -> int:
        return self.t.size * self.swimmer.size

    def columns(self) -> dict[str, np.ndarray]:
        """COLUMNS as flat arrays of `rows` values (swimmer-major)."""
        n, T = self.swimmer.size, self.t.size
        x = self.x.transpose(1, 0, 2).reshape(n * T, 3)
        return {"swimmer": np.repeat(self.swimmer, T), "group": np.repeat(self.group, T),
                "t": np.tile(self.t, n), "t_s": np.tile(self.t * self.tau_s, n),
                "x1": x[:, 0], "x2": x[:, 1], "x3": x[:, 2], "h": np.tile(self.h, n),
                "status": np.repeat(self.status, T)}

    def _rows(self):
        """The rows, one swimmer's time series at a time."""
        t, t_s, h = self.t.tolist(), (self.t * self.tau_s).tolist(), self.h.tolist()
        for j, (i, g, st) in enumerate(zip(self.swimmer.tolist(), self.group.tolist(), self.status.tolist())):
            x = self.x[:, j].tolist()
            for k in range(len(t)):
                yield (i, g, t[k], t_s[k], *x[k], h[k], st)

    def write(self, path, key: str = "trajectories") -> str:
        """Write the table to `path` (.parquet or .csv, atomically); `key` names the option
        or scenario key that gave the path, in an error."""
        check_format(path, key)
        if str(path).endswith(".parquet"):
            _write_parquet(path, self.columns())
        else:
            from .tables import write_csv

            write_csv(path, list(COLUMNS), self._rows())
        return str(path)


def check_format(path, key: str = "trajectories") -> None:
    """TrajectoryFormatError unless `path` ends in a format written here (Parquet needs
    pyarrow: without it the error says so and suggests .csv)."""
    p = str(path)
    if not p.endswith(FORMATS):
        raise TrajectoryFormatError(f"{key}: {p!r} must end in {' or '.join(FORMATS)}")
    if p.endswith(".parquet"):
        try:
            import pyarrow.parquet  # noqa: F401
        except ImportError:
            raise TrajectoryFormatError(f"{key}: {p!r}: writing Parquet needs pyarrow, which is not installed "
                                        "(pip install pyarrow, or give a .csv path)") from None


def _write_parquet(path, cols: dict):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from .io import atomic_path

    def labels(a):  # a column of names: dictionary-encoded
        names, codes = np.unique(a.astype(str), return_inverse=True)
        return pa.DictionaryArray.from_arrays(pa.array(codes.astype(np.int32)), pa.array(names.tolist()))

    table = pa.table({c: labels(cols[c]) if cols[c].dtype == object else pa.array(cols[c]) for c in COLUMNS})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)


def from_recording(rec) -> TrajectoryTable:
    """The trajectory table of a swarm recording (swarm.outputs.recording.read_recording):
    the logged swimmers at the logged times, every group in the order it was written; h
    from the recorded field curve. ValueError when it holds no swimmer trajectories."""
    info = rec.info()
    keys = info.get("group_keys", [])
    keys = [keys] if isinstance(keys, str) else list(keys)
    if not keys:
        raise ValueError(f"{rec.path}: holds no swimmer trajectories (not a recording of `swarm run` or "
                         "`swarm design`?)")
    parts = []
    for key in keys:
        t, x = rec.beads(key)
        tab = rec.swimmers(key)
        n = tab["index"].size
        group = tab["group"][0] if isinstance(tab["group"], list) else tab["group"]
        parts.append((t, x, np.asarray(tab["index"], np.int64), np.full(n, group, object),
                      np.asarray([str(s) for s in tab["status"]], object)))
    t = parts[0][0]
    h_col = rec.column("/plots/field", "Scalars:scalars")
    h = np.interp(t, h_col.times["sim_time"], h_col.values.astype(float).ravel())  # t's are among its times
    return TrajectoryTable(np.concatenate([p[2] for p in parts]), np.concatenate([p[3] for p in parts]),
                           np.concatenate([p[4] for p in parts]), np.asarray(t, float), float(info["tau_s"]),
                           np.concatenate([p[1] for p in parts], axis=1), h)
