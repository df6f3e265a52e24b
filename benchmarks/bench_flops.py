"""Floating-point operations of one physics step against the measured rate and the core's peak.

One physics step is what the env does per substep to the plant: ``plant_advance`` (an RK4 step
of 2 ms, three derivative evaluations) then ``plant_outputs`` (the first derivative evaluation
of the next step plus the algebraic outputs). The env's per-substep extras (pitch loop,
constraint margins, running metrics) are not counted.

Two counts:

* **dynamic** (the headline): the step run once in plain Python (every numba dispatcher
  swapped for its ``.py_func``) on floats that count their own arithmetic, with ``math``
  replaced by a counting proxy. It follows the branches actually taken and the loop over the
  wave components, so it is the operation count of the source, before any compiler CSE.
* **static**, from numba's optimised LLVM IR of the compiled step: ``fadd/fsub/fmul/fdiv/fneg``
  and the math intrinsics of every function, with called functions expanded by their call
  counts. A loop body is counted once (for the sea loop, once instead of once per component),
  so it is a cross-check of the compiled code, not a replacement.

A fused multiply-add (``elementary.fma``, ``llvm.fma``) counts 2, as the peak counts it.
Transcendentals are weighted by a stated cost in FLOP-equivalents, roughly the arithmetic of a
libm implementation (range reduction and a minimax polynomial): ``WEIGHTS`` below. ``sqrt`` and
the divisions count 1 each (one instruction, though a slow one).

The peak is cores x GHz x SIMD doubles x 2 (an FMA is two FLOPs) x FMA ports, from
``/proc/cpuinfo`` (clock, ``avx512f``/``avx2``/``fma`` flags; AMD Zen 4, LLVM's ``znver4``,
splits 512-bit FMAs over two 256-bit units, so it counts four doubles); the FMA ports per
core are an assumption (2 on Intel server cores with AVX-512), printed with the result. The
single-state step ("compiled step alone") is scalar code, so the scalar peak (SIMD width 1)
is printed too; the vector env steps blocks of envs through uavbuoy_gym.plant_batch, whose
stage loops LLVM widens to four envs (AVX2) or eight (AVX-512). The dynamic count evaluates
sin/cos/exp/log10 as the polynomials of uavbuoy_gym.elementary, so they appear as basic
operations and fused multiply-adds (their tables' entries count as they are used).

    python benchmarks/bench_flops.py [--seconds 2] [--envs 1024] [--threads N]
"""

from __future__ import annotations

import argparse
import collections
import math
import os
import re
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
from bench_simulation import machine_description, pure_python
from bench_vector_env import env_steps_per_s
from llvmlite.binding import get_host_cpu_name
from numba import njit

import uavbuoy_gym
from uavbuoy_gym import elementary, plant
from uavbuoy_gym.envs import core
from uavbuoy_gym.layout import N_OUTPUTS, N_PLANT_PARAMS, N_STATE

#: FLOP-equivalents of one call (stated assumption, see the module docstring)
WEIGHTS = {"sin": 20, "cos": 20, "exp": 15, "log": 20, "log10": 20, "atan": 25, "asin": 25,
           "sqrt": 1, "copysign": 0, "pow": 40}
BASIC = ("add", "sub", "mul", "div", "neg")
#: FLOPs of one fused multiply-add, as the peak counts it
FMA_FLOPS = 2
COUNTS: collections.Counter[str] = collections.Counter()


class CountingFloat(float):
    """A float that counts the arithmetic done on it (results are CountingFloats again)."""

    def _op(name: str, fn):  # noqa: N805
        def method(self, other=None):
            COUNTS[name] += 1
            return CountingFloat(fn(float(self)) if other is None else fn(float(self),
                                                                          float(other)))
        return method

    __add__ = _op("add", lambda a, b: a + b)
    __radd__ = _op("add", lambda a, b: b + a)
    __sub__ = _op("sub", lambda a, b: a - b)
    __rsub__ = _op("sub", lambda a, b: b - a)
    __mul__ = _op("mul", lambda a, b: a * b)
    __rmul__ = _op("mul", lambda a, b: b * a)
    __truediv__ = _op("div", lambda a, b: a / b)
    __rtruediv__ = _op("div", lambda a, b: b / a)
    __neg__ = _op("neg", lambda a: -a)
    __pow__ = _op("pow", lambda a, b: a**b)
    __abs__ = _op("abs", abs)  # a sign-bit clear: reported, not counted as a FLOP
    del _op


def _counting_math() -> SimpleNamespace:
    ns = SimpleNamespace(**{k: getattr(math, k) for k in dir(math) if not k.startswith("_")})
    for name in WEIGHTS:
        fn = getattr(math, name)

        def counted(*args, _fn=fn, _name=name):
            COUNTS[_name] += 1
            return CountingFloat(_fn(*(float(a) for a in args)))

        setattr(ns, name, counted)
    return ns


_FMA = elementary.fma


def _counting_fma(a: float, b: float, c: float) -> CountingFloat:
    COUNTS["fma"] += 1
    return CountingFloat(_FMA(float(a), float(b), float(c)))


