"""``uavbuoy train``: train a PPO, SAC or TD3 agent on ``uavbuoy/UAVBuoy-v0`` from a config file.

The config is an rl-baselines3-zoo hyperparameter file (``configs/train/*.yaml``): the block
under the env id ``uavbuoy/UAVBuoy-v0`` holds ``n_envs``, ``n_timesteps``, ``policy``,
``normalize``, ``policy_kwargs``, ``env_kwargs`` and the algorithm's hyperparameters, exactly as
``python -m rl_zoo3.train --algo ALGO --env uavbuoy/UAVBuoy-v0 --gym-packages uavbuoy_gym
-conf FILE`` reads it. Beside the env id sit keys that only ``uavbuoy train`` reads (the zoo
indexes the file by env id and never sees them):

* ``algo`` -- ``ppo``, ``sac`` or ``td3`` (required);
* ``seed`` -- training seed (default 0): the ``n_envs`` training envs get ``seed .. seed+n-1``;
* ``eval`` -- the held-out evaluation: ``env_kwargs`` (overrides of the training
  ``env_kwargs``, merged key by key), ``eval_freq`` (env steps, default 10000; 0: none),
  ``n_eval_episodes`` (5), ``seed`` (default ``seed + 10000``; it must not be a training env's
  seed) and ``deterministic`` (true). Every evaluation replays the same episodes (the eval env
  is re-seeded), so the curve compares like with like;
* ``checkpoint_freq`` -- env steps between checkpoints in ``RUN/checkpoints`` (default
  100000; 0: none);
* ``vec_env`` -- ``dummy`` (default), ``subproc`` (SB3's wrappers of single envs) or
  ``native`` (the batched :class:`~uavbuoy_gym.envs.vector_env.UAVBuoyVectorEnv`);
* ``torch_threads`` -- ``torch.set_num_threads`` (default 1).

Differences from the zoo's reading of the same file, all on the strict side: unknown keys, a
hyperparameter the algorithm does not take, bad ``env_kwargs`` and numbers YAML read as text
(``3e-4`` without a dot or ``!!float``) are refused with the key named, before any work.

A run folder (see :mod:`agents.artifacts`) gets ``model.zip``, ``vecnormalize.pkl`` (with
``normalize``), ``config.yaml`` (the resolved config, re-runnable), ``meta.json``,
``progress.csv``, ``evaluations.npz``, ``best_model.zip`` (+ ``best_vecnormalize.pkl``),
``training_curve.png`` and ``checkpoints/``. A killed run continues from its latest checkpoint
with ``--resume RUN/checkpoints/rl_model_<N>_steps.zip``: the VecNormalize statistics (and, for
SAC/TD3, the replay buffer of the latest checkpoint) saved beside it are loaded, the timestep
count goes on, and the learning-curve history up to the checkpoint is kept.
"""

from __future__ import annotations

import argparse
import copy
import csv
import difflib
import importlib
import importlib.util
import inspect
import math
import re
import sys
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.artifacts import (
    CONFIG_FILE,
    MODEL_FILE,
    VECNORM_FILE,
    AgentError,
    provenance,
    space_signature,
    write_meta,
)
from uavbuoy_gym import ENV_ID
from uavbuoy_gym.scenario import ConfigError, read_yaml

__all__ = [
    "ALGOS",
    "TrainConfig",
    "TrainingInterrupted",
    "add_train_arguments",
    "check_env_kwargs",
    "load_config",
    "plot_training_curve",
    "run",
    "train_from_args",
]

#: algorithms ``uavbuoy train`` runs
ALGOS = ("ppo", "sac", "td3")
OFF_POLICY = ("sac", "td3")
#: our keys beside the env id
TOP_LEVEL_KEYS = ("algo", "seed", "eval", "checkpoint_freq", "vec_env", "torch_threads")
EVAL_KEYS = ("env_kwargs", "eval_freq", "n_eval_episodes", "seed", "deterministic")
#: keys of the env block that the zoo pre-processes (not passed to the model as they are)
ZOO_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "policy_kwargs", "env_kwargs")
ZOO_NOISE_KEYS = ("noise_type", "noise_std")  # off-policy only
ZOO_UNSUPPORTED = ("frame_stack", "env_wrapper", "vec_env_wrapper", "callback", "monitor_kwargs")
#: constructor arguments a config may not set, and why
RESERVED = {
    "env": "the env is built from env_kwargs",
    "seed": "set the seed at the top level of the file (or with --seed)",
    "verbose": "use --verbose",
    "tensorboard_log": "use --log tensorboard",
    "device": "not configurable here (the zoo passes --device)",
    "_init_setup_model": "internal to stable-baselines3",
    "action_noise": "use noise_type (normal | ornstein-uhlenbeck) and noise_std",
}
SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")
EVAL_KEYS_PASSED_AS_STRINGS = ("policy_kwargs", "normalize", "replay_buffer_kwargs")
DEFAULTS = {"seed": 0, "checkpoint_freq": 100_000, "vec_env": "dummy", "torch_threads": 1}
EVAL_DEFAULTS = {"eval_freq": 10_000, "n_eval_episodes": 5, "deterministic": True}
EVAL_SEED_OFFSET = 10_000
LOG_FORMATS = ("csv", "tensorboard", "stdout", "log", "json")
CHECKPOINT_DIR = "checkpoints"
CHECKPOINT_PREFIX = "rl_model"
BEST_MODEL_FILE = "best_model.zip"
BEST_VECNORM_FILE = "best_vecnormalize.pkl"
PROGRESS_FILE = "progress.csv"
EVALUATIONS_FILE = "evaluations.npz"
CURVE_FILE = "training_curve.png"
_NUMBER_TEXT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")
_CHECKPOINT_NAME = re.compile(r"(?P<prefix>.+)_(?P<steps>\d+)_steps")


