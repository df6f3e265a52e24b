"""The inline elementary functions (uavbuoy_gym.elementary) against the C library: pointwise
on dense grids, and over 10 s of the default env against an interpreted run that uses libm."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from numba import njit

from uavbuoy_gym.elementary import all_finite, exp, fma, fmax, fmin, log10, select, sincos

ROOT = Path(__file__).resolve().parents[1]
ULP = np.finfo(float).eps  # 2.2e-16


@njit
def _table(x: np.ndarray) -> np.ndarray:
    out = np.empty((x.size, 4))
    for i in range(x.size):
        out[i, 0], out[i, 1] = sincos(x[i])
        out[i, 2] = exp(x[i])
        out[i, 3] = log10(x[i]) if x[i] > 0.0 else np.nan
    return out


def _grid() -> np.ndarray:
    rng = np.random.default_rng(0)
    return np.concatenate([
        rng.uniform(-4.0, 4.0, 200_000),  # pitch and elevation angles
        rng.uniform(-1.6e6, 1.6e6, 200_000),  # wave phases, up to the exact-reduction limit
        rng.uniform(-708.0, 709.0, 100_000),  # the exponent's whole range
        10.0 ** rng.uniform(-300.0, 300.0, 100_000),  # log10 over the normal numbers
        rng.uniform(0.5, 2.0, 100_000),  # log10 near 1, where its value is small
        np.array([0.0, -0.0, math.pi / 2, math.pi, 1.0, 2.0, 10.0]),
    ])


def test_within_an_ulp_of_the_c_library():
    """sin and cos within 1.2e-16 absolute, exp within 1 ulp relative, log10 within 2.3e-16
    absolute below 1 and 1.5 ulp relative, compiled and as Python (py_func). Measured on this
    grid: 1.1e-16 for sin and cos, 2.2e-16 relative for exp (99.93 % correctly rounded),
    1.1e-16 absolute (1 ulp between 0.5 and 1) and 2.2e-16 relative for log10: the bounds
    leave the C library its own half ulp."""
    x = _grid()
    got = _table(x)
    pos = x > 0.0
    near = np.abs(x) < 1.6e6
    assert np.max(np.abs(got[near, 0] - np.sin(x[near]))) <= 0.55 * ULP
    assert np.max(np.abs(got[near, 1] - np.cos(x[near]))) <= 0.55 * ULP
    assert np.isnan(got[~near, :2]).all()  # past the exact reduction: NaN, not noise
    in_range = np.abs(x) <= 708.0
    assert np.max(np.abs(got[in_range, 2] / np.exp(x[in_range]) - 1.0)) <= ULP
    ref = np.log10(x[pos])
    small = np.abs(ref) < 1.0
    assert np.max(np.abs(got[pos, 3] - ref)[small]) <= 1.05 * ULP
    nz = ref != 0.0
    assert np.max(np.abs(got[pos, 3][nz] / ref[nz] - 1.0)) <= 1.5 * ULP
    # the Python versions (struct for the bit casts) are the same numbers
    for v in x[::997]:
        if abs(v) < 1.6e6:
            assert sincos.py_func(v) == tuple(_table(np.array([v]))[0, :2])
        assert exp.py_func(v) == _table(np.array([v]))[0, 2]
        if v > 0.0:
            assert log10.py_func(v) == _table(np.array([v]))[0, 3]


def test_non_finite_arguments_give_nan_and_exp_saturates():
    got = _table(np.array([np.nan, np.inf, -np.inf, 800.0, -800.0]))
    assert np.isnan(got[:3, :2]).all() and np.isnan(got[:3, 2]).all()
    assert np.isnan(got[0, 3])
    # exp clamps its argument to [-708, 709]: finite, no overflow and no subnormal
    assert got[3, 2] == pytest.approx(math.exp(709.0), rel=1e-15)
    assert got[4, 2] == pytest.approx(math.exp(-708.0), rel=1e-15)


@njit
def _selects(a: float, b: float) -> tuple:
    return select(a > b, a, b), fmin(a, b), fmax(a, b)


@pytest.mark.parametrize(("a", "b"), [(1.0, 2.0), (2.0, 1.0), (-0.0, 0.0), (0.0, -0.0),
                                      (np.nan, 1.0), (1.0, np.nan), (3.0, 3.0)])
def test_selects_are_the_conditional_min_and_max(a, b):
    """select, fmin, fmax return exactly what ``a if a > b else b``, min and max return,
    NaN and signed zeros included (the physics' results must not move by their use)."""
    got = _selects(a, b)
    want = (a if a > b else b, min(a, b), max(a, b))
    for g, w in zip(got, want, strict=True):
        assert (np.isnan(g) and np.isnan(w)) or (g == w and math.copysign(1, g)
                                                 == math.copysign(1, w))


@njit
def _all_finite(a: np.ndarray) -> bool:
    return all_finite(a)


@njit
def _fma(a: float, b: float, c: float) -> float:
    return fma(a, b, c)


def test_all_finite_tells_every_nan_and_inf_at_any_place():
    """all_finite is False for one NaN, inf or -inf anywhere in 44 entries (a state and an
    output vector) and True for every finite extreme: the largest, the smallest subnormal,
    signed zeros; compiled and as Python."""
    finite = np.array([np.finfo(float).max, -np.finfo(float).max, 5e-324, -5e-324, 0.0, -0.0,
                       1.0, np.finfo(float).tiny])
    base = np.resize(finite, 44)
    assert _all_finite(base) and all_finite.py_func(base)
    for bad in (np.nan, np.inf, -np.inf):
        for i in (0, 1, 21, 42, 43):
            a = base.copy()
            a[i] = bad
            assert not _all_finite(a) and not all_finite.py_func(a), (bad, i)
    assert _all_finite(np.zeros(0))


def test_fma_rounds_once():
    """fma(a, b, c) is a b + c rounded once: where a b is not a float, it keeps what the
    rounded product loses; compiled and as Python the same number."""
    a = 1.0 + 2.0**-30
    # a^2 = 1 + 2^-29 + 2^-60: the product rounds the 2^-60 away, the fused sum keeps it
    assert a * a - (1.0 + 2.0**-29) == 0.0
    assert _fma(a, a, -(1.0 + 2.0**-29)) == fma(a, a, -(1.0 + 2.0**-29)) == 2.0**-60
    rng = np.random.default_rng(1)
    for a, b, c in rng.normal(size=(200, 3)) * 10.0 ** rng.integers(-8, 8, (200, 3)):
        assert _fma(a, b, c) == fma(a, b, c)
    assert math.isnan(_fma(np.nan, 1.0, 1.0)) and math.isnan(fma(np.inf, 0.0, 1.0))
    # past the largest float the single rounding gives infinity, with the exact sum's sign
    assert _fma(1e308, 10.0, -1e300) == fma(1e308, 10.0, -1e300) == math.inf
    assert _fma(-1e308, 10.0, 1e300) == fma(-1e308, 10.0, 1e300) == -math.inf


_RUN = textwrap.dedent("""
    import json, sys
    import numpy as np, gymnasium as gym
    import uavbuoy_gym
    from uavbuoy_gym.envs.core import W_S
    from uavbuoy_gym.layout import N_STATE
    env = gym.make(uavbuoy_gym.ENV_ID, action_mode="residual", random_phases=False,
                   episode_duration=10.0, max_episode_steps=500)
    env.reset(seed=0)
    states = []
    for _ in range(500):
        _, _, terminated, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
        states.append(env.unwrapped._ws[0, W_S:W_S + N_STATE].tolist())
        if terminated or truncated:
            break
    json.dump(states, open(sys.argv[1], "w"))
""")


def test_ten_seconds_of_the_env_stay_within_1e_7_of_the_c_library(tmp_path):
    """The default env (elastic cable, RK4, the paper's C2 sea) under the FSVC (residual mode,
    zero correction) for 10 s: every state entry of the compiled run, which evaluates
    sin/cos/exp/log10 by the polynomials, within 1e-7 of an interpreted run
    (NUMBA_DISABLE_JIT=1), which evaluates them by the C library. Measured: 1.8e-9, in the
    backward-difference memories (u / T, about 1e4 m/s); positions within 2.9e-13 m."""
    script = tmp_path / "run.py"
    script.write_text(_RUN)
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", PYTHONPATH=str(ROOT))
    subprocess.run([sys.executable, str(script), str(tmp_path / "libm.json")], check=True,
                   env=env, cwd=ROOT, timeout=600)
    compiled = tmp_path / "compiled.json"
    subprocess.run([sys.executable, str(script), str(compiled)], check=True,
                   env=dict(os.environ, PYTHONPATH=str(ROOT)), cwd=ROOT, timeout=600)
    a = np.array(json.loads(compiled.read_text()))
    b = np.array(json.loads((tmp_path / "libm.json").read_text()))
    assert a.shape == b.shape == (500, a.shape[1])  # ran the whole 10 s, no termination
    diff = np.max(np.abs(a - b))
    assert 0.0 < diff <= 1e-7, diff  # not zero: the two runs do use different functions
