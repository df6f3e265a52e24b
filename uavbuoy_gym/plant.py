"""The plant step: sea + buoy + cable + UAV + rotor lag, advanced by forward Euler or RK4.

State, parameter and output vectors follow :mod:`uavbuoy_gym.layout`. Every function works on
one state vector: the single env and the closed-loop runner call them; the vector env's blocks
of envs go through :mod:`uavbuoy_gym.plant_batch`, which evaluates the same inline physics
functions (:func:`buoy_terms`, :func:`uavbuoy_gym.sea.sea_component`,
:func:`uavbuoy_gym.cable.elastic_accelerations`) in the same order, so that both give the same
numbers bit for bit.

Per-step order (spec section 1): :func:`plant_outputs` computes every algebraic quantity from
the state at step k (sea, applied actuator outputs, accelerations, tension); the controller
then computes its commands; :func:`plant_advance` moves the state to k+1.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types

from uavbuoy_gym.cable import (
    elastic_accelerations,
    elevation_acceleration,
    elevation_angle,
    elevation_rate,
)
from uavbuoy_gym.dynamics import accelerations, tension_radial, uav_drag
from uavbuoy_gym.elementary import exp, fmax, fmin, select, sincos
from uavbuoy_gym.hydro import buoy_pitch_sincos, immersion
from uavbuoy_gym.layout import (
    N_OUTPUTS,
    N_STATE,
    P_CABLE_ELASTIC,
    P_CABLE_K,
    P_CABLE_NSUB,
    P_DT,
    P_G,
    P_H,
    P_HB,
    P_L,
    P_MC,
    P_MOTOR_A,
    P_MU,
    P_NODE_C,
    P_NODE_U,
    P_PITCH_ZERO0,
    P_RK4,
    P_SEA_EXPANSION,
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
    S_XU,
    S_XUD,
    S_Y1,
    S_Y2,
    S_ZB,
    S_ZBD,
    S_ZU,
    S_ZUD,
    Y_ALDD,
    Y_AWT,
    Y_AXIAL,
    Y_DIST,
    Y_DISTD,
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
    Y_XUDD,
    Y_ZBDD,
    Y_ZETA,
    Y_ZETA_U,
    Y_ZU,
    Y_ZUD,
    Y_ZUDD,
)
from uavbuoy_gym.params import PlantParams
from uavbuoy_gym.sea import sea_point, surface_elevation
from uavbuoy_gym.sea_expansion import EXPANSION_SIZE, X_ON, expand_sea, sea_at
from uavbuoy_gym.wind import wind_speed

__all__ = [
    "buoy_start", "derivatives", "elastic_derivatives", "expansion_reference",
    "fill_initial_state", "finish_substeps", "initial_lag_output", "initial_state",
    "no_expansion", "plant_advance", "plant_outputs", "settle_cable", "start_expansion",
]


# plant_outputs and plant_advance are compiled for these types only: a contiguous state
# vector and output vector (numba passes a contiguous row of a 2-D workspace as one), and
# ``angles`` as a run-time flag. Left to numba, every constant flag a caller passes (and a
# default left out) is a literal type of its own, and each of them and each layout another
# copy of the whole inlined step: ten of them in the test suite, 20-60 s each to compile
# from a cold cache. With signatures they compile where they are defined, so they come after
# every function they call. A strided ('A') view of the same rows is refused: it was one more
# copy (about 57 s more compiling from a cold cache, and 1.5-2 % slower per step for its
# stride) for the batched step's row-by-row fallback, which the env kernels never took.
_F = types.float64
_VEC = types.float64[::1]
_SEA = types.float64[:, ::1]
_OUTPUTS_SIGNATURE = types.void(_VEC, _VEC, _SEA, _F, _VEC, types.boolean, _VEC)
_ADVANCE_SIGNATURE = types.void(_VEC, _VEC, _SEA, _F, _F, _F, _VEC, types.boolean, _VEC)


@njit(cache=True, inline="always")
def buoy_terms(zeta: float, slope: float, zb: float, y1: float, y2: float, first: bool,
               p: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """What both cable models need besides the sea: the buoy pitch's sine and cosine from the
    wave slope (zero at k = 0 where the model forces it), the saturated actuator outputs (N,
    N m) and the immersion (m^3, m^2). Returns ``(sin theta_b, cos theta_b, u1, u2, V_im,
    A_wt)``."""
    zero = first & (p[P_PITCH_ZERO0] > 0.5)
    sb, cb = buoy_pitch_sincos(slope, p)
    sb = select(zero, 0.0, sb)
    cb = select(zero, 1.0, cb)
    u1 = fmin(fmax(y1, p[P_U1_MIN]), p[P_U1_MAX])
    u2 = fmin(fmax(y2, -p[P_U2_MAX]), p[P_U2_MAX])
    v_im, awt = immersion(zeta, zb, p)
    return sb, cb, u1, u2, v_im, awt


@njit(cache=True, inline="always")
def _buoy_inputs(xb: float, zb: float, y1: float, y2: float, t: float, first: bool,
                 p: np.ndarray, waves: np.ndarray, current: float) -> tuple:
    # what both cable models need at one point: the sea at the buoy and buoy_terms
    zeta, vwx, vwz, slope = sea_point(waves, current, xb, zb, t, p[P_H], 0.5 * p[P_HB])
    sb, cb, u1, u2, v_im, awt = buoy_terms(zeta, slope, zb, y1, y2, first, p)
    return zeta, vwx, vwz, slope, sb, cb, u1, u2, v_im, awt


@njit(cache=True, inline="always")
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
    zeta, vwx, vwz, slope, sb, cb, u1, u2, v_im, awt = _buoy_inputs(
        xb, zb, y1, y2, t, first, p, waves, current)
    xdd, zdd, add, thdd = accelerations(al, xbd, zbd, ald, th, u1, u2, sb, cb, v_im, awt,
                                        vwx, vwz, p, wind_speed(t, p))
    return xdd, zdd, add, thdd, u1, u2, v_im, awt, zeta, vwx, vwz, slope, sb


@njit(cache=True, inline="always")
def elastic_derivatives(
    xb: float, zb: float, xu: float, zu: float, xbd: float, zbd: float, xud: float,
    zud: float, th: float, y1: float, y2: float, t: float, first: bool,
    p: np.ndarray, waves: np.ndarray, current: float, expansion: np.ndarray | None,
) -> tuple[float, ...]:
    """:func:`derivatives` for the elastic cable (:mod:`uavbuoy_gym.cable`): the UAV's own
    position and velocity replace alpha and its rate, and the sea at the buoy comes from the
    control step's ``expansion`` where it is usable (None: the exact sea,
    :func:`uavbuoy_gym.sea_expansion.sea_at`). Returns ``(x_b'', z_b'', x_u'',
    z_u'', theta_u'', u1, u2, V_im, A_wt, zeta, v_wx, v_wz, slope, sin theta_b, T, r, r',
    T_u)`` with T the rope's force and T_u the tension at the UAV."""
    zeta, vwx, vwz, slope = sea_at(expansion, waves, current, xb, zb, t, p[P_H],
                                   0.5 * p[P_HB], p[P_G])
    sb, cb, u1, u2, v_im, awt = buoy_terms(zeta, slope, zb, y1, y2, first, p)
    xbdd, zbdd, xudd, zudd, thdd, tension, r, rd, tension_uav = elastic_accelerations(
        xb, zb, xu, zu, xbd, zbd, xud, zud, th, u1, u2, sb, cb, v_im, awt, vwx, vwz, p,
        wind_speed(t, p),
    )
    return (xbdd, zbdd, xudd, zudd, thdd, u1, u2, v_im, awt, zeta, vwx, vwz, slope, sb,
            tension, r, rd, tension_uav)