class TrainingInterrupted(KeyboardInterrupt):
    """Training was interrupted (Ctrl-C); a checkpoint was saved at ``checkpoint``."""

    def __init__(self, checkpoint: Path, num_timesteps: int) -> None:
        super().__init__(f"interrupted at {num_timesteps} steps; checkpoint {checkpoint}")
        self.checkpoint = checkpoint
        self.num_timesteps = num_timesteps


@dataclass
class TrainConfig:
    """A validated training config (see the module docstring for the file format)."""

    algo: str
    seed: int
    n_envs: int
    n_timesteps: int
    policy: Any  # an alias such as "MlpPolicy" or a policy class
    normalize: bool
    normalize_kwargs: dict[str, Any]
    env_kwargs: dict[str, Any]
    hyperparams: dict[str, Any]  # the other constructor arguments, schedules and kwargs built
    noise: tuple[str, float] | None  # zoo's noise_type / noise_std
    eval_env_kwargs: dict[str, Any]  # training env_kwargs merged with the eval overrides
    eval_freq: int
    n_eval_episodes: int
    eval_seed: int
    eval_deterministic: bool
    checkpoint_freq: int
    vec_env: str
    torch_threads: int
    resolved: dict[str, Any]  # the config as written to config.yaml (zoo format)
    source: Path | None = None


# --- config -----------------------------------------------------------------------------------


def _plain(value: Any) -> Any:
    """``value`` with tuples as lists and mappings as dicts (YAML- and JSON-able)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` updated by ``over``, nested mappings merged key by key."""
    out = copy.deepcopy(dict(base))
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _unknown(key: str, allowed: list[str] | tuple[str, ...], what: str) -> ConfigError:
    close = difflib.get_close_matches(key, allowed, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return ConfigError(f"{key}: unknown {what}{hint}; allowed: {', '.join(allowed)}")


def _text_number_hint(key: str, value: Any) -> None:
    if isinstance(value, str) and _NUMBER_TEXT.fullmatch(value.strip()):
        raise ConfigError(f"{key}: {value!r} is text, not a number (YAML reads 1e-4 without a "
                          f"dot as a string): write !!float {value} or a plain decimal")


def _int(value: Any, key: str, minimum: int = 0) -> int:
    _text_number_hint(key, value)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (
            isinstance(value, float) and not value.is_integer()):
        raise ConfigError(f"{key}: must be a whole number, got {value!r}")
    if value < minimum:
        raise ConfigError(f"{key}: must be at least {minimum}, got {value!r}")
    return int(value)


def _bool(value: Any, key: str) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"{key}: must be true or false, got {value!r}")
    return value


def _mapping(value: Any, key: str) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ConfigError(f"{key}: must be a mapping, got {value!r}")
    return dict(value)


def _evaluate(text: str, key: str) -> Any:
    """A zoo-style Python expression (``dict(net_arch=[64, 64], activation_fn=nn.Tanh)``)."""
    import torch
    from torch import nn

    names = {"__builtins__": {"dict": dict, "list": list, "tuple": tuple, "float": float,
                              "int": int, "bool": bool, "abs": abs, "min": min, "max": max},
             "nn": nn, "th": torch, "torch": torch, "np": np}
    try:
        return eval(text, names)  # the zoo evaluates these strings the same way
    except Exception as exc:
        raise ConfigError(f"{key}: cannot evaluate {text!r} ({type(exc).__name__}: {exc})") \
            from None


def _schedule(value: Any, key: str) -> Any:
    """``lin_<v>`` -> linear decay from v to 0 (the zoo's ``SimpleLinearSchedule``)."""
    if isinstance(value, str):
        match = re.fullmatch(r"lin_(.+)", value.strip())
        if match:
            try:
                start = float(match.group(1))
            except ValueError:
                start = math.nan
            if math.isfinite(start):
                from stable_baselines3.common.utils import LinearSchedule

                return LinearSchedule(start=start, end=0.0, end_fraction=1.0)
        _text_number_hint(key, value)
        raise ConfigError(f"{key}: {value!r} is neither a number nor a schedule 'lin_<value>'")
    if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
        raise ConfigError(f"{key}: must be a number or 'lin_<value>', got {value!r}")
    return value


def _algo_class(algo: str) -> type:
    from stable_baselines3 import PPO, SAC, TD3

    return {"ppo": PPO, "sac": SAC, "td3": TD3}[algo]


def _import_name(name: str, key: str) -> Any:
    module, _, attr = name.rpartition(".")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError, ValueError):
        raise ConfigError(f"{key}: cannot import {name!r}") from None


def _read(config: str | Path | Mapping[str, Any]) -> tuple[dict[str, Any], Path | None]:
    if isinstance(config, Mapping):
        return copy.deepcopy(dict(config)), None
    path = Path(config)
    data = read_yaml(path, "config", str(path))
    if not isinstance(data, dict):
        raise ConfigError(f"config: {path} must hold a mapping (zoo hyperparameter format)")
    return data, path


