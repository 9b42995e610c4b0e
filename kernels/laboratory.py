"""The kernels package compiled with the laboratory's terms: swarm.kernels loaded a second time,
as swarm.kernels_laboratory, with kernels.variant's LABORATORY True (the beads' magnetic factors
and the wall in the model, kernels/model.py). Its modules are Warp modules of their own, beside
the bulk ones; a run uses one package for all its swimmers (swarm.engine.chunk)."""

from __future__ import annotations

import importlib
import importlib.util
import sys
import threading
import types
from pathlib import Path

NAME = __name__.rsplit(".", 2)[0] + ".kernels_laboratory"  # swarm.kernels_laboratory
_LOCK = threading.Lock()


def package() -> types.ModuleType:
    """swarm.kernels_laboratory, loaded on first use (its `variant` says LABORATORY = True)."""
    with _LOCK:
        pkg = sys.modules.get(NAME)
        if pkg is None:
            here = Path(__file__).resolve().parent
            spec = importlib.util.spec_from_file_location(NAME, here / "__init__.py",
                                                          submodule_search_locations=[str(here)])
            pkg = importlib.util.module_from_spec(spec)
            variant = types.ModuleType(NAME + ".variant", "The laboratory's terms compiled in.")
            variant.LABORATORY = True
            sys.modules[NAME + ".variant"] = variant
            sys.modules[NAME] = pkg
            spec.loader.exec_module(pkg)
        return pkg


def module(name: str, laboratory: bool) -> types.ModuleType:
    """Kernel module `name` (runs, structs, ...) of the bulk package or of the laboratory's."""
    base = package().__name__ if laboratory else __name__.rsplit(".", 1)[0]
    return importlib.import_module(f"{base}.{name}")