@njit(cache=True, error_model="numpy")
def _elastic_outputs(s: np.ndarray, p: np.ndarray, waves: np.ndarray, current: float,
                     y: np.ndarray, angles: bool, expansion: np.ndarray | None) -> None:
    dt = p[P_DT]
    k = s[S_K]
    t = k * dt
    xu, zu = s[S_XU], s[S_ZU]
    d = elastic_derivatives(s[S_XB], s[S_ZB], xu, zu, s[S_XBD], s[S_ZBD], s[S_XUD], s[S_ZUD],
                            s[S_TH], s[S_Y1], s[S_Y2], t, k == 0.0, p, waves, current,
                            expansion)
    xbdd, zbdd, xudd, zudd = d[0], d[1], d[2], d[3]
    r, rd = d[15], d[16]
    dx, dz = xu - s[S_XB], zu - s[S_ZB]
    y[Y_XBDD] = xbdd
    y[Y_ZBDD] = zbdd
    y[Y_ALDD] = elevation_acceleration(dx, dz, xudd - xbdd, zudd - zbdd, r, rd, s[S_ALD])
    y[Y_THDD] = d[4]
    y[Y_U1] = d[5]
    y[Y_U2] = d[6]
    y[Y_VIM] = d[7]
    y[Y_AWT] = d[8]
    y[Y_ZETA] = d[9]
    y[Y_VWX] = d[10]
    y[Y_VWZ] = d[11]
    y[Y_THW] = math.atan(d[12]) if angles else d[12]
    y[Y_THB] = math.asin(d[13]) if angles else d[13]
    # the tension the rigid model reports (the UAV's radial balance), so that both cables
    # report the same quantity; the rope's own force beside it
    y[Y_TENSION] = d[17]
    y[Y_AXIAL] = d[14]
    y[Y_XUD] = xu / dt - s[S_M1X]
    y[Y_ZUD] = zu / dt - s[S_M1Z]
    y[Y_XU] = xu
    y[Y_ZU] = zu
    if angles:
        y[Y_ZETA_U] = surface_elevation(waves, xu, t, p[P_H])
    y[Y_TIME] = t
    y[Y_XUDD] = xudd
    y[Y_ZUDD] = zudd
    y[Y_DIST] = r
    y[Y_DISTD] = rd