def load_config(config: str | Path | Mapping[str, Any], *, seed: int | None = None,
                total_timesteps: int | None = None) -> TrainConfig:
    """Read and validate a training config (a YAML file or a mapping of the same shape).

    ``seed`` and ``total_timesteps`` override the file's ``seed`` and ``n_timesteps``. Raises
    :class:`~uavbuoy_gym.scenario.ConfigError` (a ``ValueError``) naming the offending key.
    Nothing is built; :func:`check_env_kwargs` then checks the env options by building one env.
    """
    data, source = _read(config)
    allowed_top = [ENV_ID, *TOP_LEVEL_KEYS]
    for key in data:
        if key not in allowed_top:
            if isinstance(key, str) and "UAVBuoy" in key:
                raise ConfigError(f"{key}: unknown top-level key; the hyperparameters sit under "
                                  f"{ENV_ID!r} (env version mismatch?)")
            raise _unknown(str(key), allowed_top, "top-level key")
    if "algo" not in data:
        raise ConfigError(f"algo: missing; one of {', '.join(ALGOS)}")
    algo = data["algo"]
    if algo not in ALGOS:
        raise ConfigError(f"algo: {algo!r} is not supported; allowed: {', '.join(ALGOS)}")
    if ENV_ID not in data:
        raise ConfigError(f"{ENV_ID}: missing; the zoo reads the hyperparameters from the "
                          "block under the env id")
    block = _mapping(data[ENV_ID], ENV_ID)
    cls = _algo_class(algo)

    # keys of the env block against the zoo's and the algorithm's
    params = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    takes = [p for p in params if p not in RESERVED and p != "policy" and p not in ZOO_KEYS]
    allowed = [*ZOO_KEYS, *(ZOO_NOISE_KEYS if algo in OFF_POLICY else ()), *takes]
    for key in block:
        name = f"{ENV_ID}.{key}"
        if key in RESERVED and key in params:
            raise ConfigError(f"{name}: not allowed in the config ({RESERVED[key]})")
        if key in ZOO_UNSUPPORTED:
            raise ConfigError(f"{name}: zoo option not supported by uavbuoy train")
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(f"{name}: unknown hyperparameter of {cls.__name__}{hint}; "
                              f"allowed: {', '.join(allowed)}")

    top = {**DEFAULTS, **{k: data[k] for k in TOP_LEVEL_KEYS if k in data and k != "eval"}}
    if seed is not None:
        top["seed"] = seed
    seed_ = _int(top["seed"], "seed")
    checkpoint_freq = _int(top["checkpoint_freq"], "checkpoint_freq")
    vec_env = top["vec_env"]
    if vec_env not in ("dummy", "subproc", "native"):
        raise ConfigError(f"vec_env: {vec_env!r}; allowed: dummy, subproc, native")
    torch_threads = _int(top["torch_threads"], "torch_threads", minimum=1)

    if "n_timesteps" not in block:
        raise ConfigError(f"{ENV_ID}.n_timesteps: missing")
    if total_timesteps is not None:
        block["n_timesteps"] = total_timesteps
    n_timesteps = _int(block["n_timesteps"], f"{ENV_ID}.n_timesteps", minimum=1)
    n_envs = _int(block.get("n_envs", 1), f"{ENV_ID}.n_envs", minimum=1)
    if "policy" not in block:
        raise ConfigError(f"{ENV_ID}.policy: missing (e.g. MlpPolicy)")
    policy = block["policy"]
    if not isinstance(policy, str):
        raise ConfigError(f"{ENV_ID}.policy: must be a name, got {policy!r}")
    if "." in policy:
        policy = _import_name(policy, f"{ENV_ID}.policy")
    elif policy not in cls.policy_aliases:
        raise ConfigError(f"{ENV_ID}.policy: {policy!r} unknown to {cls.__name__}; allowed: "
                          f"{', '.join(cls.policy_aliases)} or a dotted class name")
    env_kwargs = _mapping(block.get("env_kwargs"), f"{ENV_ID}.env_kwargs")

    # hyperparameters, pre-processed as the zoo does
    hyper: dict[str, Any] = {}
    for key, value in block.items():
        if key in ZOO_KEYS or key in ZOO_NOISE_KEYS:
            continue
        name = f"{ENV_ID}.{key}"
        if key in SCHEDULE_KEYS:
            hyper[key] = _schedule(value, name)
            continue
        if key not in EVAL_KEYS_PASSED_AS_STRINGS:
            _text_number_hint(name, value)
        if key == "replay_buffer_kwargs" and isinstance(value, str):
            value = _evaluate(value, name)
        elif key == "replay_buffer_class" and isinstance(value, str):
            value = _import_name(value, name)
        elif key == "train_freq" and isinstance(value, list):
            value = tuple(value)
        hyper[key] = value
    if "policy_kwargs" in block:
        pk = block["policy_kwargs"]
        pk = _evaluate(pk, f"{ENV_ID}.policy_kwargs") if isinstance(pk, str) else pk
        if not isinstance(pk, dict):
            raise ConfigError(f"{ENV_ID}.policy_kwargs: must give a dict, got {pk!r}")
        hyper["policy_kwargs"] = pk

    normalize, normalize_kwargs = _normalize(block.get("normalize", False), hyper)
    noise = None
    if block.get("noise_type") is not None:
        kind = str(block["noise_type"]).strip()
        if kind not in ("normal", "ornstein-uhlenbeck"):
            raise ConfigError(f"{ENV_ID}.noise_type: {kind!r}; allowed: normal, "
                              "ornstein-uhlenbeck")
        std = block.get("noise_std")
        _text_number_hint(f"{ENV_ID}.noise_std", std)
        if isinstance(std, bool) or not isinstance(std, (int, float)) or std <= 0:
            raise ConfigError(f"{ENV_ID}.noise_std: a positive number is needed with "
                              f"noise_type, got {std!r}")
        noise = (kind, float(std))
    elif "noise_std" in block:
        raise ConfigError(f"{ENV_ID}.noise_std: given without noise_type")

    # held-out evaluation
    ev = _mapping(data.get("eval"), "eval")
    for key in ev:
        if key not in EVAL_KEYS:
            raise _unknown(f"eval.{key}", [f"eval.{k}" for k in EVAL_KEYS], "eval option")
    ev = {**EVAL_DEFAULTS, "seed": seed_ + EVAL_SEED_OFFSET, "env_kwargs": {}, **ev}
    eval_over = _mapping(ev["env_kwargs"], "eval.env_kwargs")
    eval_freq = _int(ev["eval_freq"], "eval.eval_freq")
    n_eval = _int(ev["n_eval_episodes"], "eval.n_eval_episodes", minimum=1)
    eval_seed = _int(ev["seed"], "eval.seed")
    if seed_ <= eval_seed < seed_ + n_envs:
        raise ConfigError(f"eval.seed: {eval_seed} is the seed of a training env (seeds "
                          f"{seed_}..{seed_ + n_envs - 1}); a held-out eval needs another one")
    deterministic = _bool(ev["deterministic"], "eval.deterministic")

    resolved_block = _plain({**block, "n_timesteps": n_timesteps})
    resolved: dict[str, Any] = {
        "algo": algo, "seed": seed_, "checkpoint_freq": checkpoint_freq, "vec_env": vec_env,
        "torch_threads": torch_threads,
        "eval": _plain({"env_kwargs": eval_over, "eval_freq": eval_freq,
                        "n_eval_episodes": n_eval, "seed": eval_seed,
                        "deterministic": deterministic}),
        ENV_ID: resolved_block,
    }
    try:
        yaml.safe_dump(resolved)
    except yaml.YAMLError as exc:
        raise ConfigError(f"config: holds a value YAML cannot write ({exc}); give "
                          "policy_kwargs and normalize as strings, as in the files") from None
    return TrainConfig(
        algo=algo, seed=seed_, n_envs=n_envs, n_timesteps=n_timesteps, policy=policy,
        normalize=normalize, normalize_kwargs=normalize_kwargs, env_kwargs=env_kwargs,
        hyperparams=hyper, noise=noise, eval_env_kwargs=_merge(env_kwargs, eval_over),
        eval_freq=eval_freq, n_eval_episodes=n_eval, eval_seed=eval_seed,
        eval_deterministic=deterministic, checkpoint_freq=checkpoint_freq, vec_env=vec_env,
        torch_threads=torch_threads, resolved=resolved, source=source,
    )


