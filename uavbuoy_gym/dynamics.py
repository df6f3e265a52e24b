"""Equations of motion of the tethered UAV-buoy system (paper eq_dynamic_model_expended a-d,
spec sections 2.5-2.9) and the cable tension (eq_UAV_polar_frame, eq_buoy_cable_tension_X).

Generalised coordinates q = [x_b, z_b, alpha] (earth frame, z up, z_b absolute), plus the UAV
pitch theta_u (clockwise). The cable is rigid here: r = l.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from uavbuoy_gym.elementary import sincos
from uavbuoy_gym.hydro import added_mass_earth, damping_earth
from uavbuoy_gym.layout import (
    P_AERO_KX,
    P_AERO_KZ,
    P_G,
    P_GA,
    P_JA,
    P_JU,
    P_L,
    P_MA,
    P_MB,
    P_MC,
    P_MU,
    P_RHO,
    P_WIND_ON,
)


@njit(cache=True, inline="always")
def solve_sym3(
    a11: float, a12: float, a13: float, a22: float, a23: float, a33: float,
    b1: float, b2: float, b3: float,
) -> tuple[float, float, float]:
    """Solve a symmetric 3x3 system by cofactors (no allocation, for the compiled step)."""
    c11 = a22 * a33 - a23 * a23
    c12 = a13 * a23 - a12 * a33
    c13 = a12 * a23 - a13 * a22
    c22 = a11 * a33 - a13 * a13
    c23 = a12 * a13 - a11 * a23
    c33 = a11 * a22 - a12 * a12
    det = a11 * c11 + a12 * c12 + a13 * c13
    return (
        (c11 * b1 + c12 * b2 + c13 * b3) / det,
        (c12 * b1 + c22 * b2 + c23 * b3) / det,
        (c13 * b1 + c23 * b2 + c33 * b3) / det,
    )


@njit(cache=True, inline="always")
def mass_matrix_entries(
    sb: float, cb: float, sa: float, ca: float, p: np.ndarray
) -> tuple[float, float, float, float, float, float]:
    """Upper triangle (M11, M12, M13, M22, M23, M33) of the 3x3 inertia matrix (spec 2.5), for
    a buoy pitch of sine/cosine ``sb, cb`` and an elevation of sine/cosine ``sa, ca``."""
    mb11, mb22, mb12 = added_mass_earth(sb, cb, p)
    mt = p[P_MU] + p[P_MC]
    ma = p[P_MA]
    return mb11 + mt, mb12, -ma * sa, mb22 + mt, ma * ca, p[P_JA]


def mass_matrix(theta_b: float, alpha: float, p: np.ndarray) -> np.ndarray:
    """The full symmetric inertia matrix M(theta_b, alpha) (kg, kg m, kg m^2)."""
    m11, m12, m13, m22, m23, m33 = mass_matrix_entries(
        math.sin(theta_b), math.cos(theta_b), math.sin(alpha), math.cos(alpha), p
    )
    return np.array([[m11, m12, m13], [m12, m22, m23], [m13, m23, m33]])


@njit(cache=True, inline="always")
def uav_drag(
    alpha: float, xbd: float, zbd: float, ald: float, wind_x: float, p: np.ndarray
) -> tuple[float, float]:
    """Aerodynamic drag on the UAV (N), per axis, for a wind ``wind_x`` along x (m/s):
    F = 0.5 rho_a C_d A (w - v_u) |w - v_u| with v_u = [x_b' - l sin(a) a', z_b' + l cos(a) a'].
    Zero unless the scenario has wind (the authors' model has no UAV drag)."""
    if p[P_WIND_ON] < 0.5:
        return 0.0, 0.0
    sa, ca = sincos(alpha)
    rx = wind_x - (xbd - p[P_L] * sa * ald)
    rz = -(zbd + p[P_L] * ca * ald)
    return p[P_AERO_KX] * rx * abs(rx), p[P_AERO_KZ] * rz * abs(rz)


@njit(cache=True, inline="always")
def accelerations(
    alpha: float,
    xbd: float,
    zbd: float,
    ald: float,
    theta_u: float,
    u1: float,
    u2: float,
    sb: float,
    cb: float,
    v_im: float,
    wetted_area: float,
    vwx: float,
    vwz: float,
    p: np.ndarray,
    wind_x: float = 0.0,
) -> tuple[float, float, float, float]:
    """q_ddot = M^-1 (U - C q_dot - D eta - G) and theta_u_ddot = u2 / J_u (spec 2.8).

    Args are SI: angles (rad), velocities (m/s, rad/s), applied thrust u1 (N) and torque
    u2 (N m), sine and cosine of the buoy pitch, immersed volume (m^3), wetted area (m^2),
    water velocity at the buoy (m/s), wind along x at the UAV (m/s; acts only with a wind).
    Returns ``(x_b_ddot, z_b_ddot, alpha_ddot, theta_u_ddot)``.
    """
    g = p[P_G]
    ma = p[P_MA]
    sa, ca = sincos(alpha)
    eta_x = xbd - vwx
    eta_z = zbd - vwz
    d11, d22, d12 = damping_earth(sb, cb, eta_x, eta_z, wetted_area, p)
    m11, m12, m13, m22, m23, m33 = mass_matrix_entries(sb, cb, sa, ca, p)
    ald2 = ald * ald
    st, ct = sincos(theta_u)
    rhs1 = u1 * st + ma * ca * ald2 - (d11 * eta_x + d12 * eta_z)
    rhs2 = (
        u1 * ct
        + p[P_RHO] * g * v_im
        + ma * sa * ald2
        - (d12 * eta_x + d22 * eta_z)
        - (p[P_MB] + p[P_MU] + p[P_MC]) * g
    )
    rhs3 = u1 * p[P_L] * (ct * ca - st * sa) - p[P_GA] * g * ca  # cos(theta_u + alpha)
    if p[P_WIND_ON] > 0.5:
        # generalised drag forces J^T F, J = d r_u / d q = [[1, 0], [0, 1], [-l s, l c]]
        fx, fz = uav_drag(alpha, xbd, zbd, ald, wind_x, p)
        rhs1 += fx
        rhs2 += fz
        rhs3 += p[P_L] * (ca * fz - sa * fx)
    xdd, zdd, add = solve_sym3(m11, m12, m13, m22, m23, m33, rhs1, rhs2, rhs3)
    return xdd, zdd, add, u2 / p[P_JU]


@njit(cache=True, inline="always")
def tension_radial(
    u1: float, alpha: float, theta_u: float, radial_accel: float, p: np.ndarray,
    drag_radial: float = 0.0,
) -> float:
    """Cable tension from the UAV's radial balance (eq_UAV_polar_frame, spec 2.9).

    T = u1 sin(alpha + theta_u) + F_d . e_r - m_u (a_u . e_r + g sin alpha), with
    ``radial_accel`` the UAV acceleration along the cable direction e_r = [cos alpha, sin alpha]
    (m/s^2) and ``drag_radial`` = F_d . e_r the aerodynamic drag along it (N, zero without
    wind). Analytically a_u . e_r = x_b'' c + z_b'' s - l alpha_dot^2; the authors difference
    the UAV position twice.
    """
    return (u1 * sincos(alpha + theta_u)[0] + drag_radial
            - p[P_MU] * (radial_accel + p[P_G] * sincos(alpha)[0]))


@njit(cache=True, error_model="numpy")
def tension_buoy_side(
    xdd: float, zdd: float, alpha: float, theta_b: float,
    eta_x: float, eta_z: float, wetted_area: float, p: np.ndarray,
) -> float:
    """Tension from the buoy's surge equation, eq_buoy_cable_tension_X (N).

    T = (M_b11 x'' + M_b12 z'' + D_11 V_r + D_12 z~') / cos(alpha).
    """
    sb = math.sin(theta_b)
    cb = math.cos(theta_b)
    mb11, _, mb12 = added_mass_earth(sb, cb, p)
    d11, _, d12 = damping_earth(sb, cb, eta_x, eta_z, wetted_area, p)
    return (mb11 * xdd + mb12 * zdd + d11 * eta_x + d12 * eta_z) / math.cos(alpha)
