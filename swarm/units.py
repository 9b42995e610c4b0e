"""Physical units of the dimensionless model (SPEC section 5).

Defaults: bead radius a = 1 um, water (eta = 7e-4 Pa s, rho = 1000 kg/m^3), mu0 Hmax =
0.1 T (1000 Oe), apparent susceptibility chi_a = 3.

    tau    = 9e6 eta mu0 / (4 chi_a^2 B^2)          time unit       (0.0220 s)
    a/tau                                             velocity unit   (45.5 um/s)
    E0     = 8 pi chi_a^2 a^3 B^2 / (3 mu0)           energy unit     (6.0e-13 J)
    k0     = E0 / a^2                                 spring unit     (0.60 N/m)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MU0 = 4e-7 * np.pi
KB = 1.380649e-23  # Boltzmann's constant, J/K (exact in the SI)


@dataclass(frozen=True)
class Units:
    a: float = 1e-6  # bead radius, m
    eta: float = 7e-4  # viscosity, Pa s
    rho: float = 1000.0  # fluid density, kg/m^3
    B: float = 0.1  # mu0 Hmax, T
    chi_a: float = 3.0  # apparent susceptibility

    @property
    def tau(self) -> float:
        """Time unit in s."""
        return 9e6 * self.eta * MU0 / (4 * self.chi_a**2 * self.B**2)

    @property
    def velocity(self) -> float:
        """Velocity unit in m/s."""
        return self.a / self.tau

    @property
    def energy(self) -> float:
        """Energy unit in J."""
        return 8 * np.pi * self.chi_a**2 * self.a**3 * self.B**2 / (3 * MU0)

    @property
    def spring(self) -> float:
        """Spring-constant unit in N/m."""
        return self.energy / self.a**2

    def kT(self, temperature: float) -> float:
        """The thermal energy k_B T of a temperature in kelvin, in the energy unit."""
        return KB * float(temperature) / self.energy

    def diffusion(self, temperature: float) -> float:
        """A lone bead's free diffusion coefficient kT mu0 = k_B T / (6 pi eta a) in a^2 / tau."""
        from .model import MOBILITY_SCALE

        return MOBILITY_SCALE * self.kT(temperature)

    # conversions, dimensionless -> physical
    def time_s(self, t):
        return np.asarray(t) * self.tau

    def length_um(self, x):
        return np.asarray(x) * self.a * 1e6

    def velocity_um_s(self, v):
        return np.asarray(v) * self.velocity * 1e6

    def frequency_hz(self, period):
        return 1.0 / (np.asarray(period) * self.tau)

    def spring_n_per_m(self, k):
        return np.asarray(k) * self.spring

    def slew_t_per_s(self, dbdt):
        return np.asarray(dbdt) * self.B / self.tau

    def period_text(self, period) -> str:
        """`period 1.5932 tau (0.03504 s, 28.54 Hz)`, or `no period` for an aperiodic field."""
        if period is None:
            return "no period"
        s, hz = float(self.time_s(period)), float(self.frequency_hz(period))
        return f"period {period:.5g} tau ({s:.4g} s, {hz:.4g} Hz)"


DEFAULT_UNITS = Units()
