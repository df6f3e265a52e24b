"""The forward-surge velocity controller (FSVC) of Kourani & Daher, ICRA 2021.

Outer loop in polar coordinates (paper eq_alpha_desired, eq_V_desired, eq_outer_loop_u1_thetac,
eq_outer_loop_u_alpha_T); the inner pitch loop (eq_U_attitue) lives in
:mod:`uavbuoy_gym.attitude` because the env runs it too.

Two variants of the same law, selected by the gains:

* ``FSVCGains()`` = :meth:`FSVCGains.authors` -- what the authors' Simulink model runs (spec
  section 4): speed-scheduled PI of u_T, steady-state T-hat from the reference speed, V-bar
  rate without m_u, clamped integrators, filtered buoy height in alpha-bar, and their
  altitude-filter initial state. :meth:`FSVCGains.steady_start` starts that filter at steady
  state instead (the authors' initial state is a bug whose size depends on the control step:
  at 50 Hz it starts the filter 1.1 m low); the env's FSVC policy uses it.
* :meth:`FSVCGains.paper` -- the equations as the paper writes them: T-hat from the buoy's surge
  equation (eq_buoy_cable_tension_X), unscheduled PI, e^I_alpha' = e_alpha + e_alpha'/k_alpha1,
  unfiltered z_b.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numba import njit
from pydantic.dataclasses import dataclass

from uavbuoy_gym.dynamics import tension_buoy_side
from uavbuoy_gym.filters import dtf2_step, lowpass_cascade
from uavbuoy_gym.hydro import design_wetted_area, skin_friction_coefficient
from uavbuoy_gym.layout import P_B11, P_HB, P_LB, P_RHO, pack_plant
from uavbuoy_gym.measurements import (
    M_AL,
    M_ALD,
    M_CURRENT,
    M_IMM,
    M_THB,
    M_V,
    M_VBAR,
    M_VBAR_RATE,
    M_VR,
    M_XBDD,
    M_ZB,
    M_ZBDD,
    M_ZR,
    M_ZU_REF,
)
from uavbuoy_gym.params import STRICT, NonNegative, PlantParams, Positive

__all__ = ["FSVCGains", "fsvc_law"]

# packed gains; the controller's plant model follows at offset N_FSVC_GAINS
(
    F_DT, F_MU, F_L, F_G, F_H, F_KPV, F_KIV, F_IV_LIM, F_KPA, F_KIA, F_KDA, F_IA_LIM, F_INV_KA1,
    F_T_FLOOR, F_SCHEDULED, F_RATE_MASS, F_T_BUOY_EQ, F_U1_MIN, F_U1_MAX, F_PITCH_LIM,
    F_ZB1, F_ZB2, F_ZA1, F_ZA2, F_Z_FILTER, F_Z_INIT_AUTHORS, F_GATE_STEPS, F_AWT0, F_RATE_ANALYTIC,
) = range(29)
N_FSVC_GAINS = 29
# controller state
C_K, C_IV, C_IA, C_Z1, C_Z2, C_MVB, C_MAB, C_MABD = range(8)
N_FSVC_STATE = 8
# diagnostics written after the two commands
OUT_U1C, OUT_THETA_C, OUT_T_HAT, OUT_ALPHA_BAR, OUT_U_T, OUT_U_ALPHA = range(6)


@dataclass(frozen=True, config=STRICT)
class FSVCGains:
    """Gains and structure of the FSVC. Field defaults are the authors' model."""

    kp_v: Positive = 60.0  # k_PV = kp_T 12 (1/s; times V-bar when speed-scheduled)
    ki_v: Positive = 9.6  # k_IV = ki_T 12 (1/s^2)
    integral_v_limit: Positive = 10.0  # clamp of the integrator state (m/s^2 when unscheduled)
    kp_alpha: Positive = 7.0  # k_P alpha (1/s^2)
    ki_alpha: Positive = 2.0  # k_I alpha (1/s^3)
    kd_alpha: Positive = 7.0  # k_D alpha (1/s)
    integral_alpha_limit: Positive = 1.0  # clamp of the alpha integrator state (rad/s^2)
    k_alpha1: Positive | None = None  # paper's k_alpha1 in e^I' = e + e'/k_alpha1; None: plain
    tension_floor: float = 5.0  # epsilon_1, lower bound of T-hat (N)
    speed_scheduled: bool = True  # the model multiplies the u_T PI term by V-bar
    rate_term_has_mass: bool = False  # the paper's m_u c_alpha V-bar'; the model omits m_u
    tension_estimate: Literal["steady_state", "buoy_equation"] = "steady_state"
    reference_rate: Literal["difference", "analytic"] = "difference"  # how V-bar' is taken
    thrust_min_weight_fraction: NonNegative = 0.5  # u_1c >= this * m_u g
    thrust_max: Positive = 70.0  # u_1c upper clip, 3.5 K (N)
    pitch_limit: Positive = math.pi / 4  # theta_u,m of the tanh limiter (rad)
    altitude_filter_bandwidth: Positive | None = 20.0  # 1/(s/w+1)^2 on z_b (rad/s); None: off
    # initial state of the altitude filter (spec 3.2): "authors" = their [1 1](1 - sum(a))/sum(b)
    # z_b(0), whose output starts 0.15 % low at 2 ms and 11 % low at 20 ms; "steady" = z_b(0)
    altitude_filter_init: Literal["authors", "steady"] = "authors"
    alpha_accel_delay: NonNegative = 0.5  # alpha-bar'' is held at 0 before this time (s)
    frame_mean_level: float = 10.0  # H in the authors' absolute frame, for their filter init (m)

    @classmethod
    def authors(cls) -> FSVCGains:
        """Exactly what the authors ran (spec section 4), their altitude-filter initial state
        included (the defaults; the reproduction of their traces uses it)."""
        return cls()

    @classmethod
    def steady_start(cls) -> FSVCGains:
        """The authors' law with the altitude filter started at steady state: their initial
        state depends on the control step and, at 50 Hz, starts the filter 1.1 m low and
        slackens the cable in the first second. The env's FSVC policy uses this."""
        return cls(altitude_filter_init="steady")

    @classmethod
    def paper(cls) -> FSVCGains:
        """The paper's equations taken literally (k_alpha1 = 1 of the pair {1, 6} that gives
        k_P alpha = 7, k_D alpha = 7)."""
        return cls(
            integral_v_limit=1e9,
            integral_alpha_limit=1e9,
            k_alpha1=1.0,
            tension_floor=-1e9,
            speed_scheduled=False,
            rate_term_has_mass=True,
            tension_estimate="buoy_equation",
            reference_rate="analytic",
            altitude_filter_bandwidth=None,
            alpha_accel_delay=0.0,
        )

    def pack(self, plant: PlantParams, dt: float) -> np.ndarray:
        """Kernel vector at control step ``dt`` (s), the controller's plant model appended."""
        g = np.zeros(N_FSVC_GAINS)
        g[F_DT] = dt
        g[F_MU] = plant.uav.mass
        g[F_L] = plant.cable.length
        g[F_G] = plant.water.gravity
        g[F_H] = self.frame_mean_level
        g[F_KPV], g[F_KIV], g[F_IV_LIM] = self.kp_v, self.ki_v, self.integral_v_limit
        g[F_KPA], g[F_KIA], g[F_KDA] = self.kp_alpha, self.ki_alpha, self.kd_alpha
        g[F_IA_LIM] = self.integral_alpha_limit
        g[F_INV_KA1] = 0.0 if self.k_alpha1 is None else 1.0 / self.k_alpha1
        g[F_T_FLOOR] = self.tension_floor
        g[F_SCHEDULED] = self.speed_scheduled
        g[F_RATE_MASS] = self.rate_term_has_mass
        g[F_T_BUOY_EQ] = self.tension_estimate == "buoy_equation"
        g[F_U1_MIN] = self.thrust_min_weight_fraction * plant.uav.mass * plant.water.gravity
        g[F_U1_MAX] = self.thrust_max
        g[F_PITCH_LIM] = self.pitch_limit
        if self.altitude_filter_bandwidth is not None:
            b, a = lowpass_cascade((self.altitude_filter_bandwidth,) * 2, dt)
            g[F_ZB1], g[F_ZB2], g[F_ZA1], g[F_ZA2] = b[1], b[2], a[1], a[2]
            g[F_Z_FILTER] = 1.0
        g[F_Z_INIT_AUTHORS] = self.altitude_filter_init == "authors"
        g[F_GATE_STEPS] = round(self.alpha_accel_delay / dt)
        p = pack_plant(plant)
        g[F_AWT0] = design_wetted_area(plant)  # nominal, at the hydrostatic draft (spec 3.3)
        g[F_RATE_ANALYTIC] = self.reference_rate == "analytic"
        return np.concatenate([g, p])


