"""Checkpoints of a distributed run: one Parquet file per finished chunk in `DIR/NAME.parts/`.

A part is named by a hash of everything its chunk computes from (the swarm version and the
source of every module of the package and of its kernels, the swimmers' designs, the field
table, the settings and the run's scalars), so a resumed run reuses exactly the parts whose inputs match and recomputes the
rest. Each part holds the chunk's result arrays (one list column per array, shape and
dtype in the column metadata) and a SHA-256 digest of its key and every array's name,
dtype, shape and bytes, is written to a temporary file and renamed into place: a part on
disk is always complete. A resumed run reuses a part only when its digest matches what it
holds; a part that fails (a flipped bit, a truncated or overwritten file) is recomputed
and counted as damaged."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import tempfile
import threading
from pathlib import Path

import numpy as np

FORMAT = "swarm-part-2"


def chunk_key(chunk) -> str:
    """A hex digest of a chunk's inputs: numpy arrays by dtype, shape and bytes; dataclasses,
    mappings and sequences by their items; other values by repr (exact for floats); and
    the code that computes it (`code_token`), so parts of another swarm are not reused."""
    h = hashlib.sha256(FORMAT.encode())
    h.update(code_token().encode())
    _feed(h, chunk)
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def code_token() -> str:
    """The swarm version and a hash of every Python module of the swarm package and of its
    kernels (`code_files`): whatever a chunk's work or its reduction imports, a change of
    any module's source makes every part of the old code another key."""
    from .. import __version__

    h = hashlib.sha256(__version__.encode())
    for name, f in code_files():
        h.update(f"{name}\0{f.stat().st_size}\0".encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def code_files() -> list[tuple[str, Path]]:
    """(module path, file) of every .py file of the swarm package and of swarm.kernels
    (shipped from kernels/, which need not lie inside swarm/), in name order; a file is
    named by its place in the package, whatever the layout of the installation."""
    import swarm
    from .. import kernels

    roots = (("swarm/kernels", Path(kernels.__file__).parent), ("swarm", Path(swarm.__file__).parent))
    seen, out = set(), []
    for name, root in roots:
        for f in sorted(root.rglob("*.py")):
            real = f.resolve()
            if real not in seen:
                seen.add(real)
                out.append((f"{name}/{f.relative_to(root).as_posix()}", f))
    return sorted(out)


def _feed(h, v):
    if isinstance(v, np.ndarray):
        a = np.ascontiguousarray(v)
        h.update(f"nd{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    elif dataclasses.is_dataclass(v) and not isinstance(v, type):
        h.update(f"dc{type(v).__qualname__}(".encode())
        for f in dataclasses.fields(v):
            h.update(f.name.encode() + b"=")
            _feed(h, getattr(v, f.name))
        h.update(b")")
    elif isinstance(v, dict):
        h.update(b"{")
        for k in sorted(v, key=repr):
            _feed(h, k)
            h.update(b":")
            _feed(h, v[k])
        h.update(b"}")
    elif isinstance(v, (list, tuple)):
        h.update(b"[" if isinstance(v, list) else b"(")
        for x in v:
            _feed(h, x)
            h.update(b",")
        h.update(b"]")
    elif isinstance(v, (np.generic, int, float, str, bytes, bool, type(None))):
        h.update(f"{type(v).__name__}:{v!r};".encode())
    elif callable(v):
        h.update(f"fn{getattr(v, '__module__', '')}.{getattr(v, '__qualname__', repr(v))};".encode())
    else:
        raise TypeError(f"chunk: cannot hash a {type(v).__name__} (chunks carry numpy arrays and plain values)")


class DamagedPart(ValueError):
    """A part whose contents do not match its digest (or cannot be read at all)."""


def payload_digest(key: str, result: dict) -> str:
    """SHA-256 of a part's key and of every array's name, dtype, shape and bytes."""
    h = hashlib.sha256(f"{FORMAT}:{key}".encode())
    for name in sorted(result):
        a = np.ascontiguousarray(result[name])
        h.update(f"|{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


class PartStore:
    """The folder of parts of one run. `get(key)` -> result dict or None; `put(key, result,
    index)` writes atomically. `reused`, `written` and `damaged` (parts on disk that failed
    their digest, recomputed) count this run's parts."""

    def __init__(self, folder, resume: bool = False):
        self.folder = Path(folder)
        self.resume = resume
        self.reused = 0
        self.written = 0
        self.damaged = 0
        self._count = threading.Lock()  # batches run at once put and get parts from their own threads

    def path(self, key: str) -> Path:
        return self.folder / f"{key[:32]}.parquet"

    def check(self, keys=()) -> None:
        """Before any chunk runs: the folder can hold parts and nothing but a part file stands
        where one of `keys` will be written (OutputError naming that path: a file where the
        folder belongs, a folder where a part belongs)."""
        from ..outputs.io import check_folder, check_path

        check_folder(self.folder)
        for k in keys:
            if os.path.lexists(self.path(k)):
                check_path(self.path(k))

    def get(self, key: str) -> dict | None:
        if not self.resume:
            return None
        p = self.path(key)
        if not p.is_file():
            return None
        try:
            out = read_part(p, key)
        except Exception:  # noqa: BLE001 - unreadable, damaged, or another key at this name: recompute it
            with self._count:
                self.damaged += 1
            return None
        with self._count:
            self.reused += 1
        return out

    def put(self, key: str, result: dict, index: int | None = None) -> Path:
        self.folder.mkdir(parents=True, exist_ok=True)
        p = self.path(key)
        write_part(p, key, result, index)
        with self._count:
            self.written += 1
        return p

    def __repr__(self):
        return f"PartStore({str(self.folder)!r}, resume={self.resume})"


def write_part(path: Path, key: str, result: dict, index: int | None = None):
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols, fields = [], []
    for name, a in result.items():
        a = np.asarray(a)
        if a.dtype not in (np.float64, np.int32, np.int64, np.bool_):
            raise TypeError(f"part {name}: unsupported dtype {a.dtype}")
        meta = {"shape": json.dumps(list(a.shape)), "dtype": a.dtype.str}
        typ = pa.list_(pa.from_numpy_dtype(a.dtype))
        fields.append(pa.field(name, typ, metadata=meta))
        cols.append(pa.array([a.ravel()], type=typ))
    schema = pa.schema(fields, metadata={"format": FORMAT, "key": key, "digest": payload_digest(key, result),
                                         "index": "" if index is None else str(int(index))})
    table = pa.Table.from_arrays(cols, schema=schema)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def read_part(path: Path, key: str | None = None) -> dict:
    """The result dict of a part; DamagedPart when it is not a part of this format, holds
    another key than `key`, or its contents do not match its digest."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta = table.schema.metadata or {}
    if meta.get(b"format") != FORMAT.encode():
        raise DamagedPart(f"{path}: not a {FORMAT} part")
    stored = meta.get(b"key", b"").decode(errors="replace")
    if key is not None and stored != key:
        raise DamagedPart(f"{path}: holds the part of other inputs")
    out = {}
    for f in table.schema:
        shape = tuple(json.loads(f.metadata[b"shape"]))
        dtype = np.dtype(f.metadata[b"dtype"].decode())
        flat = table.column(f.name).combine_chunks().values.to_numpy(zero_copy_only=False)
        out[f.name] = np.ascontiguousarray(flat.astype(dtype, copy=False).reshape(shape))
    if meta.get(b"digest", b"").decode(errors="replace") != payload_digest(stored, out):
        raise DamagedPart(f"{path}: its contents do not match its digest")
    return out


def parts_folder(out_dir, name: str) -> Path:
    """Where a run named `name` keeps its parts: DIR/NAME.parts (DIR: the output folder, else .)."""
    return Path(out_dir or ".") / f"{name}.parts"
