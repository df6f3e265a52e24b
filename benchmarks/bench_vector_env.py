"""The natively batched vector env against ``SyncVectorEnv`` of the same single env, and PPO
training speed with the native env against ``SubprocVecEnv``.

Both sides are measured in the same run, alternately, and the ratio is what to read.

    python benchmarks/bench_vector_env.py [--sizes 1 64 1024 8192] [--ppo-steps 20000]
        [--ppo-envs 8 16 64] [--subproc-max-envs 16] [--rounds 1]
        [--ppo-settings sb3-defaults light configs/train/ppo_direct.yaml]

``--rounds R`` repeats each PPO row R times, native then ``SubprocVecEnv`` in every round, and
prints the medians with their ranges: on a shared host one round's ratio moves by a tenth.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import gymnasium as gym
import numpy as np
from bench_simulation import machine_description

import uavbuoy_gym

ENV_ID = uavbuoy_gym.ENV_ID


def env_steps_per_s(venv: gym.vector.VectorEnv, seconds: float = 2.0) -> float:
    """Env-steps per second of ``venv`` under a constant towing action."""
    n = venv.num_envs
    venv.reset(seed=0)
    act = np.tile(np.array([-0.45, 0.0], dtype=np.float32), (n, 1))
    venv.step(act)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        venv.step(act)
        steps += 1
    return n * steps / (time.perf_counter() - t0)


def vector_table(sizes: list[int], seconds: float) -> list[tuple[int, float, float]]:
    """(N, native env-steps/s, sync env-steps/s)."""
    rows = []
    for n in sizes:
        native = gym.make_vec(ENV_ID, num_envs=n)
        sync = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync")
        a = env_steps_per_s(native, seconds)
        b = env_steps_per_s(sync, seconds) if n <= 1024 else float("nan")
        rows.append((n, a, b))
        native.close()
        sync.close()
    return rows


#: PPO's settings for the training-speed rows: ``sb3-defaults`` is PPO as Stable-Baselines3
#: ships it (MlpPolicy, n_steps 2048, batch 64, 10 epochs), the learner a user starts from;
#: ``light`` is a cheap learner (short rollouts, five epochs on batches of 256), which gives the
#: env its largest share; a path is a training config of ``uavbuoy train`` (its
#: hyperparameters, normalisation and env options)
SB3_DEFAULTS = "sb3-defaults"
LIGHT = "light"


def _ppo_setting(setting: str) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any] | None]:
    """(PPO keywords, env options, VecNormalize keywords or None) of a setting."""
    if setting == SB3_DEFAULTS:
        return {"policy": "MlpPolicy"}, {}, None
    if setting == LIGHT:
        return {"policy": "MlpPolicy", "n_steps": 256, "batch_size": 256, "n_epochs": 5}, {}, None
    from agents.training import load_config

    cfg = load_config(setting)
    if cfg.algo != "ppo":
        raise SystemExit(f"--ppo-settings: {setting} trains {cfg.algo}, not ppo")
    hyper = {"policy": cfg.policy, **cfg.hyperparams}
    return hyper, dict(cfg.env_kwargs), (cfg.normalize_kwargs if cfg.normalize else None)


def ppo_steps_per_s(kind: str, n_envs: int, steps: int, setting: str = LIGHT
                    ) -> tuple[float, float]:
    """PPO training steps per second with the given vec env kind (one torch thread) and PPO
    ``setting``, and the share of the training wall-clock spent inside the vec env's step
    (under ``VecNormalize``, which is the learner's side)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnvWrapper, VecNormalize

    from agents.vec_env import make_sb3_vec_env

    class Timed(VecEnvWrapper):
        spent = 0.0

        def reset(self) -> np.ndarray:
            return self.venv.reset()

        def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
            t = time.perf_counter()
            out = self.venv.step_wait()
            Timed.spent += time.perf_counter() - t
            return out

    torch.set_num_threads(1)
    hyper, env_kwargs, normalize = _ppo_setting(setting)
    venv = Timed(make_sb3_vec_env(kind, n_envs, seed=0, env_kwargs=env_kwargs))
    if normalize is not None:
        venv = VecNormalize(venv, **normalize)
    model = PPO(env=venv, seed=0, verbose=0, **hyper)
    model.learn(n_envs * model.n_steps)  # warm-up: compilation, first rollout
    Timed.spent = 0.0
    t0 = time.perf_counter()
    model.learn(max(steps, n_envs * model.n_steps), reset_num_timesteps=False)
    dt = time.perf_counter() - t0
    done = model.num_timesteps - n_envs * model.n_steps
    venv.close()
    return done / dt, Timed.spent / dt


def main() -> None:
    """Print both tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 8192])
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--ppo-steps", type=int, default=20000)
    parser.add_argument("--ppo-envs", type=int, nargs="+", default=[8, 16, 64],
                        help="n_envs of the PPO rows")
    parser.add_argument("--subproc-max-envs", type=int, default=16,
                        help="SubprocVecEnv runs the rows up to this n_envs only: one process "
                             "per env, each about 430 MB with torch loaded (64 of them do not "
                             "fit in 24 GB)")
    parser.add_argument("--rounds", type=int, default=1,
                        help="PPO rows: rounds of native then SubprocVecEnv, interleaved; "
                             "with more than one, each number is the median of the rounds "
                             "with their range in brackets (the ratios per round)")
    parser.add_argument("--ppo-settings", nargs="+",
                        default=[SB3_DEFAULTS, LIGHT, "configs/train/ppo_direct.yaml"],
                        help=f"{SB3_DEFAULTS!r}, {LIGHT!r} or training configs (PPO) whose "
                             "settings to train with")
    args = parser.parse_args()
    for key, value in machine_description().items():
        print(f"{key}: {value}")
    print("\n| N | native env-steps/s | native physics steps/s | SyncVectorEnv env-steps/s | "
          "ratio |\n|---|---|---|---|---|")
    substeps = gym.make(ENV_ID).unwrapped.n_substeps
    for n, a, b in vector_table(args.sizes, args.seconds):
        ratio = a / b if b == b else float("nan")
        print(f"| {n} | {a:,.0f} | {a * substeps:,.0f} | {b:,.0f} | {ratio:.1f} |")
    if args.ppo_steps <= 0:
        return
    print("\nPPO, one torch thread; env share: the part of the training wall-clock inside the "
          "env's step (target for the native env: at most 5 %); env-free bound: the steps/s of "
          "the same learner with an env that costs nothing, native steps/s / (1 - env share), "
          "over SubprocVecEnv's: no env can give a larger speed-up at that setting\n\n"
          "| PPO setting | n_envs | native steps/s | env share | SubprocVecEnv steps/s | "
          "env share | native / Subproc | env-free bound / Subproc |\n"
          "|---|---|---|---|---|---|---|---|")
    if args.rounds < 1:
        parser.error(f"--rounds: must be at least 1, got {args.rounds}")
    for setting in args.ppo_settings:
        for n in args.ppo_envs:
            rows = [_ppo_round(n, args.ppo_steps, setting, n <= args.subproc_max_envs)
                    for _ in range(args.rounds)]
            native, share, sub, sub_share, ratio, bound = zip(*rows, strict=True)
            cells = [_spread(native, "{:,.0f}"), _spread(share, "{:.1%}")]
            if n <= args.subproc_max_envs:
                cells += [_spread(sub, "{:,.0f}"), _spread(sub_share, "{:.1%}"),
                          _spread(ratio, "{:.2f}"), _spread(bound, "{:.2f}")]
            else:
                cells += ["-"] * 4
            print(f"| {setting} | {n} | {' | '.join(cells)} |", flush=True)


def _ppo_round(n: int, steps: int, setting: str, subproc: bool
               ) -> tuple[float, float, float, float, float, float]:
    """One round of a PPO row: native steps/s and env share, then (if ``subproc``)
    ``SubprocVecEnv``'s, the ratio and the env-free bound (NaN without)."""
    native, share = ppo_steps_per_s("native", n, steps, setting)
    if not subproc:
        nan = float("nan")
        return native, share, nan, nan, nan, nan
    sub, sub_share = ppo_steps_per_s("subproc", n, steps, setting)
    return native, share, sub, sub_share, native / sub, native / (1.0 - share) / sub


def _spread(values: tuple[float, ...], fmt: str) -> str:
    """One number as ``fmt``, or the median of several with their range."""
    if len(values) == 1:
        return fmt.format(values[0])
    lo, mid, hi = np.min(values), np.median(values), np.max(values)
    return f"{fmt.format(mid)} [{fmt.format(lo)}–{fmt.format(hi)}]"


if __name__ == "__main__":
    main()
