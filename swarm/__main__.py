"""`python -m swarm` and the `swarm` command. The command line is imported inside `run`, so
that an interrupt while it loads (the first fraction of a second) is the same one-line
message and exit 130 as an interrupt later; once the command is over, a SIGINT or SIGTERM
while the interpreter shuts down changes nothing (everything is written or nothing is) and is
ignored: the command's own exit code stands."""

import os
import signal
import sys


def _exit_now(code: int):
    """Exit with `code` at once. The interpreter would report an interrupt that ended inside
    code run from a string (a namedtuple or dataclass being made while a module loads) as a
    death by SIGINT under `python -m`, whatever the exit code; the outputs are settled by now."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing more can reach it
            pass
    os._exit(code)


def run() -> int:
    try:
        from .cli import main

        code = main()
    except KeyboardInterrupt:  # while the command line loads: nothing was started, nothing to clean up
        print("swarm: interrupted; no partial output was written", file=sys.stderr, flush=True)
        _exit_now(130)
    for sig in (signal.SIGINT, signal.SIGTERM):  # ignored, not reset to the default by the shutdown
        signal.signal(sig, signal.SIG_IGN)
    from .interrupts import received

    if received():
        _exit_now(code)
    return code


if __name__ == "__main__":
    sys.exit(run())
