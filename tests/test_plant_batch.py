"""The widened plant step (uavbuoy_gym.plant_batch) against the single-state step, row by row."""

from __future__ import annotations

import math
import re

import gymnasium as gym
import numpy as np
import pytest

import uavbuoy_gym
from uavbuoy_gym import plant_batch
from uavbuoy_gym.envs.core import E_P0, W_CUR, W_S, W_Y
from uavbuoy_gym.layout import (
    N_OUTPUTS,
    N_PLANT_PARAMS,
    N_STATE,
    P_CABLE_NSUB,
    P_DT,
    P_L,
    S_AL,
    S_XB,
    S_XU,
    S_XUD,
    S_ZB,
    S_ZU,
    S_ZUD,
    Y_THB,
    Y_THW,
    Y_ZETA_U,
)
from uavbuoy_gym.plant import (
    finish_substeps,
    no_expansion,
    plant_advance,
    plant_outputs,
    start_expansion,
)
from uavbuoy_gym.sea_expansion import EXPANSION_SIZE, X_ON

#: the exact sea at every stage, for the plant step called directly
NO_EXPANSION = no_expansion()


def _rows(n: int = 8, **kwargs):
    """States, outputs and seas of ``n`` envs some way into their episodes."""
    venv = gym.make_vec(uavbuoy_gym.ENV_ID, num_envs=n, threads=False, **kwargs)
    venv.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(40):
        venv.step(np.clip(rng.normal([-0.45, 0.0], [0.2, 0.3], (n, 2)), -1, 1)
                  .astype(np.float32))
    ws = venv.unwrapped._ws.copy()
    waves = venv.unwrapped._waves.copy()
    p = venv.unwrapped.model.cfg_vec[E_P0:E_P0 + N_PLANT_PARAMS].copy()
    venv.close()
    return ws, waves, p


def _cross_cable(ws: np.ndarray, p: np.ndarray, b: int) -> None:
    # put row b's UAV 0.1 mm inside r = l, moving outward at 1 m/s: its step crosses r = l
    s = ws[b, W_S:W_S + N_STATE]
    dx, dz = s[S_XU] - s[S_XB], s[S_ZU] - s[S_ZB]
    r = math.hypot(dx, dz)
    scale = (p[P_L] - 1e-4) / r
    s[S_XU] = s[S_XB] + dx * scale
    s[S_ZU] = s[S_ZB] + dz * scale
    s[S_XUD] += dx / r
    s[S_ZUD] += dz / r


