"""[environment]: the laboratory the swimmers are in (docs: explanation/model.md, the laboratory's
physics).

    [environment]
    temperature = 300        # kelvin; 0 (default): the deterministic model, bit for bit
    wall = { height = 2.0 }  # the beads' centre height above a no-slip floor, units of a
    seed = 0                 # of the thermal noise
    steps_per_period = 800   # noisy steps per field period
    max_motion = 0.0         # above 0: a noisy step moving the shape more than this share of it is refined
    cycles = 40              # steady under noise: the periods the mean velocity is taken over

A group's own `height` key overrides the wall's height for its swimmers. The thermal energy
comes from the temperature in the scenario's units (its [units] section, swarm.Units: k_B T over
the energy unit); the temperature's one home is here, never in [units].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..engine.noise import STEPS_PER_PERIOD, Noise, check_motion
from ..errors import ScenarioError
from ..limits import INT32_MAX
from ..units import Units
from .schema import Table

MAX_TEMPERATURE = 1e4  # kelvin: beyond it no fluid of this model is liquid


@dataclass(frozen=True)
class Environment:
    temperature: float = 0.0  # kelvin
    wall_height: float | None = None  # the beads' centre height above the wall (units of a); None: no wall
    seed: int = 0
    steps_per_period: int = STEPS_PER_PERIOD
    cycles: int = 40
    max_motion: float = 0.0  # 0: fixed noisy steps

    @property
    def noisy(self) -> bool:
        return self.temperature > 0

    def kT(self, units: Units) -> float:
        """The thermal energy k_B T in the energy unit of `units` (the scenario's: it depends on
        the bead radius, the susceptibility and the field scale)."""
        return units.kT(self.temperature)

    def noise(self, units: Units) -> Noise | None:
        """The thermal noise a run plays (swarm.engine.noise.Noise), None at 0 K."""
        return Noise(self.kT(units), self.seed, self.steps_per_period, self.max_motion) if self.noisy else None


def parse_environment(data) -> Environment:
    t = Table(data or {}, "environment")
    temperature = t.number("temperature", 0.0, nonneg=True)
    if temperature > MAX_TEMPERATURE:
        raise ScenarioError(f"environment.temperature: at most {MAX_TEMPERATURE:g} K, got {temperature:g}")
    height = None
    if t.has("wall"):
        w = Table(t.take("wall", "table"), "environment.wall")
        height = w.number("height", required=True)
        if not (math.isfinite(height) and height > 1.0):
            raise ScenarioError(f"environment.wall.height: must be a finite centre height above 1 (the bead touching "
                                f"the wall), in units of a, got {height:g}")
        w.done()
    seed = t.take("seed", "int", 0, check=lambda n: 0 <= n < 2**64, why="must be a whole number in [0, 2^64)")
    steps = t.count("steps_per_period", STEPS_PER_PERIOD, least=10, most=INT32_MAX // 4)
    cycles = t.count("cycles", 40, least=2, most=10**6)
    motion = t.number("max_motion", 0.0, nonneg=True)
    try:
        motion = check_motion(motion)
    except ValueError as e:
        raise ScenarioError(f"environment.{e}") from None
    t.done()
    return Environment(float(temperature), height, int(seed), int(steps), int(cycles), motion)
