"""The folder of a trained agent, shared by training, evaluation and the shipped agents.

A run folder (``runs/NAME`` while training, ``agents/pretrained/NAME`` once shipped) holds:

* ``model.zip`` -- the SB3 model;
* ``vecnormalize.pkl`` -- its ``VecNormalize`` statistics, when trained with ``normalize``;
* ``config.yaml`` -- the resolved training config (zoo format, see ``configs/train``);
* ``meta.json`` -- algorithm, env id and version, env kwargs, observation and action spaces,
  whether normalisation is used, seed, timesteps, wall-clock, package versions, git commit and
  hardware (:func:`provenance`);
* ``progress.csv`` / ``evaluations.npz`` and ``training_curve.png`` -- the learning curve.

:func:`load_agent` refuses a folder whose spaces or env version do not match the env it is to
run in, or whose normalisation statistics are missing.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from agents.files import write_text_atomic

META_FILE = "meta.json"
MODEL_FILE = "model.zip"
VECNORM_FILE = "vecnormalize.pkl"
CONFIG_FILE = "config.yaml"
PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"


class AgentError(ValueError):
    """A saved agent that cannot be used with the requested env; the message says why."""


def provenance() -> dict[str, Any]:
    """Package versions, git commit and hardware of this process (for ``meta.json``)."""
    versions = {}
    for pkg in ("uavbuoy-gym", "stable-baselines3", "torch", "gymnasium", "numpy", "numba"):
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
            cwd=Path(__file__).resolve().parent,
        ).stdout.strip()
        dirty = bool(subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
            text=True, check=True, cwd=Path(__file__).resolve().parent,
        ).stdout.strip())
    except (OSError, subprocess.CalledProcessError):
        commit, dirty = None, None
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "versions": versions,
        "python": platform.python_version(),
        "git_commit": commit,
        "git_dirty": dirty,
        "hardware": {"cpu": cpu, "cores": os.cpu_count(), "machine": platform.machine(),
                     "system": platform.system()},
    }


def space_signature(space: Any) -> dict[str, Any]:
    """A JSON-able description of a Box space (shape, dtype, bounds)."""
    return {
        "shape": list(space.shape),
        "dtype": str(space.dtype),
        "low": float(np.min(space.low)),
        "high": float(np.max(space.high)),
    }


def write_meta(folder: Path, meta: dict[str, Any]) -> None:
    """Write ``meta.json`` atomically."""
    folder.mkdir(parents=True, exist_ok=True)
    write_text_atomic(folder / META_FILE, json.dumps(meta, indent=2, sort_keys=True))


def read_meta(folder: Path) -> dict[str, Any]:
    """``meta.json`` of a run folder."""
    path = folder / META_FILE
    if not path.is_file():
        raise AgentError(f"{folder}: no {META_FILE}; not a uavbuoy agent folder")
    return json.loads(path.read_text())


def resolve_agent(name_or_path: str) -> Path:
    """A shipped agent's name (``agents/pretrained/NAME``) or a path to a run folder."""
    path = Path(name_or_path)
    if path.is_dir():
        return path
    if path.suffix == ".zip" and path.is_file():
        return path.parent
    shipped = PRETRAINED_DIR / name_or_path
    if shipped.is_dir():
        return shipped
    known = sorted(p.name for p in PRETRAINED_DIR.iterdir() if p.is_dir()) \
        if PRETRAINED_DIR.is_dir() else []
    raise AgentError(f"policy {name_or_path!r}: no such agent folder; shipped agents: "
                     f"{', '.join(known) or '(none)'}, or give a path to a run folder")


@dataclass
class LoadedAgent:
    """A saved SB3 model with its normalisation, usable like a policy (``predict``)."""

    model: Any
    vecnormalize: Any | None
    meta: dict[str, Any]
    folder: Path

    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """SB3 ``predict`` on raw env observations (normalised here if the agent was)."""
        obs = np.asarray(observation)
        if self.vecnormalize is not None:
            obs = self.vecnormalize.normalize_obs(obs)
        return self.model.predict(obs, state=state, episode_start=episode_start,
                                  deterministic=deterministic)

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """The env options the agent was trained with."""
        return dict(self.meta.get("env_kwargs", {}))


def check_compatible(meta: dict[str, Any], env: Any, folder: Path) -> None:
    """Refuse an agent whose env id/version or spaces differ from ``env``'s."""
    spec = getattr(env, "spec", None) or getattr(env.unwrapped, "spec", None)
    env_id = spec.id if spec is not None else None
    if env_id is not None and meta.get("env_id") != env_id:
        raise AgentError(f"{folder}: trained on {meta.get('env_id')!r}, asked to run on "
                         f"{env_id!r} (env version mismatch)")
    for key, space in (("observation_space", env.observation_space),
                       ("action_space", env.action_space)):
        want = meta.get(key)
        have = space_signature(space)
        if want != have:
            raise AgentError(f"{folder}: {key} mismatch: the agent expects {want}, the env has "
                             f"{have}")


def load_agent(name_or_path: str, env: Any | None = None) -> LoadedAgent:
    """Load a run folder; with ``env``, check that the agent fits it first."""
    folder = resolve_agent(name_or_path)
    meta = read_meta(folder)
    if env is not None:
        check_compatible(meta, env, folder)
    model_path = folder / MODEL_FILE
    if not model_path.is_file():
        raise AgentError(f"{folder}: {MODEL_FILE} is missing")
    vecnorm = None
    if meta.get("normalize"):
        vn_path = folder / VECNORM_FILE
        if not vn_path.is_file():
            raise AgentError(f"{folder}: trained with normalisation but {VECNORM_FILE} is "
                             "missing; refusing to run it on raw observations")
        import pickle

        with vn_path.open("rb") as fh:
            vecnorm = pickle.load(fh)
        vecnorm.training = False
        vecnorm.norm_reward = False
    from stable_baselines3 import PPO, SAC, TD3

    algos = {"ppo": PPO, "sac": SAC, "td3": TD3}
    algo = meta.get("algo")
    if algo not in algos:
        raise AgentError(f"{folder}: unknown algorithm {algo!r}; allowed: {', '.join(algos)}")
    model = algos[algo].load(model_path, device="cpu")
    return LoadedAgent(model, vecnorm, meta, folder)
