"""A cable that can go slack: the buoy and the UAV as two bodies joined by a tension-only
spring-damper (``ModelOptions.cable = "elastic"``).

The paper's model (eq_dynamic_model_expended) holds the cable at r = l and reports whatever
tension that takes, negative included. Here the UAV has its own planar position and velocity,
the buoy keeps its hydrodynamics (added mass, damping, buoyancy of :mod:`uavbuoy_gym.hydro`),
and the cable pulls them together with

    T = max(0, k (r - l) + c r')  while r > l,     T = 0  while r <= l,

k = EA / l and c = 2 zeta sqrt(k mu) (:class:`uavbuoy_gym.params.CableParams`). While slack the
two bodies move freely; when the cable comes taut again the spring-damper is the impact law.

The cable's mass is a straight uniform line between the attachment points with the consistent
mass matrix m_c / 6 [[2, 1], [1, 2]] and half its weight on each end. At r = l this is exactly
the rigid rod's kinetic and potential energy, so the rigid limit is the ``rod`` cable inertia
(M_a = m_u l + m_c l / 2, J_a = m_u l^2 + m_c l^2 / 3, eq_dynamic_model_expended). While slack
the UAV therefore still carries a third of the cable's mass and half its weight.

Coordinates: q = [x_b, z_b, x_u, z_u] (earth frame, z up, absolute heights) and the UAV pitch
theta_u (clockwise, as in the rigid model). The elevation alpha = atan2(z_u - z_b, x_u - x_b) is
derived.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from uavbuoy_gym.elementary import fmax, select, sincos
from uavbuoy_gym.hydro import (
    added_mass_earth,
    damping_with_friction,
    friction_coefficients,
    friction_speeds,
)
from uavbuoy_gym.layout import (
    P_AERO_KX,
    P_AERO_KZ,
    P_CABLE_C,
    P_CABLE_K,
    P_G,
    P_JU,
    P_L,
    P_MB,
    P_MC,
    P_MU,
    P_NODE_B,
    P_NODE_C,
    P_NODE_U,
    P_RHO,
    P_WIND_ON,
)

__all__ = ["cable_tension", "elastic_accelerations", "elastic_accelerations_with_friction",
           "elevation_acceleration", "elevation_angle", "elevation_rate"]


@njit(cache=True, inline="always")
def cable_tension(
    dx: float, dz: float, dvx: float, dvz: float, p: np.ndarray
) -> tuple[float, float, float]:
    """Tension of the elastic cable for the UAV-minus-buoy offset ``dx, dz`` (m) and relative
    velocity ``dvx, dvz`` (m/s). Returns ``(T, r, r')`` in N, m, m/s; T = 0 while r <= l, and
    the damper never pushes (T >= 0)."""
    r = math.sqrt(dx * dx + dz * dz)
    # one division by r (elastic_accelerations' direction shares it once inlined): on the
    # derivative's critical path a division costs four times a multiplication
    rd = (dx * dvx + dz * dvz) * (1.0 / r)
    stretch = r - p[P_L]
    tension = select(stretch > 0.0, fmax(p[P_CABLE_K] * stretch + p[P_CABLE_C] * rd, 0.0), 0.0)
    return tension, r, rd


@njit(cache=True, inline="always")
def elevation_angle(dx: float, dz: float) -> float:
    """Cable elevation alpha = atan2(dz, dx) (rad) for the UAV-minus-buoy offset (m)."""
    return math.atan2(dz, dx)


@njit(cache=True, inline="always")
def elevation_rate(dx: float, dz: float, dvx: float, dvz: float) -> float:
    """alpha' (rad/s) for the UAV-minus-buoy offset (m) and relative velocity (m/s)."""
    return (dx * dvz - dz * dvx) / (dx * dx + dz * dz)


@njit(cache=True, inline="always")
def elevation_acceleration(dx: float, dz: float, dax: float, daz: float, r: float, rd: float,
                           ald: float) -> float:
    """alpha'' (rad/s^2) from the UAV-minus-buoy offset ``dx, dz`` (m) and relative
    acceleration ``dax, daz`` (m/s^2), the length r (m), its rate r' (m/s) and alpha' (rad/s):
    (dx a_z - dz a_x) / r^2 - 2 r' alpha' / r."""
    return (dx * daz - dz * dax) / (r * r) - 2.0 * rd * ald / r


@njit(cache=True, inline="always")
def elastic_accelerations(
    xb: float, zb: float, xu: float, zu: float,
    xbd: float, zbd: float, xud: float, zud: float,
    theta_u: float, u1: float, u2: float,
    sb: float, cb: float, v_im: float, wetted_area: float, vwx: float, vwz: float,
    p: np.ndarray, wind_x: float = 0.0,
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """Accelerations of the buoy and the UAV joined by the elastic cable.

    Arguments as in :func:`uavbuoy_gym.dynamics.accelerations`, with the UAV's absolute
    position (m) and velocity (m/s) in place of alpha and its rate. Returns
    ``(x_b'', z_b'', x_u'', z_u'', theta_u'', T, r, r', T_u)`` (m/s^2, rad/s^2, N, m, m/s, N):
    T is the rope's spring-damper force, T_u the tension at the UAV by the rigid model's
    definition (its radial balance, spec 2.9), u1 sin(alpha + theta) + F_d . e_r
    - m_u (a_u . e_r + g sin alpha), which exceeds T by the share of the cable's weight and
    inertia the UAV carries.

    Forces: on the buoy, T e_r, the hydrodynamic damping -D eta, buoyancy rho g V_im and the
    weight of the buoy and half the cable; on the UAV, the thrust u1 [sin theta, cos theta],
    -T e_r, the weight of the UAV and half the cable, and drag with a wind. The 4x4 mass matrix
    [[M_b + m_c/3 I, m_c/6 I], [m_c/6 I, (m_u + m_c/3) I]] is solved by eliminating the UAV.
    """
    eta_x = xbd - vwx
    eta_z = zbd - vwz
    speed_x, speed_z = friction_speeds(sb, cb, eta_x, eta_z, p)
    cs_x, cs_z = friction_coefficients(speed_x, speed_z, p)
    return elastic_accelerations_with_friction(
        xb, zb, xu, zu, xbd, zbd, xud, zud, theta_u, u1, u2, sb, cb, v_im, wetted_area, vwx,
        vwz, cs_x, cs_z, p, wind_x)


@njit(cache=True, inline="always")
def elastic_accelerations_with_friction(
    xb: float, zb: float, xu: float, zu: float,
    xbd: float, zbd: float, xud: float, zud: float,
    theta_u: float, u1: float, u2: float,
    sb: float, cb: float, v_im: float, wetted_area: float, vwx: float, vwz: float,
    cs_x: float, cs_z: float, p: np.ndarray, wind_x: float = 0.0,
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """:func:`elastic_accelerations` with the buoy's skin-friction coefficients ``cs_x, cs_z``
    given (-, :func:`uavbuoy_gym.hydro.friction_coefficients`): the batched step takes them in
    a loop of their own."""
    g = p[P_G]
    half_cable_weight = 0.5 * p[P_MC] * g
    dx = xu - xb
    dz = zu - zb
    tension, r, rd = cable_tension(dx, dz, xud - xbd, zud - zbd, p)
    inv_r = 1.0 / r
    ex = dx * inv_r
    ez = dz * inv_r
    eta_x = xbd - vwx
    eta_z = zbd - vwz
    d11, d22, d12 = damping_with_friction(sb, cb, eta_x, eta_z, wetted_area, cs_x, cs_z, p)
    mb11, mb22, mb12 = added_mass_earth(sb, cb, p)
    st, ct = sincos(theta_u)
    fbx = tension * ex - (d11 * eta_x + d12 * eta_z)
    fbz = (tension * ez - (d12 * eta_x + d22 * eta_z) + p[P_RHO] * g * v_im
           - p[P_MB] * g - half_cable_weight)
    # drag only with a wind (a select, not a branch: uavbuoy_gym.plant_batch)
    wind_on = p[P_WIND_ON] > 0.5
    rx = wind_x - xud
    rz = -zud
    fdx = select(wind_on, p[P_AERO_KX] * rx * abs(rx), 0.0)
    fdz = select(wind_on, p[P_AERO_KZ] * rz * abs(rz), 0.0)
    fux = u1 * st - tension * ex + fdx
    fuz = u1 * ct - tension * ez - p[P_MU] * g - half_cable_weight + fdz
    # buoy block B = M_b + m_c/3 I (M_b includes m_b); UAV block U I; coupling c I
    # the divisions as multiplications by one reciprocal each (the UAV block's is the
    # parameters' alone, off the critical path)
    extra = p[P_NODE_B] - p[P_MB]
    inv_mu = 1.0 / p[P_NODE_U]
    c = p[P_NODE_C]
    w = c * inv_mu
    a11 = mb11 + extra - c * w
    a22 = mb22 + extra - c * w
    a12 = mb12
    r1 = fbx - w * fux
    r2 = fbz - w * fuz
    inv_det = 1.0 / (a11 * a22 - a12 * a12)
    xbdd = (a22 * r1 - a12 * r2) * inv_det
    zbdd = (a11 * r2 - a12 * r1) * inv_det
    xudd = (fux - c * xbdd) * inv_mu
    zudd = (fuz - c * zbdd) * inv_mu
    # sin(alpha + theta) = e_z cos(theta) + e_x sin(theta)
    tension_uav = (u1 * (ez * ct + ex * st) + (fdx * ex + fdz * ez)
                   - p[P_MU] * (xudd * ex + zudd * ez + g * ez))
    return xbdd, zbdd, xudd, zudd, u2 / p[P_JU], tension, r, rd, tension_uav
