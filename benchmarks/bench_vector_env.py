"""The natively batched vector env against ``SyncVectorEnv`` of the same single env, and PPO
training speed with the native env against ``SubprocVecEnv``.

Both sides are measured in the same run, alternately, and the ratio is what to read.

    python benchmarks/bench_vector_env.py [--sizes 1 64 1024 8192] [--ppo-steps 20000]
"""

from __future__ import annotations

import argparse
import time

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


def ppo_steps_per_s(kind: str, n_envs: int, steps: int) -> tuple[float, float]:
    """PPO training steps per second with the given vec env kind (one torch thread), and the
    share of the training wall-clock spent inside the vec env's step."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnvWrapper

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
    venv = Timed(make_sb3_vec_env(kind, n_envs, seed=0))
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, n_epochs=5, seed=0, verbose=0)
    model.learn(n_envs * 256)  # warm-up: compilation, first rollout
    Timed.spent = 0.0
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    dt = time.perf_counter() - t0
    venv.close()
    return steps / dt, Timed.spent / dt


def main() -> None:
    """Print both tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 8192])
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--ppo-steps", type=int, default=20000)
    parser.add_argument("--ppo-envs", type=int, default=8)
    args = parser.parse_args()
    for key, value in machine_description().items():
        print(f"{key}: {value}")
    print("\n| N | native env-steps/s | native physics steps/s | SyncVectorEnv env-steps/s | "
          "ratio |\n|---|---|---|---|---|")
    substeps = gym.make(ENV_ID).unwrapped.n_substeps
    for n, a, b in vector_table(args.sizes, args.seconds):
        ratio = a / b if b == b else float("nan")
        print(f"| {n} | {a:,.0f} | {a * substeps:,.0f} | {b:,.0f} | {ratio:.1f} |")
    if args.ppo_steps > 0:
        native, share = ppo_steps_per_s("native", args.ppo_envs, args.ppo_steps)
        subproc, sub_share = ppo_steps_per_s("subproc", args.ppo_envs, args.ppo_steps)
        print(f"\nPPO ({args.ppo_envs} envs, 1 torch thread): native {native:,.0f} steps/s, "
              f"SubprocVecEnv {subproc:,.0f} steps/s, ratio {native / subproc:.2f}")
        print(f"share of PPO wall-clock inside the env's step: native {share:.1%}, "
              f"SubprocVecEnv {sub_share:.1%} (target for the native env: at most 5 %)")


if __name__ == "__main__":
    main()
