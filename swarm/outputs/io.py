"""All-or-nothing output.

Every output path of a command is checked before any work is done (`Outputs(paths)`):
its folder exists or can be created and is writable, it is not a folder itself, not in a
virtual file system like /proc, and its name fits the file system. Inside `with outputs:`
every file is written to a unique temporary beside its target (`.NAME.PID-XXXX.tmp.SUFFIX`)
and the temporaries are renamed onto their targets together when the block ends, under a
lock on the target folders, so two runs on the same outputs never mix their files; on an
error or an interrupt every temporary (and every folder made for them) is removed and the
old files stay as they were, and a rename that fails during the final commit puts back the
files it had already replaced. Temporaries left by a killed run are removed by the next run
on the same target.

Writers need not know about the transaction: `atomic_path(path)` yields the transaction's
temporary for `path` when one is open, and otherwise writes that one file atomically."""

from __future__ import annotations

import contextlib
import contextvars
import fcntl
import json
import os
import re
import secrets
import stat
import tempfile
from pathlib import Path

from ..errors import OutputError
from ..interrupts import held, settle

VIRTUAL_ROOTS = ("/proc", "/sys", "/dev")
_NAME_KEEP = 100  # characters of the target's name kept in its temporary's name
_current: contextvars.ContextVar["Outputs | None"] = contextvars.ContextVar("swarm_outputs", default=None)


def _err(path, why: str) -> OutputError:
    return OutputError(f"{os.fspath(path)}: {why}")


def _existing_ancestor(p: Path) -> Path:
    a = p
    while not os.path.lexists(a):
        a = a.parent
    return a


def _limit(folder: Path, name: str, default: int) -> int:
    try:
        return os.pathconf(folder, name)
    except (OSError, ValueError):
        return default


READ_IDLE_S = 5.0  # a FIFO or device that sends nothing for this long is refused
READ_TOTAL_S = 60.0  # ... and one that has not ended after this long


def kind_of(mode: int) -> str:
    """What a file is, in words, from its st_mode."""
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"), (stat.S_ISREG, "a file")):
        if test(mode):
            return name
    return "not a regular file"


def read_bounded(path, limit: int, what: str, error=ValueError, streams: bool = True) -> bytes:
    """The bytes of `path`, reading at most `limit` + 1 of them: `error` (one line naming the
    path) for a missing or unreadable file, a name with a NUL character, a folder, a block
    device, more than `limit` bytes (an endless stream like /dev/zero included), or a FIFO /
    character device that sends nothing for READ_IDLE_S or does not end within READ_TOTAL_S
    (never a hang). streams=False: a FIFO or character device is refused at once, unread."""
    import select
    import time

    p = os.fspath(path)
    if isinstance(p, bytes):
        p = os.fsdecode(p)
    if "\0" in p:
        raise error(f"{p!r}: not a valid file name (it holds a NUL character)")
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise error(f"{p}: no such {what}") from None
    except (OSError, ValueError) as e:
        raise error(f"{p}: cannot read it: {getattr(e, 'strerror', None) or e}") from None
    mode = st.st_mode
    if stat.S_ISDIR(mode):
        raise error(f"{p}: is a folder, not a {what}")
    if stat.S_ISBLK(mode) or stat.S_ISSOCK(mode) or (not streams and not stat.S_ISREG(mode)):
        raise error(f"{p}: is {kind_of(mode)}, not a {what}{'' if streams else ' (give a file on disk)'}")
    regular = stat.S_ISREG(mode)
    too_big = error(f"{p}: more than {limit / 2**20:.3g} MiB; too large for a {what}")
    if regular and st.st_size > limit:
        raise too_big
    try:
        fd = os.open(p, os.O_RDONLY | (0 if regular else os.O_NONBLOCK))  # a FIFO: no wait for a writer
    except OSError as e:
        raise error(f"{p}: cannot read it: {e.strerror or e}") from None
    chunks, total = [], 0
    start = time.monotonic()
    try:
        while total <= limit:
            if not regular:
                left = min(READ_IDLE_S, start + READ_TOTAL_S - time.monotonic())
                if left <= 0 or not select.select([fd], [], [], left)[0]:
                    raise error(f"{p}: {kind_of(mode)} that sent {'nothing' if not total else f'{total} bytes'} "
                                f"and did not end within {READ_IDLE_S if left > 0 else READ_TOTAL_S:g} s; "
                                f"give a {what} on disk")
            try:
                b = os.read(fd, min(1 << 20, limit + 1 - total))
            except BlockingIOError:
                continue
            except OSError as e:
                raise error(f"{p}: cannot read it: {e.strerror or e}") from None
            if not b:
                break
            chunks.append(b)
            total += len(b)
    finally:
        os.close(fd)
    if total > limit:
        raise too_big
    if not regular and not total:
        raise error(f"{p}: {kind_of(mode)} with nothing to read (no writer?); give a {what} on disk")
    return b"".join(chunks)


