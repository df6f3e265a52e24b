"""``env.step`` throughput of ``gymnasium.make("uavbuoy/UAVBuoy-v0")`` against ``CartPole-v1``.

Both envs are created with ``gymnasium.make`` (so both carry the same wrappers: TimeLimit,
OrderEnforcing, PassiveEnvChecker) and stepped with random actions, resetting when an episode
ends, alternately in several rounds so that the machine's noise hits both alike. The ratio of
the two per-step costs is what to read; the target is at most 1.5 (aim: 1.0).

    python benchmarks/bench_env_step.py [--steps 20000] [--rounds 5] [--profile default]
        [--cable rigid|elastic]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
from bench_simulation import machine_description

import uavbuoy_gym


def time_steps(env: gym.Env, actions: np.ndarray) -> float:
    """Seconds per ``env.step`` over ``actions``, resets excluded from the count."""
    env.reset(seed=0)
    spent = 0.0
    for a in actions:
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(a)
        spent += time.perf_counter() - t0
        if term or trunc:
            env.reset()
    return spent / len(actions)


def run(steps: int = 20000, rounds: int = 5, **env_kwargs: object) -> dict[str, float]:
    """Median per-step cost of both envs (s) and their ratio."""
    ours = gym.make(uavbuoy_gym.ENV_ID, **env_kwargs)
    cart = gym.make("CartPole-v1")
    rng = np.random.default_rng(0)
    # random actions around a towing command, so that episodes are not all cut short
    acts = np.clip(rng.normal([-0.45, 0.0], [0.05, 0.1], (steps, 2)), -1, 1).astype(np.float32)
    cart_acts = rng.integers(0, 2, steps)
    time_steps(ours, acts[:200])  # compile and warm up
    a, b = [], []
    for _ in range(rounds):
        a.append(time_steps(ours, acts))
        b.append(time_steps(cart, cart_acts))
    t_ours, t_cart = float(np.median(a)), float(np.median(b))
    return {"uavbuoy_s": t_ours, "cartpole_s": t_cart, "ratio": t_ours / t_cart,
            "substeps": ours.unwrapped.n_substeps}


def main() -> None:
    """Print the measurement."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--profile", default="default", choices=("default", "icra2021"))
    parser.add_argument("--cable", default=None, choices=("rigid", "elastic"),
                        help="cable model (default: the profile's, elastic under default)")
    args = parser.parse_args()
    r = run(args.steps, args.rounds, profile=args.profile, cable=args.cable)
    for key, value in machine_description().items():
        print(f"{key}: {value}")
    cable = args.cable or ("rigid" if args.profile == "icra2021" else "elastic")
    print(f"UAVBuoy-v0 ({args.profile} profile, {cable} cable, {r['substeps']} physics substeps): "
          f"{r['uavbuoy_s'] * 1e6:.2f} us/step, {1 / r['uavbuoy_s']:.0f} steps/s")
    print(f"CartPole-v1: {r['cartpole_s'] * 1e6:.2f} us/step, {1 / r['cartpole_s']:.0f} steps/s")
    print(f"ratio UAVBuoy/CartPole: {r['ratio']:.2f} (target <= 1.5, aim 1.0)")


if __name__ == "__main__":
    main()
