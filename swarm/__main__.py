"""`python -m swarm` and the `swarm` command. The command line is imported inside `run`, so
that an interrupt while it loads (the first fraction of a second) is the same one-line
message and exit 130 as an interrupt later; once the command is over, an interrupt while the
interpreter shuts down changes nothing (everything is written or nothing is) and is ignored."""

import os
import signal
import sys


def run() -> int:
    try:
        from .cli import main

        code = main()
    except KeyboardInterrupt:  # while the command line loads: nothing was started, nothing to clean up
        print("swarm: interrupted; no partial output was written", file=sys.stderr, flush=True)
        os._exit(130)  # the interpreter would turn an interrupt during an import into a death by SIGINT
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    return code


if __name__ == "__main__":
    sys.exit(run())
