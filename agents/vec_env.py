"""Stable-Baselines3 glue: the native batched env as an SB3 ``VecEnv``, and the switch between
it and SB3's own ``DummyVecEnv``/``SubprocVecEnv`` of the single env."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

import uavbuoy_gym
from uavbuoy_gym.envs.vector_env import UAVBuoyVectorEnv

__all__ = ["NativeVecEnv", "make_sb3_vec_env"]

VEC_ENV_KINDS = ("native", "dummy", "subproc")

#: from this many envs on, the SB3 adapter steps its blocks of envs on numba's threads. In a
#: training loop the learner's code runs between two steps and waking the worker thread then
#: costs more than it saves for fewer envs (PPO of configs/train/ppo_direct.yaml, 2-core AMD
#: EPYC, env share of the wall-clock serial against threaded: 8 envs 5.5-5.7 % against
#: 6.5-7.2 %, 16 envs 4.4 % against 5.0 %, 32 envs 4.7 % against 4.3 %, 64 envs 3.8 % against
#: 3.2 %), although alone, stepped in a loop, threads win from 2 envs on
#: (:data:`uavbuoy_gym.envs.vector_env.PARALLEL_THRESHOLD`)
TRAINING_PARALLEL_THRESHOLD = 32


class NativeVecEnv(VecEnv):
    """SB3's ``VecEnv`` over :class:`UAVBuoyVectorEnv`: same-step reset, the final observation
    in ``info["terminal_observation"]`` and ``info["TimeLimit.truncated"]``, as ``DummyVecEnv``.

    Per-step infos carry ``cost``; the step that ends an episode adds ``is_success`` and
    ``termination_reason``. ``threads=None`` steps on numba's threads from
    :data:`TRAINING_PARALLEL_THRESHOLD` envs on.

    With ``episode_statistics`` (the default) it is its own ``VecMonitor``: the step that
    ends an episode also carries ``info["episode"] = {"r": return, "l": length, "t": seconds
    since the adapter was made}``, as SB3's ``VecMonitor`` writes it, and ``env_is_wrapped``
    answers True for SB3's ``Monitor`` (so ``evaluate_policy`` reads those entries). The
    kernel sums the rewards and counts the steps as it goes, in float64 where ``VecMonitor``
    sums the float32 rewards in float32; in a PPO loop of 8 envs ``VecMonitor``'s Python per
    step was about a tenth of the env's time. For a ``monitor.csv``, pass
    ``episode_statistics=False`` and wrap it in ``VecMonitor(filename=...)``.
    """

    def __init__(self, num_envs: int, seed: int | None = None, threads: bool | None = None,
                 episode_statistics: bool = True, **env_kwargs: Any) -> None:
        if threads is None:
            threads = num_envs >= TRAINING_PARALLEL_THRESHOLD
        self.venv = UAVBuoyVectorEnv(num_envs, threads=threads, **env_kwargs)
        super().__init__(num_envs, self.venv.single_observation_space,
                         self.venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._first_seed = seed
        self.episode_statistics = episode_statistics
        self.t_start = time.time()

    def reset(self) -> np.ndarray:
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        if seeds is None and self._first_seed is not None:
            seeds = [self._first_seed + i for i in range(self.num_envs)]
            self._first_seed = None
        obs, _ = self.venv.reset(seed=seeds, options=self._common_options())
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def _common_options(self) -> dict[str, Any] | None:
        # SB3's set_options gives each env its own reset options; the batched env starts all
        # its episodes under one dict (UAVBuoyVectorEnv.reset)
        first = self._options[0]
        if any(o is not first and not _same(o, first) for o in self._options[1:]):
            raise ValueError(
                "set_options: the native vec env resets all its envs with one options dict; "
                "pass one dict (set_options(dict)), or use vec_env 'dummy' or 'subproc' for "
                "options per env")
        return first or None

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        # the arrays only: SB3 reads these few info entries, the others are not built
        venv = self.venv
        # same_step: a step that ends none gives one all-False array for both flags; one
        # that ends some leaves the reference update to restart, once for every env
        obs, rewards, terminated, truncated = venv.step_arrays(self._actions, np.float32,
                                                               same_step=True)
        # the kernel's contiguous copy of the costs: in a training loop every call of the
        # step is measurable (it runs from cold caches), a strided slice of the outputs too
        infos: list[dict[str, Any]] = [{"cost": c} for c in venv.costs.tolist()]
        # n_ended: the kernel's count, cheaper than reducing the flags at every step
        if not venv.n_ended:
            return obs, rewards, terminated, infos
        dones = terminated | truncated
        t = round(time.time() - self.t_start, 6)
        for i, success, reason, ret, length in venv.ended_episodes(dones, terminated):
            info = infos[i]
            if self.episode_statistics:
                info["episode"] = {"r": ret, "l": length, "t": t}
            info["terminal_observation"] = obs[i].copy()
            # the episode ended, and not by a constraint (reason None): the time limit
            info["TimeLimit.truncated"] = reason is None
            info["is_success"] = success
            info["termination_reason"] = reason
        return venv.restart(dones), rewards, dones, infos

    def close(self) -> None:
        self.venv.close()

    # One batched env holds every env: its attributes and methods are all of them at once.
    # get_attr answers its attribute for each env asked; set_attr and env_method act on all
    # envs or refuse, since a subset of them cannot be changed apart from the others.

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.venv, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        self._every_env(indices, "set_attr", attr_name)
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None,
                   **method_kwargs: Any) -> list[Any]:
        """The batched env's method, called once: its result stands for each env asked."""
        asked = self._every_env(indices, "env_method", method_name)
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in asked]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        # its episode statistics are Monitor's, which evaluate_policy asks for
        wrapped = self.episode_statistics and issubclass(wrapper_class, Monitor)
        return [wrapped for _ in self._indices(indices)]

    def _indices(self, indices: Any) -> Sequence[int]:
        n = self.num_envs
        if indices is None:
            return range(n)
        if isinstance(indices, int | np.integer):
            indices = [indices]
        asked = [int(i) for i in indices]
        if any(not -n <= i < n for i in asked):
            raise IndexError(f"indices {asked}: the vec env has {n} envs")
        return asked

    def _every_env(self, indices: Any, call: str, name: str) -> Sequence[int]:
        # set_attr and env_method change the batched env, hence every env in it: the indices
        # asked, if they are all of them
        asked = self._indices(indices)
        if sorted({i % self.num_envs for i in asked}) != list(range(self.num_envs)):
            raise ValueError(
                f"{call}({name!r}, indices={list(asked)}): the native vec env is one batched "
                f"env, so this acts on all its {self.num_envs} envs; pass indices=None (or "
                f"every index), or use vec_env 'dummy' or 'subproc' for envs of their own")
        return asked


def _same(a: Any, b: Any) -> bool:
    """Whether two reset options are equal, arrays among their values compared by entries."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return bool(np.array_equal(a, b))


def make_sb3_vec_env(kind: str, n_envs: int, seed: int = 0,
                     env_kwargs: dict[str, Any] | None = None) -> VecEnv:
    """An SB3 vec env of ``UAVBuoy-v0`` with episode statistics (the native adapter's own, or
    SB3's ``Monitor`` around each single env).

    ``kind``: ``native`` (the batched env), ``dummy`` or ``subproc`` (SB3's wrappers of
    ``n_envs`` single envs).
    """
    env_kwargs = dict(env_kwargs or {})
    if kind == "native":
        return NativeVecEnv(n_envs, seed=seed, **env_kwargs)
    if kind in ("dummy", "subproc"):
        cls = DummyVecEnv if kind == "dummy" else SubprocVecEnv
        return make_vec_env(uavbuoy_gym.ENV_ID, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs,
                            vec_env_cls=cls)
    raise ValueError(f"vec_env: unknown kind {kind!r}; allowed: {', '.join(VEC_ENV_KINDS)}")


