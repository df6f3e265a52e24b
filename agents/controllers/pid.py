"""The Cartesian PID baseline of Kourani & Daher, ICRA 2021, as the authors' model runs it
(spec section 5): a velocity channel and an elevation channel mapped to thrust and pitch.

The velocity fed back is the UAV's horizontal velocity (a backward difference of x_u), not the
buoy's: with the buoy velocity the model's thrust is missed by 8-9 N (spec 11.15).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numba import njit
from pydantic.dataclasses import dataclass

from uavbuoy_gym.measurements import M_TH, M_V, M_VBAR, M_XUD, M_ZU, M_ZU_REF, M_ZUD
from uavbuoy_gym.params import STRICT, NonNegative, PlantParams, Positive

__all__ = ["PIDGains", "pid_law"]

(
    Q_DT, Q_MU, Q_G, Q_KPX, Q_KIX, Q_KDX, Q_IX_LO, Q_IX_HI, Q_U1_LO, Q_U1_HI, Q_KPZ, Q_KIZ, Q_KDZ,
    Q_IZ_LIM, Q_U3_MIN, Q_U1C_MIN, Q_U1C_MAX, Q_PITCH_LIM, Q_GATE_STEPS, Q_BUOY_V,
) = range(20)
N_PID_GAINS = 20
# controller state: step counter, integrators, backward-difference memories
D_K, D_IX, D_IZ, D_MVU, D_MVB = range(5)
N_PID_STATE = 5


@dataclass(frozen=True, config=STRICT)
class PIDGains:
    """Gains and limits of the Cartesian PID. Defaults are the authors' model."""

    kp_x: Positive = 7.0  # velocity channel k_P (1/s)
    ki_x: Positive = 1.2  # k_I (1/s^2)
    kd_x: Positive = 5.0  # k_D (-)
    integral_x_limits: tuple[float, float] = (-200.0, 300.0)  # clamp of int e_x dt (m)
    accel_x_limits: tuple[float, float] = (-20.0, 50.0)  # clip of the x command U1 (m/s^2)
    kp_z: Positive = 3.0  # elevation channel k_P (1/s^2)
    ki_z: Positive = 1.0  # k_I (1/s^3)
    kd_z: Positive = 2.0  # k_D (1/s)
    integral_z_limit: Positive = 100.0  # clamp of int e_z dt (m s)
    accel_z_min_gravity_fraction: NonNegative = 0.5  # U3 >= this * g
    thrust_min_weight_fraction: NonNegative = 0.5  # u_1c >= this * m_u g
    thrust_max: Positive = 70.0  # u_1c upper clip (N)
    pitch_limit: Positive = math.pi / 4  # tanh limiter of theta_c (rad)
    derivative_delay_steps: int = 3  # the x derivative term is held at 0 for the first steps
    velocity_feedback: Literal["uav", "buoy"] = "uav"  # the model feeds back the UAV's velocity

    def pack(self, plant: PlantParams, dt: float) -> np.ndarray:
        """Kernel vector at control step ``dt`` (s)."""
        g = np.zeros(N_PID_GAINS)
        g[Q_DT] = dt
        g[Q_MU] = plant.uav.mass
        g[Q_G] = plant.water.gravity
        g[Q_KPX], g[Q_KIX], g[Q_KDX] = self.kp_x, self.ki_x, self.kd_x
        g[Q_IX_LO], g[Q_IX_HI] = self.integral_x_limits
        g[Q_U1_LO], g[Q_U1_HI] = self.accel_x_limits
        g[Q_KPZ], g[Q_KIZ], g[Q_KDZ] = self.kp_z, self.ki_z, self.kd_z
        g[Q_IZ_LIM] = self.integral_z_limit
        g[Q_U3_MIN] = self.accel_z_min_gravity_fraction * plant.water.gravity
        g[Q_U1C_MIN] = self.thrust_min_weight_fraction * plant.uav.mass * plant.water.gravity
        g[Q_U1C_MAX] = self.thrust_max
        g[Q_PITCH_LIM] = self.pitch_limit
        g[Q_GATE_STEPS] = self.derivative_delay_steps
        g[Q_BUOY_V] = self.velocity_feedback == "buoy"
        return g


def pid_initial_state() -> np.ndarray:
    """Zeroed controller state."""
    return np.zeros(N_PID_STATE)


@njit(cache=True, error_model="numpy")
def pid_law(m: np.ndarray, g: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    """One PID step: measurement ``m`` -> ``out[0] = u_1c`` (N), ``out[1] = theta_c`` (rad).

    ``out[2:4]`` receive the commanded accelerations U1 and U3 (m/s^2).
    """
    dt = g[Q_DT]
    first = cs[D_K] == 0.0
    v_bar = m[M_VBAR]
    # the model's IC blocks output 0 on the first step for every differenced signal
    v_fb = m[M_V] if g[Q_BUOY_V] > 0.5 else 0.0 if first else m[M_XUD]
    e_x = v_fb - v_bar
    i_x = cs[D_IX]
    d_vu = 0.0 if first else v_fb / dt - cs[D_MVU]
    d_vb = 0.0 if first else v_bar / dt - cs[D_MVB]
    e_x_d = (d_vu - d_vb) if cs[D_K] >= g[Q_GATE_STEPS] else 0.0
    u_x = -g[Q_KPX] * e_x - g[Q_KDX] * e_x_d - g[Q_KIX] * i_x
    u_x = min(max(u_x, g[Q_U1_LO]), g[Q_U1_HI])

    e_z = m[M_ZU] - m[M_ZU_REF]
    i_z = cs[D_IZ]
    e_z_d = 0.0 if first else m[M_ZUD]  # the reference is constant: its difference is 0
    u_z = -g[Q_KPZ] * e_z - g[Q_KDZ] * e_z_d - g[Q_KIZ] * i_z + g[Q_G] / math.cos(m[M_TH])
    u_z = max(g[Q_U3_MIN], u_z)

    u1c = min(max(g[Q_MU] * math.sqrt(u_x * u_x + u_z * u_z), g[Q_U1C_MIN]), g[Q_U1C_MAX])
    lim = g[Q_PITCH_LIM]
    out[0] = u1c
    out[1] = lim * math.tanh(math.atan(u_x / u_z) / lim)
    out[2] = u_x
    out[3] = u_z

    cs[D_IX] = min(max(i_x + dt * e_x, g[Q_IX_LO]), g[Q_IX_HI])
    lz = g[Q_IZ_LIM]
    cs[D_IZ] = min(max(i_z + dt * e_z, -lz), lz)
    cs[D_MVU] = v_fb / dt
    cs[D_MVB] = v_bar / dt
    cs[D_K] = cs[D_K] + 1.0
