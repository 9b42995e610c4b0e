"""The optimizer's objectives, one module each; every module of this folder is loaded with
swarm.optimize and registers its Objective (swarm.optimize.objective), so a new objective is a
new module here."""

import importlib
import pkgutil

for _module in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_module.name}")
