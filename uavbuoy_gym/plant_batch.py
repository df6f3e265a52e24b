"""The plant step of many envs at once, laid out so that the compiler widens it across envs.

:mod:`uavbuoy_gym.plant` advances one state vector, in scalar code: one lane of the core's
vector units. Here the elastic cable's RK4 step is taken for a block of envs together: each
stage evaluates the sea, the buoy terms and the accelerations of every env in loops over the
env index with no call and no branch inside (the polynomials and selects of
:mod:`uavbuoy_gym.elementary`), which LLVM vectorises: four envs per AVX2 instruction,
eight per AVX-512 one (:data:`MIN_ROWS`). The
physics are the same inline functions the single-state step calls
(:func:`uavbuoy_gym.sea.sea_component`, :func:`uavbuoy_gym.plant.buoy_terms`,
:func:`uavbuoy_gym.cable.elastic_accelerations`), in the same order of operations, so each env's
numbers are bit for bit those of :func:`uavbuoy_gym.plant.plant_advance` and
:func:`uavbuoy_gym.plant.plant_outputs` (``tests/test_plant_batch.py``).

The loops read and write one flat scratch array whose rows are :data:`BLOCK_WIDTH` floats
wide, a compile-time constant: every access is then the same pointer plus a constant plus the
env index, which LLVM proves free of overlap. With 2-D views (runtime strides) it would need a
run-time overlap check for every pair of rows a loop touches, and past eight of them it leaves
the loop scalar (the stage's rate loop: 81 ns per env scalar, 24 ns widened). The wind at the
stage times is taken in a loop of its own: its gust sines, behind a branch, made the widened
loop look dearer than the scalar one to LLVM's cost model.

A sea of many components is taken at the stages from its expansion about the control step
(:mod:`uavbuoy_gym.sea_expansion`): :func:`expand_seas` takes every env's moments once per
control step, in widened loops, into the rows R_EX...; each stage then sums the moments'
recurrences, and an env whose stage lies outside the expansion's limits takes the exact sums
(both as :func:`uavbuoy_gym.sea_expansion.expanded_sea_point` does, the same numbers).

The few parts that are not straight-line run per env after the widened loops: a substep whose
cable crosses r = l is taken again in pieces by the single-state code
(:func:`uavbuoy_gym.plant.refined_substep`, with the env's expansion copied out of the rows),
and the outputs' angles (atan, asin, atan2) come from the C library: at every physics step,
or with ``angles=False`` (the env's substeps) only at the last substep of its control step,
which also takes the surface elevation under the UAV that ``angles=False`` leaves out (the
same numbers as :func:`uavbuoy_gym.plant.finish_substeps`). The rigid
cable and forward Euler (the paper's model), and blocks of fewer than :data:`MIN_ROWS` envs,
take the single-state step env by env: the caller chooses by :func:`widens`, and
:func:`advance_rows` and :func:`outputs_rows` refuse those blocks.

Arrays: ``S`` (B, N_STATE) and ``Y`` (B, N_OUTPUTS) are the envs' states and outputs (views of
the env workspace), ``waves`` (B, n, WAVE_COLUMNS) their seas, ``current`` (B,) the lumped
currents; only the rows where ``active`` is set are advanced. ``scratch`` is a flat work array
of :func:`scratch_size` floats; :func:`prepare_seas` copies the seas into it (transposed, env
index last) with their crest heights, once for as many steps as the seas stay (until
:func:`forget_seas`), and turns the expansions off at every step; :func:`expand_seas` turns
them on for one control step. B is at most :data:`BLOCK_WIDTH` for the widened step.
"""

from __future__ import annotations

import math

import numpy as np
from numba import config, njit, types

try:  # numba's own reading of the host's features (NUMBA_ENABLE_AVX applied)
    from numba.core.codegen import get_host_cpu_features
except ImportError:  # a numba without it: llvmlite's reading

    def get_host_cpu_features() -> str:
        from llvmlite import binding

        return binding.get_host_cpu_features().flatten()

from uavbuoy_gym.cable import elastic_accelerations_with_friction, elevation_acceleration
from uavbuoy_gym.elementary import exp, fmin, select
from uavbuoy_gym.hydro import friction_coefficients, friction_speeds
from uavbuoy_gym.layout import (
    N_OUTPUTS,
    P_CABLE_ELASTIC,
    P_CABLE_NSUB,
    P_DT,
    P_G,
    P_H,
    P_HB,
    P_L,
    P_SEA_EXPANSION,
    P_TM,
    S_ALD,
    S_K,
    S_M1X,
    S_M1Z,
    S_OM,
    S_TH,
    S_XB,
    S_XBD,
    S_XU,
    S_XUD,
    S_Y1,
    S_Y2,
    S_ZB,
    S_ZBD,
    S_ZU,
    S_ZUD,
    Y_ALDD,
    Y_AWT,
    Y_AXIAL,
    Y_DIST,
    Y_DISTD,
    Y_TENSION,
    Y_THB,
    Y_THDD,
    Y_THW,
    Y_TIME,
    Y_U1,
    Y_U2,
    Y_VIM,
    Y_VWX,
    Y_VWZ,
    Y_XBDD,
    Y_XU,
    Y_XUD,
    Y_XUDD,
    Y_ZBDD,
    Y_ZETA,
    Y_ZETA_U,
    Y_ZU,
    Y_ZUD,
    Y_ZUDD,
)
from uavbuoy_gym.plant import (
    _VEC,
    _finish_step,
    _stretched,
    buoy_terms,
    expansion_reference,
    refined_substep,
    store_elastic_state,
)
from uavbuoy_gym.sea import (
    WAVE_AMPLITUDE,
    WAVE_COLUMNS,
    WAVE_DIRECTION,
    WAVE_K,
    WAVE_OMEGA,
    WAVE_PHASE,
    WAVE_STOKES,
    sea_component,
    surface_sine,
)
from uavbuoy_gym.sea_expansion import (
    EXPANSION_SIZE,
    GROUP,
    MIN_COMPONENTS,
    X_ON,
    expansion_moments,
    expansion_phasor,
    expansion_start,
    expansion_sums,
    expansion_usable,
    stage_offsets,
)
from uavbuoy_gym.wind import wind_speed

