"""`swarm list`: the shipped scenarios with one-line descriptions."""


def register(sub):
    p = sub.add_parser("list", help="list the shipped scenarios", description="List the scenarios shipped in "
                       "scenarios/ with their one-line descriptions.")
    p.set_defaults(func=main)


def main(args) -> int:
    from ..workflows.scenarios import shipped_text

    print(shipped_text())
    return 0
