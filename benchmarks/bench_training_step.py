"""The native vector env's step as a training loop sees it: warm, and with a learner's update
between steps.

In PPO the learner's forward pass, backward pass and optimiser step run between two env
steps and leave the caches to the env cold; the env's share of the training wall-clock
(``bench_vector_env.py``) is set by that cold step, not by the warm one a loop of steps
times. This script times the SB3 adapter's step and its parts, alternately warm and after a
stand-in learner update (an MLP of the PPO policy's size: a forward pass of the batch of
observations, then a forward, backward and Adam step on a batch of 256), in several rounds:

* ``kernel``: the compiled control step of all envs (``UAVBuoyVectorEnv``'s bound kernel);
* ``reference``: the residual mode's reference update (the FSVC's commands of every env,
  shown in the observations), where the config has one;
* ``step_arrays``: the vector env's step without infos (kernel, outcome, reference);
* ``step_wait``: the SB3 adapter's step (``agents.vec_env.NativeVecEnv``), what the share
  counts.

    python benchmarks/bench_training_step.py [--config configs/train/ppo_residual.yaml]
        [--envs 8] [--rounds 6] [--steps 200]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np
import torch
from bench_simulation import machine_description

from agents.training import load_config
from agents.vec_env import NativeVecEnv


def learner_update(n_envs: int, n_obs: int) -> Callable[[], None]:
    """A stand-in for what PPO does between two env steps: the policy's forward pass on the
    envs' observations and one minibatch update ([64, 64] tanh MLP, batch 256, Adam)."""
    net = torch.nn.Sequential(torch.nn.Linear(n_obs, 64), torch.nn.Tanh(),
                              torch.nn.Linear(64, 64), torch.nn.Tanh(), torch.nn.Linear(64, 2))
    opt = torch.optim.Adam(net.parameters())
    batch = torch.randn(256, n_obs)
    obs = torch.zeros(n_envs, n_obs)

    def update() -> None:
        with torch.no_grad():
            net(obs)
        loss = net(batch).square().mean()
        opt.zero_grad()
        loss.backward()
        opt.step()

    return update


def time_parts(config: str, n_envs: int, rounds: int, steps: int) -> dict[str, list[float]]:
    """Per round and part, the mean µs per call, keyed ``"<part> warm"`` and
    ``"<part> cold"`` (cold: after a learner update)."""
    cfg = load_config(config)
    adapter = NativeVecEnv(n_envs, seed=0, threads=False, **cfg.env_kwargs)
    adapter.reset()
    venv = adapter.venv
    actions = np.zeros((n_envs, 2), dtype=np.float32)

    def kernel() -> None:
        venv._set_actions(actions)
        venv._kernel(*venv._step_all, venv._no_actions)

    def step_wait() -> None:
        adapter.step_async(actions)
        adapter.step_wait()

    parts: dict[str, Callable[[], None]] = {"kernel": kernel}
    if venv._ref_update is not None:
        parts["reference"] = lambda: venv._update_reference(venv._all)
    parts["step_arrays"] = lambda: venv.step_arrays(actions, np.float32)
    parts["step_wait"] = step_wait
    torch.set_num_threads(1)
    learner = learner_update(n_envs, venv.single_observation_space.shape[0])
    for _ in range(steps):  # compilation, first touches
        step_wait()
        learner()
    out: dict[str, list[float]] = {}
    for _ in range(rounds):
        for name, part in parts.items():
            for cold in (False, True):
                spent = 0.0
                for _ in range(steps):
                    if cold:
                        learner()
                    t0 = time.perf_counter()
                    part()
                    spent += time.perf_counter() - t0
                out.setdefault(f"{name} {'cold' if cold else 'warm'}", []).append(
                    spent / steps * 1e6)
    adapter.close()
    return out


def main() -> None:
    """Print the machine and a table of the parts, best and median over the rounds."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/train/ppo_residual.yaml",
                        help="a training config of `uavbuoy train` (its env options)")
    parser.add_argument("--envs", type=int, default=8)
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--steps", type=int, default=200, help="calls per part and round")
    args = parser.parse_args()
    for key, value in machine_description().items():
        print(f"{key}: {value}")
    print(f"\n{args.config}, {args.envs} envs, serial kernel, one torch thread; µs per call, "
          f"best / median of {args.rounds} rounds of {args.steps}\n")
    print("| part | warm | after a learner update |\n|---|---|---|")
    times = time_parts(args.config, args.envs, args.rounds, args.steps)
    for name in dict.fromkeys(k.rsplit(" ", 1)[0] for k in times):
        warm, cold = times[f"{name} warm"], times[f"{name} cold"]
        print(f"| {name} | {min(warm):.1f} / {statistics.median(warm):.1f} | "
              f"{min(cold):.1f} / {statistics.median(cold):.1f} |")


if __name__ == "__main__":
    main()