def _normalize(value: Any, hyper: Mapping[str, Any]) -> tuple[bool, dict[str, Any]]:
    """The zoo's ``normalize``: a bool, a mapping or a string of a dict of VecNormalize
    keywords; the algorithm's ``gamma`` is passed on, as the zoo does."""
    key = f"{ENV_ID}.normalize"
    if isinstance(value, str):
        value = _evaluate(value, key)
    if isinstance(value, bool):
        kwargs: dict[str, Any] = {}
        on = value
    elif isinstance(value, Mapping):
        kwargs, on = dict(value), True
    else:
        raise ConfigError(f"{key}: must be true, false or a dict of VecNormalize options, "
                          f"got {value!r}")
    from stable_baselines3.common.vec_env import VecNormalize

    allowed = [p for p in inspect.signature(VecNormalize.__init__).parameters
               if p not in ("self", "venv", "training")]
    for k in kwargs:
        if k not in allowed:
            raise _unknown(f"{key}.{k}", [f"{key}.{a}" for a in allowed], "VecNormalize option")
    if on and "gamma" in hyper:
        kwargs["gamma"] = hyper["gamma"]
    return on, kwargs


def check_env_kwargs(cfg: TrainConfig) -> tuple[Any, Any]:
    """Build one training env and one eval env; their (observation, action) spaces.

    A bad option raises the env's :class:`ConfigError`, prefixed with where it came from; an
    eval env whose spaces differ from the training env's is refused, and so are episodes longer
    than the registered TimeLimit (3000 steps) unless ``max_episode_steps`` (a keyword of
    ``gymnasium.make``) is in the env_kwargs.
    """
    import gymnasium as gym

    spaces = []
    for where, kwargs in ((f"{ENV_ID}.env_kwargs", cfg.env_kwargs),
                          ("eval.env_kwargs", cfg.eval_env_kwargs)):
        try:
            env = gym.make(ENV_ID, **kwargs)
        except ConfigError as exc:
            raise ConfigError(f"{where}.{exc}") from None
        except TypeError as exc:
            raise ConfigError(f"{where}: {exc}") from None
        limit = env.spec.max_episode_steps if env.spec is not None else None
        steps = env.unwrapped.max_steps
        env.close()
        if limit is not None and steps > limit:
            raise ConfigError(f"{where}: episodes of {steps} steps would be cut at {limit} by "
                              f"the registered TimeLimit; add max_episode_steps: {steps} (or "
                              "-1) to env_kwargs")
        spaces.append((env.observation_space, env.action_space))
    (obs, act), (eval_obs, eval_act) = spaces
    for name, a, b in (("observation_space", obs, eval_obs), ("action_space", act, eval_act)):
        if space_signature(a) != space_signature(b):
            raise ConfigError(f"eval.env_kwargs: changes the {name} ({space_signature(b)} vs "
                              f"the training env's {space_signature(a)})")
    return obs, act


