"""``UAVBuoyVectorEnv``: N copies of ``UAVBuoy-v0`` advanced together in one compiled call.

It runs the same kernels as the single env (:mod:`uavbuoy_gym.envs.core`) on an (N, ...)
workspace, with per-env wave phases and setpoints drawn from per-env generators, so that env i
seeded with ``seed + i`` gives exactly what a single env seeded with ``seed + i`` gives, across
resets. Autoreset follows Gymnasium 1.x's ``NEXT_STEP`` mode: the step after an episode ends
resets that env (its action is ignored, reward 0, not terminated). Infos are dicts of arrays
with ``_key`` masks, as ``SyncVectorEnv`` builds them.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from uavbuoy_gym.envs import core
from uavbuoy_gym.envs.config import make_config
from uavbuoy_gym.envs.model import EnvModel
from uavbuoy_gym.envs.reference import bind_update, load_reference_policy
from uavbuoy_gym.plant_batch import forget_seas, scratch_size
from uavbuoy_gym.scenario import ConfigError

__all__ = ["UAVBuoyVectorEnv"]

#: from this many envs on, the kernel spreads blocks of envs over numba's threads (measured on
#: 2 cores, us per env-step with threads against serial: N = 2 12.2 against 16.2, N = 4 7.9
#: against 12.6, N = 8 6.1 against 8.0); NUMBA_NUM_THREADS=1 keeps it serial, e.g. for one
#: training per core
PARALLEL_THRESHOLD = 2


#: the column of each info key in the kernel's outputs
_INFO_COLUMN = {key: core.O_COST + i for i, key in enumerate(core.INFO_KEYS)}
#: the "_key" entries of the infos (Gymnasium's dict-of-arrays convention)
_MASK_KEYS = tuple(f"_{key}" for key in core.INFO_KEYS)
# the actions' dtype the kernel copies itself (a builtin dtype is one object)
_FLOAT32 = np.dtype(np.float32)


class UAVBuoyVectorEnv(core.BoundKernel, VectorEnv):
    """``num_envs`` UAV-buoy envs in one batched kernel (see the module docstring).

    Takes the options of ``UAVBuoy-v0`` (keywords or ``config=`` file); ``threads=None``
    chooses serial or multithreaded stepping by ``num_envs``, ``True``/``False`` forces it.
    ``max_episode_steps`` (what ``gymnasium.make_vec`` passes from the registration) sets the
    episode length in control steps when it differs from ``episode_duration``'s.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}  # noqa: RUF012
    _BOUND = ("_out", "_act", "_obs", "_ws", "_waves", "_mask", "outputs", "costs",
              "_rewards32", "_step_all", "_no_actions", "_kernel", "_ref_update")

    def __init__(self, num_envs: int, config: str | None = None, render_mode: str | None = None,
                 threads: bool | None = None, max_episode_steps: int | None = None,
                 **kwargs: Any) -> None:
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ConfigError(f"num_envs: must be a positive integer, got {num_envs!r}")
        if render_mode is not None:
            raise ConfigError("render_mode: the vector env does not render; use the single env")
        cfg = make_config(config, **kwargs)
        model = EnvModel(cfg)
        if max_episode_steps is not None and max_episode_steps != model.max_steps:
            if max_episode_steps < 1:
                raise ConfigError(f"max_episode_steps: must be positive, got {max_episode_steps}")
            cfg = make_config(config, **{**kwargs,
                                          "episode_duration": max_episode_steps * model.control_dt})
            model = EnvModel(cfg)
        model.expose(self)
        self.num_envs = num_envs
        self.render_mode = None
        self.single_observation_space = model.observation_space
        self.single_action_space = model.action_space
        self.observation_space = batch_space(model.observation_space, num_envs)
        self.action_space = batch_space(model.action_space, num_envs)
        # the envs' float arrays in one buffer and their step mask and flags in another
        # (core.step_rows_packed: two arrays for the kernel to unbox, not nine), which
        # _bind views as the arrays the other kernels take
        self._buf = np.zeros(core.packed_size(model.cfg_vec, num_envs,
                                              self.scenario.n_components))
        self._bools = np.zeros(3 * num_envs, dtype=np.bool_)
        self._bools[:num_envs] = True  # the usual step steps every env
        self._act_shape = (num_envs, 2)  # the actions' shape, not a new tuple at every step
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._autoreset = np.zeros(num_envs, dtype=np.bool_)
        self._n_autoreset = 0  # how many of them are set
        #: how many envs ended an episode (terminated or truncated) in the last step
        self.n_ended = 0
        self._was_reset = False
        self._all = np.ones(num_envs, dtype=np.bool_)
        # the envs that started a new episode in the last step, and what they drew
        self._resetting = np.zeros(num_envs, dtype=np.bool_)
        # a step_arrays(same_step=True) ended envs and left the reference update of those
        # that go on (~self._autoreset, until restart clears it) to restart
        self._reference_waits = False
        self._episodes: list[dict[str, Any]] = []
        use_threads = num_envs >= PARALLEL_THRESHOLD if threads is None else threads
        # blocks of rows for numba's threads (0: one thread, no parallel region)
        self._blocks = core.parallel_blocks(num_envs, numba.get_num_threads()) \
            if use_threads else 0
        self._cfg_vec = model.cfg_vec
        # the serial kernel's scratch for the widened plant step (the threads' blocks make
        # their own)
        self._scratch = np.zeros(0 if self._blocks else
                                 scratch_size(self.scenario.n_components))
        self._reference = None
        self._ref_state = None
        if model.residual:
            self._reference = load_reference_policy(cfg.residual_reference, self)
            self._ref_state = self._reference.initial_state(num_envs)
            self._every_row = np.arange(num_envs)
            self._reference_entries = (self.observation_index["ref_action_0"],
                                       self.observation_index["ref_action_1"])
        self._bind()

    def _bind(self) -> None:
        # what is made again when unpickled (_BOUND: pickle would copy a view): the arrays as
        # views of the buffers; the kernel's arguments for the usual step in one tuple (in a
        # training loop each Python operation of the step runs from cold caches) and its
        # code bound to their types (core.bind)
        n = self.num_envs
        (self._out, self._act, self._obs, self._ws, _,
         self._waves) = core.packed_views(self._buf, self._cfg_vec, n)
        self._mask = self._bools[:n]
        #: the last step's outputs, one row per env (read only; the next step overwrites
        #: them): the info entries, each in its :meth:`output_column`, and the reward
        #: and end flags
        self.outputs = self._out
        #: the last step's ``info["cost"]`` of every env, float32 (read only, overwritten as
        #: :attr:`outputs`), with the rewards as float32 beside it: the kernel's report
        #: (core.report_views), contiguous, for adapters to copy
        self._rewards32, self.costs = core.report_views(self._buf, self._cfg_vec, n)
        self._step_all = (self._buf, self._bools, self._cfg_vec,
                          *((self._blocks,) if self._blocks else (self._scratch,)))
        # the kernel's last argument: float32 actions that it copies in itself, or this
        # (the buffer holds them already; _kernel_actions)
        self._no_actions = np.zeros((0, 2), dtype=np.float32)
        self._kernel = core.bind(
            core.step_rows_packed_parallel if self._blocks else core.step_rows_packed,
            (*self._step_all, core.ACTIONS_TYPE))
        # the usual step's reference update of every env, bound to these arrays
        # (reference.bind_update)
        self._ref_update = None if self._reference is None else bind_update(
            self._reference, self._ws, self._obs, self._ref_state, self._every_row,
            self._cfg_vec, self._reference_entries)

    @property
    def unwrapped(self) -> UAVBuoyVectorEnv:
        return self

    # --- episodes ---------------------------------------------------------------------------
    def _start_episodes(self, rows: np.ndarray, options: dict[str, Any] | None,
                        infos: bool = True) -> list[dict[str, Any]]:
        # infos=False: what the episodes drew is not reported (same-step autoreset adapters)
        episodes = []
        for i in rows.nonzero()[0].tolist():  # plain ints, and cheaper than np.flatnonzero
            if self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random()
            if not infos and not options:
                self.model.restart_row(self._ws[i], self._waves[i], self._rngs[i])
                continue
            sc = self.model.episode_scenario(self._rngs[i], options or {})
            self.model.write_row(self._ws[i], self._waves[i], sc)
            if infos:
                episodes.append(self.model.episode_info(sc))
        core.reset_rows(self._ws, self.model.cfg_vec, self._waves, self._obs, self._out, rows)
        forget_seas(self._scratch)  # the next step copies the new seas into it
        if self._reference is not None:
            self._ref_state[rows] = 0.0
        return episodes

    def _update_reference(self, rows: np.ndarray) -> None:
        """Reference commands of the envs in ``rows`` for their next step, shown in the
        observation (an env whose episode just ended keeps its last ones, as the single env)."""
        if rows.all():  # the usual step: the whole arrays, not copies of rows
            self._ref_update()
            return
        idx = np.flatnonzero(rows)
        if len(idx) == 0:
            return
        state = self._ref_state[idx]
        cmd = self._reference.commands(self._obs[idx], state)
        self._ref_state[idx] = state
        core.show_reference(self._ws, self._obs, cmd, idx, self.model.cfg_vec,
                            *self._reference_entries)

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: {len(seeds)} seeds for num_envs={self.num_envs}")
        for i, s in enumerate(seeds):
            if s is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(s)
        if self._reference is not None:  # in place: the bound update reads this array
            self._ref_state[:] = self._reference.initial_state(self.num_envs)
        episodes = self._start_episodes(self._all, options)
        if self._reference is not None:
            self._update_reference(self._all)
        self._autoreset[:] = False
        self._n_autoreset = 0
        self._reference_waits = False
        self.n_ended = 0
        self._was_reset = True
        infos = self._infos(self._all, np.zeros(self.num_envs, bool), np.zeros(self.num_envs, bool))
        self._add_episode_infos(infos, self._all, episodes)
        return self._obs.copy(), infos

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                                  dict[str, Any]]:
        self._episodes = []  # step_arrays lists those it starts
        obs, rewards, terminated, truncated = self.step_arrays(actions)
        infos = self._infos(self._all, terminated, truncated)
        if self._episodes:
            self._add_episode_infos(infos, self._resetting, self._episodes)
        return obs, rewards, terminated, truncated, infos

    def step_arrays(self, actions: np.ndarray, reward_dtype: type = np.float64,
                    same_step: bool = False
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`step` without building the infos (for adapters that read only a few
        entries from :attr:`outputs`): observations, rewards (as ``reward_dtype``; SB3's
        ``VecEnv`` takes float32), terminated, truncated.

        ``same_step=True`` is for same-step autoreset adapters, which call :meth:`restart`
        with the ended envs right after a step that ended any (:attr:`n_ended`). Two
        things change. On a step where no env ended, terminated and truncated are one
        all-False array. On a step that ended some, the reference's commands of the envs
        that go on wait for that :meth:`restart`, which takes every env's at once; the
        observations returned then are the ended envs' final ones."""
        if self._n_autoreset or not self._was_reset:
            return self._step_restarting(actions, reward_dtype)
        # no env restarts in this step, and usually none ends: the step of same-step
        # autoreset adapters, which restart the envs themselves, in the fewest Python
        # operations and calls (in a training loop each runs from cold caches)
        ended = self._kernel(*self._step_all, self._kernel_actions(actions))
        self.n_ended = ended
        if ended:
            return self._step_outcome(ended, reward_dtype, defer_reference=same_step)
        # the kernel's count spares reading the flags, which costs more than the zeros; the
        # autoreset mask stays all False; the reference's commands for the next step, of
        # every env (_update_reference's usual step)
        if self._ref_update is not None:
            self._ref_update()
        # positional arguments: numpy's parsing of a dtype keyword costs about 1 us of cold
        # code in a training loop
        not_done = np.zeros(self.num_envs, bool)
        return (self._obs.copy(), self._rewards(reward_dtype), not_done,
                not_done if same_step else np.zeros(self.num_envs, bool))

    def _rewards(self, dtype: type) -> np.ndarray:
        # the last step's rewards as ``dtype``, a new array: float32 (SB3's) is a copy of the
        # kernel's report (core.report_views), which costs less than numpy's cast
        if dtype is np.float32:
            return self._rewards32.copy()
        return self._out[:, core.O_REWARD].astype(dtype)

    def _step_restarting(self, actions: np.ndarray, reward_dtype: type
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        # step_arrays where envs whose episode ended last step start a new one instead of
        # stepping (NEXT_STEP autoreset): reward 0, not terminated, their action ignored
        if not self._was_reset:
            # the workspace holds no state yet: its zeros would end every env as a numerical
            # failure (0/0 in the cable direction)
            raise RuntimeError("call reset() before step()")
        if self._reference_waits:  # a same_step caller that did not restart
            self._update_reference(~self._autoreset)
            self._reference_waits = False
        resetting = self._autoreset.copy()
        src = self._kernel_actions(actions)
        np.logical_not(resetting, out=self._mask)
        try:
            ended = self._kernel(*self._step_all, src)
        finally:
            self._mask[:] = True
        self.n_ended = ended
        return self._step_outcome(ended, reward_dtype, resetting)

    def _step_outcome(self, ended: int, reward_dtype: type,
                      resetting: np.ndarray | None = None, defer_reference: bool = False
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        # step_arrays' results after the kernel's step: ``ended``, the envs whose episode
        # ended (flagged for the next step's autoreset), or -1 - the first env with a NaN or
        # inf action; the reference's next commands (``defer_reference``: left to restart);
        # ``resetting``, the envs that did not step but start a new episode
        if ended < 0:
            bad = -1 - ended
            self.n_ended = 0
            raise ValueError(f"actions[{bad}] contains NaN or inf: {self._act[bad].tolist()}")
        rewards = self._rewards(reward_dtype)
        terminated = self._out[:, core.O_TERMINATED] > 0.5
        truncated = self._out[:, core.O_TRUNCATED] > 0.5
        if resetting is not None:
            self._episodes = self._start_episodes(resetting, None)
            self._resetting = resetting
            terminated[resetting] = False
            truncated[resetting] = False
            rewards[resetting] = 0.0
        done = self._autoreset = terminated | truncated
        self._n_autoreset = ended
        if self._reference is not None:
            if defer_reference:
                self._reference_waits = True
            else:
                self._update_reference(~done)
        return self._obs.copy(), rewards, terminated, truncated

    def _kernel_actions(self, actions: Any) -> np.ndarray:
        # the kernel's last argument: float32 (num_envs, 2) arrays (what SB3 and the action
        # space give), the kernel copies in itself, in any memory layout (its bound code
        # reads them through their strides, core.ACTIONS_TYPE); anything else goes through
        # _set_actions first
        if (type(actions) is np.ndarray and actions.dtype is _FLOAT32
                and actions.shape == self._act_shape):
            return actions
        self._set_actions(actions)
        return self._no_actions

    def _set_actions(self, actions: Any) -> None:
        # exactly (num_envs, 2): numpy's assignment alone would broadcast one env's action
        # (or one number) to all. An array's own shape, as np.shape costs 250 ns a step
        shape = getattr(actions, "shape", None)
        try:
            if shape is None:  # a list or other sequence
                actions = np.asarray(actions, dtype=np.float64)
                shape = actions.shape
            if shape != self._act_shape:
                raise ValueError
            self._act[:] = actions
        except (ValueError, TypeError):
            raise ValueError(f"actions must have shape ({self.num_envs}, 2), got "
                             f"{shape if shape is not None else 'a ragged sequence'}") from None

    @staticmethod
    def output_column(key: str) -> int:
        """The column of :attr:`outputs` that holds the ``info`` entry ``key``."""
        try:
            return _INFO_COLUMN[key]
        except KeyError:
            raise KeyError(f"{key!r} is not an info entry; allowed: "
                           f"{', '.join(core.INFO_KEYS)}") from None

    def termination_reasons(self, terminated: np.ndarray) -> np.ndarray:
        """``info["termination_reason"]`` of the last step: a name where ``terminated``, None
        elsewhere."""
        return core.termination_reasons(self._out, terminated)

    def successes(self, done: np.ndarray, terminated: np.ndarray) -> np.ndarray:
        """``info["is_success"]`` of the last step: set only where an episode ended (``done``)."""
        ok = core.episode_success(self._out, terminated, self.config.success_max_velocity_error)
        return done & ok

    def ended_episodes(self, done: np.ndarray, terminated: np.ndarray
                       ) -> list[tuple[int, bool, str | None, float, int]]:
        """The episodes the last step ended (``done``), for same-step autoreset adapters: one
        ``(env index, is_success, termination_reason, return, length)`` each, in one compiled
        call (:func:`uavbuoy_gym.envs.core.episode_ends`; is_success and the reason as
        :meth:`successes` and :meth:`termination_reasons` give them, the return (-) and the
        length (control steps) as the kernel counted them). Read them before :meth:`restart`
        starts the next episodes."""
        rows, success, reason, returns, lengths = core.episode_ends(
            self._ws, self._out, done, terminated, self.config.success_max_velocity_error)
        return [(i, ok, core.REASONS[r] if r >= 0 else None, ret, n) for i, ok, r, ret, n in
                zip(rows.tolist(), success.tolist(), reason.tolist(), returns.tolist(),
                    lengths.tolist(), strict=True)]

    def restart(self, rows: np.ndarray) -> np.ndarray:
        """Start new episodes now in ``rows`` (bool mask), for same-step autoreset wrappers;
        returns the observations of all envs."""
        rows = np.asarray(rows, dtype=np.bool_)
        # after step_arrays(same_step=True) the envs that went on as well (the autoreset mask
        # still holds the ended ones): one update of every env where all that ended restart
        todo = rows | ~self._autoreset if self._reference_waits else rows
        self._reference_waits = False
        if rows.any():
            self._start_episodes(rows, None, infos=False)
            self._autoreset[rows] = False
            self._n_autoreset = int(np.count_nonzero(self._autoreset))
        if self._reference is not None:
            self._update_reference(todo)
        return self._obs.copy()

    # --- infos -------------------------------------------------------------------------------
    def _infos(self, rows: np.ndarray, terminated: np.ndarray, truncated: np.ndarray
               ) -> dict[str, Any]:
        # one copy of the block, a row view per key (the step overwrites self._out); every
        # key's "_key" mask is the same read-only array
        block = self._out[:, core.O_COST:core.O_COST + len(core.INFO_KEYS)].T.copy()
        mask = rows.copy()
        mask.flags.writeable = False
        infos: dict[str, Any] = dict(zip(core.INFO_KEYS, block, strict=True))
        infos.update(dict.fromkeys(_MASK_KEYS, mask))
        infos["termination_reason"] = self.termination_reasons(terminated)
        infos["_termination_reason"] = mask
        done = terminated | truncated
        if done.any():
            infos["is_success"] = self.successes(done, terminated)
            infos["_is_success"] = done
        return infos

    def _add_episode_infos(self, infos: dict[str, Any], rows: np.ndarray,
                           episodes: list[dict[str, Any]]) -> None:
        for key in ("sea_phases", "sea_components", "setpoint_times", "setpoint_speeds"):
            values = np.full(self.num_envs, None, dtype=object)
            for i, ep in zip(np.flatnonzero(rows), episodes, strict=True):
                values[i] = ep[key]
            infos[key] = values
            infos[f"_{key}"] = rows.copy()
