"""Rotor power models for the energy column of Table II.

The paper's energy numbers come from a model (Morbidi et al. 2016) whose coefficients are not in
the authors' repository and cannot be recovered (spec section 10). Its values are within 0.4 %
of 33.0 W per newton of thrust, so :class:`ThrustProportionalPower` with that slope is the
model our Table II uses; :class:`MomentumTheoryPower` is the textbook alternative (ideal
induced power over a figure of merit), reported beside it.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic.dataclasses import dataclass

from uavbuoy_gym.params import STRICT, NonNegative, Positive

__all__ = ["MomentumTheoryPower", "ThrustProportionalPower", "energy"]


@dataclass(frozen=True, config=STRICT)
class ThrustProportionalPower:
    """P = c u_1: electrical power proportional to the total thrust."""

    watts_per_newton: Positive = 33.0  # c, fitted to the paper's Table II energies (W/N)

    def power(self, thrust: np.ndarray) -> np.ndarray:
        """Electrical power (W) at total thrust ``thrust`` (N)."""
        return self.watts_per_newton * np.maximum(thrust, 0.0)


@dataclass(frozen=True, config=STRICT)
class MomentumTheoryPower:
    """P = n (u_1/n)^1.5 / (FM sqrt(2 rho_a A)) + P_0: hover momentum theory per rotor."""

    n_rotors: int = 4  # rotors sharing the thrust (-)
    rotor_radius: Positive = 0.127  # 10-inch propellers (m)
    air_density: Positive = 1.225  # rho_a (kg/m^3)
    figure_of_merit: Positive = 0.6  # ideal-to-actual induced power ratio (-)
    avionics_power: NonNegative = 0.0  # P_0, constant electrical load (W)

    def power(self, thrust: np.ndarray) -> np.ndarray:
        """Electrical power (W) at total thrust ``thrust`` (N)."""
        area = math.pi * self.rotor_radius**2
        per_rotor = np.maximum(thrust, 0.0) / self.n_rotors
        induced = per_rotor**1.5 / math.sqrt(2.0 * self.air_density * area)
        return self.n_rotors * induced / self.figure_of_merit + self.avionics_power


def energy(
    t: np.ndarray, thrust: np.ndarray, model: ThrustProportionalPower | MomentumTheoryPower
) -> float:
    """Energy over a run (J): the trapezoidal integral of ``model.power(thrust)`` over ``t`` (s)."""
    return float(np.trapezoid(model.power(np.asarray(thrust)), np.asarray(t)))
