"""Not the package: this is the root folder of a swarm checkout (the package is swarm/ inside it).

A script run from the folder that holds a checkout named `swarm` would otherwise import this
folder, a directory without an `__init__.py`, as an empty namespace package that hides the
installed one (`module 'swarm' has no attribute 'Population'`; an editable install's finder
comes after the folders of sys.path). Imported that way, this file puts the installed package
in its place: it imports `swarm` again with this folder's parent left out of sys.path. Where no
swarm is installed it says so in one line. Never part of a built distribution
(pyproject.toml lists the packages), and never imported from inside the checkout, where
`import swarm` finds swarm/. Imported under any other name (pytest collects the checkout's
root as a package of its folder's name) it does nothing."""

import importlib
import os
import sys


def _installed():
    here = os.path.dirname(os.path.abspath(__file__))
    parent = os.path.dirname(here)
    saved = sys.path[:]
    sys.path[:] = [p for p in saved if os.path.abspath(p or os.curdir) != parent]
    del sys.modules[__name__]
    try:
        return importlib.import_module(__name__)
    except ModuleNotFoundError as e:
        if e.name != __name__:
            raise
        raise ModuleNotFoundError(
            f"`import swarm` found {here}, the folder of a swarm checkout, not the package, and no installed swarm: "
            f"install it (pip install -e {here}) or run from another folder", name=__name__) from None
    finally:
        sys.path[:] = saved


if __name__ == "swarm":  # imported under another name (a test runner collecting the checkout): nothing to do
    sys.modules[__name__] = _installed()
