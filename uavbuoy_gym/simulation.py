"""Compiled closed-loop runs: the plant, an outer-loop control law and the pitch loop, all at
the physics step, in the per-step order of the authors' model (spec section 1).

The control law is any compiled function ``law(meas, gains, state, out)`` that writes the
thrust command ``out[0]`` (N) and the pitch command ``out[1]`` (rad), and diagnostics after
them; ``agents.controllers`` provides the FSVC and the PID in that form. This module does not
know which law it runs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from uavbuoy_gym.attitude import N_PITCH_STATE, PitchLoopGains, pitch_loop
from uavbuoy_gym.layout import (
    N_OUTPUTS,
    N_STATE,
    S_AL,
    S_ALD,
    S_OM,
    S_TH,
    S_XB,
    S_XBD,
    S_ZB,
    S_ZBD,
    Y_ALDD,
    Y_AXIAL,
    Y_DIST,
    Y_DISTD,
    Y_TENSION,
    Y_THB,
    Y_THW,
    Y_TIME,
    Y_U1,
    Y_U2,
    Y_VIM,
    Y_VWX,
    Y_VWZ,
    Y_XBDD,
    Y_XU,
    Y_ZBDD,
    Y_ZETA,
    Y_ZETA_U,
    Y_ZU,
)
from uavbuoy_gym.measurements import N_MEAS, measure
from uavbuoy_gym.plant import initial_state, plant_advance, plant_outputs, settle_cable
from uavbuoy_gym.scenario import Scenario
from uavbuoy_gym.sea_expansion import EXPANSION_SIZE
from uavbuoy_gym.setpoint import setpoint_rate, setpoint_value

__all__ = ["Trace", "simulate"]

N_LAW_OUT = 8
# log row: state, plant outputs, law outputs, u_2c, V-bar
LOG_U2C = N_STATE + N_OUTPUTS + N_LAW_OUT
LOG_VBAR = LOG_U2C + 1
N_LOG = LOG_VBAR + 1


# not cached: numba's cache index keeps weak references to dispatcher arguments (the law) and
# fails to save once they are collected
@njit(cache=False, error_model="numpy")
def _run(law, gains, cstate, s, p, waves, current, sp, sp_offset, sp_tau, zu_ref,
         pitch_gains, n_steps, log):
    y = np.zeros(N_OUTPUTS)
    m = np.zeros(N_MEAS)
    out = np.zeros(N_LAW_OUT)
    ps = np.zeros(N_PITCH_STATE)
    # the exact sea at every stage: the runner steps one physics step at a time (its law acts
    # at each), and its traces are the model's reference
    ex = np.zeros(EXPANSION_SIZE)
    for k in range(n_steps + 1):
        plant_outputs(s, p, waves, current, y, True, ex)
        t = y[Y_TIME]
        v_bar = setpoint_value(t, sp, sp_offset, sp_tau)
        measure(s, y, p, current, v_bar, setpoint_rate(t, sp, sp_tau), zu_ref, m)
        law(m, gains, cstate, out)
        u2c = pitch_loop(out[1], s[S_TH], s[S_OM], k == 0, pitch_gains, ps)
        row = log[k]
        row[:N_STATE] = s
        row[N_STATE:N_STATE + N_OUTPUTS] = y
        row[N_STATE + N_OUTPUTS:LOG_U2C] = out
        row[LOG_U2C] = u2c
        row[LOG_VBAR] = v_bar
        if k < n_steps:
            plant_advance(s, p, waves, current, out[0], u2c, y, True, ex)


@dataclass(frozen=True)
class Trace:
    """Time series of one run at every physics step; ``columns`` maps a signal name to its
    array (SI units, angles in rad, heights absolute as in the spec)."""

    columns: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def names(self) -> list[str]:
        """Signal names, in column order."""
        return list(self.columns)


def _trace_from_log(log: np.ndarray, sc: Scenario, law_outputs: tuple[str, ...]) -> Trace:
    o = N_STATE
    h = sc.plant.water.mean_level
    cols = {
        "t": log[:, o + Y_TIME],
        "x_b": log[:, S_XB],
        "z_b": log[:, S_ZB],
        "xdot_b": log[:, S_XBD],
        "zdot_b": log[:, S_ZBD],
        "alpha": log[:, S_AL],
        "alpha_dot": log[:, S_ALD],
        "theta_u": log[:, S_TH],
        "omega_u": log[:, S_OM],
        "x_u": log[:, o + Y_XU],
        "z_u": log[:, o + Y_ZU],
        "u1_cmd": log[:, o + N_OUTPUTS],
        "theta_cmd": log[:, o + N_OUTPUTS + 1],
        "u2_cmd": log[:, LOG_U2C],
        "u1": log[:, o + Y_U1],
        "u2": log[:, o + Y_U2],
        "tension": log[:, o + Y_TENSION],
        "cable_force": log[:, o + Y_AXIAL],
        "r": log[:, o + Y_DIST],
        "r_dot": log[:, o + Y_DISTD],
        "V_bar": log[:, LOG_VBAR],
        "V_im": log[:, o + Y_VIM],
        "immersion_ratio": log[:, o + Y_VIM] / sc.plant.buoy.volume,
        "xddot_b": log[:, o + Y_XBDD],
        "zddot_b": log[:, o + Y_ZBDD],
        "alpha_ddot": log[:, o + Y_ALDD],
        "zeta": log[:, o + Y_ZETA],
        "V_w_x": log[:, o + Y_VWX],
        "V_w_z": log[:, o + Y_VWZ],
        "theta_w": log[:, o + Y_THW],
        "theta_b": log[:, o + Y_THB],
        "uav_clearance": log[:, o + Y_ZU] - log[:, o + Y_ZETA_U],
        "z_u_ref": np.full(len(log), sc.altitude_ref() + h),
    }
    for i, name in enumerate(law_outputs, start=2):
        cols[name] = log[:, o + N_OUTPUTS + i]
    return Trace(cols)


def simulate(
    scenario: Scenario,
    law: Callable[..., None],
    gains: np.ndarray,
    law_state: np.ndarray,
    law_outputs: tuple[str, ...] = (),
    pitch: PitchLoopGains | None = None,
    duration: float | None = None,
    seed: int = 0,
) -> Trace:
    """Run ``scenario`` in closed loop with a compiled outer-loop ``law`` at the physics step.

    Args:
        scenario: the case (plant, sea, setpoint, initial conditions).
        law: compiled ``law(meas, gains, state, out)``.
        gains: its packed gains; ``law_state``: its initial state (copied, not modified).
        law_outputs: names for the diagnostics the law writes in ``out[2:]``.
        pitch: inner pitch-loop gains (default: the authors').
        duration: override of the scenario's duration (s).
        seed: draws the components of an irregular sea.
    """
    scenario = scenario.realize(np.random.default_rng(seed))
    p = scenario.plant
    dt = p.options.dt
    n_steps = scenario.n_steps if duration is None else round(duration / dt)
    q0, qd0 = scenario.initial_buoy()
    theta0, thrust0 = scenario.initial_pitch_and_thrust()
    s = initial_state(p, q0, qd0, theta0, scenario.initial.omega_u, thrust0)
    sp, sp_offset, sp_tau = scenario.packed_setpoint()
    pitch_gains = (pitch or PitchLoopGains()).pack(p.uav.inertia, dt)
    log = np.zeros((n_steps + 1, N_LOG))
    packed, waves = scenario.packed_plant(), scenario.packed_sea()
    settle_cable(s, packed, waves, scenario.sea.current)
    _run(law, gains, law_state.copy(), s, packed, waves, scenario.sea.current, sp, sp_offset,
         sp_tau, scenario.altitude_ref(), pitch_gains, n_steps, log)
    return _trace_from_log(log, scenario, law_outputs)
