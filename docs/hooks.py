"""MkDocs hooks of the swarm site (docs/mkdocs.yml): the reference pages that are generated
from the code, so that they cannot drift from it.

- `<!-- swarm:commands -->` in a page becomes every command of `swarm.cli.build_parser()` with
  its usage, description and options (flags, value, default, help) and the exit codes.
- `<!-- swarm:scenario-keys -->` becomes every scenario key the loader reads, with its type,
  default, whether it is required and its allowed values, recorded from `swarm.scenario.load`
  itself (`swarm.scenario.schema.recording`) over the shipped scenarios and one scenario per
  field kind, beside the meaning written in `docs/scenario-keys.toml`.
- `<!-- swarm:layers -->` becomes the table of the package's import layers (`swarm.layers.LAYERS`,
  the list tests/test_architecture.py enforces), top layer first.
- `<!-- swarm:phases -->` becomes the phase table of the run kernels (`kernels/phases.py`): every
  phase with its code, what it wants evaluated, its dispatcher and function and what it does,
  then a Rosenbrock try and an ESDIRK try as the sequences of phases they run (`TRIES`).
- Markdown pages placed directly in docs/ (beside mkdocs.yml) are part of the site as well,
  at its top level.

Run as a script to print a generated part: `python docs/hooks.py commands|scenario-keys|shipped|layers|phases`.
tests/test_docs.py checks both and builds the site with `mkdocs build --strict`."""

from __future__ import annotations

import argparse
import pathlib
import re
import sys
import tomllib

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

MARKERS = {"<!-- swarm:commands -->": "commands", "<!-- swarm:scenario-keys -->": "scenario_keys",
           "<!-- swarm:shipped -->": "shipped", "<!-- swarm:layers -->": "layers", "<!-- swarm:phases -->": "phases"}


# ---------------------------------------------------------------- commands