@njit(_OUTPUTS_SIGNATURE, cache=True, error_model="numpy")
def plant_outputs(s: np.ndarray, p: np.ndarray, waves: np.ndarray, current: float,
                  y: np.ndarray, angles: bool, expansion: np.ndarray) -> None:
    """Fill ``y`` (layout ``Y_*``) with the algebraic outputs at the state ``s``.

    ``angles=True`` fills every output, as each physics step of a trace needs them.
    ``angles=False`` leaves the tangent of the wave slope in ``y[Y_THW]`` and the sine of
    the buoy pitch in ``y[Y_THB]``, and the surface elevation under the UAV ``y[Y_ZETA_U]``
    as it was, for a loop of substeps that needs them only at its end
    (:func:`finish_substeps`): their atan and asin were a few per cent of a step, the
    elevation's sine per wave component more (the env's constraint check takes it between,
    only where a crest could reach the UAV).

    ``expansion``: the sea's expansion for the control step that contains ``s``
    (:func:`start_expansion`; :data:`EXPANSION_SIZE` floats), or :func:`no_expansion` for
    the exact sea. The elastic cable's sea at the buoy comes from it where it is usable."""
    if p[P_CABLE_ELASTIC] > 0.5:
        # compiled once for each: the exact sea's stages without the expansion's branch
        if expansion[X_ON] > 0.5:
            _elastic_outputs(s, p, waves, current, y, angles, expansion)
        else:
            _elastic_outputs(s, p, waves, current, y, angles, None)
        return
    dt = p[P_DT]
    k = s[S_K]
    t = k * dt
    al = s[S_AL]
    xdd, zdd, add, thdd, u1, u2, v_im, awt, zeta, vwx, vwz, slope, sb = derivatives(
        s[S_XB], s[S_ZB], al, s[S_XBD], s[S_ZBD], s[S_ALD], s[S_TH],
        s[S_Y1], s[S_Y2], t, k == 0.0, p, waves, current,
    )
    sa, ca = sincos(al)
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
    y[Y_THW] = math.atan(slope) if angles else slope
    y[Y_THB] = math.asin(sb) if angles else sb
    drag_radial = 0.0
    if p[P_WIND_ON] > 0.5:
        fx, fz = uav_drag(al, s[S_XBD], s[S_ZBD], s[S_ALD], wind_speed(t, p), p)
        drag_radial = fx * ca + fz * sa
    y[Y_TENSION] = tension_radial(u1, al, s[S_TH], radial, p, drag_radial)
    y[Y_XUD] = xud
    y[Y_ZUD] = zud
    y[Y_XU] = xu
    y[Y_ZU] = zu
    if angles:
        y[Y_ZETA_U] = surface_elevation(waves, xu, t, p[P_H])
    y[Y_TIME] = t
    ald = s[S_ALD]
    y[Y_XUDD] = xdd - p[P_L] * (sa * add + ca * ald * ald)
    y[Y_ZUDD] = zdd + p[P_L] * (ca * add - sa * ald * ald)
    y[Y_DIST] = p[P_L]
    y[Y_DISTD] = 0.0
    y[Y_AXIAL] = y[Y_TENSION]


