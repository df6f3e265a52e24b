"""The FSVC and the PID as reference policies for ``uavbuoy/UAVBuoy-v0``.

Each computes its action from the observation alone (the privileged entries it needs -- buoy
accelerations, water-relative velocity, immersion, current -- are part of the observation, see
:mod:`uavbuoy_gym.envs.observation`), implements Stable-Baselines3's
``predict(observation, state, episode_start, deterministic)`` for one observation or a batch,
and resets its controller state where ``episode_start`` is set, so
``stable_baselines3.common.evaluation.evaluate_policy`` runs it unchanged. The actions are
``thrust_pitch`` actions in float64 (the env takes them as they are, so nothing is rounded).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from numba import njit

from agents.controllers.fsvc import N_FSVC_STATE, FSVCGains, fsvc_law
from agents.controllers.pid import N_PID_STATE, PIDGains, pid_law
from uavbuoy_gym.envs.core import bind, borrowed, show_reference
from uavbuoy_gym.envs.observation import fill_measurements, measurement_columns
from uavbuoy_gym.envs.reference import commands_call
from uavbuoy_gym.measurements import N_MEAS
from uavbuoy_gym.params import PlantParams

__all__ = ["FSVCPolicy", "PIDPolicy", "ReferencePolicy"]


@njit(inline="always", error_model="numpy")
def _batch_law(law, obs, scales, columns, gains, states, out):
    # the measurements and the law of every row in one compiled call: the residual env asks
    # for its reference commands at every step. Inlined into the per-law functions below, so
    # that the law is a global there, never a dispatcher passed as an argument
    meas = np.zeros(N_MEAS)
    for b in range(obs.shape[0]):
        fill_measurements(obs[b], scales, columns, meas)
        law(meas, gains, states[b], out[b])


@njit(cache=False, error_model="numpy")  # a dispatcher argument: see uavbuoy_gym.simulation._run
def _law_rows(law, obs, scales, columns, gains, states, out):
    # for a law without a batch function of its own (ReferencePolicy.rows)
    _batch_law(law, obs, scales, columns, gains, states, out)


# numba's dispatch of a dispatcher argument from Python took about 7 us of a call (8 envs:
# 9.1 us for 1.6 us of work), and a compiled function that passes one on is not cached

@njit(cache=True, error_model="numpy")
def _fsvc_rows(obs, scales, columns, gains, states, out):
    _batch_law(fsvc_law, obs, scales, columns, gains, states, out)


@njit(cache=True, error_model="numpy")
def _pid_rows(obs, scales, columns, gains, states, out):
    _batch_law(pid_law, obs, scales, columns, gains, states, out)


@njit(inline="always", error_model="numpy")
def _batch_update(law, obs, scales, columns, gains, states, out, ws, env_rows, cfg, i_thrust,
                  i_pitch):
    # a residual env's reference update in one compiled call: the commands of every row,
    # then show_reference of them (ReferencePolicy.bind_update); the env's arrays borrowed
    # (their rows' views count no references)
    obs, states, out, ws = borrowed(obs), borrowed(states), borrowed(out), borrowed(ws)
    _batch_law(law, obs, scales, columns, gains, states, out)
    show_reference(ws, obs, out[:, :2], env_rows, cfg, i_thrust, i_pitch)


@njit(cache=True, error_model="numpy")
def _fsvc_update(obs, scales, columns, gains, states, out, ws, env_rows, cfg, i_thrust, i_pitch):
    _batch_update(fsvc_law, obs, scales, columns, gains, states, out, ws, env_rows, cfg,
                  i_thrust, i_pitch)


@njit(cache=True, error_model="numpy")
def _pid_update(obs, scales, columns, gains, states, out, ws, env_rows, cfg, i_thrust, i_pitch):
    _batch_update(pid_law, obs, scales, columns, gains, states, out, ws, env_rows, cfg,
                  i_thrust, i_pitch)


def _compiled_for(observation: np.ndarray, state: np.ndarray) -> bool:
    # the arrays the batch functions are bound to: contiguous float64, one row per env
    return (observation.ndim == 2 and observation.dtype == np.float64
            and observation.flags.c_contiguous and state.dtype == np.float64
            and state.flags.c_contiguous)


class ReferencePolicy:
    """A compiled control law acting on the env's observations."""

    law: ClassVar[Callable[..., None]]
    #: ``rows(obs, scales, columns, gains, states, out)``: the measurements and ``law`` of every
    #: row of a batch, compiled with ``law`` in it; None: ``law`` goes to a generic batch
    #: function as an argument, at a few microseconds more per call
    rows: ClassVar[Callable[..., None] | None] = None
    #: ``update(obs, scales, columns, gains, states, out, ws, env_rows, cfg, i_thrust,
    #: i_pitch)``: ``rows``, then :func:`uavbuoy_gym.envs.core.show_reference` of its
    #: commands, in one compiled function (:meth:`bind_update`); None: two calls
    update: ClassVar[Callable[..., None] | None] = None
    state_size: ClassVar[int]
    default_gains: ClassVar[Callable[[], Any]]

    def __init__(
        self,
        *,
        observation_index: dict[str, int],
        observation_scales: np.ndarray,
        plant: PlantParams,
        control_dt: float,
        thrust_range: tuple[float, float] = (0.0, 80.0),
        pitch_range: float = np.pi / 4,
        gains: Any = None,
    ) -> None:
        self.gains = gains if gains is not None else type(self).default_gains()
        self.control_dt = control_dt
        self._packed = self.gains.pack(plant, control_dt)
        self._index = dict(observation_index)
        self._scales = np.ascontiguousarray(observation_scales, dtype=np.float64)
        self._columns = measurement_columns(self._index)
        self._thrust_range = thrust_range
        self._pitch_range = pitch_range
        self._state: np.ndarray | None = None

    @classmethod
    def for_env(cls, env: Any, gains: Any = None) -> ReferencePolicy:
        """The policy for a ``UAVBuoy-v0`` env (its observation layout, plant, control step)."""
        u = env.unwrapped
        if u.config.action_mode == "thrust_torque":
            raise ValueError(f"{cls.__name__} commands thrust and pitch: it needs action_mode "
                             "'thrust_pitch' (or drives 'residual' from inside the env)")
        return cls(
            observation_index=u.observation_index,
            observation_scales=u.observation_scales,
            plant=u.scenario.plant,
            control_dt=u.control_dt,
            thrust_range=u.config.thrust_range,
            pitch_range=u.config.pitch_range,
            gains=gains,
        )

    def initial_state(self, n: int = 1) -> np.ndarray:
        """Controller states of ``n`` fresh episodes (integrators, filters, memories at zero)."""
        return np.zeros((n, self.state_size))

    def reset(self, n: int = 1) -> None:
        """Start new episodes for the internally kept state."""
        self._state = self.initial_state(n)

    def commands(self, observation: np.ndarray, state: np.ndarray) -> np.ndarray:
        """Physical commands ``(batch, 2)`` = (u_1c in N, theta_c in rad); updates ``state``."""
        obs = np.ascontiguousarray(np.atleast_2d(observation), dtype=np.float64)
        out = np.zeros((obs.shape[0], 8))
        if self.rows is None:
            _law_rows(type(self).law, obs, self._scales, self._columns, self._packed, state, out)
        else:
            self.rows(obs, self._scales, self._columns, self._packed, state, out)
        return out[:, :2]

    def bind_commands(self, observation: np.ndarray, state: np.ndarray
                      ) -> tuple[Callable[[], None], np.ndarray]:
        """:meth:`commands` of exactly these arrays as a call without arguments, for an env
        that asks at every step: ``(call, cmd)``, where ``call()`` writes the commands of
        ``observation`` ``(batch, n_obs)`` into ``cmd`` ``(batch, 2)`` and updates ``state``,
        reading both arrays as they are then (the caller changes them in place). The compiled
        batch function is bound to their types (:func:`uavbuoy_gym.envs.core.bind`: no type
        dispatch) and its output made once. In a PPO loop of 8 envs
        (configs/train/ppo_residual.yaml), where every call runs from cold caches, the env's
        reference update took 27-32 us through :meth:`commands` and the dispatch of
        :func:`~uavbuoy_gym.envs.core.show_reference`."""
        if self.rows is None or not _compiled_for(observation, state):
            return commands_call(self, observation, state)
        out = np.zeros((observation.shape[0], 8))
        args = (observation, self._scales, self._columns, self._packed, state, out)
        return functools.partial(bind(self.rows, args), *args), out[:, :2]

    def bind_update(self, ws: np.ndarray, observation: np.ndarray, state: np.ndarray,
                    rows: np.ndarray, cfg: np.ndarray, entries: tuple[int, int]
                    ) -> Callable[[], None] | None:
        """A residual env's reference update (:func:`uavbuoy_gym.envs.reference.bind_update`,
        same arguments) as one call of one compiled function, bound to these arrays: the
        commands of every row of ``observation``, then their
        :func:`~uavbuoy_gym.envs.core.show_reference` into ``ws`` and the observation; one
        compiled call where :meth:`bind_commands` and the show make two, each with its
        arguments to unbox from cold caches in a training loop. None where the arrays are
        not the contiguous float64 ones it is compiled for (or the law has no ``update``):
        the env then binds the two calls."""
        if self.update is None or not _compiled_for(observation, state):
            return None
        out = np.zeros((observation.shape[0], 8))
        args = (observation, self._scales, self._columns, self._packed, state, out, ws, rows,
                cfg, *entries)
        return functools.partial(bind(self.update, args), *args)

    def command(self, observation: np.ndarray) -> tuple[float, float]:
        """One env's command from its observation, with the internally kept state."""
        if self._state is None or self._state.shape[0] != 1:
            self.reset(1)
        u1c, theta_c = self.commands(observation, self._state)[0]
        return float(u1c), float(theta_c)

    def predict(
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """SB3's ``predict``: normalised ``thrust_pitch`` actions and the controller state.

        With ``state=None`` the policy keeps the state itself (call :meth:`reset` at episode
        starts, or pass ``episode_start``); a given ``state`` is copied, not modified.
        ``deterministic`` is accepted for the interface; the controllers are deterministic.
        """
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        obs2 = np.atleast_2d(obs)
        n = obs2.shape[0]
        if state is None:
            if self._state is None or self._state.shape[0] != n:
                self.reset(n)
            st = self._state
        else:
            st = np.array(state, dtype=np.float64, copy=True).reshape(n, self.state_size)
        if episode_start is not None:
            st[np.asarray(episode_start, dtype=bool).reshape(n)] = 0.0
        cmd = self.commands(obs2, st)
        lo, hi = self._thrust_range
        actions = np.empty_like(cmd)
        actions[:, 0] = (cmd[:, 0] - lo) / (hi - lo) * 2.0 - 1.0
        actions[:, 1] = cmd[:, 1] / self._pitch_range
        if state is None:
            self._state = st
        return (actions[0] if single else actions), st


class FSVCPolicy(ReferencePolicy):
    """The paper's FSVC: the authors' law with its altitude filter started at steady state by
    default (``FSVCGains.steady_start()``; ``gains=FSVCGains()`` for the authors' exact
    initialisation, ``FSVCGains.paper()`` for the paper's equations). Privileged inputs: buoy
    accelerations x_b'' and z_b'', the lumped current, and for the paper variant the
    water-relative velocity, immersion and buoy pitch."""

    law = fsvc_law
    rows = staticmethod(_fsvc_rows)
    update = staticmethod(_fsvc_update)
    state_size = N_FSVC_STATE
    default_gains = FSVCGains.steady_start


class PIDPolicy(ReferencePolicy):
    """The Cartesian PID baseline. Inputs: UAV velocity (backward difference), altitude and
    its reference, V-bar, UAV pitch."""

    law = pid_law
    rows = staticmethod(_pid_rows)
    update = staticmethod(_pid_update)
    state_size = N_PID_STATE
    default_gains = PIDGains
