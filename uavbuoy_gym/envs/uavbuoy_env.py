"""``uavbuoy/UAVBuoy-v0``: a quadrotor tows a floating buoy through a cable over the sea."""

from __future__ import annotations

from array import array
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from uavbuoy_gym.envs import core
from uavbuoy_gym.envs.config import make_config
from uavbuoy_gym.envs.core import INFO_KEYS, O_REASON, O_REWARD, O_TERMINATED, O_TRUNCATED
from uavbuoy_gym.envs.model import EnvModel
from uavbuoy_gym.envs.reference import bind_update, load_reference_policy
from uavbuoy_gym.layout import (
    N_OUTPUTS,
    N_STATE,
    S_AL,
    S_TH,
    S_XB,
    S_ZB,
    Y_AXIAL,
    Y_DIST,
    Y_TIME,
)
from uavbuoy_gym.measurements import M_TENSION, M_THB, M_U1, M_V, M_VBAR

__all__ = ["UAVBuoyEnv"]

#: where the action lies in the env's buffer: after its outputs row (core.packed_offsets)
_O_ACT = core.N_OUT
# a step's info starts as a copy of this, whose values are then written over: a dict made
# at its full size costs less than one that grows key by key (0.5 of 3.2 us on the AMD EPYC)
_INFO_TEMPLATE = dict.fromkeys((*core.INFO_KEYS, "termination_reason"))
#: the single env's one row, for the kernels that take a list of rows
_ROW0 = np.zeros(1, dtype=np.int64)