def _objects(a: np.ndarray) -> np.ndarray:
    out = np.empty(a.shape, dtype=object)
    for idx, v in np.ndenumerate(a):
        out[idx] = CountingFloat(v)
    return out


def env_arrays(n: int = 1):
    """State, parameters, sea, current and outputs of a freshly reset default env."""
    env = gym.make(uavbuoy_gym.ENV_ID).unwrapped
    env.reset(seed=0)
    for _ in range(5):  # leave k = 0 behind
        env.step(np.array([-0.45, 0.0], dtype=np.float32))
    row = env._ws[0]
    s = row[core.W_S:core.W_S + N_STATE].copy()
    y = row[core.W_Y:core.W_Y + N_OUTPUTS].copy()
    p = env._cfg_vec[core.E_P0:core.E_P0 + N_PLANT_PARAMS].copy()
    return s, p, env._waves[0].copy(), float(row[core.W_CUR]), y


def dynamic_count() -> tuple[collections.Counter[str], int]:
    """Operations of one ``plant_advance`` + ``plant_outputs``, and the wave components."""
    s, p, waves, cur, y = env_arrays()
    so, po, wo, yo = _objects(s), _objects(p), _objects(waves), _objects(y)
    cmath = _counting_math()
    modules = [m for name, m in sys.modules.items()
               if name.startswith("uavbuoy_gym") and getattr(m, "math", None) is math]
    # the polynomials' fused multiply-adds and the float tables they read (as numpy floats,
    # the table entries would take the counting out of the sums they enter)
    patched = {"fma": _counting_fma, "_EXP_TAIL": _objects(elementary._EXP_TAIL),
               "_LOG_TABLE": _objects(elementary._LOG_TABLE)}
    saved = {k: getattr(elementary, k) for k in patched}
    with pure_python():
        for m in modules:
            m.math = cmath
        for k, v in patched.items():
            setattr(elementary, k, v)
        try:
            COUNTS.clear()
            plant.plant_advance(so, po, wo, CountingFloat(cur), CountingFloat(30.0),
                                CountingFloat(0.0), yo, True, _NO_EXPANSION)
            plant.plant_outputs(so, po, wo, CountingFloat(cur), yo, True, _NO_EXPANSION)
        finally:
            for m in modules:
                m.math = math
            for k, v in saved.items():
                setattr(elementary, k, v)
    return collections.Counter(COUNTS), waves.shape[0]


# the exact sea: the count is of the paper's physics step, the closed-loop runner's (passed as an
# argument: a global array is a read-only constant in compiled code, not plant_advance's type)
_NO_EXPANSION = plant.no_expansion()


@njit
def _physics_steps(n, s, p, waves, cur, y, ex):
    for _ in range(n):
        plant.plant_advance(s, p, waves, cur, 30.0, 0.0, y, True, ex)
        plant.plant_outputs(s, p, waves, cur, y, True, ex)


_IR_OPS = ("fadd", "fsub", "fmul", "fdiv", "fneg")
_IR_CALL = re.compile(r"call [^@]*@([\w.$]+)\(")


def static_count() -> dict[str, float]:
    """Operation counts from the optimised LLVM IR of the compiled step (see the docstring)."""
    if not _physics_steps.signatures:
        s, p, waves, cur, y = env_arrays()
        _physics_steps(1, s, p, waves, cur, y, _NO_EXPANSION)
    ir = _physics_steps.inspect_llvm(_physics_steps.signatures[0])
    funcs = {}
    for m in re.finditer(r"^define [^@]*@([\w.$]+)\(.*?^}", ir, re.S | re.M):
        body = m.group(0)
        own = collections.Counter()
        for op in _IR_OPS:
            own[op] = len(re.findall(rf"= {op} ", body))
        calls = collections.Counter()
        for callee in _IR_CALL.findall(body):
            intr = re.match(r"llvm\.(sin|cos|exp|log10|log|sqrt|atan|asin|pow|fma)\.f64$",
                            callee)
            if intr:
                own[intr.group(1)] += 1
            elif callee in ("atan", "asin", "sin", "cos", "exp", "log10", "log"):
                own[callee] += 1
            else:
                calls[callee] += 1
        funcs[m.group(1)] = (own, calls)

    memo: dict[str, collections.Counter] = {}

    def total(name: str) -> collections.Counter:
        if name not in memo:
            memo[name] = collections.Counter()
            own, calls = funcs.get(name, (collections.Counter(), {}))
            acc = collections.Counter(own)
            for callee, n in calls.items():
                for k, v in total(callee).items():
                    acc[k] += n * v
            memo[name] = acc
        return memo[name]

    loop = next(n for n in funcs if "_physics_steps" in n and "cpython" not in n)
    # the loop body runs one physics step; the wrapper adds nothing else
    return dict(total(loop))


def flops(counts: dict[str, float]) -> tuple[float, float]:
    """(basic FLOPs, FLOP-equivalents with the transcendental weights)."""
    basic = (sum(counts.get(k, 0) for k in BASIC) + sum(counts.get(k, 0) for k in _IR_OPS)
             + FMA_FLOPS * counts.get("fma", 0))
    weighted = basic + sum(WEIGHTS[k] * counts.get(k, 0) for k in WEIGHTS)
    return basic, weighted