@pytest.mark.parametrize(("substeps", "n", "scenario"), [
    (1, 8, "icra2021_c2"), (1, 13, "icra2021_c2"), (3, 8, "icra2021_c2"),
    (1, 8, "irregular_c2"), (1, 13, "irregular_c2"),
])
def test_rows_equal_the_single_state_step_bit_for_bit(substeps, n, scenario):
    """Ten physics steps of n rows (one crossing r = l, one inactive) give exactly the states
    and outputs of plant_advance and plant_outputs applied to each row alone, with one RK4
    substep per physics step (the default cable) and with three (a stiffer one). Thirteen
    rows are vectors of eight (AVX-512) or four (AVX2) envs and the rows the loops' scalar
    remainder takes. The 32-component irregular sea takes its stages from the sea's expansion
    about the ten steps (expand_seas against start_expansion); C2's two components, exactly."""
    ws, waves, p = _rows(n, cable="elastic", scenario=scenario)
    p[P_CABLE_NSUB] = substeps
    _cross_cable(ws, p, 2)
    y0 = ws[:, W_Y:W_Y + N_OUTPUTS]
    for b in range(n):  # outputs consistent with the edited states
        plant_outputs(ws[b, W_S:W_S + N_STATE], p, waves[b], ws[b, W_CUR], y0[b], True,
                      NO_EXPANSION)
    start = ws.copy()
    active = np.ones(n, dtype=np.bool_)
    active[5] = False
    u1c = np.linspace(30.0, 45.0, n)
    u2c = np.linspace(-0.05, 0.05, n)
    ref = ws.copy()
    S, Y = ws[:, W_S:W_S + N_STATE], ws[:, W_Y:W_Y + N_OUTPUTS]
    cur = np.ascontiguousarray(ws[:, W_CUR])
    scratch = np.empty(plant_batch.scratch_size(waves.shape[1]))
    plant_batch.prepare_seas(waves, p, scratch, 0.0)
    plant_batch.expand_seas(S, p, waves.shape[1], scratch, 10 * p[P_DT])
    ex = np.zeros((n, EXPANSION_SIZE))
    for b in range(n):
        start_expansion(ex[b], ref[b, W_S:W_S + N_STATE], p, waves[b], 10 * p[P_DT])
    assert np.all(ex[:, X_ON] == (1.0 if scenario == "irregular_c2" else 0.0))
    crossed = False
    for _ in range(10):
        before = ref[2, W_S:W_S + N_STATE].copy()
        plant_batch.advance_rows(S, Y, p, waves, cur, u1c, u2c, active, scratch, True)
        plant_batch.outputs_rows(S, Y, p, waves, cur, active, scratch, True)
        for b in range(n):
            if active[b]:
                s, y = ref[b, W_S:W_S + N_STATE], ref[b, W_Y:W_Y + N_OUTPUTS]
                plant_advance(s, p, waves[b], cur[b], u1c[b], u2c[b], y, True, ex[b])
                plant_outputs(s, p, waves[b], cur[b], y, True, ex[b])
        r0 = math.hypot(before[S_XU] - before[S_XB], before[S_ZU] - before[S_ZB])
        after = ref[2, W_S:W_S + N_STATE]
        r1 = math.hypot(after[S_XU] - after[S_XB], after[S_ZU] - after[S_ZB])
        crossed |= (r0 - p[P_L]) * (r1 - p[P_L]) < 0.0
        assert np.array_equal(ws, ref)
    assert np.array_equal(ws[5], start[5])  # the inactive row is untouched
    assert crossed  # the refined substep was exercised


@pytest.mark.parametrize(("cable", "n"), [("elastic", plant_batch.MIN_ROWS - 1), ("rigid", 8)])
def test_rows_refuse_a_block_that_does_not_widen(cable, n):
    """Blocks narrower than MIN_ROWS, and the rigid cable, take plant_advance row by row (the
    env kernels choose by widens); the widened entry points refuse them, untouched."""
    ws, waves, p = _rows(n, cable=cable)
    start = ws.copy()
    S, Y = ws[:, W_S:W_S + N_STATE], ws[:, W_Y:W_Y + N_OUTPUTS]
    cur = np.ascontiguousarray(ws[:, W_CUR])
    active = np.ones(n, dtype=np.bool_)
    scratch = np.empty(plant_batch.scratch_size(waves.shape[1]))
    assert not plant_batch.widens(p, n)
    with pytest.raises(ValueError, match="at least MIN_ROWS rows"):
        plant_batch.advance_rows(S, Y, p, waves, cur, cur, cur, active, scratch, True)
    with pytest.raises(ValueError, match="row by row with plant_advance"):
        plant_batch.outputs_rows(S, Y, p, waves, cur, active, scratch, True)
    assert np.array_equal(ws, start)


def _advance_and_outputs(S, Y, p, waves, cur, u1c, u2c, active, scratch, angles):
    # one physics step of the rows, as the env kernels take it: widened, or row by row
    if plant_batch.widens(p, S.shape[0]):
        plant_batch.advance_rows(S, Y, p, waves, cur, u1c, u2c, active, scratch, angles)
        plant_batch.outputs_rows(S, Y, p, waves, cur, active, scratch, angles)
        return
    for b in range(S.shape[0]):
        if active[b]:
            plant_advance(S[b], p, waves[b], cur[b], u1c[b], u2c[b], Y[b], angles, NO_EXPANSION)
            plant_outputs(S[b], p, waves[b], cur[b], Y[b], angles, NO_EXPANSION)