__all__ = [
    "BLOCK_WIDTH", "MIN_ROWS", "advance_rows", "expand_seas", "forget_seas", "outputs_rows",
    "prepare_seas", "scratch_size", "widens",
]


#: the most envs one block of the widened step holds: the width of every scratch row
BLOCK_WIDTH = 64
_W = BLOCK_WIDTH


def _vector_doubles() -> int:
    """Doubles in one vector register of the code numba compiles on this host (its CPU
    features, NUMBA_CPU_NAME / NUMBA_CPU_FEATURES / NUMBA_ENABLE_AVX as numba reads them):
    8 with AVX-512, 4 with AVX, else 2."""
    if config.CPU_FEATURES is not None:
        features = config.CPU_FEATURES
    elif config.CPU_NAME is not None:
        features = ""  # a named CPU without features: numba compiles for its baseline
    else:
        features = get_host_cpu_features()
    found = set(features.split(","))
    return 8 if "+avx512f" in found else 4 if "+avx" in found else 2


#: blocks narrower than this take the single-state step row by row. LLVM widens the heavy
#: loops (the sea, the stage rates) one vector register of envs per iteration, and takes a
#: narrower block, or the rest of one, in their scalar remainder, where the widened loops
#: only add their overhead: eight envs with AVX-512, four with AVX2 (and never fewer than
#: four). AMD EPYC with AVX-512, configs/train/ppo_direct.yaml, warm, us per control step of
#: 4 / 5 / 6 / 7 envs: 31.9 / 37.6 / 41.2 / 47.7 widened, 27.0 / 32.9 / 38.5 / 44.3 row by row
#: (8 envs widened: 30.7-34.0); on the AVX2 one (Zen 3), 2 envs widened took 22.9 us against
#: 20.4 row by row
MIN_ROWS = max(4, _vector_doubles())