# --- run --------------------------------------------------------------------------------------


def _default_out(cfg: TrainConfig) -> Path:
    stem = cfg.source.stem if cfg.source is not None else cfg.algo
    return Path("runs") / f"{stem}-seed{cfg.seed}"


def _latest_checkpoint(folder: Path) -> Path | None:
    found = []
    for path in (folder / CHECKPOINT_DIR).glob("*_steps.zip"):
        match = _CHECKPOINT_NAME.fullmatch(path.stem)
        if match:
            found.append((int(match.group("steps")), path))
    return max(found)[1] if found else None


def _beside(checkpoint: Path) -> tuple[Path, Path | None]:
    """The VecNormalize statistics and the replay buffer saved with a checkpoint."""
    match = _CHECKPOINT_NAME.fullmatch(checkpoint.stem)
    if match:
        prefix, steps = match.group("prefix"), match.group("steps")
        return (checkpoint.with_name(f"{prefix}_vecnormalize_{steps}_steps.pkl"),
                checkpoint.with_name(f"{prefix}_replay_buffer_{steps}_steps.pkl"))
    if checkpoint.name == BEST_MODEL_FILE:
        return checkpoint.with_name(BEST_VECNORM_FILE), None
    return checkpoint.with_name(VECNORM_FILE), None


def _run_folder_of(checkpoint: Path) -> Path:
    parent = checkpoint.parent
    return parent.parent if parent.name == CHECKPOINT_DIR else parent


def _progress_bar_available() -> bool:
    return all(importlib.util.find_spec(m) is not None for m in ("tqdm", "rich"))


def _vec_env(n_envs: int, seed: int, env_kwargs: dict[str, Any], subproc: bool,
             native: bool = False) -> Any:
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if native:
        from agents.vec_env import make_sb3_vec_env

        kwargs = {k: v for k, v in env_kwargs.items() if k != "max_episode_steps"}
        return make_sb3_vec_env("native", n_envs, seed, kwargs)

    # a worker process imports the module named before ":" (registering the env) itself
    env_id = f"uavbuoy_gym:{ENV_ID}" if subproc else ENV_ID
    return make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs,
                        vec_env_cls=SubprocVecEnv if subproc else DummyVecEnv)


def _read_history(folder: Path, upto: int) -> tuple[list[str], list[list[str]], dict | None]:
    """progress.csv rows and evaluations of a run up to ``upto`` timesteps (for a resume)."""
    header: list[str] = []
    rows: list[list[str]] = []
    path = folder / PROGRESS_FILE
    if path.is_file():
        with path.open(newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader, [])
            col = header.index("time/total_timesteps") if "time/total_timesteps" in header \
                else None
            for row in reader:
                try:
                    if col is not None and row[col] and float(row[col]) > upto:
                        continue
                except (ValueError, IndexError):
                    continue
                rows.append(row)
    evals = None
    path = folder / EVALUATIONS_FILE
    if path.is_file():
        with np.load(path) as data:
            keep = np.asarray(data["timesteps"]) <= upto
            evals = {k: np.asarray(data[k])[keep].tolist() for k in data.files
                     if len(data[k]) == len(keep)}
    return header, rows, evals


def _restore_progress(logger: Any, header: list[str], rows: list[list[str]]) -> None:
    """Put the earlier rows back at the top of the new progress.csv."""
    from stable_baselines3.common.logger import CSVOutputFormat

    if not header:
        return
    for fmt in logger.output_formats:
        if isinstance(fmt, CSVOutputFormat):
            writer = csv.writer(fmt.file, lineterminator="\n")
            writer.writerow(header)
            writer.writerows(rows)
            fmt.file.flush()
            fmt.keys = list(header)


