"""`swarm list`: the shipped scenarios with one-line descriptions."""


def register(sub):
    p = sub.add_parser("list", help="list the shipped scenarios", description="List the shipped scenarios "
                       "with their one-line descriptions; run one by name from any directory: swarm run NAME.")
    p.set_defaults(func=main)


def main(args) -> int:
    import sys

    from ..workflows.catalog import shipped_hint, shipped_text

    print(shipped_text())
    if not args.no_progress:
        print(shipped_hint(), file=sys.stderr)
    return 0