class UAVBuoyEnv(core.BoundKernel, gym.Env):
    """
    ## Description

    A quadrotor UAV tows a floating buoy across the sea through a 7 m cable, in the vertical
    plane (Kourani & Daher, "A Tethered Quadrotor UAV-Buoy System for Marine Locomotion",
    ICRA 2021). The buoy must track a filtered surge-velocity setpoint while the UAV holds its
    altitude, the cable stays taut, the buoy is not lifted out of the water by the cable
    (hanging) and does not jump over a wave (fly-over). Waves are linear deep-water components
    with Stokes drift and currents. The physics runs at its own step (2 ms) with several
    substeps per control step; the paper's inner pitch loop runs inside the env at the physics
    rate in the default action mode. The cable is elastic and can go slack (`cable="elastic"`,
    the `default` profile's: a tension-only spring-damper, the UAV a free body while slack) or
    rigid as in the paper (`cable="rigid"`, the `icra2021` profile's).

    ## Action Space

    `Box(-1, 1, (2,), float32)`; out-of-range values are clipped, NaN or inf raise `ValueError`.

    | mode | a[0] | a[1] |
    |---|---|---|
    | `thrust_pitch` | thrust command -> `thrust_range` (0..80 N) | pitch -> +-`pitch_range` |
    | `thrust_torque` | thrust command as above | torque -> +-`torque_range` (0.8 N m) |
    | `residual` | + `residual_thrust_range` (5 N) | + `residual_pitch_range` (0.1 rad) |

    `thrust_pitch` (default) maps a[1] to a pitch command (+-pi/4 rad) that the paper's pitch
    loop tracks inside the env; in `residual` mode the action is a correction added to the
    reference policy's (the FSVC's) thrust and pitch commands.

    ## Observation Space

    `Box(-clip, clip, (n,), float64)` with `clip = observation_clip` (50). Entry = physical
    value / fixed scale; `env.unwrapped.observation_index` maps names to indices and
    `env.unwrapped.observation_table()` lists name, unit, scale and meaning. With the default
    preview (0.5, 1, 2 s) there are 30 entries (32 in `residual` mode): tracking error e_V,
    V-bar and its rate, V-bar preview, alpha and rate, UAV pitch and rate, altitude error and
    reference, buoy heave state and accelerations, water-relative velocity, immersion ratio,
    tension, current, UAV velocity, buoy pitch, wave elevation, UAV clearance, applied thrust
    and torque, previous action (and the reference policy's action in residual mode), and with
    `observe_cable=True` the cable's own force and r - l (32 / 34 entries).

    ## Rewards

    Per control step: `w_V exp(-(e_V/s_V)^2) + w_z exp(-(e_z/s_z)^2) - w_E u1/(m_u g)
    - w_da |a - a_prev|^2 - w_m (b_T^2 + b_V^2)`, with `b_T = max(0, 1 - margin_T/band_T)` the
    taut-cable margin's intrusion into a band above the floor and `b_V` the same for the
    immersion ratio; `- termination_penalty` once when a constraint ends the episode. Weights in
    `reward` (`RewardWeights`): 1.0, 0.25 m/s, 0.5, 0.5 m, 0.05, 0.1, 0.5, 5 N, 0.1, 100.

    ## Starting State

    The scenario's (the authors' initial conditions, spec section 8): the buoy at rest relative
    to the water at its design immersion, the cable at 45 deg, the UAV at the authors' trim
    pitch. Wave phases are drawn uniformly in [-pi, pi) from the env's `np_random` (unless
    `random_phases=False`), the setpoint is the scenario's or a random piecewise profile
    (`setpoint="random"`). `reset(options={"phases": [...], "setpoint": {"times": [...],
    "speeds": [...]}})` replays given ones; `info["sea_phases"]`, `info["setpoint_times"]` and
    `info["setpoint_speeds"]` report what was drawn.

    ## Episode End

    Termination (`terminated=True`, `info["termination_reason"]`), each switchable in
    `termination`: `slack_cable` (T <= `tension_floor`, 0 N, or the elastic cable's own force
    is zero), `buoy_hanging` (T >= (m_b + m_c) g /
    sin(alpha), eq. 6), `fly_over` (V_im / V_b <= `immersion_floor`, eq. 7), `uav_water_contact`
    (UAV below the surface), `numerical_failure` (a non-finite state; always). Constraints are
    checked at every physics substep. Truncation: only the time limit, `episode_duration`
    (60 s, 3000 steps at 50 Hz). `info["cost"]` is the number of constraints violated during the
    step (Safety-Gymnasium convention), with `info["cost_<reason>"]` per constraint.
    `info["is_success"]` (at the episode end): no violation and mean |e_V| below
    `success_max_velocity_error`. Every step `info` also has the cable's own force
    `cable_force` (N, zero when slack), `cable_stretch` (r - l, m; negative when slack) and
    `cable_slack` (1.0 or 0.0); with `terminate_on_slack=False` a slack cable is a cost, not an
    end.

    ## Safety layer

    `tension_guard={"enabled": True, ...}` (off by default; `thrust_pitch` and `residual`
    modes) bounds the applied commands from below while the tension at the UAV is below
    `tension` (5 N): the pitch by a floor linear in T from -`backward_pitch` (0.2 rad) at the
    threshold to +`forward_pitch` (0.2 rad) at T = 0, the thrust by what holds the UAV and the
    cable up at that pitch, ((m_u + m_c) g - k_z e_z - d_z zdot_u) / cos(theta).
    `info["guard_active"]` (1.0 or 0.0) and `info["n_guard_steps"]` say when it acted. The
    action the agent sent stays what the observation and the action-rate reward see.

    ## Arguments

    Every field of `uavbuoy_gym.envs.config.EnvConfig` is a keyword of `gymnasium.make`, and
    `config="file.yaml"` reads them from a file first. Main ones: `scenario` (a name in
    `configs/scenarios` or a YAML path; default `icra2021_c2`), `profile` (`default` or
    `icra2021`), `cable` (`rigid` or `elastic`; default the profile's), `control_frequency`
    (50 Hz), `episode_duration` (60 s), `action_mode`, `setpoint`, `random_phases`, `reward`,
    `termination`, `tension_guard`, `render_mode`. When changing `episode_duration` or
    `control_frequency`, pass the matching `max_episode_steps` to `gymnasium.make` (or -1): the
    registered one is 3000.

    ## Version History

    * v0: initial release. The `default` profile's cable became the elastic, slack-capable one
      before the first tagged release; `cable="rigid"` gives the earlier dynamics.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array", "human"], "render_fps": 50}
    _BOUND = ("_buf_view", "_out", "_act", "_obs", "_ws", "_waves", "_obs_row", "_kernel",
              "_ref_update")

    def __init__(self, config: str | None = None, render_mode: str | None = None,
                 **kwargs: Any) -> None:
        cfg = make_config(config, render_mode=render_mode, **kwargs)
        model = EnvModel(cfg)
        model.expose(self)
        self.render_mode = cfg.render_mode
        self.observation_space = model.observation_space
        self.action_space = model.action_space
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.control_dt)}
        self._cfg_vec = model.cfg_vec
        # the one row's outputs, action, observation, workspace and sea in one buffer
        # (core.step_packed), which _bind views as the arrays the batched kernels take; an
        # array.array, so that iterating it gives the info dict its Python floats without
        # the list that tolist() makes (0.3 of a 15 us step)
        self._buf = array("d", bytes(8 * core.packed_size(self._cfg_vec, 1,
                                                          self.scenario.n_components)))
        self._mask = np.ones(1, dtype=np.bool_)
        self._reference = None
        if self.residual:
            # the reference's state is the env's, as the vector env keeps its envs' states
            self._reference = load_reference_policy(cfg.residual_reference, self)
            self._ref_state = self._reference.initial_state(1)
            self._reference_entries = (self.observation_index["ref_action_0"],
                                       self.observation_index["ref_action_1"])
        self._bind()
        self._renderer = None
        self._needs_reset = True
        # whether a step that does not end the episode takes the usual path: no reference
        # policy's command to fetch, no window to draw
        self._plain = self._reference is None and self.render_mode != "human"

    def observation_table(self) -> list[tuple[str, str, float, str]]:
        """(name, unit, scale, description) of each observation entry."""
        return self.model.observation_table()

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        sc = self.model.episode_scenario(self.np_random, options or {})
        self._episode = sc
        self.model.write_row(self._ws[0], self._waves[0], sc)
        core.reset_rows(self._ws, self._cfg_vec, self._waves, self._obs, self._out, self._mask)
        self._needs_reset = False
        self._last_obs = self._obs[0].copy()
        if self._reference is not None:
            self._ref_state[:] = 0.0
            self._update_reference()
        info = self._info(self._buf)
        info.update(self.model.episode_info(sc))
        if self.render_mode == "human":
            self.render()
        # _last_obs is a fresh array every step: it goes to the caller without another copy
        return self._last_obs, info

    def _update_reference(self) -> None:
        """Reference command for the next step, shown to the agent in the observation."""
        self._ref_update()
        self._last_obs = self._obs[0].copy()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise RuntimeError("call reset() before step() (and after an episode ended)")
        try:
            # an array of two: its numbers straight into the buffer (80 ns against numpy's
            # 250 for the assignment below, which takes anything else)
            self._buf[_O_ACT], self._buf[_O_ACT + 1] = action.tolist()
        except (AttributeError, TypeError, ValueError):
            # anything else of shape (2,); numpy's assignment alone would broadcast one number
            try:
                if np.shape(action) != (2,):
                    raise ValueError
                self._act[0] = action
            except (ValueError, TypeError):
                raise ValueError(f"action must be 2 numbers, got {action!r}") from None
        ended = self._kernel(self._buf_view, self._cfg_vec)
        if ended < 0:
            raise ValueError(f"action contains NaN or inf: {np.asarray(action).tolist()}")
        values = self._buf  # Python floats when read, cheaper than numpy's items
        info = _INFO_TEMPLATE.copy()
        # the row's info block comes first: zip stops at the keys' end
        info.update(zip(INFO_KEYS, values))  # noqa: B905
        if ended or not self._plain:
            return self._step_end(values, info)
        # the usual step (the episode goes on, no reference policy, no window) in the fewest
        # operations: every one is a measurable part of the step
        self._last_obs = obs = self._obs_row.copy()
        return obs, values[O_REWARD], False, False, info

    def _step_end(self, values: array, info: dict[str, Any]) -> tuple[
            np.ndarray, float, bool, bool, dict[str, Any]]:
        # the rest of a step that ends the episode, takes the reference policy's next command
        # or shows a frame
        terminated = values[O_TERMINATED] > 0.5
        truncated = values[O_TRUNCATED] > 0.5
        if values[O_REASON] == core.R_NUMERIC:
            self._obs[0] = self._last_obs
            self._last_obs = self._last_obs.copy()
        elif self._reference is not None and not (terminated or truncated):
            self._update_reference()
        else:
            self._last_obs = self._obs_row.copy()
        if terminated or truncated:
            self._needs_reset = True
            self._episode_end(info, terminated, values)
        if self.render_mode == "human":
            self.render()
        return self._last_obs, values[O_REWARD], terminated, truncated, info

    def _info(self, values: array) -> dict[str, Any]:
        # values: the step's outputs row
        info = _INFO_TEMPLATE.copy()
        info.update(zip(INFO_KEYS, values))  # noqa: B905
        return info

    def _episode_end(self, info: dict[str, Any], terminated: bool, values: array) -> None:
        # what a step that ends the episode adds to its info
        if terminated:
            info["termination_reason"] = core.REASONS[int(values[O_REASON])]
        info["is_success"] = bool(core.episode_success(
            self._out, np.array([terminated]), self.config.success_max_velocity_error)[0])

    # --- rendering -----------------------------------------------------------------------
    def render_state(self) -> Any:
        """The quantities a frame shows (for :mod:`uavbuoy_gym.envs.rendering`)."""
        from uavbuoy_gym.envs.rendering import RenderState

        row = self._ws[0]
        s = row[core.W_S:core.W_S + N_STATE]
        m = row[core.W_M:]
        y = row[core.W_Y:core.W_Y + N_OUTPUTS]
        plant = self.scenario.plant
        return RenderState(
            t=float(row[core.W_Y + Y_TIME]), x_b=float(s[S_XB]), z_b=float(s[S_ZB]),
            alpha=float(s[S_AL]), theta_u=float(s[S_TH]), thrust=float(m[M_U1]),
            tension=float(m[M_TENSION]), cable_length=plant.cable.length,
            buoy_length=plant.buoy.length, buoy_height=plant.buoy.height,
            buoy_pitch=float(m[M_THB]), waves=self._waves[0], mean_level=plant.water.mean_level,
            v_buoy=float(m[M_V]), v_ref=float(m[M_VBAR]),
            cable_slack=bool(y[Y_AXIAL] <= 0.0), distance=float(y[Y_DIST]),
        )

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        from uavbuoy_gym.envs.rendering import HumanWindow, Renderer

        if self._renderer is None:
            self._renderer = Renderer()
            self._window = HumanWindow() if self.render_mode == "human" else None
        frame = self._renderer.render(self.render_state())
        if self.render_mode == "human":
            self._window.show(frame, self.metadata["render_fps"])
            return None
        return frame

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            if getattr(self, "_window", None) is not None:
                self._window.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        state["_renderer"] = None
        state.pop("_window", None)
        return state

    def _bind(self) -> None:
        # what is made again when unpickled (_BOUND: pickle would copy a view): the arrays
        # as views of the buffer; the step kernel bound to its arguments' types (core.bind:
        # numba's dispatch was a measurable part of a 17 us step)
        self._buf_view = np.frombuffer(self._buf, dtype=np.float64)
        (self._out, self._act, self._obs, self._ws, _,
         self._waves) = core.packed_views(self._buf, self._cfg_vec, 1)
        self._obs_row = self._obs[0]
        self._kernel = core.bind(core.step_packed, (self._buf_view, self._cfg_vec))
        # the reference update, bound to these arrays (reference.bind_update)
        self._ref_update = None if self._reference is None else bind_update(
            self._reference, self._ws, self._obs, self._ref_state, _ROW0, self._cfg_vec,
            self._reference_entries)