def run(config: str | Path | Mapping[str, Any], out_dir: str | Path | None = None, *,
        seed: int | None = None, total_timesteps: int | None = None,
        resume: str | Path | None = None, progress_bar: bool = True,
        log_formats: tuple[str, ...] = ("csv",), verbose: int = 0) -> Path:
    """Train an agent from ``config`` and return its run folder.

    ``out_dir`` defaults to ``runs/<config-stem>-seed<seed>`` (with ``resume``: the run folder
    of the checkpoint); a non-empty folder is refused unless it is the run folder of the
    checkpoint resumed. ``seed`` and ``total_timesteps`` override the config's ``seed`` and
    ``n_timesteps``. ``resume`` is a
    checkpoint ``.zip`` (``RUN/checkpoints/rl_model_<N>_steps.zip``, or a run's ``model.zip``):
    the model, its VecNormalize statistics and (SAC/TD3) replay buffer saved beside it are
    loaded and training continues with ``reset_num_timesteps=False`` up to ``n_timesteps`` in
    all, with the checkpoint's hyperparameters. ``progress.csv`` is always written;
    ``log_formats`` may add ``tensorboard`` (and ``stdout``, ``log``, ``json``).

    Every user mistake raises :class:`ConfigError` before anything is written. Ctrl-C saves a
    checkpoint and raises :class:`TrainingInterrupted`.
    """
    cfg = load_config(config, seed=seed, total_timesteps=total_timesteps)
    formats = list(dict.fromkeys(["csv", *log_formats]))
    for fmt in formats:
        if fmt not in LOG_FORMATS:
            raise ConfigError(f"log: unknown format {fmt!r}; allowed: {', '.join(LOG_FORMATS)}")
    if "tensorboard" in formats and importlib.util.find_spec("tensorboard") is None:
        raise ConfigError("log: tensorboard needs the tensorboard package (pip install "
                          "tensorboard)")
    if verbose > 0 and "stdout" not in formats:
        formats.append("stdout")

    ckpt = vecnorm_path = replay_path = None
    if resume is not None:
        ckpt = Path(resume)
        if ckpt.suffix != ".zip" or not ckpt.is_file():
            raise ConfigError(f"resume: {ckpt} is not a checkpoint .zip file")
        vecnorm_path, replay_path = _beside(ckpt)
        if cfg.normalize and not vecnorm_path.is_file():
            raise ConfigError(f"resume: the config normalises but {vecnorm_path} (the "
                              "VecNormalize statistics of the checkpoint) is missing")
        if not cfg.normalize and vecnorm_path.is_file():
            raise ConfigError(f"resume: the config has normalize false but the checkpoint "
                              f"was trained with VecNormalize ({vecnorm_path})")
    folder = Path(out_dir) if out_dir is not None else (
        _run_folder_of(ckpt) if ckpt is not None else _default_out(cfg))
    own = ckpt is not None and folder.resolve() == _run_folder_of(ckpt).resolve()
    if not own and folder.exists() and any(folder.iterdir()):
        latest = _latest_checkpoint(folder)
        how = f" or continue it with --resume {latest}" if latest else ""
        raise ConfigError(f"out: {folder} is not empty; choose another folder{how}")

    obs_space, act_space = check_env_kwargs(cfg)

    import torch

    torch.set_num_threads(cfg.torch_threads)
    venv = eval_venv = None
    try:
        venv = _vec_env(cfg.n_envs, cfg.seed, cfg.env_kwargs, cfg.vec_env == "subproc",
                        cfg.vec_env == "native")
        if cfg.eval_freq > 0:
            # the same wrapper stack as training, so that sync_envs_normalization finds it
            eval_venv = _vec_env(1, cfg.eval_seed, cfg.eval_env_kwargs, False,
                                 cfg.vec_env == "native")
        model, venv, eval_venv, start = _build_model(cfg, venv, eval_venv, ckpt, vecnorm_path,
                                                     replay_path, verbose)
        if start >= cfg.n_timesteps:
            raise ConfigError(f"resume: the checkpoint is at {start} steps, n_timesteps is "
                              f"{cfg.n_timesteps}; give more with --timesteps")
        return _train(cfg, folder, model, venv, eval_venv, start, ckpt, replay_path,
                      obs_space, act_space, formats, progress_bar, verbose)
    finally:
        for env in (venv, eval_venv):
            if env is not None:
                env.close()


def _build_model(cfg: TrainConfig, venv: Any, eval_venv: Any, ckpt: Path | None,
                 vecnorm_path: Path | None, replay_path: Path | None,
                 verbose: int) -> tuple[Any, Any, Any, int]:
    """The model (new, or loaded from ``ckpt``) on the (normalised) envs."""
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
    from stable_baselines3.common.vec_env import VecNormalize

    cls = _algo_class(cfg.algo)
    if cfg.normalize:
        if ckpt is not None:
            venv = VecNormalize.load(str(vecnorm_path), venv)
            venv.training = True
        else:
            venv = VecNormalize(venv, **cfg.normalize_kwargs)
        if eval_venv is not None:
            kw = {k: v for k, v in cfg.normalize_kwargs.items() if k != "norm_reward"}
            eval_venv = VecNormalize(eval_venv, training=False, norm_reward=False, **kw)
    if ckpt is not None:
        try:
            model = cls.load(str(ckpt), env=venv, print_system_info=False, verbose=verbose)
        except Exception as exc:
            raise ConfigError(f"resume: cannot continue {ckpt} as {cls.__name__} "
                              f"({type(exc).__name__}: {' '.join(str(exc).split())})") from None
        if replay_path is not None and cfg.algo in OFF_POLICY:
            if replay_path.is_file():
                model.load_replay_buffer(str(replay_path))
            else:
                warnings.warn(f"resume: no replay buffer {replay_path}; the replay buffer "
                              "starts empty", stacklevel=3)
        start = int(model.num_timesteps)
        # new draws for the rest of the run (not a replay of its first episodes), reproducible
        model.set_random_seed(int(np.random.SeedSequence([cfg.seed, start]).generate_state(1)[0]))
        return model, venv, eval_venv, start
    kwargs = dict(cfg.hyperparams)
    if cfg.noise is not None:
        n = int(np.prod(venv.action_space.shape))
        noise_cls = NormalActionNoise if cfg.noise[0] == "normal" else \
            OrnsteinUhlenbeckActionNoise
        kwargs["action_noise"] = noise_cls(mean=np.zeros(n), sigma=cfg.noise[1] * np.ones(n))
    try:
        model = cls(cfg.policy, venv, seed=cfg.seed, verbose=verbose, **kwargs)
    except (TypeError, ValueError, AssertionError) as exc:
        raise ConfigError(f"{ENV_ID}: the {cls.__name__} hyperparameters are not usable "
                          f"({type(exc).__name__}: {' '.join(str(exc).split())})") from None
    return model, venv, eval_venv, 0