def fsvc_initial_state() -> np.ndarray:
    """Zeroed controller state; the altitude filter initialises on the first call."""
    return np.zeros(N_FSVC_STATE)


@njit(cache=True, error_model="numpy")
def fsvc_law(m: np.ndarray, g: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    """One FSVC step: measurement ``m`` -> ``out[0] = u_1c`` (N), ``out[1] = theta_c`` (rad).

    ``cs`` is the controller state, updated in place. ``out[2:6]`` receive T-hat (N),
    alpha-bar (rad), u_T and u_alpha (N) for logging.
    """
    p = g[N_FSVC_GAINS:]
    dt = g[F_DT]
    mu = g[F_MU]
    l = g[F_L]
    grav = g[F_G]
    first = cs[C_K] == 0.0
    al = m[M_AL]
    ald = m[M_ALD]
    sa = math.sin(al)
    ca = math.cos(al)
    xdd = m[M_XBDD]
    zdd = m[M_ZBDD]
    v_bar = m[M_VBAR]

    # reference governor: filtered buoy height -> corrected elevation alpha-bar (eq_alpha_desired)
    z_abs = m[M_ZB] + g[F_H]
    if g[F_Z_FILTER] > 0.5:
        if first:
            ssum = 1.0 + g[F_ZA1] + g[F_ZA2]
            bsum = g[F_ZB1] + g[F_ZB2]
            # the model's [1 1](1 - sum(a))/sum(b) z0 starts the output 0.15 % low (spec 3.2);
            # z0 / sum(a) is the steady state
            x0 = (1.0 - ssum) / bsum * z_abs if g[F_Z_INIT_AUTHORS] > 0.5 else z_abs / ssum
            cs[C_Z1] = x0
            cs[C_Z2] = x0
        z_f, z1, z2 = dtf2_step(g[F_ZB1], g[F_ZB2], g[F_ZA1], g[F_ZA2], cs[C_Z1], cs[C_Z2], z_abs)
    else:
        z_f, z1, z2 = z_abs, 0.0, 0.0
    dz = (m[M_ZU_REF] + g[F_H]) - z_f
    dz = min(max(dz, -l), l)  # never hit in the paper's cases; keeps sqrt real elsewhere
    a_bar = math.atan2(dz, math.sqrt(l * l - dz * dz))
    a_bar_d = 0.0 if first else a_bar / dt - cs[C_MAB]
    a_bar_dd = 0.0 if first else a_bar_d / dt - cs[C_MABD]
    if cs[C_K] < g[F_GATE_STEPS]:
        a_bar_dd = 0.0

    # tension estimate
    v_r_ref = v_bar - m[M_CURRENT]
    if g[F_T_BUOY_EQ] > 0.5:
        depth = m[M_IMM] * p[P_HB]  # V_im / (l_b h_b) = immersion ratio * h_b
        wetted = p[P_LB] * p[P_HB] + 2.0 * p[P_LB] * depth
        t_hat = tension_buoy_side(xdd, zdd, al, m[M_THB], m[M_VR], m[M_ZR], wetted, p)
    else:
        d11 = p[P_B11] + abs(v_bar) * g[F_AWT0] * (0.5 * p[P_RHO]) * skin_friction_coefficient(
            v_bar, p
        )
        t_hat = d11 * v_r_ref / ca
    t_hat = max(g[F_T_FLOOR], t_hat)

    # radial channel u_T
    e_v = m[M_V] - v_bar
    i_v = cs[C_IV]
    if g[F_RATE_ANALYTIC] > 0.5:
        v_bar_d = m[M_VBAR_RATE]
    else:
        v_bar_d = 0.0 if first else v_bar / dt - cs[C_MVB]
    pi_term = g[F_KPV] * e_v + i_v
    if g[F_SCHEDULED] > 0.5:
        pi_term = pi_term * v_bar
    rate_term = v_bar_d * ca * (mu if g[F_RATE_MASS] > 0.5 else 1.0)
    u_t = -mu * (l * ald * ald - zdd * sa - grav * sa) + t_hat + rate_term - mu * ca * pi_term
    u_t = max(0.0, u_t)

    # tangential channel u_alpha
    e_a = al - a_bar
    e_a_d = ald - a_bar_d
    i_a = cs[C_IA]
    h_a = (xdd * sa - zdd * ca - grav * ca) / l
    u_a = mu * l * (-h_a + a_bar_dd - (g[F_KPA] * e_a + i_a + g[F_KDA] * e_a_d))

    # coupling to thrust and pitch command (eq_outer_loop_u1_thetac) with the tanh limiter
    u1c = min(max(math.sqrt(u_t * u_t + u_a * u_a), g[F_U1_MIN]), g[F_U1_MAX])
    th_raw = math.pi / 2.0 - al - math.atan2(u_a, u_t)
    lim = g[F_PITCH_LIM]
    out[OUT_U1C] = u1c
    out[OUT_THETA_C] = lim * math.tanh(th_raw / lim)
    out[OUT_T_HAT] = t_hat
    out[OUT_ALPHA_BAR] = a_bar
    out[OUT_U_T] = u_t
    out[OUT_U_ALPHA] = u_a

    # state updates (forward-Euler integrators with clamping anti-windup)
    lv = g[F_IV_LIM]
    cs[C_IV] = min(max(i_v + dt * (g[F_KIV] * e_v), -lv), lv)
    la = g[F_IA_LIM]
    cs[C_IA] = min(max(i_a + dt * (g[F_KIA] * (e_a + e_a_d * g[F_INV_KA1])), -la), la)
    cs[C_Z1] = z1
    cs[C_Z2] = z2
    cs[C_MVB] = v_bar / dt
    cs[C_MAB] = a_bar / dt
    cs[C_MABD] = a_bar_d / dt
    cs[C_K] = cs[C_K] + 1.0