@njit(cache=True, inline="always")
def _elastic_rates(x: tuple, y1: float, y2: float, t: float, p: np.ndarray,
                   waves: np.ndarray, current: float, ex: np.ndarray | None) -> tuple:
    # x = (x_b, z_b, x_u, z_u, x_b', z_b', x_u', z_u', theta_u, omega_u): its time derivative
    d = elastic_derivatives(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], y1, y2, t,
                            False, p, waves, current, ex)
    return (x[4], x[5], x[6], x[7], d[0], d[1], d[2], d[3], x[9], d[4])


@njit(cache=True, inline="always")
def _axpy(x: tuple, a: float, v: tuple) -> tuple:
    return (x[0] + a * v[0], x[1] + a * v[1], x[2] + a * v[2], x[3] + a * v[3],
            x[4] + a * v[4], x[5] + a * v[5], x[6] + a * v[6], x[7] + a * v[7],
            x[8] + a * v[8], x[9] + a * v[9])


@njit(cache=True, inline="always")
def _rk4_combine(x: tuple, w: float, k1: tuple, k2: tuple, k3: tuple, k4: tuple) -> tuple:
    return _axpy(x, w, (
        k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0], k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1],
        k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2], k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3],
        k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4], k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5],
        k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6], k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7],
        k1[8] + 2.0 * (k2[8] + k3[8]) + k4[8], k1[9] + 2.0 * (k2[9] + k3[9]) + k4[9],
    ))


#: substeps into which a step that crosses r = l is split again: the tension's kink there
#: costs RK4 its order, an O(h^2) energy error per transition that this shrinks 256-fold
CABLE_REFINE = 16


@njit(cache=True, inline="always")
def _stretched(x: tuple, length: float) -> bool:
    dx = x[2] - x[0]
    dz = x[3] - x[1]
    return dx * dx + dz * dz > length * length


@njit(cache=True, error_model="numpy")
def _rk4_elastic(x: tuple, k1: tuple, tau: float, h: float, u1c: float, u2c: float,
                 y1: float, y2: float, t0: float, p: np.ndarray, waves: np.ndarray,
                 current: float, ex: np.ndarray | None) -> tuple:
    # one RK4 step of length h from tau after the step start; the rotor lag is exact at
    # every stage time (as in the rigid step)
    tm = p[P_TM]
    ah = exp(-(tau + 0.5 * h) / tm)
    y1h = u1c + (y1 - u1c) * ah
    y2h = u2c + (y2 - u2c) * ah
    t = t0 + tau
    k2 = _elastic_rates(_axpy(x, 0.5 * h, k1), y1h, y2h, t + 0.5 * h, p, waves, current, ex)
    k3 = _elastic_rates(_axpy(x, 0.5 * h, k2), y1h, y2h, t + 0.5 * h, p, waves, current, ex)
    a1 = exp(-(tau + h) / tm)
    k4 = _elastic_rates(_axpy(x, h, k3), u1c + (y1 - u1c) * a1, u2c + (y2 - u2c) * a1,
                        t + h, p, waves, current, ex)
    return _rk4_combine(x, h / 6.0, k1, k2, k3, k4)


