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
    sc = load(args.scenario, args.overrides)
    n = 0 if sc.population is None else sc.population.size
    groups = ", ".join(f"{g.name} ({g.count})" for g in sc.groups) or "none"
    fld = "none" if sc.field is None else f"{sc.field.kind}, period {sc.field.period}"
    extra = (", sections: " + ", ".join(sc.sections)) if sc.sections else ""
    print(f"{args.scenario}: ok: scenario {sc.name!r}, {n} swimmers in groups {groups}; field {fld}; "
          f"mode {sc.run.mode}{extra}")
    return 0
