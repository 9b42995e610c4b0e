"""The layers of the package, bottom first: a module imports only from its own layer or from
the layers below it, and no two modules import each other, directly or through others
(tests/test_architecture.py checks both over every import of swarm/ and kernels/; the
architecture page shows this table).

A layer is a name, what it holds, and its modules: a dotted name stands for that module and
every module below it (`swarm` for the package's own module only), one ending in ".*" for the
modules below it only, and the most specific name decides: the package `swarm.scenario`
itself, the loader, sits above the features whose sections it reads, while its schema and
tables sit below them."""

LAYERS = (
    ("base", "the model, the fields, the solver settings, the values and errors every layer shares, "
             "and the device code", (
        "swarm", "swarm.kernels", "swarm.layers", "swarm.limits", "swarm.units", "swarm.model", "swarm.population",
        "swarm.status", "swarm.progress", "swarm.interrupts", "swarm.x64", "swarm.selectivity", "swarm.groups",
        "swarm.versions", "swarm.errors", "swarm.solve", "swarm.fields", "swarm.physics", "swarm.frames")),
    ("engine", "batches of swimmers integrated by the kernels, on local threads or any executor",
     ("swarm.engine", "swarm.orbits")),
    ("outputs", "files written all or nothing, tables, figures and recordings of the results",
     ("swarm.outputs",)),
    ("scenario tables", "the checked reading of a scenario's tables (schema, ranges, swimmers, uncertainty)",
     ("swarm.scenario.*",)),
    ("features", "what the commands compute: designs, optimizations, analyses, clusters",
     ("swarm.addressing", "swarm.control", "swarm.analysis", "swarm.optimize", "swarm.cluster")),
    ("scenario loader", "a scenario file to a parsed Scenario, the features' sections included",
     ("swarm.scenario",)),
    ("workflows", "one function per command, from a parsed scenario to a result object; the same from "
                  "Python tables (swarm.optimize(...), swarm.design(...)); the benchmarks",
     ("swarm.workflows", "swarm.entry", "swarm.bench")),
    ("commands", "the command line: arguments, the call, the printed result; the only reader of argv",
     ("swarm.cli", "swarm.__main__")),
)


def layer_of(module: str) -> int | None:
    """The index in LAYERS of a module's layer (its most specific name), or None."""
    best, depth = None, -1.0
    for index, (_, _, names) in enumerate(LAYERS):
        for name in names:
            root = name.removesuffix(".*")
            if name.endswith(".*"):
                hit = module.startswith(root + ".")
            elif root == "swarm":
                hit = module == root
            else:
                hit = module == root or module.startswith(root + ".")
            specific = root.count(".") + (0.5 if name.endswith(".*") else 0.0)
            if hit and specific > depth:
                best, depth = index, specific
    return best
