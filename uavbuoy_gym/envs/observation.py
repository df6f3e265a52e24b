"""The observation vector of ``UAVBuoy-v0``: names, units, fixed physical scales and bounds.

Entry i of the observation is raw_i / scale_i clipped to +-``observation_clip``, with raw_i in
SI units. Every entry a reference policy needs (marked privileged) is here, so the FSVC and the
PID act from the observation alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from uavbuoy_gym.measurements import (
    M_AL,
    M_ALD,
    M_CLEAR,
    M_CURRENT,
    M_IMM,
    M_OM,
    M_TENSION,
    M_TH,
    M_THB,
    M_U1,
    M_U2,
    M_V,
    M_VBAR,
    M_VBAR_RATE,
    M_VR,
    M_XBDD,
    M_XUD,
    M_ZB,
    M_ZBD,
    M_ZBDD,
    M_ZETA,
    M_ZR,
    M_ZU,
    M_ZU_REF,
    M_ZUD,
    N_MEAS,
)

__all__ = [
    "ObservationEntry",
    "fill_measurements",
    "measurement_columns",
    "measurement_from_observation",
    "observation_entries",
]


@dataclass(frozen=True)
class ObservationEntry:
    """One entry of the observation vector."""

    name: str
    unit: str
    scale: float  # raw value (SI) = observation * scale
    description: str
    privileged: bool = False  # not measurable on a real vehicle without a model or a sensor


_BEFORE_PREVIEW = (
    ObservationEntry("e_V", "m/s", 1.0, "velocity tracking error x_b' - V-bar"),
    ObservationEntry("V_bar", "m/s", 5.0, "filtered velocity reference V-bar"),
    ObservationEntry("V_bar_rate", "m/s^2", 1.0, "rate of V-bar"),
)
_AFTER_PREVIEW = (
    ObservationEntry("alpha", "rad", 1.0, "cable elevation angle"),
    ObservationEntry("alpha_dot", "rad/s", 1.0, "cable elevation rate"),
    ObservationEntry("theta_u", "rad", 1.0, "UAV pitch (clockwise)"),
    ObservationEntry("omega_u", "rad/s", 5.0, "UAV pitch rate"),
    ObservationEntry("e_z", "m", 1.0, "altitude error z_u - z_u-bar"),
    ObservationEntry("z_u_ref", "m", 5.0, "altitude reference above mean sea level"),
    ObservationEntry("z_b", "m", 1.0, "buoy centre height above mean sea level"),
    ObservationEntry("zdot_b", "m/s", 1.0, "buoy heave velocity"),
    ObservationEntry("xddot_b", "m/s^2", 5.0, "buoy surge acceleration (FSVC)", True),
    ObservationEntry("zddot_b", "m/s^2", 5.0, "buoy heave acceleration (FSVC)", True),
    ObservationEntry("V_r", "m/s", 5.0, "surge velocity relative to the water", True),
    ObservationEntry("zdot_r", "m/s", 1.0, "heave velocity relative to the water", True),
    ObservationEntry("immersion", "-", 1.0, "immersed volume ratio V_im / V_b", True),
    ObservationEntry("tension", "N", 20.0, "cable tension at the UAV"),
    ObservationEntry("current", "m/s", 1.0, "lumped current U_l (FSVC's V-bar_r)", True),
    ObservationEntry("xdot_u", "m/s", 5.0, "UAV horizontal velocity (PID feedback)"),
    ObservationEntry("zdot_u", "m/s", 1.0, "UAV vertical velocity (PID feedback)"),
    ObservationEntry("theta_b", "rad", 0.2, "buoy pitch", True),
    ObservationEntry("zeta", "m", 1.0, "surface elevation at the buoy", True),
    ObservationEntry("uav_clearance", "m", 5.0, "UAV height above the surface beneath it"),
    ObservationEntry("u1", "N", 20.0, "applied thrust"),
    ObservationEntry("u2", "N m", 1.0, "applied torque"),
    ObservationEntry("prev_action_0", "-", 1.0, "previous action, thrust channel"),
    ObservationEntry("prev_action_1", "-", 1.0, "previous action, pitch/torque channel"),
)
_RESIDUAL = (
    ObservationEntry("ref_action_0", "-", 1.0, "reference policy's thrust action"),
    ObservationEntry("ref_action_1", "-", 1.0, "reference policy's pitch action"),
)
_CABLE = (
    ObservationEntry("cable_force", "N", 20.0, "the cable's own force, zero when slack", True),
    ObservationEntry("cable_stretch", "m", 1.0, "r - l, negative when slack by that much", True),
)

#: measurement index behind each direct entry (the others are computed from several)
_DIRECT = {
    "V_bar": M_VBAR, "V_bar_rate": M_VBAR_RATE, "alpha": M_AL, "alpha_dot": M_ALD,
    "theta_u": M_TH, "omega_u": M_OM, "z_u_ref": M_ZU_REF, "z_b": M_ZB, "zdot_b": M_ZBD,
    "xddot_b": M_XBDD, "zddot_b": M_ZBDD, "V_r": M_VR, "zdot_r": M_ZR, "immersion": M_IMM,
    "tension": M_TENSION, "current": M_CURRENT, "xdot_u": M_XUD, "zdot_u": M_ZUD,
    "theta_b": M_THB, "zeta": M_ZETA, "uav_clearance": M_CLEAR, "u1": M_U1, "u2": M_U2,
}


def observation_entries(
    preview_horizons: tuple[float, ...], residual: bool, cable: bool = False
) -> tuple[ObservationEntry, ...]:
    """The observation layout for a preview list (s), action mode and, with ``cable``, the
    cable's own state at the end (``EnvConfig.observe_cable``)."""
    preview = tuple(
        ObservationEntry(f"V_bar_preview_{h:g}s", "m/s", 1.0, f"V-bar(t + {h:g} s) - V-bar(t)")
        for h in preview_horizons
    )
    return (_BEFORE_PREVIEW + preview + _AFTER_PREVIEW + (_RESIDUAL if residual else ())
            + (_CABLE if cable else ()))


