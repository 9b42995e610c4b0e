"""How the engine integrates: methods as data (tableaux) and the one settings value of a
run (method, step-size controller, root finder, hydrodynamic order, cycles, device)."""

from .settings import DEFAULT_SETTINGS, HYDRODYNAMIC_ORDERS, Newton, PIController, Settings
from .rosenbrock import RODAS4, RODAS5P, RosenbrockTableau
from .tableaux import KVAERNO3, KVAERNO5, METHODS, ButcherTableau

__all__ = ["ButcherTableau", "DEFAULT_SETTINGS", "HYDRODYNAMIC_ORDERS", "KVAERNO3", "KVAERNO5", "METHODS", "Newton",
           "PIController", "RODAS4", "RODAS5P", "RosenbrockTableau", "Settings"]