def check_path(path) -> Path:
    """`path` as an absolute Path if a file can be written there; OutputError otherwise."""
    s = os.fspath(path)
    if not s or "\0" in s:
        raise _err(repr(s), "not a valid file name")
    try:
        os.fsencode(s)
    except UnicodeEncodeError:
        raise _err(repr(s), "not a valid file name on this system") from None
    p = Path(os.path.abspath(s))
    if s.endswith(("/", os.sep)) or Path(s).name in ("", ".", ".."):
        raise _err(s, "names a folder; give a file name")
    real = os.path.realpath(p)
    for root in VIRTUAL_ROOTS:
        if real == root or real.startswith(root + "/"):
            raise _err(s, f"is under {root}, which is not a place for files; choose a normal folder")
    ancestor = _existing_ancestor(p.parent)
    if not ancestor.is_dir():
        raise _err(s, f"{ancestor} is a file, not a folder")
    name_max = _limit(ancestor, "PC_NAME_MAX", 255)
    for part in p.parts[1:]:
        n = len(os.fsencode(part))
        if n > name_max:
            raise _err(s, f"the name {part[:24]}... is {n} bytes long; this file system allows {name_max}")
    path_max = _limit(ancestor, "PC_PATH_MAX", 4096)
    if len(os.fsencode(str(p))) >= path_max:
        raise _err(s, f"the path is {len(os.fsencode(str(p)))} bytes long; this system allows {path_max - 1}")
    if os.path.lexists(p):
        st = os.stat(p) if p.exists() else os.lstat(p)
        if stat.S_ISDIR(st.st_mode):
            raise _err(s, "is a folder; give a file name")
        if not stat.S_ISREG(st.st_mode) and not stat.S_ISLNK(os.lstat(p).st_mode):
            raise _err(s, "exists and is not a regular file")
        if not st.st_mode & stat.S_IWUSR:
            raise _err(s, "exists and is read-only (make it writable or choose another path)")
    try:  # the real test: can a file be made in the folder that will hold the temporary?
        fd, probe = tempfile.mkstemp(prefix=".swarm-probe.", dir=ancestor)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise _err(s, f"cannot write in {ancestor}: {e.strerror or e}") from None
    return p


def check_folder(path) -> Path:
    """`path` as an absolute Path if output files can be written into it (it exists or can
    be made, and is writable); OutputError otherwise."""
    s = os.fspath(path)
    if os.path.exists(s) and not os.path.isdir(s):
        raise _err(s, "is a file, not a folder")
    probe = os.path.join(s, "swarm-output")
    try:
        check_path(probe)
    except OutputError as e:
        raise OutputError(str(e).replace(f"{probe}: ", f"{s}: ", 1)) from None
    return Path(os.path.abspath(s))


_TMP = re.compile(r"^(?:(?P<pid>\d+)-[0-9a-f]+|[A-Za-z0-9_]{8})$")  # ours, or mkstemp's of older versions


def _temp_name(target: Path) -> tuple[str, str]:
    return f".{target.name[:_NAME_KEEP]}.", ".tmp" + target.suffix


_TEMP_FILE = re.compile(r"^\.(?P<name>.+)\.\d+-[0-9a-f]+\.tmp")


def target_of(path) -> str:
    """The output a temporary of ours stands for (its target's path); any other path as is.
    Error messages name what the user asked for, not `.NAME.PID-XXXX.tmp.SUFFIX`."""
    p = os.fspath(path)
    m = _TEMP_FILE.match(os.path.basename(p))
    return os.path.join(os.path.dirname(p), m.group("name")) if m else p