def measurement_columns(index: dict[str, int]) -> np.ndarray:
    """For :func:`fill_measurements`: the observation column behind each measurement
    (``N_MEAS`` entries, -1 where it is rebuilt from several), then the columns of e_V and
    e_z, for the name -> index map ``index``."""
    cols = np.full(N_MEAS + 2, -1, dtype=np.int64)
    for name, mi in _DIRECT.items():
        cols[mi] = index[name]
    cols[N_MEAS] = index["e_V"]
    cols[N_MEAS + 1] = index["e_z"]
    return cols


@njit(cache=True, error_model="numpy")
def fill_measurements(obs: np.ndarray, scales: np.ndarray, columns: np.ndarray,
                      m: np.ndarray) -> None:
    """The measurement vector ``m`` (``N_MEAS``, SI units) that a reference policy reads,
    from one observation ``obs`` (float64) with its ``scales`` and
    :func:`measurement_columns`."""
    m[:] = 0.0
    for mi in range(N_MEAS):
        c = columns[mi]
        if c >= 0:
            m[mi] = obs[c] * scales[c]
    cv = columns[N_MEAS]
    cz = columns[N_MEAS + 1]
    m[M_V] = obs[cv] * scales[cv] + m[M_VBAR]
    m[M_ZU] = obs[cz] * scales[cz] + m[M_ZU_REF]


def measurement_from_observation(
    obs: np.ndarray, index: dict[str, int], scales: np.ndarray
) -> np.ndarray:
    """Rebuild the measurement vectors (``(batch, N_MEAS)``, SI units) that a reference policy
    reads, from observations ``(batch, n_obs)`` with the name -> index map ``index``."""
    raw = np.ascontiguousarray(np.atleast_2d(obs), dtype=np.float64)
    scales = np.ascontiguousarray(scales, dtype=np.float64)
    columns = measurement_columns(index)
    m = np.zeros((raw.shape[0], N_MEAS))
    for b in range(raw.shape[0]):
        fill_measurements(raw[b], scales, columns, m[b])
    return m
