"""[units]: the physical scale of the dimensionless model (swarm.Units; docs: reference/units.md).

    [units]
    bead_radius = 1.0       # um
    viscosity = 7e-4        # Pa s
    density = 1000.0        # kg/m^3
    susceptibility = 3.0    # the beads' apparent susceptibility chi_a
    field_scale = 0.1       # mu0 Hmax, T (h = 1)

Every key left out keeps its default (swarm.DEFAULT_UNITS). The temperature has one home,
environment.temperature: it sets the thermal noise, and the energy unit these keys give
turns it into kT.
"""

from __future__ import annotations

from ..errors import ScenarioError
from ..units import BOUNDS, DEFAULT_UNITS, Units
from .schema import Table

# key: (Units field, the key's unit, SI value of one of it)
KEYS = {"bead_radius": ("a", "um", 1e-6), "viscosity": ("eta", "Pa s", 1.0), "density": ("rho", "kg/m^3", 1.0),
        "susceptibility": ("chi_a", "", 1.0), "field_scale": ("B", "T", 1.0)}


def parse_units(data) -> Units:
    t = Table(data or {}, "units")
    if t.has("temperature"):
        raise ScenarioError("units.temperature: the temperature is set in one place, environment.temperature "
                            "(kelvin), which also switches the thermal noise on; move it there")
    values = {}
    for key, (name, unit, si) in KEYS.items():
        lo, hi = (b / si for b in BOUNDS[name])
        v = t.number(key, getattr(DEFAULT_UNITS, name) / si, positive=True)
        if not lo <= v <= hi:
            raise ScenarioError(f"units.{key}: must lie in [{lo:g}, {hi:g}]{' ' + unit if unit else ''}, got {v:g}")
        values[name] = v * si
    t.done()
    return Units(**values)
