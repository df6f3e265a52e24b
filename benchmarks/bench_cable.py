"""What the slack-capable cable costs: the elastic cable against the rigid one, same run.

Three measurements, each interleaved rigid/elastic over several rounds so that the machine's
noise hits both alike, each reported as the median cost and the elastic/rigid ratio:

1. one 60 s closed-loop FSVC run of C2 (30,000 physics steps), ``agents.controllers.closed_loop``;
2. ``env.step`` of ``gymnasium.make("uavbuoy/UAVBuoy-v0", cable=...)`` with towing actions;
3. the native vector env at N = 1024, env-steps/s.

Then the stiffness study behind the issue's convergence criterion: the FSVC in C2 with EA
scaled by 1, 4, 16, 64 — the substeps the step splits itself into, the cost of a run, and the
largest deviation from the rigid cable in x_b and z_u.

    python benchmarks/bench_cable.py [--rounds 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from bench_simulation import machine_description

import uavbuoy_gym
from agents.controllers import closed_loop
from agents.controllers.fsvc import FSVCGains
from uavbuoy_gym.scenario import Scenario, load_scenario

ROOT = Path(__file__).resolve().parents[1]
CABLES = ("rigid", "elastic")


def _scenario(cable: str, stiffness_factor: float = 1.0) -> Scenario:
    sc = load_scenario(ROOT / "configs/scenarios/icra2021_c2.yaml").with_profile("default")
    plant = sc.plant.with_options(cable=cable)
    ea = plant.cable.axial_rigidity * stiffness_factor
    plant = dataclasses.replace(plant, cable=dataclasses.replace(plant.cable, axial_rigidity=ea))
    return dataclasses.replace(sc, plant=plant)


def _time(fn, repeats: int) -> float:
    best = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best.append(time.perf_counter() - t0)
    return min(best)


def _interleaved(run, subjects: dict, rounds: int) -> dict[str, float]:
    """Median of ``run(subject)`` over ``rounds``, the cables alternating, after a warm-up."""
    for x in subjects.values():
        run(x)
    out: dict[str, list[float]] = {c: [] for c in subjects}
    for _ in range(rounds):
        for c, x in subjects.items():
            out[c].append(run(x))
    return {c: statistics.median(v) for c, v in out.items()}


def simulation_cost(rounds: int) -> dict[str, float]:
    """Best-of-3 wall time of one 60 s FSVC run of C2, median over ``rounds`` (s)."""
    gains = FSVCGains.steady_start()
    scs = {c: _scenario(c) for c in CABLES}
    for sc in scs.values():
        closed_loop(sc, "fsvc", gains)
    out: dict[str, list[float]] = {c: [] for c in CABLES}
    for _ in range(rounds):
        for c in CABLES:
            out[c].append(_time(lambda c=c: closed_loop(scs[c], "fsvc", gains), 3))
    return {c: statistics.median(v) for c, v in out.items()}


def env_step_cost(rounds: int, steps: int = 5000) -> dict[str, float]:
    """Seconds per ``env.step`` (towing actions), median over ``rounds``."""
    rng = np.random.default_rng(0)
    acts = np.clip(rng.normal([-0.45, 0.0], [0.05, 0.1], (steps, 2)), -1, 1).astype(np.float32)
    envs = {c: gym.make(uavbuoy_gym.ENV_ID, cable=c) for c in CABLES}

    def run(env: gym.Env) -> float:
        env.reset(seed=0)
        t0 = time.perf_counter()
        for a in acts:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        return (time.perf_counter() - t0) / steps

    return _interleaved(run, envs, rounds)


def vector_cost(rounds: int, n: int = 1024, steps: int = 50) -> dict[str, float]:
    """Env-steps per second of the native vector env at ``n`` envs, median over ``rounds``."""
    rng = np.random.default_rng(0)
    acts = np.clip(rng.normal([-0.45, 0.0], [0.05, 0.1], (steps, n, 2)), -1, 1)
    acts = acts.astype(np.float32)
    envs = {c: gym.make_vec(uavbuoy_gym.ENV_ID, num_envs=n, cable=c) for c in CABLES}

    def run(env: gym.vector.VectorEnv) -> float:
        env.reset(seed=0)
        t0 = time.perf_counter()
        for a in acts:
            env.step(a)
        return n * steps / (time.perf_counter() - t0)

    return _interleaved(run, envs, rounds)


def stiffness_study() -> list[tuple[float, int, float, float, float]]:
    """(EA factor, substeps, run wall time s, max |dx_b| m, max |dz_u| m) against rigid."""
    gains = FSVCGains.steady_start()
    rigid = closed_loop(_scenario("rigid"), "fsvc", gains)
    rows = []
    for f in (1.0, 4.0, 16.0, 64.0):
        sc = _scenario("elastic", f)
        closed_loop(sc, "fsvc", gains)
        t = _time(lambda sc=sc: closed_loop(sc, "fsvc", gains), 3)
        el = closed_loop(sc, "fsvc", gains)
        rows.append((f, sc.plant.cable_substeps, t,
                     float(np.abs(el["x_b"] - rigid["x_b"]).max()),
                     float(np.abs(el["z_u"] - rigid["z_u"]).max())))
    return rows


def main() -> None:
    """Print the measurements."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    print(machine_description())
    print()
    print("| measurement | rigid | elastic | elastic / rigid |")
    print("|---|---|---|---|")
    sim = simulation_cost(args.rounds)
    print(f"| 60 s FSVC run of C2 (ms) | {1e3 * sim['rigid']:.1f} | {1e3 * sim['elastic']:.1f} "
          f"| {sim['elastic'] / sim['rigid']:.2f} |")
    step = env_step_cost(args.rounds)
    print(f"| env.step, 10 substeps (us) | {1e6 * step['rigid']:.1f} "
          f"| {1e6 * step['elastic']:.1f} | {step['elastic'] / step['rigid']:.2f} |")
    vec = vector_cost(args.rounds)
    print(f"| vector env N = 1024 (env-steps/s) | {vec['rigid']:.0f} | {vec['elastic']:.0f} "
          f"| {vec['rigid'] / vec['elastic']:.2f} (cost) |")
    print()
    print("| EA factor | substeps | 60 s run (ms) | max abs dx_b (m) | max abs dz_u (m) |")
    print("|---|---|---|---|---|")
    for f, n, t, dx, dz in stiffness_study():
        print(f"| {f:g} | {n} | {1e3 * t:.1f} | {dx:.2e} | {dz:.2e} |")


if __name__ == "__main__":
    main()
