"""The `swarm` command. Each subcommand lives in its own module with a `register(sub)`
function that adds its parser and sets `func(args) -> int` (the exit code)."""

from __future__ import annotations

import argparse
import importlib
import sys

from ..interrupts import EXIT_INTERRUPTED, STOPPED, Terminated, held, install, received, settled

# subcommand modules, in the order `swarm --help` lists them
COMMANDS = ["run", "validate", "list", "inspect", "export", "view", "design", "control", "optimize", "analyze", "cluster", "bench"]

EXIT_INVALID = 2  # invalid input: nothing was run, nothing was written


class _Version(argparse.Action):
    """--version: one line, unwrapped (argparse's own version action rewraps it)."""

    def __init__(self, option_strings, dest, **kw):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kw)

    def __call__(self, parser, namespace, values, option_string=None):
        from ..versions import version_line

        print(version_line())
        parser.exit()


def build_parser() -> argparse.ArgumentParser:

    p = argparse.ArgumentParser(prog="swarm", description="Simulate and design magnetically driven elastic "
                                "three-sphere microswimmers. Results go to stdout, progress to stderr.")
    p.add_argument("--version", action=_Version, help="print the versions of swarm and its main dependencies")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f".{name}", __name__).register(sub)
    from .options import NO_PROGRESS

    for leaf in _leaves(p):
        leaf.set_defaults(leaf_prog=leaf.prog)  # "swarm analyze curvature": the name its messages start with
        if "--no-progress" not in leaf._option_string_actions:
            leaf.add_argument("--no-progress", action="store_true", help=NO_PROGRESS + "; this command shows "
                              "no progress anyway")
    return p


def _leaves(parser):
    """Every parser that runs a command (`swarm analyze curvature`, not `swarm analyze`)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        return [parser]
    return [leaf for a in subs for child in a.choices.values() for leaf in _leaves(child)]


def _install_warnings(name: str):
    """Warnings as one line each on stderr: `swarm run: warning: ...`."""
    import warnings

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"{name}: warning: {message}", file=sys.stderr)

    warnings.showwarning = show


def parse(parser: argparse.ArgumentParser, argv):
    """Parse argv; an error in a subcommand's arguments prints that subcommand's usage."""
    args, extra = parser.parse_known_args(argv)
    if extra:
        sub = _subparser(parser, getattr(args, "command", None))
        (sub or parser).error(f"unrecognized arguments: {' '.join(extra)}")
    return args


def _subparser(parser, name):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and name in action.choices:
            return action.choices[name]
    return None


def error_line(e: BaseException) -> str | None:
    """The one-line message of an error that means bad input or an environment that cannot
    hold the result (exit 2); None for anything else (a defect: it keeps its traceback)."""
    from ..errors import InputError

    if isinstance(e, InputError):
        return str(e)
    if isinstance(e, MemoryError):
        return "not enough memory for this request (make it smaller: fewer swimmers, samples or grid points)"
    if isinstance(e, OSError) and not isinstance(e, BrokenPipeError):
        from ..outputs.io import target_of

        where = target_of(e.filename) if e.filename is not None else "output"
        return f"{where}: {e.strerror or e}"
    return None


def _stopped(name: str, signame: str) -> int:
    """The one line of a command a signal stopped, true to what is on disk."""
    done = "its outputs had already been written in full" if settled() else "no partial output was written"
    print(f"{name}: {STOPPED[signame]}; {done}", file=sys.stderr)
    return EXIT_INTERRUPTED[signame]


def main(argv=None) -> int:
    install()  # first: an interrupt while the command's modules load is a clean exit too
    name = "swarm"
    try:
        with held():  # the command's modules load whole: an interrupt meanwhile is raised after
            parser = build_parser()
        args = parse(parser, argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return EXIT_INVALID
        name = getattr(args, "leaf_prog", f"swarm {args.command}")
        _install_warnings(name)
        args.argv = [*(sys.argv[1:] if argv is None else argv)]  # the command's own arguments, for --resume
        from .options import check_output_options  # loaded with the parser

        check_output_options(args)
        code = int(args.func(args) or 0)
        if received():  # a first signal after the outputs were complete: the command ended as it would have
            print(f"{name}: {STOPPED[received()]} after its outputs were written in full; ended with its own exit "
                  f"code ({code})", file=sys.stderr)
        return code
    except BrokenPipeError:  # stdout closed early (e.g. piped into head): not an error
        sys.stderr.close()
        return 0
    except (KeyboardInterrupt, Terminated) as e:
        return _stopped(name, received() or ("SIGINT" if isinstance(e, KeyboardInterrupt) else "SIGTERM"))
    except Exception as e:  # noqa: BLE001 - mapped to one line if it is an input error, re-raised if not
        if received():  # the signal came out of a library as another error (numpy: an ImportError)
            return _stopped(name, received())
        line = error_line(e)
        if line is None:
            raise
        print(f"{name}: error: {line}", file=sys.stderr)
        return EXIT_INVALID


if __name__ == "__main__":
    sys.exit(main())
