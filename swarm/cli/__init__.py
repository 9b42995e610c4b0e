"""The `swarm` command. Each subcommand lives in its own module with a `register(sub)`
function that adds its parser and sets `func(args) -> int` (the exit code)."""

from __future__ import annotations

import argparse
import importlib
import sys

# subcommand modules, in the order `swarm --help` lists them
COMMANDS = ["run", "validate", "list", "inspect", "design", "optimize", "analyze", "cluster", "bench"]

EXIT_INVALID = 2  # invalid input: nothing was run, nothing was written


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    p = argparse.ArgumentParser(prog="swarm", description="Simulate and design magnetically driven elastic "
                                "three-sphere microswimmers. Results go to stdout, progress to stderr.")
    p.add_argument("--version", action="version", version=f"swarm {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as e:
            if e.name == f"{__name__}.{name}":
                continue  # command not installed in this build
            raise
        mod.register(sub)
    return p


def main(argv=None) -> int:
    from ..errors import InputError

    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_INVALID
    try:
        return int(args.func(args) or 0)
    except InputError as e:
        print(f"swarm {args.command}: error: {e}", file=sys.stderr)
        return EXIT_INVALID
    except BrokenPipeError:  # stdout closed early (e.g. piped into head): not an error
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print(f"swarm {args.command}: interrupted; no partial output was written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
