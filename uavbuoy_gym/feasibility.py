"""The surge speeds a sea state allows: the taut-cable floor bounds the tow speed from below,
the no-hanging limit and the thrust bound it from above (paper eq_taut_cable_condition,
eq_no_buoy_hanging_constraint).

Derivation. In a steady tow nothing accelerates, and the equations of motion give the tension
at the UAV as the drag along the cable plus the UAV end's share of the cable weight
(:func:`steady_tension`), with the drag D(V_r) V_r, D(V_r) = b_11 + 0.5 rho A_wt C_S |V_r| at
the hydrostatic draft and V_r = V - U - v_w the speed through the water. The water velocity
swings by the orbital velocity amplitude u_o around the current U (current + Stokes drift), so
over a wave cycle
V_r ranges over V - U -+ u_o. The cable stays above the floor T_min for every phase when
V - U - u_o >= V_T (the relative speed whose drag gives T_min cos alpha), and the buoy is not
lifted when V - U + u_o <= V_H, V_H the relative speed whose drag reaches
(m_b + m_c) g cos(alpha) / sin(alpha); the thrust limit caps V - U + u_o at the speed whose drag
the thrust can pull (:func:`uavbuoy_gym.scenario.max_tow_speed`). Hence

    V_min = U + u_o + V_T,   V_max = U - u_o + min(V_H, V_thrust).

This is a quasi-steady bound: it ignores the buoy's inertia (which smooths the response to the
waves) and the transient of a setpoint change.
"""

from __future__ import annotations

import math

import numpy as np

from uavbuoy_gym.hydro import steady_surge_damping
from uavbuoy_gym.params import PlantParams
from uavbuoy_gym.scenario import Scenario, increasing_root, max_tow_speed
from uavbuoy_gym.sea import WAVE_AMPLITUDE, WAVE_OMEGA, WAVE_STOKES
from uavbuoy_gym.spectra import IrregularSea, spectral_moment

__all__ = ["feasible_speed_range", "orbital_velocity_amplitude", "steady_tension"]


def steady_tension(v_r: float, plant: PlantParams, alpha: float = math.pi / 4) -> float:
    """Cable tension at the UAV in a steady tow at speed ``v_r`` through the water (N).

    With no acceleration the horizontal balance is u1 sin(theta) = D V_r, the alpha equation
    u1 l cos(alpha + theta) = G_a g cos(alpha) (G_a = ``alpha_gravity_moment``) and the UAV's
    radial balance T = u1 sin(alpha + theta) - m_u g sin(alpha); eliminating u1 and theta:
    T = D V_r / cos(alpha) + (G_a / l - m_u) g sin(alpha), the drag along the cable plus the
    share of the cable's weight the UAV end carries (0 in the authors' lumping).
    """
    drag = steady_surge_damping(v_r, plant)
    weight = (plant.alpha_gravity_moment / plant.cable.length - plant.uav.mass) \
        * plant.water.gravity * math.sin(alpha)
    return drag * v_r / math.cos(alpha) + weight


def _speed_for_tension(tension: float, plant: PlantParams, alpha: float) -> float:
    """The relative speed whose steady tension is ``tension`` (tension rises with speed)."""
    return increasing_root(lambda v: steady_tension(v, plant, alpha), tension)


def orbital_velocity_amplitude(scenario: Scenario) -> float:
    """Amplitude of the horizontal water velocity at the surface (m/s): the sum of omega_n A_n
    of regular components (all in phase at some instant), or twice the standard deviation,
    2 sqrt(m_2), of an irregular sea."""
    if isinstance(scenario.sea, IrregularSea):
        return 2.0 * math.sqrt(spectral_moment(scenario.sea, 2))
    waves = scenario.packed_sea()
    return float(np.sum(waves[:, WAVE_OMEGA] * waves[:, WAVE_AMPLITUDE]))


def feasible_speed_range(scenario: Scenario, tension_floor: float = 5.0,
                         alpha: float = math.pi / 4) -> tuple[float, float]:
    """``(V_min, V_max)``: the ground speeds (m/s) that keep T >= ``tension_floor`` (N; the
    authors' epsilon_1 = 5 N by default) and the buoy in the water, in every wave phase, at a
    cable elevation ``alpha`` (rad). ``V_min > V_max`` means no speed is feasible."""
    plant = scenario.plant
    u_o = orbital_velocity_amplitude(scenario)
    if isinstance(scenario.sea, IrregularSea):
        drift = 0.0
    else:
        drift = float(np.sum(scenario.packed_sea()[:, WAVE_STOKES]))
    current = scenario.sea.current_tidal + scenario.sea.current_wind + drift
    v_t = _speed_for_tension(tension_floor, plant, alpha)
    hang = (plant.buoy.mass + plant.cable.mass) * plant.water.gravity / math.sin(alpha)
    v_h = _speed_for_tension(hang, plant, alpha)
    return current + u_o + v_t, current - u_o + min(v_h, max_tow_speed(plant))
