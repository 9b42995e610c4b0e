"""`swarm validate SCENARIO`: check a scenario file without running it."""

from ..scenario import load
from .options import add_set


def register(sub):
    p = sub.add_parser("validate", help="check a scenario file without running it",
                       description="Validate a scenario: keys, types, designs, field safety. Exit code 2 if invalid.")
    p.add_argument("scenario")
    add_set(p)
    p.set_defaults(func=main)


def main(args) -> int:
    from ..workflows.catalog import validation_text

    print(validation_text(load(args.scenario, args.overrides), args.scenario))
    return 0
