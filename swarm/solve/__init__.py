"""How the engine integrates: methods as data (tableaux) and the solver settings."""

from .tableaux import KVAERNO3, KVAERNO5, METHODS, ButcherTableau, Solver

__all__ = ["ButcherTableau", "KVAERNO3", "KVAERNO5", "METHODS", "Solver"]
