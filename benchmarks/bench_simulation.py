"""Wall-clock cost of one 60 s closed-loop run (30,000 physics steps at 2 ms).

For each physics profile (``icra2021``, ``default``), case (C1, C2) and controller (FSVC, PID)
this times :func:`agents.controllers.closed_loop` end to end: scenario setup, the compiled
30,000-step kernel and the trace it returns. The first call of each configuration is timed
apart (it includes numba's compilation, or the load of numba's on-disk cache); then ``--repeats``
calls give the best and the median wall time, the best CPU time, the real-time factor
(simulated s / wall s) and the cost per physics step. A one-step run gives the fixed per-call
overhead, so the marginal cost per step is also shown.

The machine is shared and noisy, so the number that matters is a ratio measured in the same
process: the same runs in plain Python. Every numba-compiled function of ``uavbuoy_gym`` and
``agents`` is swapped for its ``.py_func`` (the undecorated Python function) for the duration of
that measurement, so the reference is the same code, line for line, run by the interpreter. It
is run for ``--py-horizon`` seconds (default 1 s = 500 steps), checked against the compiled run
over the same horizon, and scaled to 30,000 steps. Its repeats are interleaved with the compiled
ones, and the speed-up is given from wall and from CPU times (CPU time does not count the time
the process waits for a core).

Run from the repository root::

    python benchmarks/bench_simulation.py                 # --repeats 20
    python benchmarks/bench_simulation.py --repeats 50 --cold-cache

Target (from the issue): a 60 s run in well under 0.1 s.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:  # the package is imported in run(), after --cold-cache has set numba up
    from uavbuoy_gym.scenario import Scenario

__all__ = ["BenchResult", "machine_description", "main", "pure_python", "run"]

R = TypeVar("R")
REPO = Path(__file__).resolve().parents[1]
SCENARIOS = {
    "C1": REPO / "configs" / "scenarios" / "icra2021_c1.yaml",
    "C2": REPO / "configs" / "scenarios" / "icra2021_c2.yaml",
}
PROFILE_NAMES = ("icra2021", "default")
CONTROLLER_NAMES = ("fsvc", "pid")
TARGET_S = 0.1  # the target for one 60 s run (s)


@dataclass(frozen=True)
class BenchResult:
    """Timings of one (profile, case, controller); every time in seconds."""

    profile: str
    case: str
    controller: str
    n_steps: int  # physics steps of the timed run
    sim_seconds: float  # simulated duration (s)
    first_call: float  # first call, wall: compilation or cache load, plus one run
    times: list[float]  # the repeated full runs, wall
    cpu_times: list[float]  # the same runs, CPU time of this process
    overheads: list[float]  # one-step runs, wall: setup and trace, no stepping
    py_steps: int  # steps of the pure-Python reference run
    py_times: list[float]  # its repeats, wall
    py_cpu_times: list[float]  # its repeats, CPU time
    py_max_diff: float  # max |compiled - Python| over the compared columns and steps

    @property
    def best(self) -> float:
        """Fastest full run, wall (s)."""
        return min(self.times)

    @property
    def median(self) -> float:
        """Median full run, wall (s)."""
        return statistics.median(self.times)

    @property
    def cpu_best(self) -> float:
        """Fastest full run, CPU time (s)."""
        return min(self.cpu_times)

    @property
    def overhead(self) -> float:
        """Fastest one-step run, wall (s)."""
        return min(self.overheads)

    @property
    def py_full_run(self) -> float:
        """Fastest pure-Python run scaled to the full number of steps, wall (s)."""
        return min(self.py_times) / self.py_steps * self.n_steps

    @property
    def py_cpu_full_run(self) -> float:
        """The same in CPU time (s)."""
        return min(self.py_cpu_times) / self.py_steps * self.n_steps

    @property
    def py_median_full_run(self) -> float:
        """Median pure-Python run scaled to the full number of steps, wall (s)."""
        return statistics.median(self.py_times) / self.py_steps * self.n_steps


# -------------------------------------------------------------------------------------
# machine


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine_description() -> dict[str, str]:
    """CPU, cores, load and library versions, for the report."""
    import numba
    import numpy
    import scipy
    from llvmlite.binding import get_host_cpu_name

    from uavbuoy_gym.plant_batch import MIN_ROWS

    try:
        usable = str(len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        usable = "?"
    try:
        load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        load = "?"
    return {
        "cpu": _cpu_model(),
        # what numba compiles for: the widened step's vectors (eight envs with AVX-512, four
        # with AVX2) set where it pays, and with them every vector-env number
        "compiled for": f"{numba.config.CPU_NAME or get_host_cpu_name()}, widened blocks from "
                        f"{MIN_ROWS} envs (plant_batch.MIN_ROWS)",
        "cores": f"{os.cpu_count()} logical, {usable} usable by this process",
        "load average (1, 5, 15 min)": load,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "numba cache": numba.config.CACHE_DIR or "(__pycache__ beside the code)",
    }


# -------------------------------------------------------------------------------------
# pure-Python reference


@contextlib.contextmanager
def pure_python(prefixes: tuple[str, ...] = ("uavbuoy_gym", "agents")) -> Iterator[int]:
    """Swap every numba dispatcher in the loaded modules under ``prefixes`` for its
    ``.py_func``, and put them back on exit. Yields the number of functions swapped.

    The compiled functions call each other through their modules' globals, so after the swap
    a ``.py_func`` calls the other ``.py_func``s: nothing compiled runs inside the reference.
    """
    from numba.core.dispatcher import Dispatcher

    swapped: list[tuple[object, str, object]] = []
    for name, module in list(sys.modules.items()):
        if module is None or not any(name == p or name.startswith(p + ".") for p in prefixes):
            continue
        for attr, obj in list(vars(module).items()):
            if isinstance(obj, Dispatcher):
                swapped.append((module, attr, obj))
                setattr(module, attr, obj.py_func)
    try:
        yield len(swapped)
    finally:
        for module, attr, obj in swapped:
            setattr(module, attr, obj)


# -------------------------------------------------------------------------------------
# timing


def _timed(fn: Callable[[], R]) -> tuple[float, float, R]:
    """Wall time and CPU time of one call (s) and its result. The garbage collector is held
    off during the call, as :mod:`timeit` does. CPU time excludes the time this process waits
    for a core, so it is less sensitive to other load on a shared machine."""
    gc.collect()
    enabled = gc.isenabled()
    gc.disable()
    try:
        c0 = time.process_time()
        t0 = time.perf_counter()
        result = fn()
        t1 = time.perf_counter()
        c1 = time.process_time()
        return t1 - t0, c1 - c0, result
    finally:
        if enabled:
            gc.enable()


COMPARED = ("x_b", "z_b", "alpha", "xdot_b", "theta_u", "u1_cmd", "u2_cmd", "tension")


def bench_one(
    sc: Scenario, profile: str, case: str, controller: str, repeats: int,
    py_horizon: float, py_repeats: int,
) -> BenchResult:
    """Time one configuration (see the module docstring).

    The compiled runs, the one-step runs and the pure-Python runs are interleaved round by
    round, so that a burst of load on the machine hits all of them alike.
    """
    import numpy as np

    from agents.controllers import FSVCGains, PIDGains, closed_loop
    from agents.controllers.fsvc import fsvc_initial_state, fsvc_law
    from agents.controllers.pid import pid_initial_state, pid_law
    from uavbuoy_gym import simulation

    dt = sc.plant.options.dt
    law, init, gains = (
        (fsvc_law, fsvc_initial_state, FSVCGains.authors()) if controller == "fsvc"
        else (pid_law, pid_initial_state, PIDGains())
    )
    packed = gains.pack(sc.plant, dt)

    first, _, _ = _timed(lambda: closed_loop(sc, controller))  # the warm-up: compiles
    compiled = simulation.simulate(sc, law, packed, init(), duration=py_horizon)
    times, cpu_times, overheads, py_times, py_cpu_times = [], [], [], [], []
    interpreted = None
    for r in range(max(repeats, py_repeats)):
        if r < repeats:
            wall, cpu, _ = _timed(lambda: closed_loop(sc, controller))
            times.append(wall)
            cpu_times.append(cpu)
            overheads.append(_timed(lambda: closed_loop(sc, controller, duration=dt))[0])
        if r < py_repeats:
            with pure_python():
                wall, cpu, interpreted = _timed(
                    lambda: simulation.simulate(sc, law.py_func, packed, init(),
                                                duration=py_horizon)
                )
            py_times.append(wall)
            py_cpu_times.append(cpu)
    diff = max(float(np.max(np.abs(compiled[c] - interpreted[c]))) for c in COMPARED)
    return BenchResult(
        profile=profile, case=case, controller=controller, n_steps=sc.n_steps,
        sim_seconds=sc.duration, first_call=first, times=times, cpu_times=cpu_times,
        overheads=overheads, py_steps=round(py_horizon / dt), py_times=py_times,
        py_cpu_times=py_cpu_times, py_max_diff=diff,
    )


def run(
    repeats: int = 20,
    py_horizon: float = 1.0,
    py_repeats: int = 5,
    cases: Sequence[str] = ("C1", "C2"),
    profiles: Sequence[str] = PROFILE_NAMES,
    controllers: Sequence[str] = CONTROLLER_NAMES,
) -> tuple[float, list[BenchResult]]:
    """Every configuration; returns (import + scenario-load time in s, results)."""
    t0 = time.perf_counter()
    from uavbuoy_gym.scenario import load_scenario

    base = {c: load_scenario(SCENARIOS[c]) for c in cases}
    setup = time.perf_counter() - t0
    results = []
    for prof in profiles:
        for case in cases:
            sc = base[case] if base[case].profile == prof else base[case].with_profile(prof)
            for ctrl in controllers:
                results.append(bench_one(sc, prof, case, ctrl, repeats, py_horizon, py_repeats))
    return setup, results


# -------------------------------------------------------------------------------------
# report


def format_report(setup: float, results: list[BenchResult], machine: dict[str, str]) -> str:
    """Markdown report: machine, timings, pure-Python ratio and the target check."""
    lines = ["## Machine", ""]
    lines += [f"- {k}: {v}" for k, v in machine.items()]
    n = results[0].n_steps if results else 0
    sim = results[0].sim_seconds if results else 0.0
    lines += [
        "",
        f"## One {sim:g} s closed-loop run ({n} physics steps), {len(results[0].times)} repeats"
        if results else "## (no results)",
        "",
        f"import + load_scenario (compiles or loads the helpers the validators call): "
        f"{setup:.3f} s",
        "",
        "| profile | case | ctrl | first call (s) | best (ms) | median (ms) | best CPU (ms) "
        "| RTF best | RTF median | ns/step (best) | fixed overhead (ms) | marginal ns/step |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        marginal = (r.best - r.overhead) / r.n_steps * 1e9
        lines.append(
            f"| {r.profile} | {r.case} | {r.controller} | {r.first_call:.3f} | "
            f"{1e3 * r.best:.2f} | {1e3 * r.median:.2f} | {1e3 * r.cpu_best:.2f} | "
            f"{r.sim_seconds / r.best:,.0f} | {r.sim_seconds / r.median:,.0f} | "
            f"{r.best / r.n_steps * 1e9:,.0f} | {1e3 * r.overhead:.2f} | {marginal:,.0f} |"
        )
    lines += [
        "",
        "First call: the warm-up run, including numba's compilation of the run kernel for that "
        "control law (or the load of numba's cache). It is large only for the first "
        "configuration of each controller: the kernels take the profile as data. RTF: simulated "
        "seconds per wall second. Fixed overhead: the best one-step run (scenario setup, gain "
        "packing with scipy's c2d, trace assembly); marginal ns/step = (best - overhead) / steps.",
        "",
        "## Plain-Python reference (the same functions' .py_func, same process, interleaved)",
        "",
        "| profile | case | ctrl | Python steps | Python µs/step (best) | Python full run (s, "
        "scaled) | speed-up wall best/best | speed-up CPU best/best | speed-up median/median "
        "| max abs diff vs compiled |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        lines.append(
            f"| {r.profile} | {r.case} | {r.controller} | {r.py_steps} | "
            f"{1e6 * r.py_full_run / r.n_steps:,.1f} | {r.py_full_run:.2f} | "
            f"{r.py_full_run / r.best:,.0f}x | {r.py_cpu_full_run / r.cpu_best:,.0f}x | "
            f"{r.py_median_full_run / r.median:,.0f}x | {r.py_max_diff:.1e} |"
        )
    worst = max((r.median for r in results), default=float("nan"))
    worst_best = max((r.best for r in results), default=float("nan"))
    verdict = "met" if worst < TARGET_S else "NOT met"
    lines += [
        "",
        f"Target: a {sim:g} s run in well under {TARGET_S} s. Slowest best: "
        f"{1e3 * worst_best:.1f} ms ({TARGET_S / worst_best:.1f}x inside the target); slowest "
        f"median: {1e3 * worst:.1f} ms ({TARGET_S / worst:.1f}x): {verdict}.",
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Parse the arguments, run the benchmark and print the report; returns the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20,
                        help="timed runs per configuration after the first (default: %(default)s)")
    parser.add_argument("--py-horizon", type=float, default=1.0,
                        help="simulated seconds of the pure-Python reference "
                             "(default: %(default)s)")
    parser.add_argument("--py-repeats", type=int, default=5,
                        help="repeats of the pure-Python reference (default: %(default)s)")
    parser.add_argument("--cases", nargs="+", choices=sorted(SCENARIOS), default=["C1", "C2"])
    parser.add_argument("--profiles", nargs="+", choices=PROFILE_NAMES, default=list(PROFILE_NAMES))
    parser.add_argument("--controllers", nargs="+", choices=CONTROLLER_NAMES,
                        default=list(CONTROLLER_NAMES))
    parser.add_argument("--cold-cache", action="store_true",
                        help="compile into an empty numba cache, so the first call shows the "
                             "full compilation time")
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.py_repeats < 1 or args.py_horizon <= 0:
        parser.error("--repeats and --py-repeats must be >= 1 and --py-horizon > 0")
    if "numba" in sys.modules and args.cold_cache:
        parser.error("--cold-cache must be set before numba is imported (run as a script)")
    cache_dir = tempfile.mkdtemp(prefix="numba-cold-") if args.cold_cache else None
    if cache_dir is not None:
        os.environ["NUMBA_CACHE_DIR"] = cache_dir
    try:
        setup, results = run(args.repeats, args.py_horizon, args.py_repeats, args.cases,
                             args.profiles, args.controllers)
        print(format_report(setup, results, machine_description()))
    finally:
        if cache_dir is not None:
            shutil.rmtree(cache_dir, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
