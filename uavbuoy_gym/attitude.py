"""Inner pitch loop (paper eq_U_attitue; as implemented, spec section 6).

u_2c = clip(J_u (-k_P e_theta - k_D (omega_u - theta_c_dot_f) + theta_c_ddot_f), +-tau_max),
with e_theta = theta_u - theta_c and theta_c's rate and acceleration taken by backward
differences and low-pass filtered. It runs at the physics rate, inside the env in
``thrust_pitch`` mode and inside the closed-loop runner for the paper's controllers.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from pydantic.dataclasses import dataclass

from uavbuoy_gym.filters import dtf1_step, dtf2_step, lowpass_cascade
from uavbuoy_gym.params import STRICT, Positive

# packed gains
(G_KP, G_KD, G_JU, G_A1, G_B1, G_A21, G_A22, G_B21, G_B22, G_ACC_LIM, G_TQ_LIM, G_DT) = range(12)
N_PITCH_GAINS = 12
# pitch-loop state: DD(theta_c) memory, rate LPF state, DD(rate) memory, accel LPF states
N_PITCH_STATE = 5


@dataclass(frozen=True, config=STRICT)
class PitchLoopGains:
    """Gains and filters of the pitch loop. Defaults are the authors' model (spec 6, 11.4)."""

    kp: Positive = 10.0  # k_P = 1 + k3 k4 with k3 = 4.5, k4 = 2 (1/s^2); the paper prints 7.8
    kd: Positive = 6.5  # k_D = k3 + k4 (1/s); the paper prints 5.4
    rate_filter_bandwidth: Positive = 40.0  # theta_c_dot low-pass 1/(s/w + 1) (rad/s)
    accel_filter_bandwidths: tuple[Positive, Positive] = (40.0, 60.0)  # theta_c_ddot (rad/s)
    accel_limit: Positive = 5.0  # |theta_c_ddot_f| clip (rad/s^2)
    torque_limit: Positive = 0.8  # |u_2c| clip (N m)

    @classmethod
    def paper(cls) -> PitchLoopGains:
        """The gains printed in the paper, k_theta = [7.8, 0, 5.4]."""
        return cls(kp=7.8, kd=5.4)

    def pack(self, uav_inertia: float, dt: float) -> np.ndarray:
        """Kernel vector for a UAV of pitch inertia ``uav_inertia`` (kg m^2) at step ``dt`` (s)."""
        b1, a1 = lowpass_cascade((self.rate_filter_bandwidth,), dt)
        b2, a2 = lowpass_cascade(tuple(self.accel_filter_bandwidths), dt)
        g = np.zeros(N_PITCH_GAINS)
        g[G_KP], g[G_KD], g[G_JU] = self.kp, self.kd, uav_inertia
        g[G_A1], g[G_B1] = a1[1], b1[1]
        g[G_A21], g[G_A22], g[G_B21], g[G_B22] = a2[1], a2[2], b2[1], b2[2]
        g[G_ACC_LIM], g[G_TQ_LIM], g[G_DT] = self.accel_limit, self.torque_limit, dt
        return g


@njit(cache=True, inline="always")
def pitch_loop(
    theta_c: float, theta_u: float, omega_u: float, first: bool, g: np.ndarray, ps: np.ndarray
) -> float:
    """Torque command u_2c (N m) for the pitch command ``theta_c`` (rad); updates ``ps``.

    ``first`` marks the first step of a run, where the model's IC blocks force the
    differentiated command to zero.
    """
    dt = g[G_DT]
    rate_raw = 0.0 if first else theta_c / dt - ps[0]
    rate_f, x1 = dtf1_step(g[G_B1], g[G_A1], ps[1], rate_raw)
    accel_raw = rate_raw / dt - ps[2]
    accel_f, x21, x22 = dtf2_step(g[G_B21], g[G_B22], g[G_A21], g[G_A22], ps[3], ps[4], accel_raw)
    lim = g[G_ACC_LIM]
    accel_f = min(max(accel_f, -lim), lim)
    u2c = g[G_JU] * (-g[G_KP] * (theta_u - theta_c) - g[G_KD] * (omega_u - rate_f) + accel_f)
    ps[0] = theta_c / dt
    ps[1] = x1
    ps[2] = rate_raw / dt
    ps[3] = x21
    ps[4] = x22
    tq = g[G_TQ_LIM]
    return min(max(u2c, -tq), tq)