@njit(cache=True, error_model="numpy")
def _lag_rates(x: tuple, tau: float, u1c: float, u2c: float, y1: float, y2: float,
               t0: float, p: np.ndarray, waves: np.ndarray, current: float,
               ex: np.ndarray | None) -> tuple:
    a0 = exp(-tau / p[P_TM])
    return _elastic_rates(x, u1c + (y1 - u1c) * a0, u2c + (y2 - u2c) * a0, t0 + tau,
                          p, waves, current, ex)


@njit(cache=True, error_model="numpy")
def _elastic_advance(s: np.ndarray, p: np.ndarray, waves: np.ndarray, current: float,
                     u1c: float, u2c: float, y: np.ndarray, alpha: bool,
                     ex: np.ndarray | None) -> None:
    # RK4 over P_CABLE_NSUB substeps (the first stage of the first is the outputs'
    # accelerations); a substep that takes the cable across r = l is redone in CABLE_REFINE
    # pieces
    dt = p[P_DT]
    n = int(p[P_CABLE_NSUB])
    h = dt / n
    length = p[P_L]
    t0 = s[S_K] * dt
    y1, y2 = s[S_Y1], s[S_Y2]
    x = (s[S_XB], s[S_ZB], s[S_XU], s[S_ZU], s[S_XBD], s[S_ZBD], s[S_XUD], s[S_ZUD],
         s[S_TH], s[S_OM])
    for j in range(n):
        tau = j * h
        if j == 0:
            k1 = (x[4], x[5], x[6], x[7], y[Y_XBDD], y[Y_ZBDD], y[Y_XUDD], y[Y_ZUDD], x[9],
                  y[Y_THDD])
        else:
            k1 = _lag_rates(x, tau, u1c, u2c, y1, y2, t0, p, waves, current, ex)
        x_new = _rk4_elastic(x, k1, tau, h, u1c, u2c, y1, y2, t0, p, waves, current, ex)
        if _stretched(x_new, length) != _stretched(x, length):
            x_new = refined_substep(x, k1, tau, h, u1c, u2c, y1, y2, t0, p, waves, current,
                                    ex)
        x = x_new
    store_elastic_state(s, x, alpha)


@njit(cache=True, inline="always")
def refined_substep(x: tuple, k1: tuple, tau: float, h: float, u1c: float, u2c: float,
                    y1: float, y2: float, t0: float, p: np.ndarray, waves: np.ndarray,
                    current: float, ex: np.ndarray | None) -> tuple:
    """The RK4 substep of length h from ``x`` (rates ``k1``) at tau after the step start t0
    that takes the cable across r = l, taken again in CABLE_REFINE pieces; ``y1, y2`` are the
    lag outputs at t0. Inline in the single-state step (a call there cost it 3 %); the
    batched step calls it through a compiled wrapper, one copy for all its envs."""
    hf = h / CABLE_REFINE
    x_new = _rk4_elastic(x, k1, tau, hf, u1c, u2c, y1, y2, t0, p, waves, current, ex)
    for i in range(1, CABLE_REFINE):
        ti = tau + i * hf
        ki = _lag_rates(x_new, ti, u1c, u2c, y1, y2, t0, p, waves, current, ex)
        x_new = _rk4_elastic(x_new, ki, ti, hf, u1c, u2c, y1, y2, t0, p, waves, current, ex)
    return x_new


@njit(cache=True, inline="always")
def store_elastic_state(s: np.ndarray, x: tuple, alpha: bool = True) -> None:
    """Write the elastic RK4 state ``x`` (x_b, z_b, x_u, z_u, their rates, theta_u, omega_u)
    into ``s``, with the elevation alpha and its rate it implies (``alpha=False``: the rate
    only, alpha left to :func:`finish_substeps`)."""
    s[S_XB], s[S_ZB], s[S_XU], s[S_ZU] = x[0], x[1], x[2], x[3]
    s[S_XBD], s[S_ZBD], s[S_XUD], s[S_ZUD] = x[4], x[5], x[6], x[7]
    s[S_TH], s[S_OM] = x[8], x[9]
    dx, dz = x[2] - x[0], x[3] - x[1]
    if alpha:
        s[S_AL] = elevation_angle(dx, dz)
    s[S_ALD] = elevation_rate(dx, dz, x[6] - x[4], x[7] - x[5])


