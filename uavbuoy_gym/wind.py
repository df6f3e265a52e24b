"""Mean wind with gusts acting on the UAV through aerodynamic drag.

The wind blows along x (positive: following, from behind the tow) with a mean speed and up to
``MAX_GUSTS`` sinusoidal gust components, w(t) = W + sum_i a_i sin(2 pi t / T_i + phi_i). The
UAV's drag is per axis, F = 0.5 rho_a C_d A (w - v_u) |w - v_u| with the cross-sections of the
authors' parameter file (C_d = 0.2, A_x = 0.0331 m^2, A_z = 0.05 m^2, rho_a = 1.225 kg/m^3);
their model defines these but no block uses them, so a scenario without ``wind`` has no drag.
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from numba import njit
from pydantic import Field
from pydantic.dataclasses import dataclass

from uavbuoy_gym.elementary import sincos
from uavbuoy_gym.layout import P_GUST0, P_WIND_MEAN, P_WIND_ON
from uavbuoy_gym.params import STRICT, Finite, NonNegative, Positive

__all__ = ["MAX_GUSTS", "Gust", "Wind", "pack_wind", "wind_speed"]

MAX_GUSTS = 4


@dataclass(frozen=True, config=STRICT)
class Gust:
    """One sinusoidal gust component."""

    amplitude: NonNegative  # a_i (m/s)
    period: Positive  # T_i (s)
    phase: Finite = 0.0  # phi_i (rad)


@dataclass(frozen=True, config=STRICT)
class Wind:
    """Wind along x at the UAV: mean plus gusts."""

    mean: Finite = 0.0  # W, mean speed along +x (m/s)
    gusts: Annotated[tuple[Gust, ...], Field(max_length=MAX_GUSTS)] = ()


def pack_wind(wind: Wind | None, v: np.ndarray) -> None:
    """Write ``wind`` into the plant parameter vector ``v`` (drag off for ``None``)."""
    v[P_WIND_ON] = wind is not None
    v[P_WIND_MEAN] = 0.0 if wind is None else wind.mean
    v[P_GUST0:P_GUST0 + 3 * MAX_GUSTS] = 0.0
    for i, g in enumerate(() if wind is None else wind.gusts):
        v[P_GUST0 + 3 * i:P_GUST0 + 3 * i + 3] = (g.amplitude, 2.0 * math.pi / g.period, g.phase)


@njit(cache=True, inline="always")
def wind_speed(t: float, p: np.ndarray) -> float:
    """w(t) along x (m/s) from the packed plant parameters; 0 without a wind (no drag then,
    and four sines fewer in every derivative evaluation)."""
    w = 0.0
    if p[P_WIND_ON] > 0.5:  # one exit: see uavbuoy_gym.plant_batch
        w = p[P_WIND_MEAN]
        for i in range(MAX_GUSTS):
            j = P_GUST0 + 3 * i
            w += p[j] * sincos(p[j + 1] * t + p[j + 2])[0]
    return w