def remove_stale(target: Path) -> list[Path]:
    """Remove temporaries of `target` left by runs that are no longer alive; returns them."""
    prefix, suffix = _temp_name(target)
    removed = []
    if not target.parent.is_dir():
        return removed
    for f in target.parent.iterdir():
        n = f.name
        if not (n.startswith(prefix) and n.endswith(suffix)) or len(n) <= len(prefix) + len(suffix):
            continue
        m = _TMP.match(n[len(prefix):-len(suffix)])
        if m is None or (m["pid"] is not None and _alive(int(m["pid"]))):
            continue
        with contextlib.suppress(OSError):
            if f.is_dir() and not f.is_symlink():
                continue
            f.unlink()
            removed.append(f)
    return removed


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class Outputs:
    """The outputs of one command: `Outputs(paths)` checks every path (OutputError naming
    the first that cannot be written); `with outputs:` collects the files written inside it
    and renames them onto their targets together at the end, or removes them all."""

    def __init__(self, paths=()):
        items = paths.values() if isinstance(paths, dict) else paths
        self.targets: dict[Path, Path | None] = {}  # target -> its temporary, once asked for
        self._made: list[Path] = []
        self._token = None
        self.committed = False
        for p in items:
            self.add(p)

    def add(self, path) -> Path:
        p = check_path(path)
        if p in self.targets:
            if self._token is None:
                raise _err(path, "is named twice among this command's outputs")
            return p
        self.targets[p] = None
        return p

    def temp(self, path) -> Path:
        """The temporary that stands for `path` until the commit (made on first use)."""
        p = Path(os.path.abspath(os.fspath(path)))
        if p not in self.targets:
            p = self.add(path)
        if self.targets[p] is None:
            self._mkdirs(p.parent)
            prefix, suffix = _temp_name(p)
            tmp = p.parent / f"{prefix}{os.getpid()}-{secrets.token_hex(4)}{suffix}"
            self.targets[p] = tmp  # known before it exists: an interrupt right after creating it removes it
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # mode from the umask
            os.close(fd)
        return self.targets[p]

    def _mkdirs(self, folder: Path):
        missing = []
        a = folder
        while not a.exists():
            missing.append(a)
            a = a.parent
        for d in reversed(missing):
            self._made.append(d)  # before it exists, as for the temporaries
            try:
                d.mkdir()
            except FileExistsError:
                self._made.pop()

    def __enter__(self):
        outer = _current.get()
        if outer is not None:  # nested: the outer transaction collects everything
            for p in self.targets:
                outer.targets.setdefault(p, None)
            self._token = False
            return outer
        for p in self.targets:
            remove_stale(p)
        self._token = _current.set(self)
        return self

    def __exit__(self, kind, value, tb):
        if self._token is False:
            return False
        _current.reset(self._token)
        if kind is None:
            try:
                self.commit()
            except BaseException:
                if not self.committed:
                    self.rollback()
                raise
        else:
            self.rollback()
        return False

    def commit(self):
        """Rename every temporary onto its target, with SIGINT/SIGTERM held back meanwhile
        and the target folders locked against a concurrent commit. All or nothing: each old
        file is kept under a hard link until every rename is done, and a rename that fails
        puts the files already replaced back (a target that was new is removed again)."""
        ready = [(t, p) for p, t in self.targets.items() if t is not None]
        with held():
            with _locked({p.parent for _, p in ready}):
                done = []  # (target, hard link to its old file or None)
                try:
                    for tmp, p in ready:
                        keep = _keep_old(p)
                        try:
                            os.replace(tmp, p)
                        except BaseException:
                            _discard(keep)
                            raise
                        done.append((p, keep))
                except BaseException:
                    for p, keep in reversed(done):
                        with contextlib.suppress(OSError):
                            if keep is not None:
                                os.replace(keep, p)
                            else:
                                os.unlink(p)
                    raise
                for _, keep in done:
                    _discard(keep)
            self.committed = True
            if ready:
                settle()  # before the signals are let through: one that came meanwhile finds the outputs complete

    def rollback(self):
        for p, t in self.targets.items():
            if t is not None:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(t)
                self.targets[p] = None
        for d in reversed(self._made):
            with contextlib.suppress(OSError):
                d.rmdir()  # only if empty: a concurrent run may have put files there
        self._made.clear()


def _keep_old(target: Path) -> Path | None:
    """A hard link to the file at `target` under a temporary's name (None: no regular file
    there, or the file system has no hard links)."""
    if not target.is_file() or target.is_symlink():
        return None
    prefix, suffix = _temp_name(target)
    link = target.parent / f"{prefix}{os.getpid()}-{secrets.token_hex(4)}{suffix}"
    try:
        os.link(target, link)
    except OSError:
        return None
    return link


def _discard(link: Path | None):
    if link is not None:
        with contextlib.suppress(OSError):
            os.unlink(link)


@contextlib.contextmanager
def _locked(folders):
    fds = []
    try:
        for d in sorted(map(str, folders)):  # one order for every run: no deadlock
            fd = os.open(d, os.O_RDONLY)
            fds.append(fd)
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        for fd in fds:
            os.close(fd)  # closing releases the lock


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield the path to write `path`'s new content to. Inside an open `Outputs` it is that
    transaction's temporary (renamed at its end); otherwise a temporary renamed onto `path`
    when the block ends, or removed on an error."""
    tx = _current.get()
    try:
        if tx is not None:
            yield tx.temp(path)
            return
        with Outputs([path]) as own:
            yield own.temp(path)
    except OSError as e:
        if e.filename is None or target_of(e.filename) != os.fspath(e.filename):
            raise OSError(e.errno, e.strerror, os.fspath(path)) from None  # name the output, not its temporary
        raise


def written_file(path) -> Path:
    """Where the content just written for `path` is now: the open transaction's temporary
    (until its commit), else `path` itself."""
    tx = _current.get()
    p = Path(os.path.abspath(os.fspath(path)))
    if tx is not None and tx.targets.get(p) is not None:
        return tx.targets[p]
    return Path(path)


def write_text(path, text: str):
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_json(path, obj):
    write_text(path, json.dumps(obj, indent=2) + "\n")
