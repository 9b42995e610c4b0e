"""The layers stay apart: every import of swarm/ and kernels/ (function-level ones included),
read with `ast`, goes to the importer's own layer or one below it (swarm.layers.LAYERS), and no
two modules import each other, directly or through others. Importing the engine loads no
output module; nothing below the commands reads the command line."""

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

from swarm.layers import LAYERS, layer_of

ROOT = Path(__file__).resolve().parents[1]


def modules() -> dict[str, Path]:
    """Dotted name -> source file of every module of the package (kernels/ is swarm.kernels)."""
    out = {}
    for top, name in ((ROOT / "swarm", "swarm"), (ROOT / "kernels", "swarm.kernels")):
        for path in sorted(top.rglob("*.py")):
            rel = path.relative_to(top).with_suffix("").parts
            if top.name == "swarm" and rel[0] in ("kernels", "scenarios"):  # links to ../kernels, ../scenarios
                continue
            parts = [name, *rel]
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


MODULES = modules()


def _target(name: str) -> str | None:
    """The module of the package that an imported name lives in (a name inside a module: that module)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def imports(module: str) -> set[str]:
    """The package's modules that `module` imports anywhere in its source."""
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {_target(a.name) for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module
            for a in node.names:  # `from . import launch` imports the module swarm.engine.launch
                sub = f"{source}.{a.name}"
                found.add(sub if sub in MODULES else _target(source))
    return {m for m in found if m and m != module}


GRAPH = {m: imports(m) for m in MODULES}


def test_the_graph_is_read():
    """The checks below must not pass on an empty or mis-read graph."""
    assert len(MODULES) > 100 and "swarm.kernels.runs" in MODULES and "swarm.cli.run" in MODULES
    assert "swarm.engine.chunk" in GRAPH["swarm.engine.launch"]
    assert "swarm.kernels.laboratory" in GRAPH["swarm.engine.chunk"]  # a function-level import


def test_every_module_has_a_layer():
    assert [m for m in MODULES if layer_of(m) is None] == []


def test_no_import_goes_up_a_layer():
    up = [f"{m} ({LAYERS[layer_of(m)][0]}) imports {t} ({LAYERS[layer_of(t)][0]})"
          for m, targets in GRAPH.items() for t in sorted(targets) if layer_of(t) > layer_of(m)]
    assert up == []


def _cycle(graph) -> list[str] | None:
    """One import cycle of the graph, as the modules around it, or None."""
    state, stack = {}, []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for t in sorted(graph[m]):
            if state.get(t) == "open":
                return stack[stack.index(t):] + [t]
            if t not in state:
                found = visit(t)
                if found:
                    return found
        stack.pop()
        state[m] = "done"
        return None

    for m in sorted(graph):
        if m not in state:
            found = visit(m)
            if found:
                return found
    return None


def test_no_import_cycle_between_modules():
    cycle = _cycle(GRAPH)
    assert cycle is None, " -> ".join(cycle)


def test_the_cycle_check_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]


def _loaded_after(statement: str) -> set[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    r = subprocess.run([sys.executable, "-c", f"import sys; {statement}; print(' '.join(sys.modules))"],
                       capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return set(r.stdout.split())


def test_importing_the_engine_loads_no_output_module():
    loaded = _loaded_after("import swarm.engine")
    assert "swarm.engine.batch" in loaded
    assert sorted(m for m in loaded if m.startswith(("swarm.outputs", "swarm.cli", "swarm.workflows"))) == []


def _reads_argv(module: str) -> bool:
    tree = ast.parse(MODULES[module].read_text())
    return any(isinstance(n, ast.Attribute) and n.attr == "argv" and isinstance(n.value, ast.Name)
               and n.value.id == "sys" for n in ast.walk(tree))


def test_only_the_commands_read_argv():
    commands = LAYERS.index(next(layer for layer in LAYERS if layer[0] == "commands"))
    readers = [m for m in MODULES if _reads_argv(m)]
    assert "swarm.cli" in readers  # the check sees a reader
    assert [m for m in readers if layer_of(m) < commands] == []


@pytest.mark.parametrize("section", ["optimize", "design"])
def test_a_section_parser_that_fails_to_import_is_an_error(section):
    """A broken parser module must not leave its section unchecked (the raw table kept)."""
    parser = {"optimize": "swarm.optimize.spec", "design": "swarm.addressing.spec"}[section]
    scenario = {"optimize": "optimize-triangle.toml", "design": "design-paper-pair.toml"}[section]
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    code = (f"import sys; sys.modules[{parser!r}] = None\n"  # any import of it now fails
            "import swarm.scenario as s\n"
            f"sc = s.load({str(ROOT / 'scenarios' / scenario)!r})\n"
            f"print('kept', type(sc.sections[{section!r}]).__name__)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert r.returncode != 0 and "ModuleNotFoundError" in r.stderr, r.stdout


COMMAND_LINES = 150  # a command declares its arguments, calls a workflow and prints: no more


def test_every_command_module_is_thin():
    long = {p.name: n for p in sorted((ROOT / "swarm" / "cli").glob("*.py"))
            if (n := len(p.read_text().splitlines())) > COMMAND_LINES}
    assert long == {}


def test_every_package_is_installed():
    """A package directory missing from pyproject's package list works from a checkout and is left
    out of a built wheel (`pip install .`): every folder of swarm/ with an __init__.py is listed."""
    import tomllib

    root = Path(__file__).resolve().parents[1]
    listed = set(tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(root).parts) for p in (root / "swarm").rglob("__init__.py")
             if not p.parent.is_symlink() and "__pycache__" not in p.parts}
    assert found - listed == set(), f"pyproject.toml [tool.setuptools] packages lacks {sorted(found - listed)}"
