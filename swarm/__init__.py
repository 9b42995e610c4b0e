"""swarm: simulator and design tool for magnetically driven elastic three-sphere microswimmers.

    import swarm
    pop = swarm.Population(l1=13.2, l2=17.0, c1=8.1, c2=9.8)
    field = swarm.fields.Triangle(hi=1.02, lo=0.55, dbdt=0.59, phi0=0.3)
    res = swarm.steady_state(pop, field)          # res.velocity -> [0.48274]
"""

from . import fields
from .fields import Cosine, Samples, Schedule, Triangle
from .population import DesignError, Population
from .engine import SteadyState, Trajectory, simulate, steady_state
from .solve import KVAERNO3, KVAERNO5, RODAS4, RODAS5P, ButcherTableau, Newton, PIController, RosenbrockTableau, Settings
from .status import Status
from .units import DEFAULT_UNITS, Units

__version__ = "0.1.0"

__all__ = ["ButcherTableau", "Cosine", "DEFAULT_UNITS", "DesignError", "KVAERNO3", "KVAERNO5", "Population",
           "Newton", "PIController", "RODAS4", "RODAS5P", "RosenbrockTableau", "Samples", "Schedule", "Settings", "Status", "SteadyState", "Trajectory", "Triangle", "Units", "fields",
           "simulate", "steady_state", "__version__"]