@njit(cache=True, inline="always")
def finish_substeps(s: np.ndarray, p: np.ndarray, waves: np.ndarray, y: np.ndarray) -> None:
    """What a loop of substeps left out (``plant_advance(..., angles=False)`` and
    ``plant_outputs(..., angles=False)``): the elastic cable's elevation alpha (rad) from its
    end points, the wave slope angle and the buoy pitch (rad) from their tangent and sine,
    the surface elevation under the UAV (m). The same numbers as the substeps would give."""
    if p[P_CABLE_ELASTIC] > 0.5:
        s[S_AL] = elevation_angle(s[S_XU] - s[S_XB], s[S_ZU] - s[S_ZB])
    y[Y_THW] = math.atan(y[Y_THW])
    y[Y_THB] = math.asin(y[Y_THB])
    y[Y_ZETA_U] = surface_elevation(waves, y[Y_XU], y[Y_TIME], p[P_H])


@njit(cache=True, error_model="numpy")
def _finish_step(s: np.ndarray, p: np.ndarray, u1c: float, u2c: float,
                 y: np.ndarray) -> None:
    # rotor lag, backward-difference memories and the step counter, whatever the cable
    dt = p[P_DT]
    a = p[P_MOTOR_A]
    y1, y2 = s[S_Y1], s[S_Y2]
    s[S_Y1] = a * y1 + (1.0 - a) * u1c
    s[S_Y2] = a * y2 + (1.0 - a) * u2c
    s[S_M1X] = y[Y_XU] / dt
    s[S_M1Z] = y[Y_ZU] / dt
    s[S_M2X] = y[Y_XUD] / dt
    s[S_M2Z] = y[Y_ZUD] / dt
    s[S_K] = s[S_K] + 1.0


@njit(_ADVANCE_SIGNATURE, cache=True, error_model="numpy")
def plant_advance(s: np.ndarray, p: np.ndarray, waves: np.ndarray, current: float,
                  u1c: float, u2c: float, y: np.ndarray, angles: bool,
                  expansion: np.ndarray) -> None:
    """Advance ``s`` in place from step k to k+1 under the commands ``u1c`` (N), ``u2c`` (N m).

    ``angles=True`` updates the whole state. ``angles=False``: the elastic cable's elevation
    alpha is not updated (its rate is), for a loop of substeps that reads it only at its end
    (:func:`finish_substeps`).

    ``y`` must hold :func:`plant_outputs` of ``s``: its accelerations are the first stage;
    ``expansion`` as in :func:`plant_outputs`. The
    rotor lag is solved exactly for a command held over the step,
    y(tau) = u_c + (y_k - u_c) exp(-tau / T_m): at tau = T this is the model's ZOH transfer
    function (spec 2.10), and RK4 reads it at its stage times.
    """
    dt = p[P_DT]
    a = p[P_MOTOR_A]
    if p[P_CABLE_ELASTIC] > 0.5:
        if expansion[X_ON] > 0.5:  # as in plant_outputs
            _elastic_advance(s, p, waves, current, u1c, u2c, y, angles, expansion)
        else:
            _elastic_advance(s, p, waves, current, u1c, u2c, y, angles, None)
        _finish_step(s, p, u1c, u2c, y)
        return
    xb, zb, al = s[S_XB], s[S_ZB], s[S_AL]
    xbd, zbd, ald = s[S_XBD], s[S_ZBD], s[S_ALD]
    th, om = s[S_TH], s[S_OM]
    y1, y2 = s[S_Y1], s[S_Y2]
    k1 = (y[Y_XBDD], y[Y_ZBDD], y[Y_ALDD], y[Y_THDD])
    if p[P_RK4] > 0.5:
        t = s[S_K] * dt
        h = dt / 2.0
        ah = exp(-h / p[P_TM])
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
    _finish_step(s, p, u1c, u2c, y)


