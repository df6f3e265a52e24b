"""Batched env kernels: one control step of B environments in one compiled call.

The single env runs them with B = 1 and the vector env with B = N, so both step the same code
(the physics of :mod:`uavbuoy_gym.plant`, the pitch loop of :mod:`uavbuoy_gym.attitude`). Per
env, everything that changes lives in one row of the workspace ``ws`` (state, plant outputs,
pitch-loop state, measurements, running metrics, setpoint); everything shared lives in the
config vector ``cfg``. Few arguments keep the per-call overhead low.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from numba import njit, prange
from numba.extending import intrinsic, overload

from uavbuoy_gym.attitude import N_PITCH_GAINS, N_PITCH_STATE, pitch_loop
from uavbuoy_gym.constraints import (
    fly_over_margin,
    hanging_margin,
    hanging_margin_sine,
    taut_cable_margin,
)
from uavbuoy_gym.elementary import all_finite, exp
from uavbuoy_gym.layout import (
    N_OUTPUTS,
    N_PLANT_PARAMS,
    N_STATE,
    P_CABLE_ELASTIC,
    P_DT,
    P_G,
    P_H,
    P_L,
    P_MU,
    P_VOL,
    S_AL,
    S_K,
    S_OM,
    S_TH,
    S_XBD,
    S_ZB,
    Y_AXIAL,
    Y_DIST,
    Y_TENSION,
    Y_TIME,
    Y_U1,
    Y_VIM,
    Y_XU,
    Y_ZU,
)
from uavbuoy_gym.measurements import (
    M_AL,
    M_ALD,
    M_CLEAR,
    M_CURRENT,
    M_IMM,
    M_OM,
    M_T,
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
    measure,
)
from uavbuoy_gym.plant import (
    buoy_start,
    fill_initial_state,
    finish_substeps,
    plant_advance,
    plant_outputs,
    settle_cable,
    start_expansion,
)
from uavbuoy_gym.plant_batch import (
    BLOCK_WIDTH,
    advance_rows,
    expand_seas,
    outputs_rows,
    prepare_seas,
    scratch_size,
    widens,
)
from uavbuoy_gym.sea import WAVE_COLUMNS, crest_height, surface_elevation
from uavbuoy_gym.sea_expansion import EXPANSION_SIZE, LANES_SIZE, X_ON
from uavbuoy_gym.setpoint import setpoint_rate_sum, setpoint_sum, write_jumps

# --- workspace row -----------------------------------------------------------------------
W_S = 0
W_Y = W_S + N_STATE
W_PS = W_Y + N_OUTPUTS
W_M = W_PS + N_PITCH_STATE
W_ACC = W_M + N_MEAS
(
    A_ENERGY,  # integral of u1 dt (N s)
    A_SUM_EV,  # sum of |e_V| over physics samples (m/s)
    A_SUM_EZ,  # sum of |e_z| over physics samples (m)
    A_N,  # physics samples counted (-)
    A_MIN_T,  # minimum tension (N)
    A_MIN_IMM,  # minimum immersion ratio (-)
    A_N_SLACK,  # control steps with a violation of each constraint (-)
    A_N_HANG,
    A_N_FLY,
    A_N_UAV,
    A_PREV0,  # previous action (-)
    A_PREV1,
    A_STEPS,  # control steps taken (-)
    A_MAX_T,  # maximum tension (N)
    A_GUARDED,  # 1 if the tension guard changed a command in the last step (-)
    A_N_GUARD,  # control steps in which it did (-)
    A_RETURN,  # sum of the episode's rewards (-)
) = range(17)
N_ACC = 17
W_CUR = W_ACC + N_ACC  # lumped current (m/s)
W_ZREF = W_CUR + 1  # UAV height reference above the mean level (m)
W_SPOFF = W_ZREF + 1  # setpoint offset (m/s)
W_REF = W_SPOFF + 1  # residual mode: the reference policy's thrust (N) and pitch (rad) commands
W_CMD = W_REF + 2  # the commands applied in the last step (N; rad or N m)
W_EX = W_CMD + 2  # the control step's sea expansion (the single-state step's), with its lanes
_W_EX_END = W_EX + EXPANSION_SIZE + LANES_SIZE
W_SP = _W_EX_END  # setpoint (time, jump) pairs follow


def workspace_width(n_segments: int) -> int:
    """Length of one workspace row for setpoints of up to ``n_segments`` segments."""
    return W_SP + 2 * n_segments


# --- config vector -------------------------------------------------------------------------
(
    E_NSUB, E_MODE, E_TAU, E_NSEG, E_NPREV, E_CLIP, E_T_FLOOR, E_TERM_SLACK, E_HANG_IMM,
    E_TERM_HANG, E_IMM_FLOOR, E_TERM_FLY, E_CLEAR_FLOOR, E_TERM_UAV, E_RW_V, E_RS_V, E_RW_Z,
    E_RS_Z, E_RW_E, E_RW_DA, E_RW_M, E_R_TBAND, E_R_IBAND, E_R_PENALTY, E_DURATION,
    E_U1_LO, E_U1_HI, E_PITCH_RANGE, E_TORQUE_RANGE, E_RES_THRUST, E_RES_PITCH, E_OBS_CABLE,
    # the tension guard (EnvConfig.tension_guard): on, T_g (N), backward and forward pitch
    # (rad), k_z (N/m), d_z (N s/m), the weight it holds up (N)
    E_GUARD_ON, E_GUARD_T, E_GUARD_BACK, E_GUARD_FWD, E_GUARD_KZ, E_GUARD_DZ, E_GUARD_W,
) = range(39)
E_P0 = 39  # plant parameter vector
MODE_THRUST_PITCH, MODE_THRUST_TORQUE, MODE_RESIDUAL = range(3)
E_G0 = E_P0 + N_PLANT_PARAMS  # pitch-loop gains
E_PV0 = E_G0 + N_PITCH_GAINS  # preview horizons, then the observation scales

# --- per-step outputs -----------------------------------------------------------------------
# what ``info`` holds comes first (INFO_KEYS, in order), so that the single env zips the keys
# with the whole row, no slice of it; the step's reward and ends follow
(
    O_COST, O_COST_SLACK, O_COST_HANG, O_COST_FLY, O_COST_UAV, O_R_V, O_R_Z, O_R_E, O_R_DA,
    O_R_M,
    # physical quantities and running metrics
    O_T, O_V, O_VBAR, O_EV, O_ZU, O_EZ, O_TENSION, O_IMM, O_ALPHA, O_THETA, O_U1, O_U2,
    O_MEAN_EV, O_MEAN_EZ, O_IMPULSE, O_MIN_T, O_MIN_IMM, O_N_SLACK, O_N_HANG, O_N_FLY, O_N_UAV,
    O_CABLE_FORCE, O_CABLE_STRETCH, O_CABLE_SLACK, O_GUARD, O_N_GUARD,
    O_REWARD, O_TERMINATED, O_TRUNCATED, O_REASON,
) = range(40)
N_OUT = 40
#: ``info`` keys of the entries O_COST (0) to N_INFO - 1, in order
INFO_KEYS = (
    "cost", "cost_slack_cable", "cost_buoy_hanging", "cost_fly_over", "cost_uav_water_contact",
    "reward_velocity", "reward_altitude", "reward_effort", "reward_action_rate", "reward_margin",
    "t", "V", "V_bar", "e_V", "z_u", "e_z", "tension", "immersion", "alpha", "theta_u", "u1",
    "u2", "mean_abs_eV_cm_s", "mean_abs_ez_cm", "thrust_impulse_Ns", "min_tension",
    "min_immersion", "n_slack_cable", "n_buoy_hanging", "n_fly_over", "n_uav_water_contact",
    "cable_force", "cable_stretch", "cable_slack", "guard_active", "n_guard_steps",
)
N_INFO = len(INFO_KEYS)

REASONS = ("", "slack_cable", "buoy_hanging", "fly_over", "uav_water_contact",
           "numerical_failure")
R_NONE, R_SLACK, R_HANG, R_FLY, R_UAV, R_NUMERIC = range(6)


@njit(cache=True, inline="always")
def _succeeded(out: np.ndarray, terminated: bool, max_velocity_error: float) -> bool:
    # one row of episode_success
    violations = out[O_N_SLACK] + out[O_N_HANG] + out[O_N_FLY] + out[O_N_UAV]
    return (not terminated) and violations == 0.0 and out[O_MEAN_EV] / 100.0 < max_velocity_error


@njit(cache=True, error_model="numpy")
def episode_success(out: np.ndarray, terminated: np.ndarray,
                    max_velocity_error: float) -> np.ndarray:
    """``info["is_success"]`` of the rows of ``out`` (B, N_OUT) whose episode just ended: not
    ended by a constraint, no violation counted, mean |e_V| below ``max_velocity_error`` (m/s)."""
    ok = np.empty(out.shape[0], dtype=np.bool_)
    for b in range(out.shape[0]):
        ok[b] = _succeeded(out[b], terminated[b], max_velocity_error)
    return ok


@njit(cache=True, error_model="numpy")
def episode_ends(ws: np.ndarray, out: np.ndarray, done: np.ndarray, terminated: np.ndarray,
                 max_velocity_error: float) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                     np.ndarray, np.ndarray]:
    """What the step that ended the episodes of ``done`` reports of them, in one call (on
    the step that ends an episode, an adapter's numpy calls for each of these cost more than
    the step's kernel): their rows, ``is_success`` (:func:`episode_success`), the reason's
    index in :data:`REASONS` (-1 where not ``terminated``), the return (-) and the length
    (control steps) counted by the kernel."""
    rows = np.flatnonzero(done)
    n = rows.shape[0]
    success = np.empty(n, dtype=np.bool_)
    reason = np.empty(n, dtype=np.int64)
    returns = np.empty(n)
    lengths = np.empty(n, dtype=np.int64)
    for j in range(n):
        b = rows[j]
        success[j] = _succeeded(out[b], terminated[b], max_velocity_error)
        reason[j] = int(out[b, O_REASON]) if terminated[b] else -1
        returns[j] = ws[b, W_ACC + A_RETURN]
        lengths[j] = int(ws[b, W_ACC + A_STEPS])
    return rows, success, reason, returns, lengths


def termination_reasons(out: np.ndarray, terminated: np.ndarray) -> np.ndarray:
    """``info["termination_reason"]`` of each row of ``out``: the reason's name where
    ``terminated``, None elsewhere (object array)."""
    reasons = np.full(out.shape[0], None, dtype=object)
    for i in np.flatnonzero(terminated):
        reasons[i] = REASONS[int(out[i, O_REASON])]
    return reasons


@njit(cache=True, error_model="numpy")
def _observe(row: np.ndarray, cfg: np.ndarray, waves: np.ndarray, obs: np.ndarray) -> None:
    """Measurements of the row's current state, then its normalised observation."""
    s = row[W_S:W_S + N_STATE]
    y = row[W_Y:W_Y + N_OUTPUTS]
    m = row[W_M:W_M + N_MEAS]
    p = cfg[E_P0:E_P0 + N_PLANT_PARAMS]
    times, jumps = _setpoint_steps(row, cfg)
    tau = cfg[E_TAU]
    off = row[W_SPOFF]
    t = y[Y_TIME]
    v_bar = setpoint_sum(t, times, jumps, off, tau)
    measure(s, y, p, row[W_CUR], v_bar, setpoint_rate_sum(t, times, jumps, tau), row[W_ZREF],
            m)
    npv = int(cfg[E_NPREV])
    scales = cfg[E_PV0 + npv:]
    obs[0] = m[M_V] - v_bar
    obs[1] = v_bar
    obs[2] = m[M_VBAR_RATE]
    for j in range(npv):
        obs[3 + j] = setpoint_sum(t + cfg[E_PV0 + j], times, jumps, off, tau) - v_bar
    i = 3 + npv
    obs[i] = m[M_AL]
    obs[i + 1] = m[M_ALD]
    obs[i + 2] = m[M_TH]
    obs[i + 3] = m[M_OM]
    obs[i + 4] = m[M_ZU] - m[M_ZU_REF]
    obs[i + 5] = m[M_ZU_REF]
    obs[i + 6] = m[M_ZB]
    obs[i + 7] = m[M_ZBD]
    obs[i + 8] = m[M_XBDD]
    obs[i + 9] = m[M_ZBDD]
    obs[i + 10] = m[M_VR]
    obs[i + 11] = m[M_ZR]
    obs[i + 12] = m[M_IMM]
    obs[i + 13] = m[M_TENSION]
    obs[i + 14] = m[M_CURRENT]
    obs[i + 15] = m[M_XUD]
    obs[i + 16] = m[M_ZUD]
    obs[i + 17] = m[M_THB]
    obs[i + 18] = m[M_ZETA]
    obs[i + 19] = m[M_CLEAR]
    obs[i + 20] = m[M_U1]
    obs[i + 21] = m[M_U2]
    obs[i + 22] = row[W_ACC + A_PREV0]
    obs[i + 23] = row[W_ACC + A_PREV1]
    if cfg[E_OBS_CABLE] > 0.5:
        # the last two entries (after the residual mode's): the rope's own force and r - l
        y = row[W_Y:W_Y + N_OUTPUTS]
        n = scales.shape[0]
        obs[n - 2] = y[Y_AXIAL]
        obs[n - 1] = y[Y_DIST] - p[P_L]
    clip = cfg[E_CLIP]
    for j in range(scales.shape[0]):
        v = obs[j] / scales[j]
        obs[j] = min(max(v, -clip), clip)


@njit(cache=True, inline="always")
def _setpoint_steps(row: np.ndarray, cfg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # the row's setpoint switch times (s) and jumps (m/s), two strided views of the row: at
    # every physics sample they cost less than reshaping it into (n, 2)
    end = W_SP + 2 * int(cfg[E_NSEG])
    return row[W_SP:end:2], row[W_SP + 1:end:2]


@njit(cache=True, inline="always")
def _accumulate(row: np.ndarray, cfg: np.ndarray, p: np.ndarray) -> None:
    """Running metrics at one physics sample (``p``: the plant's part of ``cfg``).

    It indexes the row directly rather than through views of its parts: at every physics
    sample of every env, the views' bounds arithmetic was a measurable part of the sample."""
    times, jumps = _setpoint_steps(row, cfg)
    t = row[W_Y + Y_TIME]
    v_bar = setpoint_sum(t, times, jumps, row[W_SPOFF], cfg[E_TAU])
    tension = row[W_Y + Y_TENSION]
    row[W_ACC + A_SUM_EV] += abs(row[W_S + S_XBD] - v_bar)
    row[W_ACC + A_SUM_EZ] += abs(row[W_Y + Y_ZU] - p[P_H] - row[W_ZREF])
    row[W_ACC + A_N] += 1.0
    row[W_ACC + A_MIN_T] = min(row[W_ACC + A_MIN_T], tension)
    row[W_ACC + A_MAX_T] = max(row[W_ACC + A_MAX_T], tension)
    row[W_ACC + A_MIN_IMM] = min(row[W_ACC + A_MIN_IMM], row[W_Y + Y_VIM] / p[P_VOL])


@njit(cache=True, error_model="numpy")
def _fill_info(row: np.ndarray, cfg: np.ndarray, out: np.ndarray) -> None:
    m = row[W_M:W_M + N_MEAS]
    y = row[W_Y:W_Y + N_OUTPUTS]
    acc = row[W_ACC:W_ACC + N_ACC]
    out[O_T] = m[M_T]
    out[O_V] = m[M_V]
    out[O_VBAR] = m[M_VBAR]
    out[O_EV] = m[M_V] - m[M_VBAR]
    out[O_ZU] = m[M_ZU]
    out[O_EZ] = m[M_ZU] - m[M_ZU_REF]
    out[O_TENSION] = m[M_TENSION]
    out[O_IMM] = m[M_IMM]
    out[O_ALPHA] = m[M_AL]
    out[O_THETA] = m[M_TH]
    out[O_U1] = m[M_U1]
    out[O_U2] = m[M_U2]
    n = max(acc[A_N], 1.0)
    out[O_MEAN_EV] = 100.0 * acc[A_SUM_EV] / n
    out[O_MEAN_EZ] = 100.0 * acc[A_SUM_EZ] / n
    out[O_IMPULSE] = acc[A_ENERGY]
    out[O_MIN_T] = acc[A_MIN_T]
    out[O_MIN_IMM] = acc[A_MIN_IMM]
    out[O_N_SLACK] = acc[A_N_SLACK]
    out[O_N_HANG] = acc[A_N_HANG]
    out[O_N_FLY] = acc[A_N_FLY]
    out[O_N_UAV] = acc[A_N_UAV]
    # the cable's own force (zero while the elastic cable is slack; the tension if rigid), the
    # distance margin r - l (negative: slack by that much) and whether it is slack now
    out[O_CABLE_FORCE] = y[Y_AXIAL]
    out[O_CABLE_STRETCH] = y[Y_DIST] - cfg[E_P0 + P_L]
    out[O_CABLE_SLACK] = y[Y_AXIAL] <= 0.0
    out[O_GUARD] = acc[A_GUARDED]
    out[O_N_GUARD] = acc[A_N_GUARD]


@njit(cache=True, error_model="numpy")
def show_reference(ws: np.ndarray, obs: np.ndarray, cmd: np.ndarray, rows: np.ndarray,
                   cfg: np.ndarray, i_thrust: int, i_pitch: int) -> None:
    """The residual mode's reference commands ``cmd[j]`` (thrust in N, pitch in rad) for env
    ``rows[j]``: into its workspace row, which the next step adds the correction to, and,
    scaled as ``thrust_pitch`` actions are, into its observation entries ``i_thrust`` and
    ``i_pitch`` (``ref_action_0``, ``ref_action_1``)."""
    lo = cfg[E_U1_LO]
    hi = cfg[E_U1_HI]
    for j in range(rows.size):
        b = rows[j]
        ws[b, W_REF] = cmd[j, 0]
        ws[b, W_REF + 1] = cmd[j, 1]
        obs[b, i_thrust] = (cmd[j, 0] - lo) / (hi - lo) * 2.0 - 1.0
        obs[b, i_pitch] = cmd[j, 1] / cfg[E_PITCH_RANGE]


#: an episode's start besides its sea and setpoint (EnvModel.start_vector): the buoy's x (m)
#: and height above the surface (m), the cable's elevation (rad) and its rate (rad/s), the UAV
#: pitch (rad) and its rate (rad/s), the thrust lag's output (N), the current (m/s), the water
#: velocity the setpoint removes before its filter and adds back after it (m/s), 1 where the
#: filter starts at the buoy's velocity, and the UAV height reference above the mean level (m;
#: NaN: from the start, as Scenario.altitude_ref takes it)
(ST_XB, ST_HEIGHT, ST_AL, ST_ALD, ST_TH, ST_OM, ST_Y1, ST_CUR, ST_REMOVED, ST_ADDED,
 ST_FROM_BUOY, ST_ZREF) = range(12)
N_START = 12


@njit(cache=True, error_model="numpy")
def start_row(row: np.ndarray, waves: np.ndarray, cfg: np.ndarray, start: np.ndarray,
              times: np.ndarray, speeds: np.ndarray) -> None:
    """Write an episode's start into a workspace row whose sea ``waves`` is written: the
    state at t = 0, the setpoint's switch ``times`` (s) and ``speeds`` (m/s) as (time, jump)
    pairs (unused pairs switch at t = inf), the current and the height reference.

    The compiled form of ``Scenario.initial_buoy``, ``initial_state``, ``settle_cable``,
    ``Scenario.packed_setpoint`` and ``Scenario.altitude_ref`` through the same functions
    (:func:`uavbuoy_gym.plant.buoy_start`, :func:`uavbuoy_gym.plant.fill_initial_state`,
    :func:`uavbuoy_gym.setpoint.write_jumps`): an episode start in one call, where the Python
    path's dozen took 130 us of a training loop's ended step (8 envs, PPO).
    """
    p = cfg[E_P0:E_P0 + N_PLANT_PARAMS]
    cur = start[ST_CUR]
    h = p[P_H]
    al = start[ST_AL]
    zb, vx, vz = buoy_start(waves, cur, start[ST_XB], h, start[ST_HEIGHT])
    row[:] = 0.0
    s = row[W_S:W_S + N_STATE]
    fill_initial_state(s, start[ST_XB], zb, al, vx, vz, start[ST_ALD], start[ST_TH],
                       start[ST_OM], start[ST_Y1], p[P_L], p[P_DT], p[P_CABLE_ELASTIC] > 0.5)
    settle_cable(s, p, waves, cur)
    # pack_setpoint's filter start: at rest at the buoy's velocity, or at zero state
    lead = vx - start[ST_ADDED] if start[ST_FROM_BUOY] > 0.5 else 0.0
    pairs = row[W_SP:]
    pairs[0::2] = np.inf
    row[W_SPOFF] = write_jumps(times, speeds, start[ST_REMOVED], start[ST_ADDED], lead, pairs)
    row[W_CUR] = cur
    zref = start[ST_ZREF]
    # Scenario.altitude_ref: zu_bar = X0_b(2) + l sin(alpha_0), over the mean level
    row[W_ZREF] = (zb + p[P_L] * math.sin(al)) - h if np.isnan(zref) else zref


@njit(cache=True, error_model="numpy")
def reset_rows(ws: np.ndarray, cfg: np.ndarray, waves: np.ndarray, obs: np.ndarray,
               out: np.ndarray, mask: np.ndarray) -> None:
    """Initialise outputs, metrics and observations of the rows where ``mask`` is set.

    The caller has written each such row's state, current, height reference and setpoint.
    """
    p = cfg[E_P0:E_P0 + N_PLANT_PARAMS]
    for b in range(ws.shape[0]):
        if not mask[b]:
            continue
        row = ws[b]
        row[W_PS:W_PS + N_PITCH_STATE] = 0.0
        acc = row[W_ACC:W_ACC + N_ACC]
        acc[:] = 0.0
        acc[A_MIN_T] = np.inf
        acc[A_MAX_T] = -np.inf
        acc[A_MIN_IMM] = np.inf
        ex = row[W_EX:_W_EX_END]
        ex[X_ON] = 0.0  # the exact sea at an episode's start
        plant_outputs(row[W_S:W_S + N_STATE], p, waves[b], row[W_CUR], row[W_Y:W_Y + N_OUTPUTS],
                      True, ex)
        _accumulate(row, cfg, p)
        _observe(row, cfg, waves[b], obs[b])
        out[b, :] = 0.0
        _fill_info(row, cfg, out[b])


@njit(cache=True, error_model="numpy")
def _commands(row: np.ndarray, cfg: np.ndarray, action: np.ndarray) -> None:
    """Clip the action to [-1, 1] in place and map it to the physical commands in ``row``."""
    a0 = min(max(action[0], -1.0), 1.0)
    a1 = min(max(action[1], -1.0), 1.0)
    action[0] = a0
    action[1] = a1
    lo = cfg[E_U1_LO]
    hi = cfg[E_U1_HI]
    mode = cfg[E_MODE]
    if mode == MODE_RESIDUAL:
        lim = cfg[E_PITCH_RANGE]
        row[W_CMD] = min(max(row[W_REF] + cfg[E_RES_THRUST] * a0, lo), hi)
        row[W_CMD + 1] = min(max(row[W_REF + 1] + cfg[E_RES_PITCH] * a1, -lim), lim)
    else:
        row[W_CMD] = lo + (a0 + 1.0) * 0.5 * (hi - lo)
        rng = cfg[E_TORQUE_RANGE] if mode == MODE_THRUST_TORQUE else cfg[E_PITCH_RANGE]
        row[W_CMD + 1] = a1 * rng
    if cfg[E_GUARD_ON] > 0.5:
        changed = _guard(row, cfg)
        acc = row[W_ACC:W_ACC + N_ACC]
        acc[A_GUARDED] = changed
        acc[A_N_GUARD] += changed


@njit(cache=True, inline="always")
def _guard(row: np.ndarray, cfg: np.ndarray) -> float:
    """The tension guard on the row's thrust and pitch commands (``EnvConfig.tension_guard``):
    1.0 if it changed one, else 0.0.

    Below T_g at the UAV (the tension the observation shows) the pitch command is bounded from
    below by a floor linear in T, from -backward pitch at T_g to +forward pitch at T = 0: a UAV
    that keeps pitching back while the cable slackens runs onto the buoy (the irregular-sea
    failures of the residual agent and the FSVC). The thrust is bounded from below by what
    holds the UAV and the cable up at that pitch with an altitude correction,
    (W - k_z e_z - d_z zdot_u) / cos(theta), within the thrust range."""
    m = row[W_M:W_M + N_MEAS]
    t_g = cfg[E_GUARD_T]
    tension = m[M_TENSION]
    if not tension < t_g:
        return 0.0
    s = max(tension, 0.0) / t_g
    floor = -cfg[E_GUARD_BACK] * s + cfg[E_GUARD_FWD] * (1.0 - s)
    changed = 0.0
    if row[W_CMD + 1] < floor:
        row[W_CMD + 1] = floor
        changed = 1.0
    lift = (cfg[E_GUARD_W] - cfg[E_GUARD_KZ] * (m[M_ZU] - m[M_ZU_REF])
            - cfg[E_GUARD_DZ] * m[M_ZUD]) / math.cos(row[W_CMD + 1])
    lift = min(lift, cfg[E_U1_HI])
    if row[W_CMD] < lift:
        row[W_CMD] = lift
        changed = 1.0
    return changed


# rows of _step_block's own work arrays ahead of the plant's scratch: current, the two
# commands and seven tracks
_WORK_ROWS = 10


@njit(cache=True, inline="always")
def _torque_command(row: np.ndarray, cfg: np.ndarray, g: np.ndarray) -> float:
    # the torque command of a row (N m): its own in thrust_torque mode, else the pitch loop's
    s = row[W_S:W_S + N_STATE]
    if cfg[E_MODE] == MODE_THRUST_TORQUE:
        return row[W_CMD + 1]
    return pitch_loop(row[W_CMD + 1], s[S_TH], s[S_OM], s[S_K] == 0.0, g,
                      row[W_PS:W_PS + N_PITCH_STATE])


@njit(cache=True, inline="always")
def _sample(row: np.ndarray, cfg: np.ndarray, p: np.ndarray, waves: np.ndarray, top: float,
            worst_taut: float, worst_hang: float, worst_fly: float, worst_uav: float,
            u1_prev: float, u1_sum: float) -> tuple:
    """One physics sample of a row's control step: energy and running metrics, and the
    constraint margins' minima over the step (``p``: the plant's part of ``cfg``, sliced once
    per step by the caller; ``top``: :func:`_crest_top` of the row's sea ``waves``). Returns
    the updated ``(worst_taut, worst_hang, worst_fly, worst_uav, u1_prev, u1_sum)``; of
    ``worst_uav`` only the sign is the clearance margin's."""
    u1 = row[W_Y + Y_U1]
    row[W_ACC + A_ENERGY] += 0.5 * (u1_prev + u1) * p[P_DT]
    _accumulate(row, cfg, p)
    tension = row[W_Y + Y_TENSION]
    imm = row[W_Y + Y_VIM] / p[P_VOL]
    worst_taut = min(worst_taut, taut_cable_margin(tension, cfg[E_T_FLOOR]))
    if p[P_CABLE_ELASTIC] > 0.5:
        # the tension at the UAV stays positive on a slack cable (the cable's weight): its
        # own force is what tells slack
        worst_taut = min(worst_taut, row[W_Y + Y_AXIAL])
        # sin(alpha) from the end points: the substeps leave alpha to the step's end
        hang = hanging_margin_sine(
            tension, (row[W_Y + Y_ZU] - row[W_S + S_ZB]) / row[W_Y + Y_DIST], p)
    else:
        hang = hanging_margin(tension, row[W_S + S_AL], p)
    worst_hang = min(worst_hang, hang,
                     imm - cfg[E_HANG_IMM] if cfg[E_HANG_IMM] > 0.0 else np.inf)
    worst_fly = min(worst_fly, fly_over_margin(imm, cfg[E_IMM_FLOOR]))
    # the UAV's clearance from the surface beneath it, which the substeps leave out
    # (plant_outputs, angles=False): taken only where the highest crest, ``top`` (m), could
    # reach the UAV, since only its sign counts; above, the margin to the crest stands in
    zu = row[W_Y + Y_ZU]
    above = zu - top - cfg[E_CLEAR_FLOOR]
    if not above > 0.0:
        above = zu - surface_elevation(waves, row[W_Y + Y_XU], row[W_Y + Y_TIME],
                                       p[P_H]) - cfg[E_CLEAR_FLOOR]
    worst_uav = min(worst_uav, above)
    return worst_taut, worst_hang, worst_fly, worst_uav, u1, u1_sum + u1


@njit(cache=True, inline="always")
def _crest_top(waves: np.ndarray, p: np.ndarray) -> float:
    # the highest the surface can reach, H + sum |A| (m), a nanometre above for rounding:
    # :func:`_sample`'s bound on the surface under the UAV
    return p[P_H] + crest_height(waves, 1e-9)


@njit(cache=True, error_model="numpy")
def _step_row(row: np.ndarray, cfg: np.ndarray, waves: np.ndarray, action: np.ndarray,
              obs: np.ndarray, out: np.ndarray) -> None:
    """One control step of one row by the single-state plant step (the single env)."""
    _commands(row, cfg, action)
    p = cfg[E_P0:E_P0 + N_PLANT_PARAMS]
    g = cfg[E_G0:E_G0 + N_PITCH_GAINS]
    s = row[W_S:W_S + N_STATE]
    y = row[W_Y:W_Y + N_OUTPUTS]
    cur = row[W_CUR]
    wt = wh = wf = wu = np.inf
    u1_prev = y[Y_U1]
    u1_sum = 0.0
    failed = False
    top = _crest_top(waves, p)
    nsub = int(cfg[E_NSUB])
    ex = row[W_EX:_W_EX_END]
    start_expansion(ex, s, p, waves, nsub * p[P_DT])
    for _ in range(nsub):
        u2c = _torque_command(row, cfg, g)
        plant_advance(s, p, waves, cur, row[W_CMD], u2c, y, False, ex)
        plant_outputs(s, p, waves, cur, y, False, ex)
        if not (all_finite(s) and all_finite(y)):
            failed = True
            break
        wt, wh, wf, wu, u1_prev, u1_sum = _sample(row, cfg, p, waves, top, wt, wh, wf, wu,
                                                  u1_prev, u1_sum)
    finish_substeps(s, p, waves, y)
    _finish_row(row, cfg, waves, action, obs, out, failed, wt, wh, wf, wu, u1_sum)


@njit(cache=True, error_model="numpy")
def _step_any(ws: np.ndarray, cfg: np.ndarray, waves: np.ndarray, actions: np.ndarray,
              obs: np.ndarray, out: np.ndarray, mask: np.ndarray, work: np.ndarray,
              flags: np.ndarray, scratch: np.ndarray, stamp: float) -> None:
    # the widened plant step for blocks of the elastic cable wide enough for it, else row by
    # row; a block given no scratch (one of step_rows_parallel's) makes its own, only here
    # where it needs one; ``stamp``: the block's name for prepare_seas (0: none)
    if widens(cfg[E_P0:E_P0 + N_PLANT_PARAMS], ws.shape[0]):
        if scratch.shape[0] < scratch_size(waves.shape[1]):
            scratch = np.empty(scratch_size(waves.shape[1]))
            stamp = 0.0
        _step_block(ws, cfg, waves, actions, obs, out, mask, work, flags, scratch, stamp)
        return
    for b in range(ws.shape[0]):
        if mask[b]:
            _step_row(ws[b], cfg, waves[b], actions[b], obs[b], out[b])


@njit(cache=True, error_model="numpy")
def _step_block(ws: np.ndarray, cfg: np.ndarray, waves: np.ndarray, actions: np.ndarray,
                obs: np.ndarray, out: np.ndarray, mask: np.ndarray, work: np.ndarray,
                flags: np.ndarray, scratch: np.ndarray, stamp: float) -> None:
    """One control step of the rows of ``ws`` where ``mask`` is set (actions finite), with the
    widened plant step's ``scratch`` (:func:`uavbuoy_gym.plant_batch.scratch_size` floats),
    which holds the block ``stamp``'s seas from its last step unless they were forgotten
    since (:func:`uavbuoy_gym.plant_batch.prepare_seas`).

    The physics substeps go through :mod:`uavbuoy_gym.plant_batch`, all rows at a time, the
    sea at their stages from its expansion about the control step where the sea has enough
    components (:func:`uavbuoy_gym.plant_batch.expand_seas`, as :func:`_step_row` takes
    :func:`uavbuoy_gym.plant.start_expansion`); the
    pitch loop, the running metrics and the constraint margins are taken row by row between
    them (:func:`_torque_command`, :func:`_sample`, as in :func:`_step_row`). A row whose state
    stops being finite leaves the substep loop (numerical failure)."""
    nb = ws.shape[0]
    p = cfg[E_P0:E_P0 + N_PLANT_PARAMS]
    g = cfg[E_G0:E_G0 + N_PITCH_GAINS]
    S = ws[:, W_S:W_S + N_STATE]
    Y = ws[:, W_Y:W_Y + N_OUTPUTS]
    nsub = int(cfg[E_NSUB])
    # the work arrays, views of the caller's buffers (packed_offsets): currents, commands,
    # per-row tracks (worst taut, hanging, fly-over and UAV-clearance margins, previous
    # thrust, sum of the thrust samples, the crest top), and the active and failed flags
    cur = work[0:nb]
    u1c = work[nb:2 * nb]
    u2c = work[2 * nb:3 * nb]
    track = work[3 * nb:_WORK_ROWS * nb].reshape((7, nb))
    prepare_seas(waves, p, scratch, stamp)
    expand_seas(S, p, waves.shape[1], scratch, nsub * p[P_DT])
    active = flags[0:nb]
    failed = flags[nb:2 * nb]
    for b in range(nb):
        cur[b] = ws[b, W_CUR]
        active[b] = mask[b]
        failed[b] = False
        if mask[b]:
            _commands(ws[b], cfg, actions[b])
            track[0:4, b] = np.inf
            track[4, b] = Y[b, Y_U1]
            track[5, b] = 0.0
            track[6, b] = _crest_top(waves[b], p)
    for i in range(nsub):
        # the last substep takes what the others leave out (the angles and the surface under
        # each UAV, widened): finish_substeps, row by row, only for the rows that left the
        # loop before it
        last = i == nsub - 1
        for b in range(nb):
            if last and mask[b] and failed[b]:
                finish_substeps(S[b], p, waves[b], Y[b])
            if active[b]:
                u1c[b] = ws[b, W_CMD]
                u2c[b] = _torque_command(ws[b], cfg, g)
        advance_rows(S, Y, p, waves, cur, u1c, u2c, active, scratch, last)
        outputs_rows(S, Y, p, waves, cur, active, scratch, last)
        for b in range(nb):
            if not active[b]:
                continue
            # the state and the outputs, adjacent in the row, as one contiguous slice: rows
            # of S and Y are strided views to numba, whose loads the check gathered
            if not all_finite(ws[b, W_S:W_Y + N_OUTPUTS]):
                failed[b] = True
                active[b] = False
                continue
            (track[0, b], track[1, b], track[2, b], track[3, b], track[4, b],
             track[5, b]) = _sample(ws[b], cfg, p, waves[b], track[6, b], track[0, b],
                                    track[1, b], track[2, b], track[3, b], track[4, b],
                                    track[5, b])
    for b in range(nb):
        if mask[b]:
            _finish_row(ws[b], cfg, waves[b], actions[b], obs[b], out[b], failed[b],
                        track[0, b], track[1, b], track[2, b], track[3, b], track[5, b])


@njit(cache=True, error_model="numpy")
def _finish_row(row: np.ndarray, cfg: np.ndarray, waves: np.ndarray, action: np.ndarray,
                obs: np.ndarray, out: np.ndarray, failed: bool, worst_taut: float,
                worst_hang: float, worst_fly: float, worst_uav: float, u1_sum: float) -> None:
    # the end of a row's control step: constraints, reward, observation and info
    p = cfg[E_P0:E_P0 + N_PLANT_PARAMS]
    s = row[W_S:W_S + N_STATE]
    acc = row[W_ACC:W_ACC + N_ACC]
    dt = p[P_DT]
    nsub = int(cfg[E_NSUB])
    acc[A_STEPS] += 1.0
    out[:] = 0.0
    if failed:
        out[O_TERMINATED] = 1.0
        out[O_REASON] = R_NUMERIC
        out[O_REWARD] = -cfg[E_R_PENALTY]
        acc[A_RETURN] += out[O_REWARD]
        _fill_info(row, cfg, out)  # the measurements (and the observation) are the last finite ones
        return
    _observe(row, cfg, waves, obs)
    c_slack = worst_taut <= 0.0
    c_hang = worst_hang <= 0.0
    c_fly = worst_fly <= 0.0
    c_uav = worst_uav <= 0.0
    acc[A_N_SLACK] += c_slack
    acc[A_N_HANG] += c_hang
    acc[A_N_FLY] += c_fly
    acc[A_N_UAV] += c_uav
    out[O_COST_SLACK] = c_slack
    out[O_COST_HANG] = c_hang
    out[O_COST_FLY] = c_fly
    out[O_COST_UAV] = c_uav
    out[O_COST] = c_slack + c_hang + c_fly + c_uav
    reason = R_NONE
    if c_slack and cfg[E_TERM_SLACK] > 0.5:
        reason = R_SLACK
    if c_hang and cfg[E_TERM_HANG] > 0.5:
        reason = R_HANG
    if c_fly and cfg[E_TERM_FLY] > 0.5:
        reason = R_FLY
    if c_uav and cfg[E_TERM_UAV] > 0.5:
        reason = R_UAV

    # reward terms (documented in RewardWeights)
    m = row[W_M:W_M + N_MEAS]
    e_v = (m[M_V] - m[M_VBAR]) / cfg[E_RS_V]
    e_z = (m[M_ZU] - m[M_ZU_REF]) / cfg[E_RS_Z]
    r_v = cfg[E_RW_V] * exp(-e_v * e_v)
    r_z = cfg[E_RW_Z] * exp(-e_z * e_z)
    r_e = -cfg[E_RW_E] * (u1_sum / nsub) / (p[P_MU] * p[P_G])
    da0 = action[0] - acc[A_PREV0]
    da1 = action[1] - acc[A_PREV1]
    r_da = -cfg[E_RW_DA] * (da0 * da0 + da1 * da1)
    tb = max(0.0, 1.0 - worst_taut / cfg[E_R_TBAND])
    ib = max(0.0, 1.0 - worst_fly / cfg[E_R_IBAND])
    r_m = -cfg[E_RW_M] * (tb * tb + ib * ib)
    reward = r_v + r_z + r_e + r_da + r_m
    if reason != R_NONE:
        reward -= cfg[E_R_PENALTY]
        out[O_TERMINATED] = 1.0
    elif s[S_K] * dt >= cfg[E_DURATION] - 0.5 * dt:
        out[O_TRUNCATED] = 1.0
    out[O_REASON] = reason
    out[O_REWARD] = reward
    acc[A_RETURN] += reward
    out[O_R_V] = r_v
    out[O_R_Z] = r_z
    out[O_R_E] = r_e
    out[O_R_DA] = r_da
    out[O_R_M] = r_m
    acc[A_PREV0] = action[0]
    acc[A_PREV1] = action[1]
    # the previous action is part of the observation: refresh those two entries
    npv = int(cfg[E_NPREV])
    i = 3 + npv + 22
    obs[i] = action[0]
    obs[i + 1] = action[1]
    _fill_info(row, cfg, out)


@njit(cache=True, error_model="numpy")
def first_invalid_action(actions: np.ndarray, mask: np.ndarray) -> int:
    """Index of the first row of ``actions`` (among ``mask``) with a NaN or inf, or -1."""
    for b in range(actions.shape[0]):
        if not mask[b]:
            continue
        for v in actions[b]:
            if not math.isfinite(v):
                return b
    return -1


@njit(cache=True, error_model="numpy")
def _count_ended(out: np.ndarray, mask: np.ndarray) -> int:
    # rows of the mask whose episode the last step ended
    n = 0
    for b in range(out.shape[0]):
        if mask[b] and (out[b, O_TERMINATED] > 0.5 or out[b, O_TRUNCATED] > 0.5):
            n += 1
    return n


@njit(cache=True, error_model="numpy")
def step_rows(ws: np.ndarray, cfg: np.ndarray, waves: np.ndarray, actions: np.ndarray,
              obs: np.ndarray, out: np.ndarray, mask: np.ndarray, work: np.ndarray,
              flags: np.ndarray, scratch: np.ndarray) -> tuple[int, int]:
    """One control step of the rows where ``mask`` is set, under normalised ``actions``
    (B, 2), clipped in place; ``work, flags``: B _WORK_ROWS floats and 2 B flags to work in
    (in the envs' buffers, :func:`packed_offsets`). The rows go in blocks
    of :data:`uavbuoy_gym.plant_batch.BLOCK_WIDTH`, the widest the widened plant step takes,
    one after the other in ``scratch`` (:func:`uavbuoy_gym.plant_batch.scratch_size` floats).
    The caller keeps it: allocating its 150 KB for a 32-component sea at every step cost 9 us
    of a step that a training loop runs from cold caches.

    Returns ``(bad, ended)``: ``bad`` is -1, or, without stepping anything, the first row
    whose action is not finite; ``ended`` is how many of the stepped rows ended their episode
    (terminated or truncated), so that the callers test one integer, not two columns.
    """
    bad = first_invalid_action(actions, mask)
    if bad >= 0:
        return bad, 0
    n = ws.shape[0]
    for lo in range(0, n, BLOCK_WIDTH):
        hi = min(lo + BLOCK_WIDTH, n)
        # the block's stamp: its first row, which names it at every step
        _step_any(ws[lo:hi], cfg, waves[lo:hi], actions[lo:hi], obs[lo:hi], out[lo:hi],
                  mask[lo:hi], work[lo * _WORK_ROWS:hi * _WORK_ROWS], flags[2 * lo:2 * hi],
                  scratch, lo + 1.0)
    return -1, _count_ended(out, mask)


@njit(cache=True, error_model="numpy")
def packed_offsets(cfg: np.ndarray, n: int) -> tuple[int, int, int, int, int]:
    """Where the arrays of ``n`` envs start in their one float buffer (:func:`step_packed`,
    :func:`step_rows_packed`): the outputs (n x N_OUT) at 0, then the actions (n x 2), the
    observations, the workspace rows, the step's work buffer (:func:`step_rows`), the
    step's report (n floats, :func:`report_views`) and the seas (n x n_components x
    WAVE_COLUMNS), row after row. Returns the offsets of the actions, observations,
    workspace, work buffer and seas; the sizes follow from ``cfg`` (its observation scales,
    its setpoint segments)."""
    n_obs = cfg.shape[0] - (E_PV0 + int(cfg[E_NPREV]))
    o_obs = n * (N_OUT + 2)
    o_ws = o_obs + n * n_obs
    o_work = o_ws + n * (W_SP + 2 * int(cfg[E_NSEG]))
    return n * N_OUT, o_obs, o_ws, o_work, o_work + n * (_WORK_ROWS + 1)


def packed_size(cfg: np.ndarray, n: int, n_components: int) -> int:
    """Floats in the buffer of ``n`` envs whose seas have ``n_components``."""
    return packed_offsets(cfg, n)[4] + n * n_components * WAVE_COLUMNS


@njit(cache=True, inline="always")
def _report(buf: np.ndarray, cfg: np.ndarray, n: int) -> np.ndarray:
    # the report's n floats (the last before the seas) as 2 n float32
    o_sea = packed_offsets(cfg, n)[4]
    return buf[o_sea - n:o_sea].view(np.float32)


@njit(cache=True, inline="always")
def _write_report(buf: np.ndarray, cfg: np.ndarray, n: int, out: np.ndarray) -> None:
    # every row's reward and cost, as float32 (what SB3's VecEnv returns), into the report
    report = _report(buf, cfg, n)
    for b in range(n):
        report[b] = out[b, O_REWARD]
        report[n + b] = out[b, O_COST]


def report_views(buf: np.ndarray, cfg: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The last step's rewards and costs (``info["cost"]``) of the ``n`` envs in a buffer of
    :func:`step_rows_packed`, two contiguous float32 (n,) views the kernel writes after
    every step (of the rows it did not step, their last values): what an SB3 adapter
    returns costs one copy, where numpy's cast of the strided float64 column took 4 of the
    49 us a step of 2 envs took in PPO (ppo_residual.yaml, AMD EPYC)."""
    report = _report(np.frombuffer(buf, dtype=np.float64), cfg, n)
    return report[:n], report[n:]


def packed_views(buf: Any, cfg: np.ndarray, n: int) -> tuple[np.ndarray, ...]:
    """The arrays of ``n`` envs as views of their float64 buffer ``buf``
    (:func:`packed_offsets`), in the shapes the kernels take: outputs (n, N_OUT), actions
    (n, 2), observations (n, n_obs), workspace (n, width), work buffer (n _WORK_ROWS,),
    seas (n, n_components, WAVE_COLUMNS)."""
    return _unpack(np.frombuffer(buf, dtype=np.float64), cfg, n)


def borrowed(arr: np.ndarray) -> np.ndarray:
    """In compiled code, the array ``arr`` with no owner: its data, shape and strides without
    its reference to the memory's owner, so that the views taken of it count no references.
    For arrays the caller holds through the whole call; nothing made from them may outlive
    it. In Python (and under ``NUMBA_DISABLE_JIT``) ``arr`` itself.

    Numba counts a reference to the owner for every view an array gives (a row passed to a
    function that is not inlined), by an atomic increment and decrement: in the env step of
    8 envs these were 17-19 % of the samples (perf, ppo_residual.yaml's env, AMD EPYC), and
    the step took 45.5-46.0 us against 49.2-49.6 us with them (warm, one thread)."""
    return arr


@intrinsic
def _borrowed(typingctx: Any, arr: Any) -> Any:
    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        src = context.make_array(sig.args[0])(context, builder, args[0])
        dst = context.make_array(sig.return_type)(context, builder)
        context.populate_array(dst, data=src.data, shape=src.shape, strides=src.strides,
                               itemsize=src.itemsize, meminfo=None, parent=None)
        return dst._getvalue()

    return arr(arr), codegen


@overload(borrowed, inline="always")
def _borrowed_compiled(arr):  # unannotated, as numba compares it with the lambda
    if isinstance(arr, numba.types.Array):
        return lambda arr: _borrowed(arr)
    return None


@njit(cache=True, inline="always")
def _unpack(buf: np.ndarray, cfg: np.ndarray, n: int) -> tuple:
    # packed_views of a float64 buffer, for the kernels and (called from Python) the envs:
    # (out, actions, obs, ws, work, waves), views sharing the buffer's memory
    o_act, o_obs, o_ws, o_work, o_sea = packed_offsets(cfg, n)
    n_comp = (buf.shape[0] - o_sea) // (n * WAVE_COLUMNS)
    return (buf[:o_act].reshape((n, N_OUT)), buf[o_act:o_obs].reshape((n, 2)),
            buf[o_obs:o_ws].reshape((n, (o_ws - o_obs) // n)),
            buf[o_ws:o_work].reshape((n, (o_work - o_ws) // n)), buf[o_work:o_sea],
            buf[o_sea:].reshape((n, n_comp, WAVE_COLUMNS)))


@njit(cache=True, error_model="numpy")
def step_packed(buf: np.ndarray, cfg: np.ndarray) -> int:
    """One control step of the single env, its arrays packed in one buffer
    (:func:`packed_offsets`, n = 1), by the single-state plant step (which one row takes in
    :func:`step_rows` too): -1, without stepping, if the action is not finite; else 1 if
    the step ended the episode, 0 if not.

    Two arrays to unbox, not nine, and an int to box, not a tuple: an empty call cost 0.49 us
    with nine, 0.2 with two, at a step of 15 us."""
    out, actions, obs, ws, _, waves = _unpack(borrowed(buf), borrowed(cfg), 1)
    action = actions[0]
    if not all_finite(action):
        return -1
    _step_row(ws[0], cfg, waves[0], action, obs[0], out[0])
    return int(out[0, O_TERMINATED] > 0.5 or out[0, O_TRUNCATED] > 0.5)


@njit(cache=True, inline="always")
def _take_actions(actions: np.ndarray, src: np.ndarray) -> None:
    # the caller's float32 actions (n, 2) into the packed ones; an empty src: already there
    if src.shape[0] == actions.shape[0]:
        for b in range(actions.shape[0]):
            actions[b, 0] = src[b, 0]
            actions[b, 1] = src[b, 1]


@njit(cache=True, error_model="numpy")
def step_rows_packed(buf: np.ndarray, bools: np.ndarray, cfg: np.ndarray,
                     scratch: np.ndarray, src: np.ndarray) -> int:
    """:func:`step_rows` of n envs whose float arrays are packed in ``buf``
    (:func:`packed_offsets`) and whose mask and flags are ``bools`` (n then 2 n entries), in
    the widened plant step's ``scratch``: ``ended``, or ``-1 - bad`` if row ``bad``'s action
    is not finite (nothing stepped). ``src``: the actions as float32 (n, 2), copied into the
    buffer's first, or an empty float32 (0, 2) where the buffer holds them already. A step
    writes its rewards and costs into the buffer's report as well (:func:`report_views`).

    In a training loop the step runs from caches the learner's update has emptied, and there
    unboxing nine arrays was most of the kernel call's fixed cost; numpy's cast of SB3's
    float32 actions into the buffer took 5 us of a PPO step's 86 (ppo_residual.yaml,
    8 envs), more than this copy and one more array to unbox."""
    n = bools.shape[0] // 3
    buf, bools, cfg, scratch = borrowed(buf), borrowed(bools), borrowed(cfg), \
        borrowed(scratch)
    out, actions, obs, ws, work, waves = _unpack(buf, cfg, n)
    _take_actions(actions, src)
    bad, ended = step_rows(ws, cfg, waves, actions, obs, out, bools[:n], work, bools[n:],
                           scratch)
    if bad >= 0:
        return -1 - bad
    _write_report(buf, cfg, n, out)
    return ended


@njit(cache=True, error_model="numpy")
def step_rows_packed_parallel(buf: np.ndarray, bools: np.ndarray, cfg: np.ndarray,
                              nblocks: int, src: np.ndarray) -> int:
    """:func:`step_rows_packed` by :func:`step_rows_parallel`."""
    n = bools.shape[0] // 3
    buf, bools, cfg = borrowed(buf), borrowed(bools), borrowed(cfg)
    out, actions, obs, ws, work, waves = _unpack(buf, cfg, n)
    _take_actions(actions, src)
    bad, ended = step_rows_parallel(ws, cfg, waves, actions, obs, out, bools[:n], work,
                                    bools[n:], nblocks)
    if bad >= 0:
        return -1 - bad
    _write_report(buf, cfg, n, out)
    return ended


#: the type the vector env binds its step kernel's actions argument to: float32 (n, 2) in
#: any layout, read through its strides (read-only, unaligned: any such array). Its shape and
#: dtype the caller checks (uavbuoy_gym.envs.vector_env, _kernel_actions)
ACTIONS_TYPE = numba.types.Array(numba.types.float32, 2, "A", readonly=True, aligned=False)


def bind(kernel: Any, args: tuple) -> Callable[..., Any]:
    """``kernel``'s compiled code for arguments of exactly the types of ``args`` (arrays, or
    numba types such as :data:`ACTIONS_TYPE`), to be called without numba's type dispatch:
    what ``Dispatcher.compile`` returns for their signature (loaded from the cache or
    compiled), the function the dispatcher itself calls once it has typed the arguments.

    An env binds its step kernel once to its own arrays. In a training loop the learner's
    update leaves every cache cold, and there the dispatch of nine arguments took 3 us of
    the 9 us an empty call costs (PPO of configs/train/ppo_direct.yaml, 2 envs, AMD EPYC);
    warm, 1.3 against 0.8 us. The compiled code does not check what it is given: call it
    with arguments of those types only (the same arrays, another boolean mask). Under
    ``NUMBA_DISABLE_JIT`` this is ``kernel`` itself.
    """
    if not hasattr(kernel, "compile"):  # NUMBA_DISABLE_JIT: the Python function
        return kernel
    return kernel.compile(tuple(a if isinstance(a, numba.types.Type) else numba.typeof(a)
                                for a in args))


class BoundKernel:
    """Pickling for an env whose step kernel is bound to its buffers (:func:`bind`) and whose
    arrays are views of them (:func:`packed_views`): what ``_bind`` makes is left out of the
    pickle (pickle would copy a view, and compiled code does not pickle) and made again
    from the buffers when unpickled. A subclass names those attributes in ``_BOUND``."""

    _BOUND: tuple[str, ...] = ()

    def _bind(self) -> None:
        raise NotImplementedError

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for key in self._BOUND:
            del state[key]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind()


def parallel_blocks(n_rows: int, n_threads: int) -> int:
    """How many blocks :func:`step_rows_parallel` splits ``n_rows`` rows into: one per thread
    at least, and none wider than :data:`BLOCK_WIDTH`."""
    return max(min(n_threads, n_rows), -(-n_rows // BLOCK_WIDTH))


@njit(cache=True, parallel=True, error_model="numpy")
def step_rows_parallel(ws: np.ndarray, cfg: np.ndarray, waves: np.ndarray, actions: np.ndarray,
                       obs: np.ndarray, out: np.ndarray, mask: np.ndarray,
                       work: np.ndarray, flags: np.ndarray, nblocks: int) -> tuple[int, int]:
    """:func:`step_rows` with the rows cut into ``nblocks`` blocks spread over threads
    (:func:`parallel_blocks`), each widened block in a scratch array of its own."""
    bad = first_invalid_action(actions, mask)
    if bad >= 0:
        return bad, 0
    n = ws.shape[0]
    for i in prange(nblocks):
        lo = i * n // nblocks
        hi = (i + 1) * n // nblocks
        _step_any(ws[lo:hi], cfg, waves[lo:hi], actions[lo:hi], obs[lo:hi], out[lo:hi],
                  mask[lo:hi], work[lo * _WORK_ROWS:hi * _WORK_ROWS], flags[2 * lo:2 * hi],
                  np.empty(0), 0.0)
    return -1, _count_ended(out, mask)