def _subparsers(parser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices
    return {}


def command_parsers(parser=None, prefix="swarm"):
    """(command line, parser) for every command, nested ones (`swarm analyze curvature`) included."""
    from swarm.cli import build_parser

    parser = parser or build_parser()
    out = []
    for name, sub in _subparsers(parser).items():
        line = f"{prefix} {name}"
        nested = _subparsers(sub)
        if nested:
            out += command_parsers(sub, line)
        else:
            out.append((line, sub))
    return out


def _cell(text) -> str:
    """Text for a table cell: a pipe outside a code span escaped (inside one the site's Markdown
    keeps it as it is, and shows a backslash before an escaped one)."""
    parts = str(text).replace("\n", " ").split("`")
    return "`".join(p if i % 2 else p.replace("|", "\\|") for i, p in enumerate(parts))


def _option_row(a: argparse.Action) -> str | None:
    if isinstance(a, argparse._HelpAction):
        return None
    if a.option_strings:
        name = ", ".join(f"`{o}`" for o in a.option_strings)
        if a.nargs != 0:
            value = a.metavar or ("{" + ",".join(map(str, a.choices)) + "}" if a.choices else a.dest.upper())
            name += f" `{value}`"
    else:
        name = f"`{a.metavar or a.dest}`" + (" (optional)" if a.nargs == "?" else "")
    default = "" if a.default in (None, False, [], argparse.SUPPRESS) else f"`{a.default}`"
    return f"| {_cell(name)} | {_cell(default)} | {_cell(a.help or '')} |"


def commands() -> str:
    """The command reference, from the argparse parsers."""
    from swarm.cli import EXIT_INVALID
    from swarm.interrupts import EXIT_INTERRUPTED

    parts = []
    for line, p in command_parsers():
        parts.append(f"### `{line}`\n")
        if p.description:
            parts.append(p.description + "\n")
        usage = p.format_usage().replace("usage: ", "", 1).strip()
        parts.append(f"```text\n{usage}\n```\n")
        rows = [r for r in map(_option_row, p._actions) if r]
        if rows:
            parts.append("| argument | default | meaning |\n|---|---|---|\n" + "\n".join(rows) + "\n")
    interrupted = ", ".join(f"{code} ({sig})" for sig, code in EXIT_INTERRUPTED.items())
    parts.append("### Exit codes\n")
    parts.append(f"Every command: 0 done; {EXIT_INVALID} invalid input or an output that cannot be written "
                 f"(one line on stderr, nothing written); {interrupted} interrupted, nothing left behind. "
                 "`swarm design` also 1 (targets missed after every round) and 3 (infeasible targets); "
                 "`swarm bench` 1 when two runs that must agree do not.\n")
    return "\n".join(parts)


# ---------------------------------------------------------------- scenario keys

FIELD_EXAMPLES = {
    "triangle": "kind = 'triangle'\nhi = 1.02\nlo = 0.55\ndbdt = 0.59",
    "cosine": "kind = 'cosine'\nhmin = 0.0\nhmax = 1.0\ndbdt = 0.59",
    "schedule (segments)": "kind = 'schedule'\ndbdt = 0.59\n[[field.segments]]\nhi = 1.02\nlo = 0.55\nperiods = 2",
    "schedule (turning points)": "kind = 'schedule'\ndbdt = 0.59\nturning_points = [0.55, 1.02]",
    "samples": "kind = 'samples'\nt = [0.0, 1.0]\nh = [0.5, 0.9]",
}


def _example_scenarios():
    """Scenario texts that between them reach every key the loader reads."""
    from swarm.scenario import shipped_dir

    texts = [p.read_text() for p in sorted(shipped_dir().glob("*.toml"))]
    base = ("[scenario]\nname = 'k'\n[[swimmers]]\nname = 'A'\nl1 = 13.2\nl2 = 17.0\nc1 = 8.1\nc2 = 9.8\n"
            "lmax1 = 9.2\nlmax2 = 13.0\n")
    for body in FIELD_EXAMPLES.values():
        texts.append(base + "[field]\n" + body + "\n[run]\nmode = 'simulate'\nduration = 2.0\n")
    texts.append(base + "[field]\n" + FIELD_EXAMPLES["triangle"] + "\n[cluster]\naddress = 'local:2'\n")
    texts.append(base + "[field]\n" + FIELD_EXAMPLES["triangle"] + "\n[cluster]\naddress = 'tls://head:8786'\n"
                 "security = { ca_file = 'ca.pem', cert = 'client.pem', key = 'client.key' }\n")
    texts.append(base + "count = 4\n" + UNCERTAIN_EXAMPLE)
    texts.append(base + "[field]\n" + FIELD_EXAMPLES["triangle"] + "\n" + UNITS_EXAMPLE)
    return texts


UNITS_EXAMPLE = """[units]
bead_radius = 2.0
viscosity = 1e-3
density = 1000.0
susceptibility = 3.0
field_scale = 0.1
"""


# the keys no shipped scenario reaches: a full [uncertainty], [[design.stress]] cases and a
# batch-scheduler [cluster]
UNCERTAIN_EXAMPLE = """
[uncertainty]
spread = { l = 0.01, c = 0.03, g = 0.01 }
kind = 't'
dof = 3
shared = [['c1', 'c2']]
correlation = { l1-l2 = 0.5 }
field = { amplitude = 0.02, slew = 0.01 }
batch = { m = 0.02 }
scale = [1.0, 1.5]
[design]
waveforms = [{ kind = 'triangle', hi = 1.02, lo = 0.55, dbdt = 0.59 }]
targets = { A = 10.0 }
[[design.stress]]
name = 'wide'
scale = 1.5
kind = 't'
dof = 4
shared = [['g1', 'g2']]
gap = 0.01
amplitude = 0.01
slew = -0.01
play = 2
[cluster]
kind = 'slurm'
cores = 2
memory = '4GB'
walltime = '01:00:00'
jobs = 2
queue = 'normal'
account = 'lab'
directives = ['--gres=gpu:1']
"""


def recorded_keys() -> dict:
    """{key path: take() record} for every key the loader reads in the example scenarios;
    list indices are written `[]` (`swimmers[].c1`)."""
    import re

    from swarm.scenario import loads
    from swarm.scenario.schema import recording

    keys = {}
    with recording() as seen:
        for text in _example_scenarios():
            try:
                loads(text)
            except Exception:  # an example that needs a file beside it: its keys were still read
                pass
    for r in seen:
        if r["path"] in SECTIONS:
            continue  # a section: its keys follow
        path = re.sub(r"\[\d+\]", "[]", r["path"])
        old = keys.setdefault(path, dict(r, path=path))
        old["required"] = old["required"] or r["required"]
    return keys


def meanings() -> dict:
    return tomllib.loads((HERE / "scenario-keys.toml").read_text())["keys"]


def _section(path: str) -> str:
    head = path.split(".")[0]
    return head.split("[")[0] if "." in path else "(top level)"


def scenario_keys() -> str:
    keys, mean = recorded_keys(), meanings()
    rows, section = [], None
    index = {p: i for i, p in enumerate(keys)}
    for path in sorted(keys, key=lambda p: (_rank(p), index[p])):
        r = keys[path]
        if _section(path) != section:
            section = _section(path)
            rows.append(f"\n#### `[{section}]`\n\n| key | type | default | meaning |\n|---|---|---|---|")
        default = "**required**" if r["required"] else ("" if r["default"] is None else f"`{r['default']!r}`")
        kind = r["kind"] + (" of " + ", ".join(f"`{c!r}`" for c in r["choices"]) if r["choices"] else "")
        rows.append(f"| `{path}` | {_cell(kind)} | {_cell(default)} | {_cell(mean.get(path, ''))} |")
    return "\n".join(rows).lstrip("\n") + "\n"


# the order of the reference; every key of each has its meaning in docs/scenario-keys.toml
SECTIONS = ["scenario", "solver", "swimmers", "field", "run", "output", "environment", "units", "uncertainty", "design",
            "control", "optimize", "analysis", "cluster"]


def _rank(path: str) -> int:
    head = _section(path)
    return SECTIONS.index(head) if head in SECTIONS else len(SECTIONS)


def shipped() -> str:
    """The shipped scenarios, as `swarm list` gives them."""
    from swarm.workflows.catalog import shipped_scenarios

    rows = [f"| `{name}` | {_cell(text)} |" for name, text in shipped_scenarios()]
    return "| scenario | description |\n|---|---|\n" + "\n".join(rows) + "\n"


# ---------------------------------------------------------------- mkdocs hooks

def layers() -> str:
    """The import layers, top first: each imports only from its own row and the rows below."""
    from swarm.layers import LAYERS

    rows = ["| layer | what it holds | modules |", "|---|---|---|"]
    for name, holds, modules in reversed(LAYERS):
        rows.append(f"| {name} | {_cell(holds)} | {', '.join(f'`{m}`' for m in modules)} |")
    return "\n".join(rows) + "\n"


EVALUATES = {"nothing": "nothing", "rates": "the rates", "jacobian": "the rates and their Jacobian"}


def _stages(method) -> str:
    """A method's stages, and for an ESDIRK one how many after the first are explicit."""
    if method.kind != "esdirk":
        return f"{method.stages} stages"
    explicit = sum(method.a[i][i] == 0 for i in range(1, method.stages))
    return f"{method.stages} stages; after the first, {explicit} explicit and {method.stages - 1 - explicit} implicit"


def phases() -> str:
    """The run kernels' phases (kernels/phases.py), then each kind of try as its phases in order."""
    from swarm.kernels.phases import BY_NAME, DISPATCHERS, PHASES, TRIES
    from swarm.solve.tableaux import METHODS

    rows = ["| phase | code | evaluated first | run by | what it does |", "|---|---|---|---|---|"]
    for p in PHASES:
        where = f"`{p.module}.{p.function}`" if p.function else "(the kernel's loop ends)"
        if p.level in DISPATCHERS:
            where += f" from `{'.'.join(DISPATCHERS[p.level])}`"
        rows.append(f"| `{p.name}` | {p.code} | {EVALUATES[p.wants]} | {where} | {_cell(p.does)} |")
    parts = ["\n".join(rows) + "\n"]
    for kind, runs in TRIES.items():
        steps = [f"{i}. `{r.phase}` ({BY_NAME[r.phase].code}; {EVALUATES[BY_NAME[r.phase].wants]} first), {r.times}: "
                 f"{BY_NAME[r.phase].does}" for i, r in enumerate(runs, 1)]
        shipped = ", ".join(f"`{name}` ({_stages(m)})" for name, m in METHODS.items() if m.kind == kind.lower())
        parts.append(f"#### {kind}: one try (`kernels/{BY_NAME[runs[0].phase].module}.py`)\n\n" + "\n".join(steps)
                     + f"\n\nThe shipped methods of this kind: {shipped}.\n")
    return "\n".join(parts)


def on_files(files, config):
    """Pages put directly in docs/ (beside mkdocs.yml) join the site at its top level."""
    from mkdocs.structure.files import File

    present = {f.src_uri for f in files}
    for md in sorted(HERE.glob("*.md")):
        if md.name not in present:
            files.append(File(md.name, str(HERE), config["site_dir"], config["use_directory_urls"]))
    return files


def on_page_markdown(markdown, page, config, files):
    """Each marker that stands on a line of its own becomes its table (a marker quoted in the
    text, as on the about page, stays as it is)."""
    for marker, name in MARKERS.items():
        pattern = re.compile(r"^" + re.escape(marker) + r"[ \t]*$", re.M)
        if pattern.search(markdown):
            table = globals()[name]()
            markdown = pattern.sub(lambda _: table, markdown)
    return markdown


if __name__ == "__main__":
    print({"commands": commands, "scenario-keys": scenario_keys, "shipped": shipped, "layers": layers,
           "phases": phases}[sys.argv[1]]())
