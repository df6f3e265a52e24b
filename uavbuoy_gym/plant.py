"""The plant step: sea + buoy + cable + UAV + rotor lag, advanced by forward Euler or RK4.

State, parameter and output vectors follow :mod:`uavbuoy_gym.layout`. Every function works on
one state vector; the batched kernels loop over a leading axis and call these, so the single
env, the vector env and the closed-loop runner share one implementation.

Per-step order (spec section 1): :func:`plant_outputs` computes every algebraic quantity from
the state at step k (sea, applied actuator outputs, accelerations, tension); the controller
then computes its commands; :func:`plant_advance` moves the state to k+1.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from uavbuoy_gym.dynamics import accelerations, tension_radial, uav_drag
from uavbuoy_gym.hydro import buoy_pitch_sincos, immersion
from uavbuoy_gym.layout import (
    N_OUTPUTS,
    N_STATE,
    P_DT,
    P_H,
    P_L,
    P_MOTOR_A,
    P_PITCH_ZERO0,
    P_RK4,
    P_TENSION_FD,
    P_TM,
    P_U1_MAX,
    P_U1_MIN,
    P_U2_MAX,
    P_WIND_ON,
    S_AL,
    S_ALD,
    S_K,
    S_M1X,
    S_M1Z,
    S_M2X,
    S_M2Z,
    S_OM,
    S_TH,
    S_XB,
    S_XBD,
    S_Y1,
    S_Y2,
    S_ZB,
    S_ZBD,
    Y_ALDD,
    Y_AWT,
    Y_TENSION,
    Y_THB,
    Y_THDD,
    Y_THW,
    Y_TIME,
    Y_U1,
    Y_U2,
    Y_VIM,
    Y_VWX,
    Y_VWZ,
    Y_XBDD,
    Y_XU,
    Y_XUD,
    Y_ZBDD,
    Y_ZETA,
    Y_ZETA_U,
    Y_ZU,
    Y_ZUD,
)
from uavbuoy_gym.params import PlantParams
from uavbuoy_gym.sea import sea_point, surface_elevation
from uavbuoy_gym.wind import wind_speed

__all__ = ["derivatives", "initial_state", "plant_advance", "plant_outputs"]


@njit(cache=True)
def derivatives(
    xb: float, zb: float, al: float, xbd: float, zbd: float, ald: float, th: float,
    y1: float, y2: float, t: float, first: bool,
    p: np.ndarray, waves: np.ndarray, current: float,
) -> tuple[float, ...]:
    """Accelerations and the algebraic quantities they need, at one point of the trajectory.

    ``y1, y2`` are the rotor-lag outputs before saturation (N, N m), ``first`` marks k = 0 (the
    model forces theta_b(0) = 0 there). Returns ``(x_b'', z_b'', alpha'', theta_u'', u1, u2,
    V_im, A_wt, zeta, v_wx, v_wz, slope, sin theta_b)`` where slope = tan theta_w.
    """
    zeta, vwx, vwz, slope = sea_point(waves, current, xb, zb, t, p[P_H])
    if first and p[P_PITCH_ZERO0] > 0.5:
        sb, cb = 0.0, 1.0
    else:
        sb, cb = buoy_pitch_sincos(slope, p)
    u1 = min(max(y1, p[P_U1_MIN]), p[P_U1_MAX])
    u2 = min(max(y2, -p[P_U2_MAX]), p[P_U2_MAX])
    v_im, awt = immersion(zeta, zb, p)
    xdd, zdd, add, thdd = accelerations(al, xbd, zbd, ald, th, u1, u2, sb, cb, v_im, awt,
                                        vwx, vwz, p, wind_speed(t, p))
    return xdd, zdd, add, thdd, u1, u2, v_im, awt, zeta, vwx, vwz, slope, sb


@njit(cache=True)
def plant_outputs(s: np.ndarray, p: np.ndarray, waves: np.ndarray, current: float,
                  y: np.ndarray) -> None:
    """Fill ``y`` (layout ``Y_*``) with the algebraic outputs at the state ``s``."""
    dt = p[P_DT]
    k = s[S_K]
    t = k * dt
    al = s[S_AL]
    xdd, zdd, add, thdd, u1, u2, v_im, awt, zeta, vwx, vwz, slope, sb = derivatives(
        s[S_XB], s[S_ZB], al, s[S_XBD], s[S_ZBD], s[S_ALD], s[S_TH],
        s[S_Y1], s[S_Y2], t, k == 0.0, p, waves, current,
    )
    ca = math.cos(al)
    sa = math.sin(al)
    xu = s[S_XB] + p[P_L] * ca
    zu = s[S_ZB] + p[P_L] * sa
    # backward differences in the model's form u/T - m (spec 1, Discrete Derivative)
    xud = xu / dt - s[S_M1X]
    zud = zu / dt - s[S_M1Z]
    if p[P_TENSION_FD] > 0.5:
        # Step(2T) gate: the doubly differenced acceleration is zero for the first two steps
        radial = (xud / dt - s[S_M2X]) * ca + (zud / dt - s[S_M2Z]) * sa if k >= 2.0 else 0.0
    else:
        ald = s[S_ALD]
        radial = xdd * ca + zdd * sa - p[P_L] * ald * ald
    y[Y_XBDD] = xdd
    y[Y_ZBDD] = zdd
    y[Y_ALDD] = add
    y[Y_THDD] = thdd
    y[Y_U1] = u1
    y[Y_U2] = u2
    y[Y_VIM] = v_im
    y[Y_AWT] = awt
    y[Y_ZETA] = zeta
    y[Y_VWX] = vwx
    y[Y_VWZ] = vwz
    y[Y_THW] = math.atan(slope)
    y[Y_THB] = math.asin(sb)
    drag_radial = 0.0
    if p[P_WIND_ON] > 0.5:
        fx, fz = uav_drag(al, s[S_XBD], s[S_ZBD], s[S_ALD], wind_speed(t, p), p)
        drag_radial = fx * ca + fz * sa
    y[Y_TENSION] = tension_radial(u1, al, s[S_TH], radial, p, drag_radial)
    y[Y_XUD] = xud
    y[Y_ZUD] = zud
    y[Y_XU] = xu
    y[Y_ZU] = zu
    y[Y_ZETA_U] = surface_elevation(waves, xu, t, p[P_H])
    y[Y_TIME] = t


@njit(cache=True)
def plant_advance(s: np.ndarray, p: np.ndarray, waves: np.ndarray, current: float,
                  u1c: float, u2c: float, y: np.ndarray) -> None:
    """Advance ``s`` in place from step k to k+1 under the commands ``u1c`` (N), ``u2c`` (N m).

    ``y`` must hold :func:`plant_outputs` of ``s``: its accelerations are the first stage. The
    rotor lag is solved exactly for a command held over the step,
    y(tau) = u_c + (y_k - u_c) exp(-tau / T_m): at tau = T this is the model's ZOH transfer
    function (spec 2.10), and RK4 reads it at its stage times.
    """
    dt = p[P_DT]
    a = p[P_MOTOR_A]
    xb, zb, al = s[S_XB], s[S_ZB], s[S_AL]
    xbd, zbd, ald = s[S_XBD], s[S_ZBD], s[S_ALD]
    th, om = s[S_TH], s[S_OM]
    y1, y2 = s[S_Y1], s[S_Y2]
    k1 = (y[Y_XBDD], y[Y_ZBDD], y[Y_ALDD], y[Y_THDD])
    if p[P_RK4] > 0.5:
        t = s[S_K] * dt
        h = dt / 2.0
        ah = math.exp(-h / p[P_TM])
        y1h = u1c + (y1 - u1c) * ah
        y2h = u2c + (y2 - u2c) * ah
        # stage 2
        b = derivatives(xb + h * xbd, zb + h * zbd, al + h * ald,
                        xbd + h * k1[0], zbd + h * k1[1], ald + h * k1[2], th + h * om,
                        y1h, y2h, t + h, False, p, waves, current)
        v2 = (xbd + h * k1[0], zbd + h * k1[1], ald + h * k1[2], om + h * k1[3])
        # stage 3
        c = derivatives(xb + h * v2[0], zb + h * v2[1], al + h * v2[2],
                        xbd + h * b[0], zbd + h * b[1], ald + h * b[2], th + h * v2[3],
                        y1h, y2h, t + h, False, p, waves, current)
        v3 = (xbd + h * b[0], zbd + h * b[1], ald + h * b[2], om + h * b[3])
        # stage 4
        d = derivatives(xb + dt * v3[0], zb + dt * v3[1], al + dt * v3[2],
                        xbd + dt * c[0], zbd + dt * c[1], ald + dt * c[2], th + dt * v3[3],
                        u1c + (y1 - u1c) * a, u2c + (y2 - u2c) * a, t + dt, False,
                        p, waves, current)
        v4 = (xbd + dt * c[0], zbd + dt * c[1], ald + dt * c[2], om + dt * c[3])
        w = dt / 6.0
        s[S_XB] = xb + w * (xbd + 2.0 * v2[0] + 2.0 * v3[0] + v4[0])
        s[S_ZB] = zb + w * (zbd + 2.0 * v2[1] + 2.0 * v3[1] + v4[1])
        s[S_AL] = al + w * (ald + 2.0 * v2[2] + 2.0 * v3[2] + v4[2])
        s[S_TH] = th + w * (om + 2.0 * v2[3] + 2.0 * v3[3] + v4[3])
        s[S_XBD] = xbd + w * (k1[0] + 2.0 * b[0] + 2.0 * c[0] + d[0])
        s[S_ZBD] = zbd + w * (k1[1] + 2.0 * b[1] + 2.0 * c[1] + d[1])
        s[S_ALD] = ald + w * (k1[2] + 2.0 * b[2] + 2.0 * c[2] + d[2])
        s[S_OM] = om + w * (k1[3] + 2.0 * b[3] + 2.0 * c[3] + d[3])
    else:
        s[S_XB] = xb + dt * xbd
        s[S_ZB] = zb + dt * zbd
        s[S_AL] = al + dt * ald
        s[S_TH] = th + dt * om
        s[S_XBD] = xbd + dt * k1[0]
        s[S_ZBD] = zbd + dt * k1[1]
        s[S_ALD] = ald + dt * k1[2]
        s[S_OM] = om + dt * k1[3]
    s[S_Y1] = a * y1 + (1.0 - a) * u1c
    s[S_Y2] = a * y2 + (1.0 - a) * u2c
    s[S_M1X] = y[Y_XU] / dt
    s[S_M1Z] = y[Y_ZU] / dt
    s[S_M2X] = y[Y_XUD] / dt
    s[S_M2Z] = y[Y_ZUD] / dt
    s[S_K] = s[S_K] + 1.0


def initial_state(
    p: PlantParams,
    q: tuple[float, float, float],
    q_dot: tuple[float, float, float],
    theta_u: float,
    omega_u: float,
    thrust: float,
) -> np.ndarray:
    """State vector at t = 0.

    Args:
        p: plant parameters.
        q: ``(x_b, z_b, alpha)`` with z_b absolute (m, m, rad).
        q_dot: their rates (m/s, m/s, rad/s).
        theta_u, omega_u: UAV pitch (rad) and pitch rate (rad/s).
        thrust: the thrust the rotors hold at t = 0 (N). Under ``motor_init = "authors"`` the
            lag output starts at exp(-T/T_m) times it, as the model's transfer-function
            initial state gives (spec 2.10).
    """
    s = np.zeros(N_STATE)
    s[S_XB], s[S_ZB], s[S_AL] = q
    s[S_XBD], s[S_ZBD], s[S_ALD] = q_dot
    s[S_TH] = theta_u
    s[S_OM] = omega_u
    s[S_Y1] = p.motor_decay * thrust if p.options.motor_init == "authors" else thrust
    dt = p.options.dt
    l = p.cable.length
    al, ald = q[2], q_dot[2]
    xu = q[0] + l * math.cos(al)
    zu = q[1] + l * math.sin(al)
    vxu = q_dot[0] - l * math.sin(al) * ald
    vzu = q_dot[1] + l * math.cos(al) * ald
    # memories chosen so that the first backward difference equals the true UAV velocity
    s[S_M1X] = xu / dt - vxu
    s[S_M1Z] = zu / dt - vzu
    s[S_M2X] = vxu / dt
    s[S_M2Z] = vzu / dt
    return s


def new_outputs() -> np.ndarray:
    """An output vector to fill with :func:`plant_outputs`."""
    return np.zeros(N_OUTPUTS)