@pytest.mark.parametrize(("cable", "n"), [("elastic", 8), ("elastic", 1), ("rigid", 8)])
def test_angles_left_to_the_end_are_the_ones_every_substep_takes(cable, n):
    """Ten physics steps with angles=False (the env's substeps: alpha of the elastic cable,
    theta_w, theta_b and the surface under the UAV left out) and then finish_substeps end
    with exactly the states and outputs of ten steps that take them at every step: widened
    (8 elastic rows), single state (1 row) and the rigid cable's outputs (whose alpha is a
    state). In between, only those four entries differ."""
    ws, waves, p = _rows(n, cable=cable)
    if cable == "elastic":
        _cross_cable(ws, p, 0)
    y0 = ws[:, W_Y:W_Y + N_OUTPUTS]
    for b in range(n):
        plant_outputs(ws[b, W_S:W_S + N_STATE], p, waves[b], ws[b, W_CUR], y0[b], True,
                      NO_EXPANSION)
    ref = ws.copy()
    active = np.ones(n, dtype=np.bool_)
    u1c, u2c = np.full(n, 38.0), np.full(n, 0.02)
    cur = np.ascontiguousarray(ws[:, W_CUR])
    scratch = np.empty(plant_batch.scratch_size(waves.shape[1]))
    plant_batch.prepare_seas(waves, p, scratch, 0.0)
    views = [(w[:, W_S:W_S + N_STATE], w[:, W_Y:W_Y + N_OUTPUTS]) for w in (ws, ref)]
    (S, Y), (S_ref, Y_ref) = views
    left_out = [W_Y + Y_THW, W_Y + Y_THB, W_Y + Y_ZETA_U] + (
        [W_S + S_AL] if cable == "elastic" else [])
    kept = np.setdiff1d(np.arange(ws.shape[1]), left_out)
    for _ in range(10):
        _advance_and_outputs(S, Y, p, waves, cur, u1c, u2c, active, scratch, False)
        _advance_and_outputs(S_ref, Y_ref, p, waves, cur, u1c, u2c, active, scratch, True)
        assert np.array_equal(ws[:, kept], ref[:, kept])
        # the slope's tangent and the pitch's sine stand in for the two angles
        np.testing.assert_allclose(Y[:, Y_THW], np.tan(Y_ref[:, Y_THW]), rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(Y[:, Y_THB], np.sin(Y_ref[:, Y_THB]), rtol=1e-14, atol=1e-15)
    assert not np.array_equal(ws, ref)
    for b in range(n):
        finish_substeps(S[b], p, waves[b], Y[b])
    assert np.array_equal(ws, ref)


def test_prepare_seas_refuses_a_block_it_cannot_hold():
    """A block wider than BLOCK_WIDTH, or a scratch array too short for its seas, is an error,
    not a write past the rows."""
    p = np.zeros(N_PLANT_PARAMS)
    waves = np.zeros((plant_batch.BLOCK_WIDTH + 1, 2, 6))
    with pytest.raises(ValueError, match="BLOCK_WIDTH"):
        plant_batch.prepare_seas(waves, p, np.empty(plant_batch.scratch_size(2)), 0.0)
    with pytest.raises(ValueError, match="scratch_size"):
        plant_batch.prepare_seas(waves[:8], p, np.empty(plant_batch.scratch_size(1)), 0.0)


def test_stage_loops_compile_to_packed_arithmetic():
    """The RK4 stage's loop (two call sites of _rates) and the outputs' loop compile to packed
    vector arithmetic: the square roots of cable_tension and buoy_pitch_sincos become vsqrtpd
    (x86 with AVX2), two per site, and one more per site in the skin friction's speed loop
    before each (buoy_pitch_sincos). Every other test passes whether LLVM widens these loops
    or not, and the vector env runs at half the speed when it does not: with 2-D views of the
    scratch array (run-time strides) and signed run-time offsets, it left them scalar (no
    vsqrtpd at all); with log10's table lookups inside the rate loop, it left that loop scalar
    (2 and 1 vsqrtpd, those of the speed loops). Compiles both functions afresh, as the cache
    keeps no assembly: about 20 s. The widest of those square roots (ymm, zmm registers) is
    also the width MIN_ROWS reads from the CPU features."""
    from llvmlite import binding
    from numba import njit, typeof

    try:
        avx2 = bool(binding.get_host_cpu_features().get("avx2"))
    except RuntimeError:  # LLVM cannot read this host's features
        avx2 = False
    if not avx2:
        pytest.skip("counts AVX2 instructions; this CPU has none")
    ws, waves, p = _rows(8)
    S, Y = ws[:, W_S:W_S + N_STATE], ws[:, W_Y:W_Y + N_OUTPUTS]
    cur = np.ascontiguousarray(ws[:, W_CUR])
    flags = np.ones(8, dtype=np.bool_)
    scratch = np.empty(plant_batch.scratch_size(waves.shape[1]))
    cases = [
        (plant_batch._elastic_rows, (S, Y, p, waves, cur, cur, cur, flags, scratch, False), 6),
        (plant_batch._elastic_outputs_rows,
         (S, Y, p, waves.shape[1], cur, flags, scratch, False), 3),
    ]
    for kernel, args, sites in cases:
        fresh = njit(error_model="numpy")(kernel.py_func)
        fresh.compile(tuple(typeof(a) for a in args))
        asm = next(iter(fresh.inspect_asm().values()))
        assert asm.count("vsqrtpd") >= sites, kernel.__name__
        # the widest packed square roots are as many doubles as MIN_ROWS takes from the CPU
        # features: a block narrower than them runs in the loops' scalar remainder
        lanes = {"x": 2, "y": 4, "z": 8}
        widest = max(lanes[r] for r in re.findall(r"vsqrtpd\s+[^\n]*%([xyz])mm", asm))
        assert max(4, widest) == plant_batch.MIN_ROWS, kernel.__name__


@pytest.mark.parametrize(("features", "doubles"), [
    ("+avx,+avx2,+fma,-avx512f", 4), ("+avx,+avx2,+avx512f,+fma", 8), ("+sse2,-avx", 2),
    ("", 2)])
def test_vector_width_from_the_cpu_features_numba_compiles_for(monkeypatch, features, doubles):
    """MIN_ROWS follows the widest vector numba compiles for (NUMBA_CPU_FEATURES when set):
    a block narrower than one vector would run the widened loops in their scalar remainder.
    (test_stage_loops_compile_to_packed_arithmetic checks the host's against its assembly.)"""
    monkeypatch.setattr(plant_batch.config, "CPU_FEATURES", features)
    assert plant_batch._vector_doubles() == doubles


def test_prepare_seas_copies_a_blocks_seas_once_until_forgotten():
    """With a block's stamp the seas are copied at its first step only; forget_seas (an env
    writing new seas) or another block's stamp makes the next call copy them again, and
    stamp 0 copies at every call. The expansions are turned off at every call."""
    p = np.zeros(N_PLANT_PARAMS)
    rng = np.random.default_rng(2)
    waves = rng.uniform(0.1, 1.0, (4, 3, 6))
    scratch = np.zeros(plant_batch.scratch_size(3))

    def held() -> np.ndarray:  # the seas as the scratch rows hold them, (B, n, columns)
        rows = scratch[plant_batch.R_WAVES * plant_batch.BLOCK_WIDTH:].reshape(
            3, 6, plant_batch.BLOCK_WIDTH)
        return rows[:, :, :4].transpose(2, 0, 1)

    plant_batch.prepare_seas(waves, p, scratch, 1.0)
    assert np.array_equal(held(), waves)
    new = rng.uniform(0.1, 1.0, waves.shape)
    scratch[plant_batch.R_EX_ANY * plant_batch.BLOCK_WIDTH] = 1.0
    plant_batch.prepare_seas(new, p, scratch, 1.0)  # the same block: kept
    assert np.array_equal(held(), waves)
    assert scratch[plant_batch.R_EX_ANY * plant_batch.BLOCK_WIDTH] == 0.0
    plant_batch.forget_seas(scratch)
    plant_batch.prepare_seas(new, p, scratch, 1.0)
    assert np.array_equal(held(), new)
    plant_batch.prepare_seas(waves, p, scratch, 5.0)  # another block
    assert np.array_equal(held(), waves)
    plant_batch.prepare_seas(new, p, scratch, 0.0)
    plant_batch.prepare_seas(waves, p, scratch, 0.0)
    assert np.array_equal(held(), waves)
