"""The plant step of many envs at once, laid out so that the compiler widens it across envs.

:mod:`uavbuoy_gym.plant` advances one state vector, in scalar code: one lane of the core's
vector units. Here the elastic cable's RK4 step is taken for a block of envs together: each
stage evaluates the sea, the buoy terms and the accelerations of every env in loops over the
env index with no call and no branch inside (the polynomials and selects of
:mod:`uavbuoy_gym.elementary`), which LLVM vectorises: four envs per AVX2 instruction (a
prototype stage took 23 ns per env this way against 91 ns one env at a time). The physics are
the same inline functions the single-state step calls (:func:`uavbuoy_gym.sea.sea_component`,
:func:`uavbuoy_gym.plant.buoy_terms`, :func:`uavbuoy_gym.cable.elastic_accelerations`), in the
same order of operations, so each env's numbers are bit for bit those of
:func:`uavbuoy_gym.plant.plant_advance` and
:func:`uavbuoy_gym.plant.plant_outputs` (``tests/test_plant_batch.py``).

The few parts that are not straight-line run per env after the widened loops: a substep whose
cable crosses r = l is taken again in pieces by the single-state code, and the outputs' angles
(atan, asin, atan2) come from the C library. The rigid cable and forward Euler (the paper's
model), and blocks of fewer than :data:`MIN_ROWS` envs, take the single-state step env by env.

Arrays: ``S`` (B, N_STATE) and ``Y`` (B, N_OUTPUTS) are the envs' states and outputs (views of
the env workspace), ``waves`` (B, n, WAVE_COLUMNS) their seas and ``sea`` the same transposed to
(n, WAVE_COLUMNS, B); ``current`` (B,) the lumped currents; only the rows where ``active`` is
set are advanced. ``scratch`` is a (N_SCRATCH, B) work array. :func:`prepare_seas` fills
``sea`` and the seas' crest heights in ``scratch``, once for as many steps as the seas stay.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from uavbuoy_gym.cable import elastic_accelerations, elevation
from uavbuoy_gym.elementary import exp, fmin
from uavbuoy_gym.layout import (
    N_OUTPUTS,
    P_CABLE_ELASTIC,
    P_CABLE_NSUB,
    P_DT,
    P_H,
    P_HB,
    P_L,
    P_TM,
    S_AL,
    S_ALD,
    S_K,
    S_M1X,
    S_M1Z,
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
from uavbuoy_gym.plant import (
    CABLE_REFINE,
    _finish_step,
    _lag_rates,
    _rk4_elastic,
    _stretched,
    buoy_terms,
    plant_advance,
    plant_outputs,
)
from uavbuoy_gym.sea import (
    WAVE_AMPLITUDE,
    WAVE_COLUMNS,
    WAVE_DIRECTION,
    WAVE_K,
    WAVE_OMEGA,
    WAVE_PHASE,
    WAVE_STOKES,
    sea_component,
    surface_sine,
)
from uavbuoy_gym.wind import wind_speed

__all__ = ["MIN_ROWS", "N_SCRATCH", "advance_rows", "outputs_rows", "prepare_seas", "widens"]

# rows of the scratch array: the RK4 state x (10), the stage state, the four stage rates, the
# stage's accelerations and buoy terms, and per-env times and lag outputs
_NX = 10
R_X = 0
R_XS = R_X + _NX
R_K1 = R_XS + _NX
R_K2 = R_K1 + _NX
R_K3 = R_K2 + _NX
R_K4 = R_K3 + _NX
R_SEA = R_K4 + _NX  # zeta, v_wx, v_wz, slope, capped height
R_T = R_SEA + 5  # stage time (s)
R_Y1 = R_T + 1  # lag outputs at the stage (N, N m)
R_Y2 = R_Y1 + 1
R_CREST = R_Y2 + 1  # the sea's crest_height per env (m)
R_OUT = R_CREST + 1  # the outputs, in the order Y_*, before they are copied into Y
N_SCRATCH = R_OUT + N_OUTPUTS
#: blocks narrower than this take the single-state step row by row: below one vector of
#: envs the widened loops only add their overhead
MIN_ROWS = 4


@njit(cache=True, inline="always")
def widens(p: np.ndarray, n_rows: int) -> bool:
    """Whether a block of ``n_rows`` envs takes the widened step (elastic cable, at least
    :data:`MIN_ROWS` rows) rather than the single-state one row by row."""
    return p[P_CABLE_ELASTIC] > 0.5 and n_rows >= MIN_ROWS


@njit(cache=True)
def prepare_seas(waves: np.ndarray, p: np.ndarray, sea: np.ndarray,
                 scratch: np.ndarray) -> None:
    """Copy ``waves`` (B, n, WAVE_COLUMNS) into ``sea`` (n, WAVE_COLUMNS, B), and put each
    env's :func:`uavbuoy_gym.sea.crest_height` (with the buoy's half height, as
    :func:`uavbuoy_gym.plant.plant_outputs` takes it) in ``scratch``, summed in the same
    order."""
    for b in range(waves.shape[0]):
        for n in range(waves.shape[1]):
            for c in range(WAVE_COLUMNS):
                sea[n, c, b] = waves[b, n, c]
    crest = scratch[R_CREST]
    for b in range(waves.shape[0]):
        crest[b] = 0.5 * p[P_HB]
    for n in range(sea.shape[0]):
        for b in range(waves.shape[0]):
            crest[b] += abs(sea[n, WAVE_AMPLITUDE, b])


@njit(cache=True, inline="always", error_model="numpy")
def _sea_at_buoys(w: np.ndarray, xs: np.ndarray, h_mean: float, sea: np.ndarray,
                  current: np.ndarray) -> None:
    # sea_point of every env at its buoy (x = xs[0], z = xs[1]) at the times w[R_T], into
    # w[R_SEA:R_SEA + 5]: the same additions, component after component
    nb = current.shape[0]
    zeta = w[R_SEA]
    vwx = w[R_SEA + 1]
    vwz = w[R_SEA + 2]
    slope = w[R_SEA + 3]
    height = w[R_SEA + 4]
    tt = w[R_T]
    crest = w[R_CREST]
    for b in range(nb):
        zeta[b] = h_mean
        vwx[b] = current[b]
        vwz[b] = 0.0
        slope[b] = 0.0
        height[b] = fmin(xs[1, b] - h_mean, crest[b])
    for n in range(sea.shape[0]):
        c = sea[n]
        for b in range(nb):
            dz, dvx, dvz, dsl = sea_component(
                c[WAVE_AMPLITUDE, b], c[WAVE_OMEGA, b], c[WAVE_K, b], c[WAVE_DIRECTION, b],
                c[WAVE_PHASE, b], c[WAVE_STOKES, b], xs[0, b], height[b], tt[b])
            zeta[b] += dz
            vwx[b] += dvx
            vwz[b] += dvz
            slope[b] += dsl


@njit(cache=True, inline="always", error_model="numpy")
def _rates(w: np.ndarray, p: np.ndarray, sea: np.ndarray, current: np.ndarray,
           k: np.ndarray) -> None:
    """Stage rates ``k`` (10, B) of the stage states ``w[R_XS]`` at the times ``w[R_T]`` under
    the lag outputs ``w[R_Y1], w[R_Y2]``: :func:`uavbuoy_gym.plant._elastic_rates` per env."""
    nb = k.shape[1]
    h_mean = p[P_H]
    xs = w[R_XS:R_XS + _NX]
    zeta = w[R_SEA]
    vwx = w[R_SEA + 1]
    vwz = w[R_SEA + 2]
    slope = w[R_SEA + 3]
    tt = w[R_T]
    _sea_at_buoys(w, xs, h_mean, sea, current)
    y1 = w[R_Y1]
    y2 = w[R_Y2]
    for b in range(nb):
        sb, cb, u1, u2, v_im, awt = buoy_terms(zeta[b], slope[b], xs[1, b], y1[b], y2[b],
                                               False, p)
        d = elastic_accelerations(xs[0, b], xs[1, b], xs[2, b], xs[3, b], xs[4, b], xs[5, b],
                                  xs[6, b], xs[7, b], xs[8, b], u1, u2, sb, cb, v_im, awt,
                                  vwx[b], vwz[b], p, wind_speed(tt[b], p))
        k[0, b] = xs[4, b]
        k[1, b] = xs[5, b]
        k[2, b] = xs[6, b]
        k[3, b] = xs[7, b]
        k[4, b] = d[0]
        k[5, b] = d[1]
        k[6, b] = d[2]
        k[7, b] = d[3]
        k[8, b] = xs[9, b]
        k[9, b] = d[4]


@njit(cache=True, inline="always", error_model="numpy")
def _stage_state(x: np.ndarray, a: float, k: np.ndarray, xs: np.ndarray) -> None:
    # xs = x + a k, as plant._axpy
    for i in range(_NX):
        for b in range(x.shape[1]):
            xs[i, b] = x[i, b] + a * k[i, b]


@njit(cache=True, inline="always", error_model="numpy")
def _lag(w: np.ndarray, S: np.ndarray, u1c: np.ndarray, u2c: np.ndarray, decay: float) -> None:
    # the rotor-lag outputs u_c + (y_k - u_c) decay at a stage
    for b in range(S.shape[0]):
        w[R_Y1, b] = u1c[b] + (S[b, S_Y1] - u1c[b]) * decay
        w[R_Y2, b] = u2c[b] + (S[b, S_Y2] - u2c[b]) * decay


@njit(cache=True, inline="always", error_model="numpy")
def _times(w: np.ndarray, S: np.ndarray, dt: float, tau: float, offset: float) -> None:
    # the stage times (t_k + tau) + offset, summed as the single-state step sums them
    for b in range(S.shape[0]):
        w[R_T, b] = (S[b, S_K] * dt + tau) + offset


@njit(cache=True, error_model="numpy")
def _elastic_rows(S: np.ndarray, Y: np.ndarray, p: np.ndarray, waves: np.ndarray,
                  sea: np.ndarray, current: np.ndarray, u1c: np.ndarray, u2c: np.ndarray,
                  active: np.ndarray, w: np.ndarray) -> None:
    # plant._elastic_advance for every env: the same RK4 substeps, stage by stage across envs
    nb = S.shape[0]
    dt = p[P_DT]
    n = int(p[P_CABLE_NSUB])
    h = dt / n
    tm = p[P_TM]
    length = p[P_L]
    x = w[R_X:R_X + _NX]
    xs = w[R_XS:R_XS + _NX]
    k1 = w[R_K1:R_K1 + _NX]
    k2 = w[R_K2:R_K2 + _NX]
    k3 = w[R_K3:R_K3 + _NX]
    k4 = w[R_K4:R_K4 + _NX]
    for b in range(nb):
        x[0, b] = S[b, S_XB]
        x[1, b] = S[b, S_ZB]
        x[2, b] = S[b, S_XU]
        x[3, b] = S[b, S_ZU]
        x[4, b] = S[b, S_XBD]
        x[5, b] = S[b, S_ZBD]
        x[6, b] = S[b, S_XUD]
        x[7, b] = S[b, S_ZUD]
        x[8, b] = S[b, S_TH]
        x[9, b] = S[b, S_OM]
    for j in range(n):
        tau = j * h
        if j == 0:
            for b in range(nb):
                k1[0, b] = x[4, b]
                k1[1, b] = x[5, b]
                k1[2, b] = x[6, b]
                k1[3, b] = x[7, b]
                k1[4, b] = Y[b, Y_XBDD]
                k1[5, b] = Y[b, Y_ZBDD]
                k1[6, b] = Y[b, Y_XUDD]
                k1[7, b] = Y[b, Y_ZUDD]
                k1[8, b] = x[9, b]
                k1[9, b] = Y[b, Y_THDD]
        else:
            xs[:] = x
            _lag(w, S, u1c, u2c, exp(-tau / tm))
            _times(w, S, dt, tau, 0.0)
            _rates(w, p, sea, current, k1)
        # _rk4_elastic, stage by stage: stage i + 2 from the rates of stage i + 1, at
        # tau + h/2, tau + h/2, tau + h (one call site, so that _rates is inlined once)
        for i in range(3):
            c = h if i == 2 else 0.5 * h
            if i != 1:
                _lag(w, S, u1c, u2c, exp(-(tau + c) / tm))
                _times(w, S, dt, tau, c)
            _stage_state(x, c, w[R_K1 + _NX * i:R_K2 + _NX * i], xs)
            _rates(w, p, sea, current, w[R_K2 + _NX * i:R_K3 + _NX * i])
        wgt = h / 6.0
        for i in range(_NX):
            for b in range(nb):
                xs[i, b] = x[i, b] + wgt * (k1[i, b] + 2.0 * (k2[i, b] + k3[i, b]) + k4[i, b])
        for b in range(nb):
            if not active[b]:
                continue
            old = (x[0, b], x[1, b], x[2, b], x[3, b], x[4, b], x[5, b], x[6, b], x[7, b],
                   x[8, b], x[9, b])
            new = (xs[0, b], xs[1, b], xs[2, b], xs[3, b], xs[4, b], xs[5, b], xs[6, b],
                   xs[7, b], xs[8, b], xs[9, b])
            if _stretched(new, length) != _stretched(old, length):
                new = _refined(old, (k1[0, b], k1[1, b], k1[2, b], k1[3, b], k1[4, b],
                                     k1[5, b], k1[6, b], k1[7, b], k1[8, b], k1[9, b]),
                               tau, h, u1c[b], u2c[b], S[b, S_Y1], S[b, S_Y2],
                               S[b, S_K] * dt, p, waves[b], current[b])
            for i in range(_NX):
                x[i, b] = new[i]
    for b in range(nb):
        if not active[b]:
            continue
        s = S[b]
        s[S_XB], s[S_ZB], s[S_XU], s[S_ZU] = x[0, b], x[1, b], x[2, b], x[3, b]
        s[S_XBD], s[S_ZBD], s[S_XUD], s[S_ZUD] = x[4, b], x[5, b], x[6, b], x[7, b]
        s[S_TH], s[S_OM] = x[8, b], x[9, b]
        s[S_AL], s[S_ALD] = elevation(x[2, b] - x[0, b], x[3, b] - x[1, b],
                                      x[6, b] - x[4, b], x[7, b] - x[5, b])
        _finish_step(s, p, u1c[b], u2c[b], Y[b])


@njit(cache=True)
def _refined(x: tuple, k1: tuple, tau: float, h: float, u1c: float, u2c: float, y1: float,
             y2: float, t0: float, p: np.ndarray, waves: np.ndarray, current: float) -> tuple:
    # the substep of plant._elastic_advance that takes the cable across r = l, in pieces
    hf = h / CABLE_REFINE
    x_new = _rk4_elastic(x, k1, tau, hf, u1c, u2c, y1, y2, t0, p, waves, current)
    for i in range(1, CABLE_REFINE):
        ti = tau + i * hf
        ki = _lag_rates(x_new, ti, u1c, u2c, y1, y2, t0, p, waves, current)
        x_new = _rk4_elastic(x_new, ki, ti, hf, u1c, u2c, y1, y2, t0, p, waves, current)
    return x_new


@njit(cache=True)
def advance_rows(S: np.ndarray, Y: np.ndarray, p: np.ndarray, waves: np.ndarray,
                 sea: np.ndarray, current: np.ndarray, u1c: np.ndarray, u2c: np.ndarray,
                 active: np.ndarray, scratch: np.ndarray) -> None:
    """:func:`uavbuoy_gym.plant.plant_advance` of every active env under the commands
    ``u1c`` (N), ``u2c`` (N m); ``Y`` holds their outputs at the current state."""
    if widens(p, S.shape[0]):
        _elastic_rows(S, Y, p, waves, sea, current, u1c, u2c, active, scratch)
        return
    for b in range(S.shape[0]):
        if active[b]:
            plant_advance(S[b], p, waves[b], current[b], u1c[b], u2c[b], Y[b])


@njit(cache=True)
def outputs_rows(S: np.ndarray, Y: np.ndarray, p: np.ndarray, waves: np.ndarray,
                 sea: np.ndarray, current: np.ndarray, active: np.ndarray,
                 scratch: np.ndarray) -> None:
    """:func:`uavbuoy_gym.plant.plant_outputs` of every active env."""
    if widens(p, S.shape[0]):
        _elastic_outputs_rows(S, Y, p, sea, current, active, scratch)
        return
    for b in range(S.shape[0]):
        if active[b]:
            plant_outputs(S[b], p, waves[b], current[b], Y[b])


@njit(cache=True, error_model="numpy")
def _elastic_outputs_rows(S: np.ndarray, Y: np.ndarray, p: np.ndarray, sea: np.ndarray,
                          current: np.ndarray, active: np.ndarray, w: np.ndarray) -> None:
    # plant._elastic_outputs for every env
    nb = S.shape[0]
    dt = p[P_DT]
    h_mean = p[P_H]
    x = w[R_X:R_X + _NX]
    o = w[R_OUT:R_OUT + N_OUTPUTS]
    zeta = w[R_SEA]
    vwx = w[R_SEA + 1]
    vwz = w[R_SEA + 2]
    slope = w[R_SEA + 3]
    tt = w[R_T]
    for b in range(nb):
        s = S[b]
        x[0, b] = s[S_XB]
        x[1, b] = s[S_ZB]
        x[2, b] = s[S_XU]
        x[3, b] = s[S_ZU]
        x[4, b] = s[S_XBD]
        x[5, b] = s[S_ZBD]
        x[6, b] = s[S_XUD]
        x[7, b] = s[S_ZUD]
        x[8, b] = s[S_TH]
        x[9, b] = s[S_K]
        w[R_Y1, b] = s[S_Y1]
        w[R_Y2, b] = s[S_Y2]
        o[Y_XUD, b] = s[S_M1X]
        o[Y_ZUD, b] = s[S_M1Z]
        o[Y_ALDD, b] = s[S_ALD]
    for b in range(nb):
        tt[b] = x[9, b] * dt
        o[Y_ZETA_U, b] = h_mean
    _sea_at_buoys(w, x, h_mean, sea, current)
    for n in range(sea.shape[0]):  # surface_elevation under each UAV
        c = sea[n]
        for b in range(nb):
            o[Y_ZETA_U, b] += c[WAVE_AMPLITUDE, b] * surface_sine(
                c[WAVE_OMEGA, b], c[WAVE_K, b], c[WAVE_DIRECTION, b], c[WAVE_PHASE, b],
                x[2, b], tt[b])
    for b in range(nb):
        xb, zb, xu, zu = x[0, b], x[1, b], x[2, b], x[3, b]
        sb, cb, u1, u2, v_im, awt = buoy_terms(zeta[b], slope[b], zb, w[R_Y1, b], w[R_Y2, b],
                                               x[9, b] == 0.0, p)
        xbdd, zbdd, xudd, zudd, thdd, tension, r, rd, tension_uav = elastic_accelerations(
            xb, zb, xu, zu, x[4, b], x[5, b], x[6, b], x[7, b], x[8, b], u1, u2, sb, cb, v_im,
            awt, vwx[b], vwz[b], p, wind_speed(tt[b], p))
        dx, dz = xu - xb, zu - zb
        o[Y_XBDD, b] = xbdd
        o[Y_ZBDD, b] = zbdd
        o[Y_ALDD, b] = ((dx * (zudd - zbdd) - dz * (xudd - xbdd)) / (r * r)
                        - 2.0 * rd * o[Y_ALDD, b] / r)
        o[Y_THDD, b] = thdd
        o[Y_U1, b] = u1
        o[Y_U2, b] = u2
        o[Y_VIM, b] = v_im
        o[Y_AWT, b] = awt
        o[Y_ZETA, b] = zeta[b]
        o[Y_VWX, b] = vwx[b]
        o[Y_VWZ, b] = vwz[b]
        o[Y_THW, b] = slope[b]  # the angles follow, per env
        o[Y_THB, b] = sb
        o[Y_TENSION, b] = tension_uav
        o[Y_AXIAL, b] = tension
        o[Y_XUD, b] = xu / dt - o[Y_XUD, b]
        o[Y_ZUD, b] = zu / dt - o[Y_ZUD, b]
        o[Y_XU, b] = xu
        o[Y_ZU, b] = zu
        o[Y_TIME, b] = tt[b]
        o[Y_XUDD, b] = xudd
        o[Y_ZUDD, b] = zudd
        o[Y_DIST, b] = r
        o[Y_DISTD, b] = rd
    for b in range(nb):
        if not active[b]:
            continue
        y = Y[b]
        for i in range(N_OUTPUTS):
            y[i] = o[i, b]
        y[Y_THW] = math.atan(o[Y_THW, b])
        y[Y_THB] = math.asin(o[Y_THB, b])
