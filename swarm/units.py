"""Physical units of the dimensionless model (SPEC section 5).

Defaults: bead radius a = 1 um, water (eta = 7e-4 Pa s, rho = 1000 kg/m^3), mu0 Hmax =
0.1 T (1000 Oe), apparent susceptibility chi_a = 3. A scenario's `[units]` section sets them
(`Scenario.units`; docs: reference/units.md).

    tau    = 9e6 eta mu0 / (4 chi_a^2 B^2)          time unit       (0.0220 s)
    a/tau                                             velocity unit   (45.5 um/s)
    E0     = 8 pi chi_a^2 a^3 B^2 / (3 mu0)           energy unit     (6.0e-13 J)
    k0     = E0 / a^2                                 spring unit     (0.60 N/m)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

MU0 = 4e-7 * np.pi
KB = 1.380649e-23  # Boltzmann's constant, J/K (exact in the SI)

# The one home of the physically sane range of each field (SI units): the model is Stokes flow
# of beads between 10 nm and 1 mm in a liquid between thinner than air and thicker than honey;
# an apparent susceptibility chi / (1 + chi / 3) of a sphere is at most 3 (chi -> infinity).
BOUNDS = {"a": (1e-8, 1e-3), "eta": (1e-5, 1e4), "rho": (1.0, 3e4), "B": (1e-6, 10.0), "chi_a": (1e-6, 3.0)}


def bound_problem(name: str, value) -> str | None:
    """Why `value` (SI) cannot be the Units field `name` (not a finite number in BOUNDS), or None."""
    lo, hi = BOUNDS[name]
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        return f"expected a number, got {value!r}"
    if not (math.isfinite(value) and lo <= value <= hi):
        return f"must lie in [{lo:g}, {hi:g}], got {value:g}"
    return None


@dataclass(frozen=True)
class Units:
    """The physical scale of the dimensionless model: each dimensionless result times its
    unit (tau, a / tau, E0, k0) is the physical value. Fields are SI; every field must lie in
    its range in `BOUNDS` (ValueError naming the field otherwise)."""

    a: float = 1e-6
    """Bead radius in m (the length unit; a scenario's `units.bead_radius` in um)."""
    eta: float = 7e-4
    """Dynamic viscosity of the fluid in Pa s (`units.viscosity`)."""
    rho: float = 1000.0
    """Fluid density in kg/m^3 (`units.density`); only the Reynolds number 2 rho v a / eta needs it."""
    B: float = 0.1
    """The field scale mu0 Hmax in T (`units.field_scale`): h = 1 is this field."""
    chi_a: float = 3.0
    """Apparent susceptibility of a bead, chi / (1 + chi / 3) (`units.susceptibility`)."""

    def __post_init__(self):
        for f in fields(self):
            problem = bound_problem(f.name, getattr(self, f.name))
            if problem:
                raise ValueError(f"Units.{f.name}: {problem}")

    @property
    def tau(self) -> float:
        """Time unit in s: 9e6 eta mu0 / (4 chi_a^2 B^2)."""
        return 9e6 * self.eta * MU0 / (4 * self.chi_a**2 * self.B**2)

    @property
    def velocity(self) -> float:
        """Velocity unit a / tau in m/s."""
        return self.a / self.tau

    @property
    def energy(self) -> float:
        """Energy unit E0 = 8 pi chi_a^2 a^3 B^2 / (3 mu0) in J."""
        return 8 * np.pi * self.chi_a**2 * self.a**3 * self.B**2 / (3 * MU0)

    @property
    def spring(self) -> float:
        """Spring-constant unit E0 / a^2 in N/m."""
        return self.energy / self.a**2

    def kT(self, temperature: float) -> float:
        """The thermal energy k_B T of a temperature in kelvin, in the energy unit E0."""
        return KB * float(temperature) / self.energy

    def diffusion(self, temperature: float) -> float:
        """A lone bead's free diffusion coefficient kT mu0 = k_B T / (6 pi eta a) in a^2 / tau."""
        from .model import MOBILITY_SCALE

        return MOBILITY_SCALE * self.kT(temperature)

    # conversions, dimensionless -> physical
    def time_s(self, t):
        """Times in units of tau -> s."""
        return np.asarray(t) * self.tau

    def length_um(self, x):
        """Lengths in units of a -> um."""
        return np.asarray(x) * self.a * 1e6

    def velocity_um_s(self, v):
        """Velocities in units of a / tau -> um/s."""
        return np.asarray(v) * self.velocity * 1e6

    def diffusion_um2_s(self, d):
        """Diffusion coefficients in units of a^2 / tau -> um^2/s."""
        return np.asarray(d) * (self.a * 1e6) ** 2 / self.tau

    def frequency_hz(self, period):
        """Periods in units of tau -> their frequency in Hz."""
        return 1.0 / (np.asarray(period) * self.tau)

    def spring_n_per_m(self, k):
        """Spring constants in units of E0 / a^2 -> N/m."""
        return np.asarray(k) * self.spring

    def slew_t_per_s(self, dbdt):
        """Slew rates dh/dt in units of Hmax / tau -> T/s."""
        return np.asarray(dbdt) * self.B / self.tau

    def period_text(self, period) -> str:
        """`period 1.5932 tau (0.03504 s, 28.54 Hz)`, or `no period` for an aperiodic field."""
        if period is None:
            return "no period"
        s, hz = float(self.time_s(period)), float(self.frequency_hz(period))
        return f"period {period:.5g} tau ({s:.4g} s, {hz:.4g} Hz)"

    def to_json(self) -> dict:
        """The units in a report: the scenario's values (um, Pa s, kg/m^3, T) and the units they give."""
        return {"bead_radius_um": self.a * 1e6, "viscosity_pa_s": self.eta, "density_kg_m3": self.rho,
                "field_scale_t": self.B, "susceptibility": self.chi_a, "tau_s": self.tau,
                "velocity_um_s": self.velocity * 1e6, "energy_j": self.energy, "spring_n_m": self.spring}


DEFAULT_UNITS = Units()
