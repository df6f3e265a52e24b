"""``uavbuoy sweep`` throughput: units (cell x policy, all seeds) per second with 1 and 2 local
workers and with the Ray backend, and the parallel efficiency (speed-up / workers).

Each measurement is a whole :func:`agents.sweep.run_sweep` into a fresh folder, as the command
line runs it: validation is done once before, but the pool start (spawned workers importing the
package and loading the numba cache), the journal and the outputs are inside the time. One
worker runs in this process (no pool), which is what ``--workers 1`` does. The "steady" rate
leaves the start out: units between the first and the last journal write.

    python benchmarks/bench_sweep.py [--duration 30] [--seeds 2] [--speeds 2 3 4 5 6]
                                     [--rounds 2] [--no-ray]

The default is FSVC and PID over sea states 0-5 x 5 speeds: 60 units, 120 episodes of 30 s,
about 12 s of work for one core; the whole script takes about a minute on 2 idle cores.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

from bench_simulation import machine_description

from agents.sweep import Sweep, load_sweep, run_sweep


def make_sweep(folder: Path, duration: float, seeds: int, speeds: list[float]) -> Sweep:
    """FSVC and PID over sea states 0-5 x ``speeds``."""
    path = folder / "bench.yaml"
    path.write_text(
        "base_scenario: icra2021_c2\n"
        f"duration: {duration}\n"
        "policies: [fsvc, pid]\n"
        f"seeds: {seeds}\n"
        "env: {terminate: false}\n"
        f"grid: {{sea_state: [0, 1, 2, 3, 4, 5], target_speed: {speeds}}}\n"
    )
    return load_sweep(path)


def time_run(sweep: Sweep, out: Path, **kwargs: Any) -> dict[str, float]:
    """Wall time of one whole sweep, and the steady rate from the journal's write times."""
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    res = run_sweep(sweep, out, progress=False, plots=False, **kwargs)
    wall = time.perf_counter() - t0
    assert res.failed_units == 0 and res.ran_units == len(sweep.units())
    stamps = sorted(p.stat().st_mtime for p in (out / "journal").glob("*.json"))
    steady = (len(stamps) - 1) / (stamps[-1] - stamps[0]) if stamps[-1] > stamps[0] else 0.0
    return {"wall": wall, "rate": res.ran_units / wall, "steady": steady}


def main() -> None:
    """Print the measurements."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0, help="episode length (s)")
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--speeds", type=float, nargs="+", default=[2.0, 3.0, 4.0, 5.0, 6.0])
    parser.add_argument("--rounds", type=int, default=2, help="best of this many runs")
    parser.add_argument("--no-ray", action="store_true", help="skip the Ray backend")
    args = parser.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    try:
        sweep = make_sweep(tmp, args.duration, args.seeds, args.speeds)
        n = len(sweep.units())
        for key, value in machine_description().items():
            print(f"{key}: {value}")
        print(f"sweep: {len(sweep.cells)} cells x {len(sweep.policies)} policies = {n} units, "
              f"{sweep.n_episodes} episodes of {args.duration:g} s; best of {args.rounds}")
        # compile or load the kernels in this process first
        time_run(load_sweep(tmp / "bench.yaml"), tmp / "warm", workers=1)

        results: list[tuple[str, int, dict[str, float]]] = []
        cores = os.cpu_count() or 1
        for workers in sorted({1, 2, cores} if cores > 2 else {1, 2}):
            best = min((time_run(sweep, tmp / f"local{workers}", workers=workers)
                        for _ in range(args.rounds)), key=lambda r: r["wall"])
            results.append(("local", workers, best))
        if not args.no_ray:
            try:
                import ray
            except ImportError:
                print("ray: not installed (pip install 'ray[default]'); skipped")
            else:
                t0 = time.perf_counter()
                ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
                print(f"ray.init(num_cpus=2): {time.perf_counter() - t0:.1f} s (not counted)")
                try:
                    best = min((time_run(sweep, tmp / "ray", backend="ray")
                                for _ in range(args.rounds)), key=lambda r: r["wall"])
                finally:
                    ray.shutdown()
                results.append(("ray", 2, best))

        base = results[0][2]
        print(f"\n{'backend':8s} {'workers':>7s} {'wall (s)':>9s} {'units/s':>8s} "
              f"{'episodes/s':>10s} {'speed-up':>8s} {'efficiency':>10s} {'steady units/s':>15s}")
        for backend, workers, r in results:
            speedup = base["wall"] / r["wall"]
            print(f"{backend:8s} {workers:7d} {r['wall']:9.2f} {r['rate']:8.2f} "
                  f"{r['rate'] * len(sweep.seeds):10.2f} {speedup:8.2f} "
                  f"{speedup / workers:10.0%} {r['steady']:15.2f}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