def kernel_rate(seconds: float) -> float:
    """Physics steps per second of the compiled step alone, one core."""
    s, p, waves, cur, y = env_arrays()
    s0 = s.copy()
    _physics_steps(10, s, p, waves, cur, y, _NO_EXPANSION)
    best = 0.0
    t_end = time.perf_counter() + seconds
    while time.perf_counter() < t_end:
        s[:] = s0
        t = time.perf_counter()
        _physics_steps(20000, s, p, waves, cur, y, _NO_EXPANSION)
        best = max(best, 20000 / (time.perf_counter() - t))
    return best


def vector_rate(n: int, seconds: float) -> tuple[float, int]:
    """Physics steps per second of the native vector env at ``n`` envs, and the threads."""
    import numba

    venv = gym.make_vec(uavbuoy_gym.ENV_ID, num_envs=n)
    substeps = gym.make(uavbuoy_gym.ENV_ID).unwrapped.n_substeps
    rate = env_steps_per_s(venv, seconds) * substeps
    venv.close()
    return rate, numba.get_num_threads()


def peak() -> dict[str, float]:
    """Clock (GHz), SIMD doubles, FMA ports (assumed), cores, and the peaks (GFLOP/s)."""
    cpuinfo = Path("/proc/cpuinfo")
    text = cpuinfo.read_text() if cpuinfo.exists() else ""
    mhz = [float(x) for x in re.findall(r"cpu MHz\s*:\s*([\d.]+)", text)]
    ghz = max(mhz) / 1000.0 if mhz else float("nan")
    flags = set(re.findall(r"flags\s*:\s*(.*)", text)[0].split()) if "flags" in text else set()
    simd = 8 if "avx512f" in flags else 4 if "avx2" in flags or "avx" in flags else 2
    if simd == 8 and get_host_cpu_name() == "znver4":
        # Zen 4 takes a 512-bit FMA on both of its 256-bit units: four doubles per unit and
        # cycle, as with AVX2
        simd = 4
    fma = 2 if "fma" in flags else 1  # FLOPs per lane per instruction
    ports = 2  # FMA units per core: assumption
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    per_core = ghz * simd * fma * ports
    return {"ghz": ghz, "simd": simd, "fma": fma, "ports": ports, "cores": cores,
            "peak_core": per_core, "peak_machine": per_core * cores,
            "scalar_core": ghz * fma * ports}


def main() -> None:
    """Print the counts, the rates and the fractions of the peak."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--envs", type=int, default=1024)
    parser.add_argument("--threads", type=int, default=0,
                        help="numba threads for the vector env (default: all)")
    args = parser.parse_args()
    if args.threads > 0:
        import numba

        numba.set_num_threads(args.threads)
    for key, value in machine_description().items():
        print(f"{key}: {value}")
    dyn, ncomp = dynamic_count()
    stat = static_count()
    b_dyn, w_dyn = flops(dyn)
    b_st, w_st = flops(stat)
    print(f"\none physics step (plant_advance + plant_outputs, {ncomp} wave components)")
    print("dynamic count:", ", ".join(f"{k} {v}" for k, v in sorted(dyn.items())))
    print("static IR count:", ", ".join(f"{k} {v}" for k, v in sorted(stat.items()) if v))
    print(f"transcendental weights (FLOP-equivalents): {WEIGHTS}")
    print(f"FLOPs per physics step: dynamic {b_dyn:.0f} basic, {w_dyn:.0f} weighted; "
          f"static IR {b_st:.0f} basic, {w_st:.0f} weighted (loop bodies once)")
    pk = peak()
    print(f"peak: {pk['cores']} cores x {pk['ghz']:.2f} GHz x {pk['simd']} doubles x "
          f"{pk['fma']} (FMA) x {pk['ports']} FMA ports (assumed) = "
          f"{pk['peak_machine']:.1f} GFLOP/s ({pk['peak_core']:.1f} per core; scalar code: "
          f"{pk['scalar_core']:.1f} per core)")
    print(f"arithmetic limit of one core: {w_dyn / pk['peak_core']:.0f} ns per physics step at "
          f"the vector peak, {w_dyn / pk['scalar_core']:.0f} ns at the scalar peak "
          f"(weighted dynamic count)")
    rk = kernel_rate(args.seconds)
    rv, threads = vector_rate(args.envs, args.seconds)
    for label, rate, cores in (("compiled step alone, 1 core", rk, 1),
                               (f"vector env N={args.envs}, {threads} threads", rv, threads)):
        per_core = rate / cores
        g_b, g_w = per_core * b_dyn / 1e9, per_core * w_dyn / 1e9
        print(f"{label}: {rate:,.0f} physics steps/s ({per_core:,.0f} per core, "
              f"{1e9 / per_core:.0f} ns/step) -> {g_b:.2f} GFLOP/s basic, {g_w:.2f} weighted "
              f"per core = {g_w / pk['peak_core']:.1%} of the vector peak, "
              f"{g_w / pk['scalar_core']:.1%} of the scalar peak")


if __name__ == "__main__":
    main()
