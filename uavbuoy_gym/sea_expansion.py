"""The sea of one control step from moments of its components, taken once at the step's middle.

An env's control step evaluates the sea at the buoy (:func:`uavbuoy_gym.sea.sea_point`) at
every RK4 stage: 40 times for ten physics steps, each a sine, a cosine and an exponential per
component. Within one control step the buoy moves a few centimetres and the time a hundredth
of a second, so every stage lies close to one reference point (x0, h0, t0): the buoy's
position predicted for the step's middle, h0 its capped height above the mean level. With
deep-water components (k = omega^2 / g) the phasor of component n at a stage,
exp(i phi_n) exp(k_n dh) with phi = sigma + d omega t - k x, is its value at the reference times

    exp(d omega (i dt) + (d omega)^2 (dh - i dx) / g) = sum_q c_q(beta, gamma) (d omega)^q

with beta = i dt, gamma = (dh - i dx) / g: the generating function exp(beta w + gamma w^2) of
the polynomials c_q, which follow q c_q = beta c_(q-1) + 2 gamma c_(q-2) (c_0 = 1,
c_1 = beta). The sums of :func:`uavbuoy_gym.sea.sea_point` are then

    zeta - H  = Im sum_q c_q(beta, -i dx / g) mu_q        mu_q = sum_n A (d omega)^q Z_n
    slope     = Re sum_q c_q(beta, -i dx / g) mu_(q+2) / g
    v_z + i (v_x - U - sum U_s) = sum_q c_q(beta, gamma) nu_q
                                  nu_q = sum_n A e^(k h0) (d omega)^(q+1) Z_n

(the elevation has no decay, hence its own gamma), with Z_n = exp(i phi_n) at the reference.
The moments mu, nu cost one exact evaluation per control step and ORDER + 3 multiply-adds per
component; each stage then costs two recurrences of ORDER terms, whatever the component count.
For the 32-component irregular sea, the env kernel of 8 envs under the residual agent's
training settings took 47-49 us a control step against 94 us with the exact sums at every
stage (warm, one thread, Zen 3; ``docs/performance-log.md``).

Truncation after q = ORDER leaves the terms with n + 2 m > ORDER of
exp(b + g) = sum b^n g^m / (n! m!), where b = |dt| omega_max and g = k_max |dh - i dx|: at
most R = 1.3e-12 of sum |A| (of sum |A omega e^(k h0)| for the velocities) for
b <= PHASE_LIMIT and g <= DISPLACEMENT_LIMIT. A stage outside those limits, or of an env whose
expansion is off, takes the exact sum. In the residual agent's training (8 envs, 3-6 m/s
setpoints) the stages lie at b <= 0.027 and g <= 0.07, where the sums differ from the exact
ones by less than 1e-13 of sum |A| (``tests/test_sea_expansion.py``), and a trajectory
follows the exact sea's as closely as one whose wave phases are nudged by 1e-13 rad.

The stage sums and the moments' accumulation are written out term by term (generated at
import): LLVM does not unroll the recurrence's loop, and while it is a loop the env loop
around it stays scalar (13 us against 4.5 us for the 40 stages of 8 envs). Each function takes
the expansion as entries ``o + j * stride`` of a float array: one env's vector (stride 1,
:mod:`uavbuoy_gym.plant`) or one env's column of the widened step's scratch rows (stride
``BLOCK_WIDTH``, :mod:`uavbuoy_gym.plant_batch`), so that both compute the same numbers in
the same order.

Row by row (the single-state step), a stage's sums have nothing beside them to widen. There
the expansion carries its moments a second time, laid out as four-lane vectors
(:data:`LANES_SIZE`), and :func:`lane_sums` takes the four sums in the lanes of one vector,
each lane's operations those of :func:`expansion_sums`. In both, the recurrence's 1/q sits
in its factors and the term on c_(q-1) is an fma, so that the chain from one term to the
next is one fma. Together these took the kernel of 2 envs under the residual agent's
training settings from 22.6-22.9 us to 21.1-21.5 us warm (Zen 3); either alone gained
nothing measurable.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic, overload

from uavbuoy_gym.elementary import exp, fma, fmax, fmin, select, sincos
from uavbuoy_gym.sea import (
    WAVE_AMPLITUDE,
    WAVE_DIRECTION,
    WAVE_K,
    WAVE_OMEGA,
    WAVE_PHASE,
    WAVE_STOKES,
    crest_height,
    sea_point,
    wave_phase,
)

__all__ = [
    "DISPLACEMENT_LIMIT", "EXPANSION_SIZE", "LANES_SIZE", "MIN_COMPONENTS", "ORDER",
    "PHASE_LIMIT", "expand_sea", "expanded_sea_point", "expansion_moments",
    "expansion_phasor", "expansion_start", "expansion_sums", "expansion_usable", "lane_sums",
    "sea_at", "stage_offsets",
]

#: the highest power of d omega kept (the recurrences' length)
ORDER = 14
#: components whose terms are added to the moments together (expand_sea and
#: plant_batch.expand_seas take them four at a time)
GROUP = 4
#: seas of fewer components are always summed exactly: for them the moments cost more than
#: the 40 evaluations they replace
MIN_COMPONENTS = 8
#: the largest |dt| omega_max (-) and k_max |dh - i dx| (-, bounded by k_max (|dx| + |dh|)) a
#: stage may have for the expansion; the truncation bound there is 1.3e-12 (module docstring)
PHASE_LIMIT = 0.05
DISPLACEMENT_LIMIT = 0.1

# entries of one env's expansion: on (1) or off (0), the reference time (s), x (m) and capped
# height above the mean level (m), the capped height's ceiling (crest_height, m), the largest
# omega (rad/s) and k (rad/m), the summed Stokes drift (m/s), then the moments: mu_q (real,
# then imaginary parts, q = 0 .. ORDER + 2) and nu_q (q = 0 .. ORDER)
(X_ON, X_T, X_X, X_H, X_CREST, X_OMEGA, X_K, X_STOKES) = range(8)
_N_MU = ORDER + 3
_N_NU = ORDER + 1
X_MU = 8
X_MU_IM = X_MU + _N_MU
X_NU = X_MU_IM + _N_MU
X_NU_IM = X_NU + _N_NU
#: floats of one env's expansion
EXPANSION_SIZE = X_NU_IM + _N_NU
#: floats of the moments laid out for :func:`lane_sums`, which an expansion of the
#: single-state step carries after its EXPANSION_SIZE: for q = 0 .. ORDER the four-lane
#: vectors A_q = (mu_im_q, mu_(q+2), nu_q, nu_im_q) and B_q = (mu_q, -mu_im_(q+2), -nu_im_q,
#: nu_q), the factors of the four sums (zeta, slope, v_x, v_z) at term q
LANES_SIZE = 8 * (ORDER + 1)


@njit(cache=True, inline="always")
def expansion_start(m: np.ndarray, o: int, stride: int, on: bool, t: float, x: float,
                    height: float, crest: float) -> None:
    """Start an expansion about time ``t`` (s), position ``x`` (m) and ``height`` (m, capped
    at ``crest``, both above the mean level) in ``m[o + j * stride]``; ``on=False`` makes
    every stage take the exact sum. The components follow by :func:`expansion_phasor` and
    :func:`expansion_moments`."""
    m[o + X_ON * stride] = 1.0 if on else 0.0
    m[o + X_T * stride] = t
    m[o + X_X * stride] = x
    m[o + X_H * stride] = height
    m[o + X_CREST * stride] = crest
    m[o + X_OMEGA * stride] = 0.0
    m[o + X_K * stride] = 0.0
    m[o + X_STOKES * stride] = 0.0
    for j in range(X_MU, EXPANSION_SIZE):
        m[o + j * stride] = 0.0


@njit(cache=True, inline="always")
def expansion_usable(m: np.ndarray, o: int, stride: int, dt: float, dx: float,
                     dh: float) -> bool:
    """Whether the stage ``dt`` (s), ``dx`` (m), ``dh`` (m) from the reference lies within the
    limits where the truncation is bounded (False for NaN, and for an expansion that is off)."""
    b = abs(dt) * m[o + X_OMEGA * stride]
    g = (abs(dx) + abs(dh)) * m[o + X_K * stride]
    return (m[o + X_ON * stride] > 0.5) & (b <= PHASE_LIMIT) & (g <= DISPLACEMENT_LIMIT)


@njit(cache=True, inline="always")
def expansion_phasor(m: np.ndarray, o: int, stride: int, a: float, om: float, k: float,
                     d: float, phase: float, stokes: float,
                     gravity: float) -> tuple[float, float, float, float, float]:
    """Component n (amplitude ``a`` (m), ``om`` (rad/s), ``k`` (rad/m), direction ``d``,
    ``phase`` (rad), Stokes drift ``stokes`` (m/s)) at the reference of the expansion in
    ``m[o + j * stride]``: ``(A cos phi, A sin phi, w cos phi, w sin phi, d omega)`` with
    w = d omega A exp(k h0), the sine, cosine and decay of
    :func:`uavbuoy_gym.sea.sea_component`. Updates the expansion's largest omega and k and its
    Stokes drift; a component off the deep-water relation k = omega^2 / ``gravity`` (m/s^2)
    turns the expansion off."""
    s, c = sincos(wave_phase(om, k, d, phase, m[o + X_X * stride], m[o + X_T * stride]))
    dom = d * om
    wb = dom * a * exp(k * m[o + X_H * stride])
    m[o + X_OMEGA * stride] = fmax(m[o + X_OMEGA * stride], abs(om))
    m[o + X_K * stride] = fmax(m[o + X_K * stride], abs(k))
    m[o + X_STOKES * stride] += stokes
    # the moments' slope and velocities take k = omega^2 / g
    m[o + X_ON * stride] = select(abs(k * gravity - om * om) > 1e-12 * (om * om), 0.0,
                                  m[o + X_ON * stride])
    return a * c, a * s, wb * c, wb * s, dom


def _source_moments() -> str:
    # expansion_moments: the terms A (d omega)^q Z and w (d omega)^q Z of GROUP components,
    # added to each moment together (one load and store of the moment for GROUP terms)
    parts = ("ar", "ai", "br", "bi", "dom")
    args = ", ".join(f"{v}{i}" for i in range(GROUP) for v in parts)
    lines = [f"def expansion_moments(m, o, stride, {args}):"]

    def total(v: str) -> str:
        return " + ".join(f"{v}{i}" for i in range(GROUP))

    for q in range(_N_MU):
        lines += [f"    m[o + {X_MU + q} * stride] += {total('ar')}",
                  f"    m[o + {X_MU_IM + q} * stride] += {total('ai')}"]
        if q < _N_NU:
            lines += [f"    m[o + {X_NU + q} * stride] += {total('br')}",
                      f"    m[o + {X_NU_IM + q} * stride] += {total('bi')}"]
        for i in range(GROUP):
            if q < _N_MU - 1:
                lines += [f"    ar{i} *= dom{i}", f"    ai{i} *= dom{i}"]
            if q < _N_NU - 1:
                lines += [f"    br{i} *= dom{i}", f"    bi{i} *= dom{i}"]
    return "\n".join(lines)


def _source_sums() -> str:
    # expansion_sums: c_q of the elevation (e*) and of the velocities (v*), term by term
    lines = [
        "def expansion_sums(m, o, stride, dt, dx, dh, gravity):",
        "    gx = 2.0 * dx / gravity",
        "    gh = 2.0 * dh / gravity",
        # q = 0 and 1: c_0 = 1, c_1 = i dt
        f"    zeta = m[o + {X_MU_IM} * stride] + dt * m[o + {X_MU + 1} * stride]",
        f"    slope = m[o + {X_MU + 2} * stride] - dt * m[o + {X_MU_IM + 3} * stride]",
        f"    vr = m[o + {X_NU} * stride] - dt * m[o + {X_NU_IM + 1} * stride]",
        f"    vi = m[o + {X_NU_IM} * stride] + dt * m[o + {X_NU + 1} * stride]",
        "    er2 = 1.0",
        "    ei2 = 0.0",
        "    er1 = 0.0",
        "    ei1 = dt",
        "    vr2 = 1.0",
        "    vi2 = 0.0",
        "    vr1 = 0.0",
        "    vi1 = dt",
    ]
    for q in range(2, ORDER + 1):
        inv = repr(1.0 / q)
        lines += [
            # q c_q = i dt c_(q-1) + 2 gamma c_(q-2); gamma = -i dx / g, and (dh - i dx) / g.
            # The 1/q goes into the factors, which no term waits for, and the term on
            # c_(q-1) is an fma: the chain from one c_q to the next is one fma (lane_sums
            # takes the same steps in its lanes)
            f"    dq = dt * {inv}",
            f"    xq = gx * {inv}",
            f"    hq = gh * {inv}",
            "    er = fma(-dq, ei1, xq * ei2)",
            "    ei = fma(dq, er1, -(xq * er2))",
            "    wr = fma(-dq, vi1, hq * vr2 + xq * vi2)",
            "    wi = fma(dq, vr1, hq * vi2 - xq * vr2)",
            f"    zeta += er * m[o + {X_MU_IM + q} * stride] + ei * m[o + {X_MU + q} * stride]",
            f"    slope += er * m[o + {X_MU + q + 2} * stride]"
            f" - ei * m[o + {X_MU_IM + q + 2} * stride]",
            f"    vr += wr * m[o + {X_NU + q} * stride] - wi * m[o + {X_NU_IM + q} * stride]",
            f"    vi += wr * m[o + {X_NU_IM + q} * stride] + wi * m[o + {X_NU + q} * stride]",
            "    er2 = er1",
            "    ei2 = ei1",
            "    er1 = er",
            "    ei1 = ei",
            "    vr2 = vr1",
            "    vi2 = vi1",
            "    vr1 = wr",
            "    vi1 = wi",
        ]
    lines += [f"    return zeta, m[o + {X_STOKES} * stride] + vi, vr, slope / gravity"]
    return "\n".join(lines)


def _compile(source: str, name: str):
    namespace: dict = {"fma": fma}
    exec(compile(source, f"<uavbuoy_gym.sea_expansion.{name}>", "exec"), namespace)
    return njit(inline="always", error_model="numpy")(namespace[name])


expansion_moments = _compile(_source_moments(), "expansion_moments")
expansion_moments.__doc__ = f"""Add the terms of {GROUP} components to every moment of the
expansion in ``m[o + j * stride]``: for each, :func:`expansion_phasor`'s ``(ar, ai, br, bi,
dom)``, in that order (zeros for a component the sea does not have)."""


expansion_sums = _compile(_source_sums(), "expansion_sums")


@njit(cache=True, inline="always")
def _write_lanes(m: np.ndarray) -> None:
    # the moments as lane_sums reads them, after the expansion (LANES_SIZE)
    for q in range(ORDER + 1):
        j = EXPANSION_SIZE + 8 * q
        m[j] = m[X_MU_IM + q]
        m[j + 1] = m[X_MU + q + 2]
        m[j + 2] = m[X_NU + q]
        m[j + 3] = m[X_NU_IM + q]
        m[j + 4] = m[X_MU + q]
        m[j + 5] = -m[X_MU_IM + q + 2]
        m[j + 6] = -m[X_NU_IM + q]
        m[j + 7] = m[X_NU + q]


def lane_sums(m: np.ndarray, dt: float, dx: float, dh: float,
              gravity: float) -> tuple[float, float, float, float]:
    """:func:`expansion_sums` of an expansion that carries its lanes (``m`` of at least
    EXPANSION_SIZE + LANES_SIZE floats, stride 1; :func:`expand_sea` writes them), the four
    sums in the four lanes of one vector: each term of the recurrences and of the sums is
    then a few vector operations where it was sixteen scalar ones (the single-state step
    evaluates the sums 40 times a control step, row by row, with nothing beside them to
    widen). The same operations in the same order in every lane as the scalar sums, hence
    the same numbers (a zero's sign aside, where one term is 0 x a moment). As Python
    (NUMBA_DISABLE_JIT) it is :func:`expansion_sums`."""
    return expansion_sums(m, 0, 1, dt, dx, dh, gravity)


_V4 = ir.VectorType(ir.DoubleType(), 4)


def _vec(builder: ir.IRBuilder, values: list) -> ir.Value:
    v = ir.Constant(_V4, ir.Undefined)
    for i, x in enumerate(values):
        if isinstance(x, float):
            x = ir.Constant(ir.DoubleType(), x)
        v = builder.insert_element(v, x, ir.Constant(ir.IntType(32), i))
    return v


def _shuffle(builder: ir.IRBuilder, v: ir.Value, lanes: tuple[int, ...]) -> ir.Value:
    mask = ir.Constant(ir.VectorType(ir.IntType(32), 4), [ir.Constant(ir.IntType(32), i)
                                                          for i in lanes])
    return builder.shuffle_vector(v, v, mask)


@intrinsic
def _lane_sums(typingctx, m, dt, dx, dh, gravity):
    # (zeta, slope, v_x, v_z) before the Stokes drift and 1/g, as expansion_sums adds them:
    # lanes (er, ei, wr, wi) of c_q for the elevation and the velocities; each lane's
    # operations are the scalar sums' (_source_sums), term by term
    if not (isinstance(m, types.Array) and m.ndim == 1 and m.layout == "C"
            and m.dtype == types.float64):
        return None
    sig = types.UniTuple(types.float64, 4)(m, dt, dx, dh, gravity)

    def codegen(context, builder, signature, args):
        arr = context.make_array(signature.args[0])(context, builder, args[0])
        i64 = ir.IntType(64)
        base = builder.bitcast(builder.gep(arr.data, [ir.Constant(i64, EXPANSION_SIZE)]),
                               _V4.as_pointer())

        def lanes(k):  # A_q (k = 2 q) or B_q (k = 2 q + 1); align 8: the row's own
            return builder.load(builder.gep(base, [ir.Constant(i64, k)]), align=8)

        dtv, dxv, dhv, g = args[1:]
        two = ir.Constant(ir.DoubleType(), 2.0)
        gx = builder.fdiv(builder.fmul(two, dxv), g)
        gh = builder.fdiv(builder.fmul(two, dhv), g)
        ndt = builder.fsub(ir.Constant(ir.DoubleType(), -0.0), dtv)
        ngx = builder.fsub(ir.Constant(ir.DoubleType(), -0.0), gx)
        gv = _vec(builder, [0.0, 0.0, gh, gh])
        xv = _vec(builder, [gx, ngx, gx, ngx])
        tv = _vec(builder, [ndt, dtv, ndt, dtv])
        dts = _vec(builder, [dtv] * 4)
        # q = 0 and 1: c_0 = 1, c_1 = i dt
        acc = builder.fadd(lanes(0), builder.fmul(dts, lanes(3)))
        v2 = _vec(builder, [1.0, 0.0, 1.0, 0.0])
        v1 = _vec(builder, [0.0, dtv, 0.0, dtv])
        fma4 = cgutils.get_or_insert_function(builder.module, ir.FunctionType(_V4, [_V4] * 3),
                                              "llvm.fma.v4f64")
        for q in range(2, ORDER + 1):
            inv = _vec(builder, [1.0 / q] * 4)
            gq, xq, tq = (builder.fmul(f, inv) for f in (gv, xv, tv))
            # lanes (0, 0, hq, hq) v2 + (xq, -xq, xq, -xq) swap(v2), then the fma on c_(q-1):
            # expansion_sums' er, ei, wr, wi (0 x er2 + xq ei2 is xq ei2 to its zero's sign)
            rest = builder.fadd(builder.fmul(gq, v2),
                                builder.fmul(xq, _shuffle(builder, v2, (1, 0, 3, 2))))
            v = builder.call(fma4, [tq, _shuffle(builder, v1, (1, 0, 3, 2)), rest])
            terms = builder.fadd(builder.fmul(_shuffle(builder, v, (0, 0, 2, 2)), lanes(2 * q)),
                                 builder.fmul(_shuffle(builder, v, (1, 1, 3, 3)),
                                              lanes(2 * q + 1)))
            acc = builder.fadd(acc, terms)
            v2, v1 = v1, v
        out = [builder.extract_element(acc, ir.Constant(ir.IntType(32), i)) for i in range(4)]
        return context.make_tuple(builder, signature.return_type, out)

    return sig, codegen


@overload(lane_sums, inline="always")
def _lane_sums_compiled(m, dt, dx, dh, gravity):
    def sums(m, dt, dx, dh, gravity):
        zeta, slope, vr, vi = _lane_sums(m, dt, dx, dh, gravity)
        return zeta, m[X_STOKES] + vi, vr, slope / gravity
    return sums
expansion_sums.__doc__ = """The sea's sums at a stage ``dt`` (s), ``dx`` (m), ``dh`` (m) from
the reference, from the expansion in ``m[o + j * stride]``, for ``gravity`` (m/s^2) the
dispersion relation's: ``(zeta - H, v_x - U, v_z, slope)`` in m, m/s, m/s and - (the Stokes
drift included in v_x, not the current). Valid where :func:`expansion_usable` holds."""


@njit(cache=True, inline="always")
def expand_sea(m: np.ndarray, waves: np.ndarray, on: bool, x: float, z: float, t: float,
               mean_level: float, clearance: float, gravity: float) -> None:
    """One env's expansion ``m`` (:data:`EXPANSION_SIZE` floats, or with the lanes of
    :func:`lane_sums` after them :data:`LANES_SIZE` more) of the packed sea ``waves``
    about ``x`` (m), the absolute height ``z`` (m) and ``t`` (s), the height capped as
    :func:`uavbuoy_gym.sea.sea_point` caps it with ``clearance``; off (exact sums at every
    stage) unless ``on`` and the sea has at least :data:`MIN_COMPONENTS` components."""
    n = waves.shape[0]
    if not (on and n >= MIN_COMPONENTS):
        # only the flag: the single env's step of a two-component sea starts one of these at
        # every control step
        m[X_ON] = 0.0
        return
    crest = crest_height(waves, clearance)
    expansion_start(m, 0, 1, True, t, x, fmin(z - mean_level, crest), crest)
    for first in range(0, n, GROUP):
        a0, b0, c0, d0, e0 = _phasor_of(m, waves, first, gravity)
        a1, b1, c1, d1, e1 = _phasor_of(m, waves, first + 1, gravity)
        a2, b2, c2, d2, e2 = _phasor_of(m, waves, first + 2, gravity)
        a3, b3, c3, d3, e3 = _phasor_of(m, waves, first + 3, gravity)
        expansion_moments(m, 0, 1, a0, b0, c0, d0, e0, a1, b1, c1, d1, e1, a2, b2, c2, d2, e2,
                          a3, b3, c3, d3, e3)
    if m.shape[0] >= EXPANSION_SIZE + LANES_SIZE:
        _write_lanes(m)


@njit(cache=True, inline="always")
def _phasor_of(m: np.ndarray, waves: np.ndarray, i: int,
               gravity: float) -> tuple[float, float, float, float, float]:
    # expansion_phasor of component i of one env's packed sea, zeros past its last
    if i >= waves.shape[0]:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    w = waves[i]
    return expansion_phasor(m, 0, 1, w[WAVE_AMPLITUDE], w[WAVE_OMEGA], w[WAVE_K],
                            w[WAVE_DIRECTION], w[WAVE_PHASE], w[WAVE_STOKES], gravity)


@njit(cache=True, inline="always")
def expanded_sea_point(m: np.ndarray, waves: np.ndarray, current: float, x: float, z: float,
                       t: float, mean_level: float, clearance: float,
                       gravity: float) -> tuple[float, float, float, float]:
    """:func:`uavbuoy_gym.sea.sea_point` at ``x`` (m), ``z`` (m), ``t`` (s) from one env's
    expansion ``m`` where :func:`expansion_usable` holds there, else the exact sum."""
    if m[X_ON] > 0.5:
        ok, zeta, vx, vz, slope = _from_expansion(m, x, z, t, mean_level, gravity)
        if ok:
            return mean_level + zeta, current + vx, vz, slope
    return sea_point(waves, current, x, z, t, mean_level, clearance)


@njit(cache=True, error_model="numpy")
def _from_expansion(m: np.ndarray, x: float, z: float, t: float, mean_level: float,
                    gravity: float) -> tuple[bool, float, float, float, float]:
    # expanded_sea_point's sums from the expansion, and whether they hold there. A call, not
    # inline: the single-state step evaluates the sea at five call sites, and the unrolled
    # sums at each made its code so much larger that the single env's step, of a sea that
    # never takes them, slowed by a tenth
    dt, dx, dh = stage_offsets(m, 0, 1, x, z, t, mean_level)
    if m.shape[0] >= EXPANSION_SIZE + LANES_SIZE:  # the single-state step's: its lanes
        zeta, vx, vz, slope = lane_sums(m, dt, dx, dh, gravity)
    else:
        zeta, vx, vz, slope = expansion_sums(m, 0, 1, dt, dx, dh, gravity)
    return expansion_usable(m, 0, 1, dt, dx, dh), zeta, vx, vz, slope


@njit(cache=True, inline="always")
def stage_offsets(m: np.ndarray, o: int, stride: int, x: float, z: float, t: float,
                  mean_level: float) -> tuple[float, float, float]:
    """``(dt, dx, dh)`` (s, m, m) of a stage from the reference of the expansion in
    ``m[o + j * stride]``: the buoy at ``x`` (m) and the absolute height ``z`` (m) at ``t``
    (s), its height capped as the reference's was. What :func:`expansion_usable` and
    :func:`expansion_sums` take, in the single-state and the widened step alike."""
    height = fmin(z - mean_level, m[o + X_CREST * stride])
    return (t - m[o + X_T * stride], x - m[o + X_X * stride], height - m[o + X_H * stride])


def sea_at(expansion: np.ndarray | None, waves: np.ndarray, current: float, x: float, z: float,
           t: float, mean_level: float, clearance: float,
           gravity: float) -> tuple[float, float, float, float]:
    """:func:`expanded_sea_point`, or with ``expansion=None`` :func:`uavbuoy_gym.sea.sea_point`
    itself. In compiled code the choice is the argument's type, made when the caller is
    compiled: the single-state step compiles its stages once for each (``plant``), so that a
    sea that does not take the expansion has stages without its branch (with it, the single
    env's step of the two-component sea took 4 % longer)."""
    if expansion is None:
        return sea_point(waves, current, x, z, t, mean_level, clearance)
    return expanded_sea_point(expansion, waves, current, x, z, t, mean_level, clearance,
                              gravity)


@overload(sea_at, inline="always")
def _sea_at(expansion, waves, current, x, z, t, mean_level, clearance, gravity):
    if isinstance(expansion, types.NoneType):
        def exact(expansion, waves, current, x, z, t, mean_level, clearance, gravity):
            return sea_point(waves, current, x, z, t, mean_level, clearance)
        return exact

    def expanded(expansion, waves, current, x, z, t, mean_level, clearance, gravity):
        return expanded_sea_point(expansion, waves, current, x, z, t, mean_level, clearance,
                                  gravity)
    return expanded
