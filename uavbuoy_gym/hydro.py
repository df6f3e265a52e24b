"""Buoy hydrostatics and hydrodynamics (spec sections 2.3-2.6, paper Table I).

Pure compiled functions over the packed parameter vector ``p`` (see :mod:`uavbuoy_gym.layout`).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

from uavbuoy_gym.elementary import fmax, fmin, log10, select
from uavbuoy_gym.layout import (
    P_A11,
    P_A33,
    P_B11,
    P_B33,
    P_CS1,
    P_CS2,
    P_FRAME_AUTHORS,
    P_HB,
    P_HEAVE_COPY,
    P_ITTC,
    P_LB,
    P_MB,
    P_NU,
    P_PITCH_COS,
    P_PITCH_LIMIT,
    P_PITCH_SIN,
    P_PITCH_TAN,
    P_RE_MIN,
    P_RHO,
    pack_plant,
)
from uavbuoy_gym.params import PlantParams


@njit(cache=True, error_model="numpy")
def buoy_pitch(theta_w: float, p: np.ndarray) -> float:
    """Buoy pitch from the wave slope, eq_buoy_tilt_angle, clipped as the model does (rad)."""
    lim = p[P_PITCH_LIMIT]
    return min(max(theta_w, -lim), lim)


@njit(cache=True, inline="always")
def buoy_pitch_sincos(slope: float, p: np.ndarray) -> tuple[float, float]:
    """(sin, cos) of the clipped buoy pitch atan(slope) without evaluating the angle.

    sin(atan s) = s / sqrt(1 + s^2) and cos(atan s) = 1 / sqrt(1 + s^2); past the clip the
    pitch is the limit, whose sine and cosine are in ``p``.
    """
    # one exit, so that the batched step's loops (uavbuoy_gym.plant_batch) stay straight-line
    c = 1.0 / math.sqrt(1.0 + slope * slope)
    clipped = abs(slope) > p[P_PITCH_TAN]
    return (select(clipped, math.copysign(p[P_PITCH_SIN], slope), slope * c),
            select(clipped, p[P_PITCH_COS], c))


@njit(cache=True, inline="always")
def immersion(zeta: float, z_b: float, p: np.ndarray) -> tuple[float, float]:
    """Immersed volume and wetted area of the cuboid, taken vertically at its centre.

    Returns ``(V_im, A_wt)``: V_im = l_b h_b clip(zeta - z_b, -h_b/2, h_b/2) + l_b h_b^2/2
    in [0, V_b] (m^3), and A_wt = l_b h_b + 2 l_b d with the immersed depth
    d = clip(zeta - z_b + h_b/2, 0, h_b): the bottom and the two long sides (m^2).
    """
    lb = p[P_LB]
    hb = p[P_HB]
    half = hb / 2.0
    v_im = lb * hb * fmin(fmax(zeta - z_b, -half), half) + lb * hb * hb / 2.0
    depth = fmin(fmax(zeta - z_b + half, 0.0), hb)
    return v_im, lb * hb + 2.0 * lb * depth


@njit(cache=True, inline="always")
def ittc57(reynolds: float) -> float:
    """ITTC-57 friction line C_F = 0.075 / (log10 Re - 2)^2 (-)."""
    d = log10(reynolds) - 2.0
    return 0.075 / (d * d)


@njit(cache=True, inline="always")
def skin_friction_coefficient(speed: float, p: np.ndarray) -> float:
    """ITTC-57 coefficient at a relative speed, Re = l_b |v| / nu clamped below (-)."""
    return ittc57(fmax(p[P_LB] / p[P_NU] * abs(speed), p[P_RE_MIN]))


@njit(cache=True, inline="always")
def added_mass_earth(s: float, c: float, p: np.ndarray) -> tuple[float, float, float]:
    """Buoy inertia with added mass in the earth frame, R M'_b R^T (spec 2.5), for a buoy
    pitch of sine ``s`` and cosine ``c``.

    Returns ``(M_b11, M_b22, M_b12)`` (kg); sin(2 theta_b) / 2 = s c.
    """
    m11 = p[P_MB] + p[P_A11]
    m22 = p[P_MB] + p[P_A33]
    return (
        m22 * s * s + m11 * c * c,
        m11 * s * s + m22 * c * c,
        s * c * (m22 - m11),
    )


@njit(cache=True, inline="always")
def friction_speeds(s: float, c: float, eta_x: float, eta_z: float,
                    p: np.ndarray) -> tuple[float, float]:
    """The speeds whose Reynolds numbers the skin friction of :func:`damping_earth` takes along
    the buoy's two axes (m/s): the buoy-frame components of the water-relative velocity
    ``eta_x, eta_z``, or with the model's rotation (``P_FRAME_AUTHORS``, spec 11.9) its
    earth-frame ones. ``s, c``: sine and cosine of the buoy pitch."""
    authors = p[P_FRAME_AUTHORS] > 0.5
    nu_x, nu_z = _buoy_frame(s, c, eta_x, eta_z, authors)
    # the model takes Re from earth-frame components
    return select(authors, eta_x, nu_x), select(authors, eta_z, nu_z)


@njit(cache=True, inline="always")
def _buoy_frame(s: float, c: float, eta_x: float, eta_z: float,
                authors: bool) -> tuple[float, float]:
    # R eta with R = [[c, -s], [s, c]], or with the model's rotation (spec 11.9) R^T eta
    return (select(authors, c * eta_x + s * eta_z, c * eta_x - s * eta_z),
            select(authors, -s * eta_x + c * eta_z, s * eta_x + c * eta_z))


@njit(cache=True, inline="always")
def friction_coefficients(speed_x: float, speed_z: float, p: np.ndarray) -> tuple[float, float]:
    """Skin-friction coefficients C_S along the buoy's axes at the :func:`friction_speeds`
    (-): the ITTC-57 line, or the constants C_S1, C_S2 (spec 11.11).

    The batched step (:mod:`uavbuoy_gym.plant_batch`) takes these in a loop of their own:
    log10's table lookups would make its widened rate loop look dearer to LLVM than the
    scalar one."""
    ittc = p[P_ITTC] > 0.5
    return (select(ittc, skin_friction_coefficient(speed_x, p), p[P_CS1]),
            select(ittc, skin_friction_coefficient(speed_z, p), p[P_CS2]))


@njit(cache=True, inline="always")
def damping_earth(
    s: float, c: float, eta_x: float, eta_z: float, wetted_area: float, p: np.ndarray
) -> tuple[float, float, float]:
    """Radiation plus skin-friction damping in the earth frame, R D'_b R^T (eq_buoy_body_damping).

    ``s, c`` are the sine and cosine of the buoy pitch, ``eta_x, eta_z`` the buoy's velocity
    relative to the water in the earth frame (m/s).
    Returns ``(D_11, D_22, D_12)`` (N s/m). The switches in ``p`` select the model's
    rotation, friction line and heave selector (spec 2.6, 11.9, 11.11).
    """
    speed_x, speed_z = friction_speeds(s, c, eta_x, eta_z, p)
    cs_x, cs_z = friction_coefficients(speed_x, speed_z, p)
    return damping_with_friction(s, c, eta_x, eta_z, wetted_area, cs_x, cs_z, p)


@njit(cache=True, inline="always")
def damping_with_friction(
    s: float, c: float, eta_x: float, eta_z: float, wetted_area: float, cs_x: float,
    cs_z: float, p: np.ndarray,
) -> tuple[float, float, float]:
    """:func:`damping_earth` with its skin-friction coefficients ``cs_x, cs_z`` (-) given."""
    # selects in place of branches: the batched step (uavbuoy_gym.plant_batch) needs a
    # straight-line loop body
    nu_x, nu_z = _buoy_frame(s, c, eta_x, eta_z, p[P_FRAME_AUTHORS] > 0.5)
    half_rho = 0.5 * p[P_RHO]
    ds_x = abs(nu_x) * wetted_area * half_rho * cs_x
    ds_z = abs(nu_z) * wetted_area * half_rho * cs_z
    d_x = ds_x + p[P_B11]
    d_z = select(p[P_HEAVE_COPY] > 0.5, ds_x, ds_z) + p[P_B33]
    return (
        d_z * s * s + d_x * c * c,
        d_x * s * s + d_z * c * c,
        s * c * (d_z - d_x),
    )


@functools.lru_cache(maxsize=64)
def _plant_vector(plant: PlantParams) -> np.ndarray:
    # the bisections of uavbuoy_gym.feasibility evaluate the steady drag ~100 times per plant
    v = pack_plant(plant)
    v.flags.writeable = False
    return v


@functools.lru_cache(maxsize=64)
def design_wetted_area(plant: PlantParams) -> float:
    """Wetted area A_wt of the buoy floating at its hydrostatic draft m_b / (rho l_b h_b) in
    calm water (m^2; 0.30 m^2 for Table I, spec 3.3)."""
    b = plant.buoy
    h = plant.water.mean_level
    draft = b.mass / (plant.water.density * b.waterplane_area)
    return immersion(h, h + b.height / 2.0 - draft, _plant_vector(plant))[1]


def steady_surge_damping(v_r: float, plant: PlantParams) -> float:
    """Surge damping D(V_r) = b_11 + 0.5 rho A_wt C_S(V_r) |V_r| at the hydrostatic draft, for
    a buoy towed at ``v_r`` through calm water (N s/m), with the plant's friction law."""
    b = plant.buoy
    if plant.options.friction_law == "ittc":
        cs = skin_friction_coefficient(v_r, _plant_vector(plant))
    else:
        cs = b.skin_friction_coefficients[0]
    return (b.radiation_damping_surge
            + 0.5 * plant.water.density * design_wetted_area(plant) * cs * abs(v_r))