def initial_lag_output(p: PlantParams, thrust: float) -> float:
    """The thrust lag's output at t = 0 for rotors that hold ``thrust`` (N): under
    ``motor_init = "authors"`` exp(-T/T_m) times it, as the model's transfer-function initial
    state gives (spec 2.10), else the thrust itself."""
    return p.motor_decay * thrust if p.options.motor_init == "authors" else thrust


def initial_state(
    p: PlantParams,
    q: tuple[float, float, float],
    q_dot: tuple[float, float, float],
    theta_u: float,
    omega_u: float,
    thrust: float,
) -> np.ndarray:
    """State vector at t = 0 (:func:`fill_initial_state`).

    Args:
        p: plant parameters.
        q: ``(x_b, z_b, alpha)`` with z_b absolute (m, m, rad).
        q_dot: their rates (m/s, m/s, rad/s).
        theta_u, omega_u: UAV pitch (rad) and pitch rate (rad/s).
        thrust: the thrust the rotors hold at t = 0 (N), see :func:`initial_lag_output`.
    """
    s = np.empty(N_STATE)
    fill_initial_state(s, float(q[0]), float(q[1]), float(q[2]), float(q_dot[0]),
                       float(q_dot[1]), float(q_dot[2]), float(theta_u), float(omega_u),
                       float(initial_lag_output(p, thrust)), p.cable.length, p.options.dt,
                       p.options.cable == "elastic")
    return s


@njit(cache=True, error_model="numpy")
def fill_initial_state(s: np.ndarray, xb: float, zb: float, al: float, xbd: float,
                       zbd: float, ald: float, theta_u: float, omega_u: float, y1: float,
                       length: float, dt: float, elastic: bool) -> None:
    """Write the state at t = 0 into ``s``: the buoy at ``(xb, zb)`` (m, z absolute) with
    velocity ``(xbd, zbd)`` (m/s), the cable at elevation ``al`` (rad) turning at ``ald``
    (rad/s), the UAV at its end with pitch ``theta_u`` (rad) and rate ``omega_u`` (rad/s), the
    thrust lag's output ``y1`` (N); the cable's ``length`` (m), the physics step ``dt`` (s).
    The UAV's own states (``elastic``) and the difference memories follow from the rigid
    cable's geometry; :func:`settle_cable` then stretches an elastic one."""
    s[:] = 0.0
    s[S_XB], s[S_ZB], s[S_AL] = xb, zb, al
    s[S_XBD], s[S_ZBD], s[S_ALD] = xbd, zbd, ald
    s[S_TH] = theta_u
    s[S_OM] = omega_u
    s[S_Y1] = y1
    xu = xb + length * math.cos(al)
    zu = zb + length * math.sin(al)
    vxu = xbd - length * math.sin(al) * ald
    vzu = zbd + length * math.cos(al) * ald
    _place_uav(s, xu, zu, vxu, vzu, dt, elastic)


@njit(cache=True, error_model="numpy")
def buoy_start(waves: np.ndarray, current: float, x_b: float, mean_level: float,
               height_above: float) -> tuple[float, float, float]:
    """The buoy at t = 0 on the surface at rest relative to the water (spec 8): ``(z_b, v_x,
    v_z)``, its absolute height ``height_above`` the surface at ``x_b`` (m) and the water
    velocity at the mean level (m/s; z = H, no decay, as the authors' .m computes it)."""
    zeta0, vx, vz, _ = sea_point(waves, current, x_b, mean_level, 0.0, mean_level)
    return zeta0 + height_above, vx, vz