# rows of the scratch array: the RK4 state x (10), the stage state, the four stage rates, the
# rates a stage evaluates, the stage's sea (zeta, v_wx, v_wz, slope, capped height), per-env
# stage times, wind and lag outputs, the step's start time and lag states, the crest heights,
# the skin friction along the buoy's two axes, the outputs (in the order Y_*, before they are
# copied into Y), then the seas
_NX = 10
R_X = 0
R_XS = R_X + _NX
R_K1 = R_XS + _NX
R_K2 = R_K1 + _NX
R_K3 = R_K2 + _NX
R_K4 = R_K3 + _NX
R_KS = R_K4 + _NX
R_SEA = R_KS + _NX
R_T = R_SEA + 5  # stage time (s)
R_WIND = R_T + 1  # wind along x at the stage time (m/s)
R_Y1 = R_WIND + 1  # lag outputs at the stage (N, N m)
R_Y2 = R_Y1 + 1
R_T0 = R_Y2 + 1  # t_k of the step (s)
R_Y1K = R_T0 + 1  # lag outputs at t_k (N, N m)
R_Y2K = R_Y1K + 1
R_CREST = R_Y2K + 1  # the sea's crest_height per env (m)
R_CS = R_CREST + 1  # the stage's friction speeds (m/s), then skin-friction coefficients (-)
R_OUT = R_CS + 2
# the seas' expansions (sea_expansion: entry j of env b's is row R_EX + j), whether any env's
# is on, which envs' stage took it, the exact sums of a stage that did not (zeta, v_wx, v_wz,
# slope), the group of components being added (their WAVE_COLUMNS, then their phasors), and
# one env's expansion as a vector (for the single-state refined substep)
R_EX = R_OUT + N_OUTPUTS
R_EX_ANY = R_EX + EXPANSION_SIZE
R_EX_OK = R_EX_ANY + 1
R_EXACT = R_EX_OK + 1
R_EX_WAVE = R_EXACT + 4
R_EX_PHASOR = R_EX_WAVE + GROUP * WAVE_COLUMNS
R_EX_ONE = R_EX_PHASOR + 5 * GROUP
# which block's seas the rows from R_WAVES hold (prepare_seas' stamp; 0: none)
R_SEAS_OF = R_EX_ONE + -(-EXPANSION_SIZE // _W)
R_WAVES = R_SEAS_OF + 1  # component n's column c is row R_WAVES + n WAVE_COLUMNS + c
# offsets of those rows in the flat array
_X, _XS, _K1, _KS = R_X * _W, R_XS * _W, R_K1 * _W, R_KS * _W
_ZETA, _VWX, _VWZ, _SLOPE, _HEIGHT = ((R_SEA + i) * _W for i in range(5))
_T, _WIND, _Y1, _Y2 = R_T * _W, R_WIND * _W, R_Y1 * _W, R_Y2 * _W
_T0, _Y1K, _Y2K, _CREST, _OUT = R_T0 * _W, R_Y1K * _W, R_Y2K * _W, R_CREST * _W, R_OUT * _W
_CSX, _CSZ = R_CS * _W, (R_CS + 1) * _W
_EX, _EX_ANY, _EX_OK, _EXACT = R_EX * _W, R_EX_ANY * _W, R_EX_OK * _W, R_EXACT * _W
_EX_WAVE, _EX_PHASOR, _EX_ONE = R_EX_WAVE * _W, R_EX_PHASOR * _W, R_EX_ONE * _W
_SEAS_OF = R_SEAS_OF * _W


@njit(cache=True, inline="always")
def scratch_size(n_components: int) -> int:
    """Floats of the scratch array of one block, for seas of ``n_components`` components."""
    return (R_WAVES + n_components * WAVE_COLUMNS) * _W


@njit(cache=True, inline="always")
def widens(p: np.ndarray, n_rows: int) -> bool:
    """Whether a block of ``n_rows`` envs takes the widened step (elastic cable, at least
    :data:`MIN_ROWS` rows) rather than the single-state one row by row."""
    return p[P_CABLE_ELASTIC] > 0.5 and n_rows >= MIN_ROWS


@njit(cache=True, inline="always")
def _get(w: np.ndarray, i: int) -> float:
    """``w[i]`` for an offset known only at run time: as an unsigned index, which numba does
    not wrap around for negative values. The signed index's wrap-around select hides from
    LLVM that the address moves by one float per env, and the loop stays scalar."""
    return w[np.uint64(i)]


@njit(cache=True, inline="always")
def _put(w: np.ndarray, i: int, v: float) -> None:
    """``w[i] = v``, as :func:`_get`."""
    w[np.uint64(i)] = v


@njit(cache=True, inline="always")
def _column(w: np.ndarray, o: int, b: int) -> tuple:
    # env b's _NX values in the rows from offset o (a state or a rate, as plant's tuples)
    return (w[o + b], w[o + _W + b], w[o + 2 * _W + b], w[o + 3 * _W + b],
            w[o + 4 * _W + b], w[o + 5 * _W + b], w[o + 6 * _W + b], w[o + 7 * _W + b],
            w[o + 8 * _W + b], w[o + 9 * _W + b])


@njit(cache=True, inline="always")
def _wave(n: int, column: int) -> int:
    # offset of component n's column in the scratch array
    return (R_WAVES + n * WAVE_COLUMNS + column) * _W


@njit(cache=True, error_model="numpy")
def prepare_seas(waves: np.ndarray, p: np.ndarray, w: np.ndarray, stamp: float) -> None:
    """Copy ``waves`` (B, n, WAVE_COLUMNS) into the scratch array ``w``, env index last, with
    each env's :func:`uavbuoy_gym.sea.crest_height` (with the buoy's half height, as
    :func:`uavbuoy_gym.plant.plant_outputs` takes it), summed in the same order; turn the
    expansions off.

    ``stamp`` > 0 names the block (an env's step takes the same one at every step): where
    ``w`` holds that block's seas already, they are not copied again. Whoever writes the
    block's seas in between calls :func:`forget_seas`. 0: copy in any case. An env step of
    8 envs with a 32-component sea spent 3.5 % of its samples copying seas that had not
    changed (perf, AMD EPYC)."""
    nb = waves.shape[0]
    if nb > BLOCK_WIDTH or w.shape[0] < scratch_size(waves.shape[1]):
        raise ValueError("a widened block holds at most BLOCK_WIDTH envs, in a scratch array "
                         "of scratch_size(n_components) floats")
    w[_EX_ANY] = 0.0
    for b in range(nb):
        w[_EX + X_ON * _W + b] = 0.0
    if stamp > 0.0 and w[_SEAS_OF] == stamp:
        return
    for n in range(waves.shape[1]):
        for c in range(WAVE_COLUMNS):
            o = _wave(n, c)
            for b in range(nb):
                w[o + b] = waves[b, n, c]
    for b in range(nb):
        w[_CREST + b] = 0.5 * p[P_HB]
    for n in range(waves.shape[1]):
        o = _wave(n, WAVE_AMPLITUDE)
        for b in range(nb):
            w[_CREST + b] += abs(w[o + b])
    w[_SEAS_OF] = stamp


def forget_seas(scratch: np.ndarray) -> None:
    """Mark the seas a scratch array holds (:func:`prepare_seas`) as stale, so that the next
    step copies them again: for whoever writes an env's seas."""
    if scratch.shape[0] > _SEAS_OF:
        scratch[_SEAS_OF] = 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _exact_sea(w: np.ndarray, xs: int, dst: int, h_mean: float, current: np.ndarray, nb: int,
               n_components: int) -> None:
    # sea_point of every env at its buoy (x in row xs, z in the next) at the times of row
    # R_T, into the four rows from dst: the same additions, component after component
    for b in range(nb):
        w[dst + b] = h_mean
        w[dst + _W + b] = current[b]
        w[dst + 2 * _W + b] = 0.0
        w[dst + 3 * _W + b] = 0.0
        w[_HEIGHT + b] = fmin(w[xs + _W + b] - h_mean, w[_CREST + b])
    for n in range(n_components):
        a = _wave(n, WAVE_AMPLITUDE)
        om = _wave(n, WAVE_OMEGA)
        k = _wave(n, WAVE_K)
        d = _wave(n, WAVE_DIRECTION)
        ph = _wave(n, WAVE_PHASE)
        st = _wave(n, WAVE_STOKES)
        for b in range(nb):
            dz, dvx, dvz, dsl = sea_component(
                _get(w, a + b), _get(w, om + b), _get(w, k + b), _get(w, d + b),
                _get(w, ph + b), _get(w, st + b), w[xs + b], w[_HEIGHT + b], w[_T + b])
            w[dst + b] += dz
            w[dst + _W + b] += dvx
            w[dst + 2 * _W + b] += dvz
            w[dst + 3 * _W + b] += dsl


@njit(cache=True, inline="always", error_model="numpy")
def _sea_at_buoys(w: np.ndarray, xs: int, p: np.ndarray, current: np.ndarray, nb: int,
                  n_components: int) -> None:
    # the sea at every env's buoy into the rows R_SEA...: from its expansion where that is
    # usable (as sea_expansion.expanded_sea_point takes them), else the exact sums
    h_mean = p[P_H]
    if w[_EX_ANY] < 0.5:
        _exact_sea(w, xs, _ZETA, h_mean, current, nb, n_components)
        return
    gravity = p[P_G]
    for b in range(nb):
        dt, dx, dh = stage_offsets(w, _EX + b, _W, w[xs + b], w[xs + _W + b], w[_T + b],
                                   h_mean)
        ok = expansion_usable(w, _EX + b, _W, dt, dx, dh)
        zeta, vx, vz, slope = expansion_sums(w, _EX + b, _W, dt, dx, dh, gravity)
        w[_ZETA + b] = h_mean + zeta
        w[_VWX + b] = current[b] + vx
        w[_VWZ + b] = vz
        w[_SLOPE + b] = slope
        w[_EX_OK + b] = select(ok, 1.0, 0.0)
    # counted in a loop of its own: an integer sum in the loop above left it scalar
    exact = 0
    for b in range(nb):
        exact += w[_EX_OK + b] < 0.5
    if exact == 0:
        return
    _exact_sea(w, xs, _EXACT, h_mean, current, nb, n_components)
    for b in range(nb):
        if w[_EX_OK + b] < 0.5:
            for i in range(4):
                w[_ZETA + i * _W + b] = w[_EXACT + i * _W + b]


@njit(cache=True, error_model="numpy")
def expand_seas(S: np.ndarray, p: np.ndarray, n_components: int, w: np.ndarray,
                duration: float) -> None:
    """:func:`uavbuoy_gym.plant.start_expansion` of every env of a block whose seas
    :func:`prepare_seas` has copied into ``w``, into its rows R_EX...: the same numbers, in
    widened loops (a sea of fewer than ``MIN_COMPONENTS`` components, or ``P_SEA_EXPANSION``
    off, leaves them off)."""
    nb = S.shape[0]
    if (p[P_SEA_EXPANSION] < 0.5) | (n_components < MIN_COMPONENTS):
        return
    w[_EX_ANY] = 1.0
    h_mean = p[P_H]
    for b in range(nb):
        t, x, z = expansion_reference(S[b], p, duration)
        crest = w[_CREST + b]
        expansion_start(w, _EX + b, _W, True, t, x, fmin(z - h_mean, crest), crest)
    gravity = p[P_G]
    for first in range(0, n_components, GROUP):
        # four components at a time, as expand_sea takes them: their phasors into fixed rows
        # (zeros past the last component), then their terms of the moments. The components
        # are first copied into fixed rows: read at run-time offsets in the loop that
        # stores the phasors, they needed more overlap checks than LLVM makes, and the loop
        # stayed scalar
        count = min(GROUP, n_components - first)
        for c in range(GROUP * WAVE_COLUMNS if count == GROUP else count * WAVE_COLUMNS):
            o = _wave(first, c)
            for b in range(nb):
                _put(w, _EX_WAVE + c * _W + b, _get(w, o + b))
        _group_phasor(w, 0, count, nb, gravity)
        _group_phasor(w, 1, count, nb, gravity)
        _group_phasor(w, 2, count, nb, gravity)
        _group_phasor(w, 3, count, nb, gravity)
        v = _EX_PHASOR
        for b in range(nb):
            expansion_moments(
                w, _EX + b, _W, w[v + b], w[v + _W + b], w[v + 2 * _W + b], w[v + 3 * _W + b],
                w[v + 4 * _W + b], w[v + 5 * _W + b], w[v + 6 * _W + b], w[v + 7 * _W + b],
                w[v + 8 * _W + b], w[v + 9 * _W + b], w[v + 10 * _W + b], w[v + 11 * _W + b],
                w[v + 12 * _W + b], w[v + 13 * _W + b], w[v + 14 * _W + b],
                w[v + 15 * _W + b], w[v + 16 * _W + b], w[v + 17 * _W + b],
                w[v + 18 * _W + b], w[v + 19 * _W + b])


@njit(cache=True, inline="always", error_model="numpy")
def _group_phasor(w: np.ndarray, j: int, count: int, nb: int, gravity: float) -> None:
    # expansion_phasor of the group's component j (rows R_EX_WAVE + j WAVE_COLUMNS...) for
    # every env, into rows R_EX_PHASOR + 5 j...; zeros where the group has no component j
    c = _EX_WAVE + j * WAVE_COLUMNS * _W
    v = _EX_PHASOR + 5 * j * _W
    if j >= count:
        for i in range(5):
            for b in range(nb):
                w[v + i * _W + b] = 0.0
        return
    for b in range(nb):
        ar, ai, br, bi, dom = expansion_phasor(
            w, _EX + b, _W, w[c + WAVE_AMPLITUDE * _W + b], w[c + WAVE_OMEGA * _W + b],
            w[c + WAVE_K * _W + b], w[c + WAVE_DIRECTION * _W + b],
            w[c + WAVE_PHASE * _W + b], w[c + WAVE_STOKES * _W + b], gravity)
        w[v + b] = ar
        w[v + _W + b] = ai
        w[v + 2 * _W + b] = br
        w[v + 3 * _W + b] = bi
        w[v + 4 * _W + b] = dom


@njit(cache=True, inline="always", error_model="numpy")
def _rates(w: np.ndarray, p: np.ndarray, current: np.ndarray, nb: int,
           n_components: int) -> None:
    """Stage rates (rows R_KS...) of the stage states (rows R_XS...) at the times of row R_T
    under the lag outputs of rows R_Y1, R_Y2: :func:`uavbuoy_gym.plant._elastic_rates` per
    env. Fixed rows, which the caller copies where the stage's rates go: stored at a run-time
    offset, they leave this loop scalar (``tests/test_plant_batch.py`` counts its packed
    square roots)."""
    for b in range(nb):
        w[_WIND + b] = wind_speed(w[_T + b], p)
    _sea_at_buoys(w, _XS, p, current, nb, n_components)
    _skin_friction(w, _XS, p, nb, False)
    for b in range(nb):
        sb, cb, u1, u2, v_im, awt = buoy_terms(w[_ZETA + b], w[_SLOPE + b], w[_XS + _W + b],
                                               w[_Y1 + b], w[_Y2 + b], False, p)
        d = elastic_accelerations_with_friction(
            w[_XS + b], w[_XS + _W + b], w[_XS + 2 * _W + b], w[_XS + 3 * _W + b],
            w[_XS + 4 * _W + b], w[_XS + 5 * _W + b], w[_XS + 6 * _W + b],
            w[_XS + 7 * _W + b], w[_XS + 8 * _W + b], u1, u2, sb, cb, v_im, awt,
            w[_VWX + b], w[_VWZ + b], w[_CSX + b], w[_CSZ + b], p, w[_WIND + b])
        w[_KS + b] = w[_XS + 4 * _W + b]
        w[_KS + _W + b] = w[_XS + 5 * _W + b]
        w[_KS + 2 * _W + b] = w[_XS + 6 * _W + b]
        w[_KS + 3 * _W + b] = w[_XS + 7 * _W + b]
        w[_KS + 4 * _W + b] = d[0]
        w[_KS + 5 * _W + b] = d[1]
        w[_KS + 6 * _W + b] = d[2]
        w[_KS + 7 * _W + b] = d[3]
        w[_KS + 8 * _W + b] = w[_XS + 9 * _W + b]
        w[_KS + 9 * _W + b] = d[4]


@njit(cache=True, inline="always", error_model="numpy")
def _skin_friction(w: np.ndarray, xs: int, p: np.ndarray, nb: int, outputs: bool) -> None:
    # hydro.friction_coefficients of every env at the state in rows xs... and the sea of rows
    # R_SEA..., into rows R_CS: the speeds in one widened loop, their log10 in another.
    # In the rate loop, log10's table lookups (scalar loads: LLVM emits no AVX2 gathers for
    # Zen) made its cost model leave the whole loop scalar.
    # ``outputs``: the step's first evaluation, where the buoy pitch may be forced to zero
    for b in range(nb):
        first = outputs & (w[xs + 9 * _W + b] == 0.0)
        sb, cb, _, _, _, _ = buoy_terms(w[_ZETA + b], w[_SLOPE + b], w[xs + _W + b],
                                        w[_Y1 + b], w[_Y2 + b], first, p)
        w[_CSX + b], w[_CSZ + b] = friction_speeds(
            sb, cb, w[xs + 4 * _W + b] - w[_VWX + b], w[xs + 5 * _W + b] - w[_VWZ + b], p)
    for b in range(nb):
        w[_CSX + b], w[_CSZ + b] = friction_coefficients(w[_CSX + b], w[_CSZ + b], p)


@njit(cache=True, inline="always", error_model="numpy")
def _copy_rows(w: np.ndarray, src: int, dst: int, nb: int) -> None:
    # the _NX rows at offset src into those at dst
    for i in range(_NX):
        for b in range(nb):
            _put(w, dst + i * _W + b, _get(w, src + i * _W + b))


@njit(cache=True, inline="always", error_model="numpy")
def _stage_state(w: np.ndarray, a: float, k: int, nb: int) -> None:
    # xs = x + a k, as plant._axpy
    for i in range(_NX):
        for b in range(nb):
            _put(w, _XS + i * _W + b, _get(w, _X + i * _W + b) + a * _get(w, k + i * _W + b))


@njit(cache=True, inline="always", error_model="numpy")
def _lag(w: np.ndarray, u1c: np.ndarray, u2c: np.ndarray, decay: float, nb: int) -> None:
    # the rotor-lag outputs u_c + (y_k - u_c) decay at a stage
    for b in range(nb):
        w[_Y1 + b] = u1c[b] + (w[_Y1K + b] - u1c[b]) * decay
        w[_Y2 + b] = u2c[b] + (w[_Y2K + b] - u2c[b]) * decay


@njit(cache=True, inline="always", error_model="numpy")
def _times(w: np.ndarray, tau: float, offset: float, nb: int) -> None:
    # the stage times (t_k + tau) + offset, summed as the single-state step sums them
    for b in range(nb):
        w[_T + b] = (w[_T0 + b] + tau) + offset


@njit(cache=True, inline="always", error_model="numpy")
def _load_state(w: np.ndarray, S: np.ndarray, nb: int, tenth: int) -> None:
    # rows R_X... from the envs' states: x_b, z_b, x_u, z_u, their rates, theta_u, and the
    # state entry ``tenth`` (omega_u for the RK4 step, the step counter for the outputs)
    for b in range(nb):
        s = S[b]
        w[_X + b] = s[S_XB]
        w[_X + _W + b] = s[S_ZB]
        w[_X + 2 * _W + b] = s[S_XU]
        w[_X + 3 * _W + b] = s[S_ZU]
        w[_X + 4 * _W + b] = s[S_XBD]
        w[_X + 5 * _W + b] = s[S_ZBD]
        w[_X + 6 * _W + b] = s[S_XUD]
        w[_X + 7 * _W + b] = s[S_ZUD]
        w[_X + 8 * _W + b] = s[S_TH]
        w[_X + 9 * _W + b] = s[tenth]


@njit(cache=True, error_model="numpy")
def _elastic_rows(S: np.ndarray, Y: np.ndarray, p: np.ndarray, waves: np.ndarray,
                  current: np.ndarray, u1c: np.ndarray, u2c: np.ndarray, active: np.ndarray,
                  w: np.ndarray, angles: bool) -> None:
    # plant._elastic_advance for every env: the same RK4 substeps, stage by stage across envs
    nb = S.shape[0]
    ncomp = waves.shape[1]
    dt = p[P_DT]
    n = int(p[P_CABLE_NSUB])
    h = dt / n
    tm = p[P_TM]
    length = p[P_L]
    _load_state(w, S, nb, S_OM)
    for b in range(nb):
        s = S[b]
        w[_T0 + b] = s[S_K] * dt
        w[_Y1K + b] = s[S_Y1]
        w[_Y2K + b] = s[S_Y2]
    for j in range(n):
        tau = j * h
        if j == 0:
            for b in range(nb):
                y = Y[b]
                w[_K1 + b] = w[_X + 4 * _W + b]
                w[_K1 + _W + b] = w[_X + 5 * _W + b]
                w[_K1 + 2 * _W + b] = w[_X + 6 * _W + b]
                w[_K1 + 3 * _W + b] = w[_X + 7 * _W + b]
                w[_K1 + 4 * _W + b] = y[Y_XBDD]
                w[_K1 + 5 * _W + b] = y[Y_ZBDD]
                w[_K1 + 6 * _W + b] = y[Y_XUDD]
                w[_K1 + 7 * _W + b] = y[Y_ZUDD]
                w[_K1 + 8 * _W + b] = w[_X + 9 * _W + b]
                w[_K1 + 9 * _W + b] = y[Y_THDD]
        else:
            _copy_rows(w, _X, _XS, nb)
            _lag(w, u1c, u2c, exp(-tau / tm), nb)
            _times(w, tau, 0.0, nb)
            _rates(w, p, current, nb, ncomp)
            _copy_rows(w, _KS, _K1, nb)
        # _rk4_elastic, stage by stage: stage i + 2 from the rates of stage i + 1, at
        # tau + h/2, tau + h/2, tau + h (one call site, so that _rates is inlined once)
        for i in range(3):
            c = h if i == 2 else 0.5 * h
            if i != 1:
                _lag(w, u1c, u2c, exp(-(tau + c) / tm), nb)
                _times(w, tau, c, nb)
            _stage_state(w, c, _K1 + i * _NX * _W, nb)
            _rates(w, p, current, nb, ncomp)
            _copy_rows(w, _KS, _K1 + (i + 1) * _NX * _W, nb)
        wgt = h / 6.0
        k2, k3, k4 = _K1 + _NX * _W, _K1 + 2 * _NX * _W, _K1 + 3 * _NX * _W
        for i in range(_NX):
            o = i * _W
            for b in range(nb):
                _put(w, _XS + o + b, _get(w, _X + o + b) + wgt * (
                    _get(w, _K1 + o + b) + 2.0 * (_get(w, k2 + o + b) + _get(w, k3 + o + b))
                    + _get(w, k4 + o + b)))
        for b in range(nb):
            if not active[b]:
                continue
            old = _column(w, _X, b)
            new = _column(w, _XS, b)
            if _stretched(new, length) != _stretched(old, length):
                for i in range(EXPANSION_SIZE):
                    w[_EX_ONE + i] = w[_EX + i * _W + b]
                new = _refined(old, _column(w, _K1, b), tau, h, u1c[b], u2c[b], w[_Y1K + b],
                               w[_Y2K + b], w[_T0 + b], p, waves[b], current[b],
                               w[_EX_ONE:_EX_ONE + EXPANSION_SIZE])
            for i in range(_NX):
                w[_X + i * _W + b] = new[i]
    for b in range(nb):
        if not active[b]:
            continue
        store_elastic_state(S[b], _column(w, _X, b), angles)
        _finish_step(S[b], p, u1c[b], u2c[b], Y[b])


@njit(cache=True, error_model="numpy")
def _refined(x: tuple, k1: tuple, tau: float, h: float, u1c: float, u2c: float, y1: float,
             y2: float, t0: float, p: np.ndarray, waves: np.ndarray, current: float,
             ex: np.ndarray) -> tuple:
    # plant.refined_substep, compiled once here rather than inlined into the env loop
    return refined_substep(x, k1, tau, h, u1c, u2c, y1, y2, t0, p, waves, current, ex)


# advance_rows and outputs_rows are compiled for these types only (``angles`` a run-time
# flag), as plant.plant_advance is: the rows are a 2-D workspace's column slices, and a
# constant flag or a contiguous block would each be another copy of the widened step. They
# compile where they are defined: outputs_rows is last, after _elastic_outputs_rows. They
# take widened blocks only: a row of such a view is strided to numba, and plant_advance,
# compiled for contiguous rows, would have needed a copy of its own for it.
_ROWS = types.float64[:, :]
_SEAS = types.float64[:, :, ::1]
_FLAGS = types.boolean[::1]
_NOT_WIDENED = ("advance_rows and outputs_rows take blocks of the elastic cable of at least "
                "MIN_ROWS rows (widens); step the others row by row with plant_advance and "
                "plant_outputs")


@njit(types.void(_ROWS, _ROWS, _VEC, _SEAS, _VEC, _VEC, _VEC, _FLAGS, _VEC, types.boolean),
      cache=True, error_model="numpy")
def advance_rows(S: np.ndarray, Y: np.ndarray, p: np.ndarray, waves: np.ndarray,
                 current: np.ndarray, u1c: np.ndarray, u2c: np.ndarray, active: np.ndarray,
                 scratch: np.ndarray, angles: bool) -> None:
    """:func:`uavbuoy_gym.plant.plant_advance` of every active env of a block that
    :func:`widens` under the commands ``u1c`` (N), ``u2c`` (N m); ``Y`` holds their outputs
    at the current state. ``angles`` as there. A block that does not widen takes
    ``plant_advance`` row by row, on each row's contiguous views (the env kernels' choice)."""
    if not widens(p, S.shape[0]):
        raise ValueError(_NOT_WIDENED)
    _elastic_rows(S, Y, p, waves, current, u1c, u2c, active, scratch, angles)


@njit(cache=True, error_model="numpy")
def _elastic_outputs_rows(S: np.ndarray, Y: np.ndarray, p: np.ndarray, n_components: int,
                          current: np.ndarray, active: np.ndarray, w: np.ndarray,
                          angles: bool) -> None:
    # plant._elastic_outputs for every env; rows R_X... hold the state with k in place of
    # omega, R_Y1, R_Y2 the lag outputs and the outputs' rows the memories they need
    nb = S.shape[0]
    dt = p[P_DT]
    h_mean = p[P_H]
    _load_state(w, S, nb, S_K)
    for b in range(nb):
        s = S[b]
        w[_Y1 + b] = s[S_Y1]
        w[_Y2 + b] = s[S_Y2]
        w[_OUT + Y_XUD * _W + b] = s[S_M1X]
        w[_OUT + Y_ZUD * _W + b] = s[S_M1Z]
        w[_OUT + Y_ALDD * _W + b] = s[S_ALD]
    zeta_u = _OUT + Y_ZETA_U * _W
    for b in range(nb):
        w[_T + b] = w[_X + 9 * _W + b] * dt
        w[zeta_u + b] = h_mean
    for b in range(nb):
        w[_WIND + b] = wind_speed(w[_T + b], p)
    _sea_at_buoys(w, _X, p, current, nb, n_components)
    for n in range(n_components if angles else 0):  # surface_elevation under each UAV
        a = _wave(n, WAVE_AMPLITUDE)
        om = _wave(n, WAVE_OMEGA)
        k = _wave(n, WAVE_K)
        d = _wave(n, WAVE_DIRECTION)
        ph = _wave(n, WAVE_PHASE)
        for b in range(nb):
            w[zeta_u + b] += _get(w, a + b) * surface_sine(
                _get(w, om + b), _get(w, k + b), _get(w, d + b), _get(w, ph + b),
                w[_X + 2 * _W + b], w[_T + b])
    _skin_friction(w, _X, p, nb, True)
    for b in range(nb):
        xb, zb = w[_X + b], w[_X + _W + b]
        xu, zu = w[_X + 2 * _W + b], w[_X + 3 * _W + b]
        sb, cb, u1, u2, v_im, awt = buoy_terms(w[_ZETA + b], w[_SLOPE + b], zb, w[_Y1 + b],
                                               w[_Y2 + b], w[_X + 9 * _W + b] == 0.0, p)
        xbdd, zbdd, xudd, zudd, thdd, tension, r, rd, tension_uav = (
            elastic_accelerations_with_friction(
                xb, zb, xu, zu, w[_X + 4 * _W + b], w[_X + 5 * _W + b], w[_X + 6 * _W + b],
                w[_X + 7 * _W + b], w[_X + 8 * _W + b], u1, u2, sb, cb, v_im, awt,
                w[_VWX + b], w[_VWZ + b], w[_CSX + b], w[_CSZ + b], p, w[_WIND + b]))
        dx, dz = xu - xb, zu - zb
        w[_OUT + Y_XBDD * _W + b] = xbdd
        w[_OUT + Y_ZBDD * _W + b] = zbdd
        w[_OUT + Y_ALDD * _W + b] = elevation_acceleration(
            dx, dz, xudd - xbdd, zudd - zbdd, r, rd, w[_OUT + Y_ALDD * _W + b])
        w[_OUT + Y_THDD * _W + b] = thdd
        w[_OUT + Y_U1 * _W + b] = u1
        w[_OUT + Y_U2 * _W + b] = u2
        w[_OUT + Y_VIM * _W + b] = v_im
        w[_OUT + Y_AWT * _W + b] = awt
        w[_OUT + Y_ZETA * _W + b] = w[_ZETA + b]
        w[_OUT + Y_VWX * _W + b] = w[_VWX + b]
        w[_OUT + Y_VWZ * _W + b] = w[_VWZ + b]
        w[_OUT + Y_THW * _W + b] = w[_SLOPE + b]  # the angles follow, per env
        w[_OUT + Y_THB * _W + b] = sb
        w[_OUT + Y_TENSION * _W + b] = tension_uav
        w[_OUT + Y_AXIAL * _W + b] = tension
        w[_OUT + Y_XUD * _W + b] = xu / dt - w[_OUT + Y_XUD * _W + b]
        w[_OUT + Y_ZUD * _W + b] = zu / dt - w[_OUT + Y_ZUD * _W + b]
        w[_OUT + Y_XU * _W + b] = xu
        w[_OUT + Y_ZU * _W + b] = zu
        w[_OUT + Y_TIME * _W + b] = w[_T + b]
        w[_OUT + Y_XUDD * _W + b] = xudd
        w[_OUT + Y_ZUDD * _W + b] = zudd
        w[_OUT + Y_DIST * _W + b] = r
        w[_OUT + Y_DISTD * _W + b] = rd
    for b in range(nb):
        if not active[b]:
            continue
        y = Y[b]
        zeta = y[Y_ZETA_U]
        for i in range(N_OUTPUTS):
            y[i] = w[_OUT + i * _W + b]
        if angles:
            y[Y_THW] = math.atan(y[Y_THW])
            y[Y_THB] = math.asin(y[Y_THB])
        else:
            y[Y_ZETA_U] = zeta  # left as it was, as plant_outputs leaves it


@njit(types.void(_ROWS, _ROWS, _VEC, _SEAS, _VEC, _FLAGS, _VEC, types.boolean), cache=True,
      error_model="numpy")
def outputs_rows(S: np.ndarray, Y: np.ndarray, p: np.ndarray, waves: np.ndarray,
                 current: np.ndarray, active: np.ndarray, scratch: np.ndarray,
                 angles: bool) -> None:
    """:func:`uavbuoy_gym.plant.plant_outputs` of every active env of a block that
    :func:`widens` (``angles`` as in :func:`advance_rows`)."""
    if not widens(p, S.shape[0]):
        raise ValueError(_NOT_WIDENED)
    _elastic_outputs_rows(S, Y, p, waves.shape[1], current, active, scratch, angles)
