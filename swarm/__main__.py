"""`python -m swarm` and the `swarm` command. The command line is imported inside `run`, so
that an interrupt while it loads (the first fraction of a second) is the same one-line
message and exit 130 as an interrupt later."""

import sys


def run() -> int:
    try:
        from .cli import main
    except KeyboardInterrupt:
        print("swarm: interrupted; no partial output was written", file=sys.stderr)
        return 130
    return main()


if __name__ == "__main__":
    sys.exit(run())
