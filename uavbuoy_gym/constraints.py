"""The system's constraints as signed margins: positive means satisfied (paper
eq_taut_cable_condition, eq_no_buoy_hanging_constraint, eq_water_contact_condition).

Each works on scalars or arrays alike (numba compiles one version per argument type).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from uavbuoy_gym.layout import P_G, P_MB, P_MC

ArrayLike = float | np.ndarray


@njit(cache=True, inline="always")
def taut_cable_margin(tension: ArrayLike, floor: float) -> ArrayLike:
    """T - T_floor (N). The paper's condition is T > 0; the authors' tension floor is 5 N."""
    return tension - floor


@njit(cache=True, inline="always")
def hanging_margin(tension: ArrayLike, alpha: ArrayLike, p: np.ndarray) -> ArrayLike:
    """(m_b + m_c) g / sin(alpha) - T (N): the cable must not lift the buoy out of the water."""
    return hanging_margin_sine(tension, np.sin(alpha), p)


@njit(cache=True, inline="always")
def hanging_margin_sine(tension: ArrayLike, sin_alpha: ArrayLike, p: np.ndarray) -> ArrayLike:
    """:func:`hanging_margin` from sin(alpha) rather than alpha (the elastic cable's is its
    end points' height difference over its length)."""
    return (p[P_MB] + p[P_MC]) * p[P_G] / sin_alpha - tension


@njit(cache=True, inline="always")
def fly_over_margin(immersion: ArrayLike, floor: float) -> ArrayLike:
    """V_im / V_b - floor (-): the buoy must stay partly immersed (V_im > 0)."""
    return immersion - floor


@njit(cache=True, error_model="numpy")
def uav_clearance_margin(clearance: ArrayLike, floor: float) -> ArrayLike:
    """Height of the UAV above the surface beneath it, minus a floor (m)."""
    return clearance - floor
