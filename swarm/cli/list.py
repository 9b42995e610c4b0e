"""`swarm list`: the shipped scenarios with one-line descriptions."""

import tomllib

from ..scenario import shipped_dir


def register(sub):
    p = sub.add_parser("list", help="list the shipped scenarios", description="List the scenarios shipped in "
                       "scenarios/ with their one-line descriptions.")
    p.set_defaults(func=main)


def main(args) -> int:
    d = shipped_dir()
    rows = []
    for f in sorted(d.glob("*.toml")):
        try:
            meta = tomllib.loads(f.read_text()).get("scenario", {})
        except tomllib.TOMLDecodeError:
            meta = {"description": "(not valid TOML)"}
        rows.append((f"scenarios/{f.name}", meta.get("description", "").split("\n")[0]))
    w = max((len(r[0]) for r in rows), default=0)
    for name, desc in rows:
        print(f"{name.ljust(w)}  {desc}")
    return 0