def _callbacks(cfg: TrainConfig, folder: Path, eval_venv: Any, history: dict | None,
               verbose: int) -> tuple[list[Any], Any, Any]:
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback

    class SaveBestStats(BaseCallback):
        """Save the VecNormalize statistics that go with best_model.zip."""

        def _on_step(self) -> bool:
            vn = self.model.get_vec_normalize_env()
            if vn is not None:
                vn.save(str(folder / BEST_VECNORM_FILE))
            return True

    class HeldOutEval(EvalCallback):
        """EvalCallback that replays the same held-out episodes at every evaluation."""

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.seed(cfg.eval_seed)
            return super()._on_step()

    class Checkpoint(CheckpointCallback):
        """CheckpointCallback that keeps the replay buffer of the latest checkpoint only."""

        last_replay: Path | None = None

        def _on_step(self) -> bool:
            if self.n_calls % self.save_freq == 0:
                self.save_now()
            return True

        def save_now(self) -> Path:
            path = Path(self._checkpoint_path(extension="zip"))
            self.model.save(str(path))
            vn = self.model.get_vec_normalize_env()
            if self.save_vecnormalize and vn is not None:
                vn.save(self._checkpoint_path("vecnormalize_", extension="pkl"))
            if self.save_replay_buffer and getattr(self.model, "replay_buffer", None) is not None:
                replay = Path(self._checkpoint_path("replay_buffer_", extension="pkl"))
                self.model.save_replay_buffer(str(replay))
                if self.last_replay is not None and self.last_replay != replay:
                    self.last_replay.unlink(missing_ok=True)
                self.last_replay = replay
            return path

    callbacks: list[Any] = []
    evaluator = None
    if eval_venv is not None:
        evaluator = HeldOutEval(
            eval_venv, callback_on_new_best=SaveBestStats() if cfg.normalize else None,
            n_eval_episodes=cfg.n_eval_episodes, eval_freq=max(cfg.eval_freq // cfg.n_envs, 1),
            log_path=str(folder), best_model_save_path=str(folder),
            deterministic=cfg.eval_deterministic, verbose=verbose, warn=False,
        )
        if history:
            evaluator.evaluations_timesteps = list(history.get("timesteps", []))
            evaluator.evaluations_results = list(history.get("results", []))
            evaluator.evaluations_length = list(history.get("ep_lengths", []))
            evaluator.evaluations_successes = list(history.get("successes", []))
            if evaluator.evaluations_results:
                evaluator.best_mean_reward = float(max(np.mean(r) for r in
                                                       evaluator.evaluations_results))
        callbacks.append(evaluator)
    saver = Checkpoint(max(cfg.checkpoint_freq // cfg.n_envs, 1) if cfg.checkpoint_freq
                       else 2**62, str(folder / CHECKPOINT_DIR), name_prefix=CHECKPOINT_PREFIX,
                       save_replay_buffer=cfg.algo in OFF_POLICY, save_vecnormalize=True,
                       verbose=verbose)
    callbacks.append(saver)
    return callbacks, evaluator, saver


def _train(cfg: TrainConfig, folder: Path, model: Any, venv: Any, eval_venv: Any, start: int,
           ckpt: Path | None, replay_path: Path | None, obs_space: Any, act_space: Any,
           formats: list[str], progress_bar: bool, verbose: int) -> Path:
    from stable_baselines3.common.logger import configure

    header, rows, history = ([], [], None) if ckpt is None else \
        _read_history(_run_folder_of(ckpt), start)
    folder.mkdir(parents=True, exist_ok=True)
    _write_config(cfg, folder)
    logger = configure(str(folder), formats)
    _restore_progress(logger, header, rows)
    model.set_logger(logger)
    callbacks, evaluator, saver = _callbacks(cfg, folder, eval_venv, history, verbose)
    if progress_bar and not _progress_bar_available():
        warnings.warn("no progress bar: it needs tqdm and rich (pip install tqdm rich)",
                      stacklevel=3)
        progress_bar = False

    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Training and eval env are not of the same")
            model.learn(cfg.n_timesteps - start, callback=callbacks,
                        reset_num_timesteps=ckpt is None, progress_bar=progress_bar)
    except KeyboardInterrupt:
        saver.num_timesteps = model.num_timesteps
        path = saver.save_now()
        logger.close()
        raise TrainingInterrupted(path, int(model.num_timesteps)) from None
    wall = time.perf_counter() - t0
    saver.num_timesteps = model.num_timesteps
    if _latest_checkpoint(folder) != Path(saver._checkpoint_path(extension="zip")):
        saver.save_now()  # the final state is resumable too (e.g. with a larger --timesteps)

    model.save(str(folder / MODEL_FILE))
    if cfg.normalize:
        model.get_vec_normalize_env().save(str(folder / VECNORM_FILE))
    logger.close()
    trained = int(model.num_timesteps) - start
    meta: dict[str, Any] = {
        "algo": cfg.algo,
        "env_id": ENV_ID,
        "env_kwargs": _plain(cfg.env_kwargs),
        "observation_space": space_signature(obs_space),
        "action_space": space_signature(act_space),
        "normalize": cfg.normalize,
        "seed": cfg.seed,
        "n_timesteps": int(model.num_timesteps),
        "wall_clock_s": round(wall, 3),
        "steps_per_s": round(trained / wall, 1) if wall > 0 else None,
        "config_file": str(cfg.source) if cfg.source is not None else None,
        "n_envs": cfg.n_envs,
        "eval": {
            "env_kwargs": _plain(cfg.eval_env_kwargs), "seed": cfg.eval_seed,
            "n_eval_episodes": cfg.n_eval_episodes, "eval_freq": cfg.eval_freq,
            "best_mean_reward": _finite(evaluator.best_mean_reward) if evaluator else None,
            "last_mean_reward": _finite(evaluator.last_mean_reward) if evaluator else None,
        },
        "resumed_from": str(ckpt) if ckpt is not None else None,
        "resumed_at_timesteps": start if ckpt is not None else None,
        **provenance(),
    }
    write_meta(folder, meta)
    plot_training_curve(folder, title=f"{cfg.algo.upper()} on {ENV_ID}")
    return folder


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _write_config(cfg: TrainConfig, folder: Path) -> None:
    text = (f"# resolved by uavbuoy train from {cfg.source or 'a mapping'}; runs as it is with\n"
            f"# uavbuoy train {folder / CONFIG_FILE}\n")
    (folder / CONFIG_FILE).write_text(text + yaml.safe_dump(cfg.resolved, sort_keys=False))


def plot_training_curve(folder: str | Path, title: str = "") -> Path:
    """``training_curve.png`` of a run folder: the training episode return
    (``rollout/ep_rew_mean`` of progress.csv) and the held-out eval return (evaluations.npz,
    mean +- std) against environment steps."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    folder = Path(folder)
    fig = Figure(figsize=(7, 4), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    steps, returns = [], []
    path = folder / PROGRESS_FILE
    if path.is_file():
        with path.open(newline="") as fh:
            for row in csv.DictReader(fh):
                x, y = row.get("time/total_timesteps"), row.get("rollout/ep_rew_mean")
                if x and y:
                    steps.append(float(x))
                    returns.append(float(y))
    if steps:
        ax.plot(steps, returns, label="training (rollout/ep_rew_mean)", color="C0")
    path = folder / EVALUATIONS_FILE
    if path.is_file():
        with np.load(path) as data:
            t = np.asarray(data["timesteps"], dtype=float)
            res = np.asarray(data["results"], dtype=float).reshape(len(t), -1)
        if len(t):
            mean, std = res.mean(axis=1), res.std(axis=1)
            ax.plot(t, mean, "o-", color="C1", markersize=3, label="held-out eval (mean ± std)")
            ax.fill_between(t, mean - std, mean + std, color="C1", alpha=0.25)
    if not ax.lines:
        ax.text(0.5, 0.5, "no episode finished yet", ha="center", va="center",
                transform=ax.transAxes)
    else:
        ax.legend(loc="best")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return")
    ax.set_title(title or folder.name)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = folder / CURVE_FILE
    fig.savefig(out)
    return out


# --- command line -----------------------------------------------------------------------------


def _count(text: str) -> int:
    """A positive step count; ``2e6`` is accepted."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value.is_integer() or value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1: {text!r}")
    return int(value)


def add_train_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``uavbuoy train`` to ``parser``."""
    parser.add_argument("config", metavar="CONFIG",
                        help="training config, e.g. configs/train/ppo_direct.yaml")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="run folder (default: runs/<config-stem>-seed<seed>, or the "
                             "checkpoint's run folder with --resume)")
    parser.add_argument("--seed", metavar="N", type=int, default=None,
                        help="override the config's seed")
    parser.add_argument("--timesteps", metavar="N", type=_count, default=None,
                        help="override n_timesteps (the total, also when resuming)")
    parser.add_argument("--resume", metavar="CHECKPOINT", default=None,
                        help="continue from RUN/checkpoints/rl_model_<N>_steps.zip")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--log", action="append", choices=("csv", "tensorboard"), default=None,
                        help="logger output, repeatable (progress.csv is always written)")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="print SB3's training log")


def train_from_args(args: argparse.Namespace) -> int:
    """Run ``uavbuoy train``; 0 on success, 2 after one ``uavbuoy: error:`` line for a user
    mistake, 130 when interrupted (a checkpoint is saved and the resume command printed)."""
    try:
        folder = run(args.config, args.out, seed=args.seed, total_timesteps=args.timesteps,
                     resume=args.resume, progress_bar=not args.no_progress,
                     log_formats=tuple(getattr(args, "log", None) or ("csv",)),
                     verbose=getattr(args, "verbose", 0))
    except TrainingInterrupted as exc:
        print(f"uavbuoy: interrupted at {exc.num_timesteps} steps; continue with: uavbuoy "
              f"train {args.config} --resume {exc.checkpoint}", file=sys.stderr)
        return 130
    except (ConfigError, AgentError) as exc:
        print(f"uavbuoy: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    print(f"wrote {folder}")
    return 0
