"""SIGINT and SIGTERM in the `swarm` command.

Each signal is raised in the main thread as an exception (KeyboardInterrupt, Terminated), so
that every open output is rolled back on the way out, and it is remembered: an interrupt that
lands while a C extension loads can come out of the import as another error (numpy reports
an ImportError, and a second import of it then fails too), and the command still ends as
interrupted, with its exit code. `held()` keeps both signals back over a stretch that must
not be cut; one that arrives meanwhile is raised when the stretch ends.

Once the command's outputs are written in full (`settle()`, called by the commit of its
outputs), there is nothing left to roll back: a first signal is remembered but no longer
raised, and the command ends as it would have (closing its cluster, printing its summary,
with its own exit code), saying that the signal came after its outputs were complete; a
second signal stops it at once, and the message says the outputs were written."""

from __future__ import annotations

import contextlib
import signal


class Terminated(BaseException):
    """SIGTERM, raised like KeyboardInterrupt so that every open output is rolled back."""


EXIT_INTERRUPTED = {"SIGINT": 130, "SIGTERM": 143}  # 128 + the signal's number, as a shell reports it
STOPPED = {"SIGINT": "interrupted", "SIGTERM": "terminated"}  # the word the one-line message uses

_received: str | None = None  # the first of the two signals that came, by name
_settled = False  # the command's outputs are written in full


def _on_signal(signum, frame):
    global _received
    name = signal.Signals(signum).name
    first = _received is None
    _received = _received or name
    if _settled and first:
        return  # nothing to roll back: the command ends as it would have (the command line says so)
    raise KeyboardInterrupt if name == "SIGINT" else Terminated()


def install():
    """Raise SIGINT and SIGTERM as exceptions and remember them; a file-size limit (SIGXFSZ)
    becomes the write error it is (EFBIG), not a kill."""
    global _received, _settled
    _received, _settled = None, False
    signal.signal(signal.SIGINT, _on_signal)
    signal.signal(signal.SIGTERM, _on_signal)
    if hasattr(signal, "SIGXFSZ"):
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


def settle():
    """The command's outputs are written in full: a first signal from now on no longer stops it."""
    global _settled
    _settled = True


def settled() -> bool:
    """Whether the command's outputs were written in full (since `install()`)."""
    return _settled


def received() -> str | None:
    """'SIGINT' or 'SIGTERM' once one came since `install()`, else None."""
    return _received


@contextlib.contextmanager
def held():
    """Hold SIGINT and SIGTERM back in this thread for the block's length."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
