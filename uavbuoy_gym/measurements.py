"""The measurement vector: physical quantities a controller may read at one control step.

The env's observation is this vector selected and scaled; the closed-loop runner hands it
unscaled to the paper's controllers. Both therefore see the same numbers, which is what lets
the env reproduce the core runs exactly. Heights are relative to the mean water level H.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from uavbuoy_gym.layout import (
    P_H,
    P_VOL,
    S_AL,
    S_ALD,
    S_OM,
    S_TH,
    S_XBD,
    S_ZB,
    S_ZBD,
    Y_TENSION,
    Y_THB,
    Y_TIME,
    Y_U1,
    Y_U2,
    Y_VIM,
    Y_VWX,
    Y_VWZ,
    Y_XBDD,
    Y_XUD,
    Y_ZBDD,
    Y_ZETA,
    Y_ZETA_U,
    Y_ZU,
    Y_ZUD,
)

#: name, unit and meaning of each entry, in order
MEASUREMENTS: tuple[tuple[str, str, str], ...] = (
    ("t", "s", "time"),
    ("V", "m/s", "buoy surge velocity x_b'"),
    ("V_bar", "m/s", "filtered velocity reference"),
    ("V_bar_rate", "m/s^2", "time derivative of the velocity reference"),
    ("zdot_b", "m/s", "buoy heave velocity"),
    ("z_b", "m", "buoy centre height above the mean water level"),
    ("xddot_b", "m/s^2", "buoy surge acceleration"),
    ("zddot_b", "m/s^2", "buoy heave acceleration"),
    ("alpha", "rad", "cable elevation angle"),
    ("alpha_dot", "rad/s", "cable elevation rate"),
    ("theta_u", "rad", "UAV pitch, clockwise"),
    ("omega_u", "rad/s", "UAV pitch rate"),
    ("z_u", "m", "UAV height above the mean water level"),
    ("z_u_ref", "m", "UAV height reference above the mean water level"),
    ("xdot_u", "m/s", "UAV horizontal velocity, backward difference over one physics step"),
    ("zdot_u", "m/s", "UAV vertical velocity, backward difference over one physics step"),
    ("current", "m/s", "lumped current U_l (tidal + wind), without Stokes drift"),
    ("tension", "N", "cable tension at the UAV (its radial balance)"),
    ("immersion", "-", "immersed volume ratio V_im / V_b"),
    ("V_r", "m/s", "buoy surge velocity relative to the water"),
    ("zdot_r", "m/s", "buoy heave velocity relative to the water"),
    ("theta_b", "rad", "buoy pitch"),
    ("u1", "N", "applied thrust"),
    ("u2", "N m", "applied torque"),
    ("zeta", "m", "surface elevation at the buoy above the mean level"),
    ("uav_clearance", "m", "UAV height above the surface beneath it"),
)
N_MEAS = len(MEASUREMENTS)
MEAS_INDEX = {name: i for i, (name, _, _) in enumerate(MEASUREMENTS)}
(
    M_T, M_V, M_VBAR, M_VBAR_RATE, M_ZBD, M_ZB, M_XBDD, M_ZBDD, M_AL, M_ALD, M_TH, M_OM, M_ZU,
    M_ZU_REF, M_XUD, M_ZUD, M_CURRENT, M_TENSION, M_IMM, M_VR, M_ZR, M_THB, M_U1, M_U2, M_ZETA,
    M_CLEAR,
) = range(N_MEAS)


@njit(cache=True, error_model="numpy")
def measure(
    s: np.ndarray, y: np.ndarray, p: np.ndarray, current: float,
    v_bar: float, v_bar_rate: float, z_u_ref: float, m: np.ndarray,
) -> None:
    """Fill ``m`` from the state ``s`` and its plant outputs ``y``.

    ``v_bar, v_bar_rate`` is the reference (m/s, m/s^2), ``z_u_ref`` the UAV height reference
    above the mean level (m), ``current`` the lumped current (m/s).
    """
    h = p[P_H]
    m[M_T] = y[Y_TIME]
    m[M_V] = s[S_XBD]
    m[M_VBAR] = v_bar
    m[M_VBAR_RATE] = v_bar_rate
    m[M_ZBD] = s[S_ZBD]
    m[M_ZB] = s[S_ZB] - h
    m[M_XBDD] = y[Y_XBDD]
    m[M_ZBDD] = y[Y_ZBDD]
    m[M_AL] = s[S_AL]
    m[M_ALD] = s[S_ALD]
    m[M_TH] = s[S_TH]
    m[M_OM] = s[S_OM]
    m[M_ZU] = y[Y_ZU] - h
    m[M_ZU_REF] = z_u_ref
    m[M_XUD] = y[Y_XUD]
    m[M_ZUD] = y[Y_ZUD]
    m[M_CURRENT] = current
    m[M_TENSION] = y[Y_TENSION]
    m[M_IMM] = y[Y_VIM] / p[P_VOL]
    m[M_VR] = s[S_XBD] - y[Y_VWX]
    m[M_ZR] = s[S_ZBD] - y[Y_VWZ]
    m[M_THB] = y[Y_THB]
    m[M_U1] = y[Y_U1]
    m[M_U2] = y[Y_U2]
    m[M_ZETA] = y[Y_ZETA] - h
    m[M_CLEAR] = y[Y_ZU] - y[Y_ZETA_U]
