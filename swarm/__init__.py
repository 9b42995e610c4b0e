"""swarm: simulator and design tool for magnetically driven elastic three-sphere microswimmers.

    import swarm
    pop = swarm.Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8)
    field = swarm.fields.Triangle(hi=1.02, lo=0.55, dbdt=0.59, phi0=0.3)
    res = swarm.steady_state(pop, field)          # res.velocity -> [0.48274]
"""

# The public names load on first use (PEP 562), so that `import swarm` (and with it the
# command line, which installs its signal handlers first) starts without numpy and the kernels.
_EXPORTS = {
    "fields": "fields", "Cosine": "fields", "Samples": "fields", "Schedule": "fields", "Triangle": "fields",
    "DesignError": "population", "Population": "population",
    "SteadyState": "engine", "Trajectory": "engine", "simulate": "engine", "steady_state": "engine",
    "KVAERNO3": "solve", "KVAERNO5": "solve", "RODAS4": "solve", "RODAS5P": "solve", "ButcherTableau": "solve",
    "Newton": "solve", "PIController": "solve", "RosenbrockTableau": "solve", "Settings": "solve",
    "Status": "status", "FailedSwimmersWarning": "status", "DEFAULT_UNITS": "units", "Units": "units",
    "FieldSweep": "fields", "optimize": "optimize", "design": "entry",
}


def __getattr__(name):
    import importlib

    where = _EXPORTS.get(name)
    if where is None:
        raise AttributeError(f"module 'swarm' has no attribute {name!r}")
    module = importlib.import_module(f".{where}", __name__)
    value = module if name == where else getattr(module, name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))


__version__ = "0.1.0"

__all__ = ["ButcherTableau", "Cosine", "DEFAULT_UNITS", "DesignError", "KVAERNO3", "KVAERNO5", "Population",
           "Newton", "PIController", "RODAS4", "RODAS5P", "RosenbrockTableau", "Samples", "Schedule", "Settings", "Status", "SteadyState", "Trajectory", "Triangle", "Units", "fields",
           "FailedSwimmersWarning", "FieldSweep", "design", "optimize", "simulate", "steady_state", "__version__"]