@njit(cache=True, error_model="numpy")
def settle_cable(s: np.ndarray, p: np.ndarray, waves: np.ndarray, current: float) -> None:
    """Stretch the elastic cable of an initial state ``s`` to the rigid model's tension.

    The rigid model (:func:`derivatives`) gives the accelerations at ``s``; the UAV node's
    equation of :func:`uavbuoy_gym.cable.elastic_accelerations` then gives the spring force
    T_s that produces them, and the UAV is placed at r = l + T_s / k along the cable with the
    rigid motion's velocity. Both models then start with the same accelerations, so the
    cable's axial mode is not excited by the initial condition. A no-op for the rigid cable.
    """
    if p[P_CABLE_ELASTIC] < 0.5:
        return
    dt = p[P_DT]
    t = s[S_K] * dt
    xb, zb, al = s[S_XB], s[S_ZB], s[S_AL]
    xbd, zbd, ald, th = s[S_XBD], s[S_ZBD], s[S_ALD], s[S_TH]
    d = derivatives(xb, zb, al, xbd, zbd, ald, th, s[S_Y1], s[S_Y2], t, s[S_K] == 0.0,
                    p, waves, current)
    xdd, zdd, add, u1 = d[0], d[1], d[2], d[4]
    sa, ca = sincos(al)
    l = p[P_L]
    axu = xdd - l * (sa * add + ca * ald * ald)
    azu = zdd + l * (ca * add - sa * ald * ald)
    st, ct = sincos(th)
    fx = u1 * st
    fz = u1 * ct - (p[P_MU] + 0.5 * p[P_MC]) * p[P_G]
    if p[P_WIND_ON] > 0.5:
        dx_, dz_ = uav_drag(al, xbd, zbd, ald, wind_speed(t, p), p)
        fx += dx_
        fz += dz_
    mu, c = p[P_NODE_U], p[P_NODE_C]
    ts = (fx - mu * axu - c * xdd) * ca + (fz - mu * azu - c * zdd) * sa
    r0 = l + max(ts, 0.0) / p[P_CABLE_K]
    xu = xb + r0 * ca
    zu = zb + r0 * sa
    vxu = xbd - r0 * sa * ald
    vzu = zbd + r0 * ca * ald
    _place_uav(s, xu, zu, vxu, vzu, dt, True)


@njit(cache=True, error_model="numpy")
def _place_uav(s: np.ndarray, xu: float, zu: float, vxu: float, vzu: float, dt: float,
               elastic: bool) -> None:
    # the UAV's own states (elastic cable) and the backward-difference memories, chosen so
    # that the first difference gives the true UAV velocity
    if elastic:
        s[S_XU], s[S_ZU], s[S_XUD], s[S_ZUD] = xu, zu, vxu, vzu
    s[S_M1X] = xu / dt - vxu
    s[S_M1Z] = zu / dt - vzu
    s[S_M2X] = vxu / dt
    s[S_M2Z] = vzu / dt


def no_expansion() -> np.ndarray:
    """An expansion that is off: :func:`plant_outputs` and :func:`plant_advance` then sum
    every wave component at every stage."""
    return np.zeros(EXPANSION_SIZE)


@njit(cache=True, error_model="numpy")
def start_expansion(expansion: np.ndarray, s: np.ndarray, p: np.ndarray, waves: np.ndarray,
                    duration: float) -> None:
    """The sea's expansion for the control step of ``duration`` (s) that starts at the state
    ``s``: about its middle, the buoy where its velocity takes it by then
    (:func:`uavbuoy_gym.sea_expansion.expand_sea`). Off for the rigid cable (whose step sums
    the sea exactly) and where the parameters' ``P_SEA_EXPANSION`` is off."""
    on = (p[P_SEA_EXPANSION] > 0.5) & (p[P_CABLE_ELASTIC] > 0.5)
    t, x, z = expansion_reference(s, p, duration)
    expand_sea(expansion, waves, on, x, z, t, p[P_H], 0.5 * p[P_HB], p[P_G])


@njit(cache=True, inline="always")
def expansion_reference(s: np.ndarray, p: np.ndarray,
                        duration: float) -> tuple[float, float, float]:
    """``(t, x, z)``: the middle of the control step of ``duration`` (s) that starts at the
    state ``s``, and the buoy's position (m, z absolute) where its velocity takes it by then:
    the point the sea is expanded about (:func:`start_expansion`, and
    :func:`uavbuoy_gym.plant_batch.expand_seas` for a block)."""
    half = 0.5 * duration
    return s[S_K] * p[P_DT] + half, s[S_XB] + s[S_XBD] * half, s[S_ZB] + s[S_ZBD] * half


def new_outputs() -> np.ndarray:
    """An output vector to fill with :func:`plant_outputs`."""
    return np.zeros(N_OUTPUTS)
