"""Sine and cosine together, exp and log10 as branch-free inline polynomials.

The C library's functions are calls the loop vectoriser cannot widen: with them the batched
plant step (:mod:`uavbuoy_gym.plant_batch`) would run one env after the other. These reduce the
argument the way fdlibm does and evaluate fdlibm's minimax polynomials inline, with selects in
place of branches, so that LLVM computes four envs per instruction (AVX2):

* :func:`sincos` -- sin x and cos x from one reduction by pi/2 in four parts, exact for
  |x| < 1.6e6 rad (2^20 pi/2: a 1 rad/s wave component for 19 days); beyond, NaN;
* :func:`exp` -- 2^j exp(r) with |r| <= ln2 / 2, 2^j built from its bits; the argument is
  clamped to [-708, 709] (no overflow to inf, no subnormal result);
* :func:`log10` -- from the exponent and the mantissa's log1p polynomial, for positive normal
  numbers.

A NaN or infinite argument gives NaN. Each is within 1 ulp of the C library's
(``tests/test_elementary.py`` pins the error on dense grids), and compiled code and the
Python function (``py_func``, struct in place of the bit casts) compute the same numbers. Under
``NUMBA_DISABLE_JIT=1`` they call :mod:`math` instead: that interpreted run is the reference the
compiled one is checked against (the same test: 10 s of the default env agree within 1e-7).
"""

from __future__ import annotations

import math
import struct
from fractions import Fraction

import numpy as np
from llvmlite import ir
from numba import config, njit, types
from numba.extending import intrinsic, overload

__all__ = ["all_finite", "exp", "fma", "fmax", "fmin", "log10", "select", "sincos"]

#: under NUMBA_DISABLE_JIT the C library's functions: the reference run
LIBM = bool(config.DISABLE_JIT)


def _bits(x: float) -> int:
    """The IEEE-754 bits of a float64, as an int64."""
    return struct.unpack("<q", struct.pack("<d", x))[0]


def _float(n: int) -> float:
    """The float64 whose IEEE-754 bits are the int64 ``n``."""
    return struct.unpack("<d", struct.pack("<q", n))[0]


@intrinsic
def _bitcast_to_int(typingctx, x):
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _bitcast_to_float(typingctx, n):
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


def select(cond: bool, a: float, b: float) -> float:
    """``a if cond else b`` without a branch in compiled code (LLVM's ``select``): numba
    lowers a conditional expression to basic blocks, which keep the batched step's loops from
    vectorising. Both arguments are evaluated."""
    return a if cond else b


@njit(cache=True, inline="always")
def fmin(a: float, b: float) -> float:
    """``min(a, b)`` (the same result, NaN included) as a :func:`select`: numba's ``min``
    branches."""
    return select(b < a, b, a)


@njit(cache=True, inline="always")
def fmax(a: float, b: float) -> float:
    """``max(a, b)`` as a :func:`select`."""
    return select(b > a, b, a)


@intrinsic
def _select(typingctx, cond, a, b):
    def codegen(context, builder, signature, args):
        c = context.cast(builder, args[0], signature.args[0], types.boolean)
        return builder.select(c, args[1], args[2])

    return types.float64(types.boolean, types.float64, types.float64), codegen


@overload(select, inline="always")
def _select_compiled(cond, a, b):
    return lambda cond, a, b: _select(cond, a, b)


def fma(a: float, b: float, c: float) -> float:
    """``a * b + c`` rounded once (IEEE-754 fusedMultiplyAdd). Compiled, the ``llvm.fma``
    intrinsic: one instruction where the CPU has FMA, and the same number in the batched
    step's widened loops as in the single-state one, which LLVM's own contraction of
    ``a * b + c`` (fastmath ``contract``) does not promise. In a polynomial's Horner chain it
    halves the latency of each term. As Python (``py_func``, tests), exact rational
    arithmetic, whose rounding to float is the same single rounding."""
    if math.isfinite(a) and math.isfinite(b) and math.isfinite(c):
        exact = Fraction(a) * Fraction(b) + Fraction(c)
        try:
            return float(exact)
        except OverflowError:  # beyond the largest float: IEEE rounds it to infinity
            return math.inf if exact > 0 else -math.inf
    return a * b + c


@intrinsic
def _fma(typingctx, a, b, c):
    def codegen(context, builder, signature, args):
        fn = builder.module.declare_intrinsic("llvm.fma", [ir.DoubleType()] * 3)
        return builder.call(fn, args)

    return types.float64(types.float64, types.float64, types.float64), codegen


@overload(fma, inline="always")
def _fma_compiled(a, b, c):
    return lambda a, b, c: _fma(a, b, c)


# compiled code casts in a register; Python (py_func, tests) goes through struct
@overload(_bits, inline="always")
def _bits_compiled(x):
    return lambda x: _bitcast_to_int(x)


@overload(_float, inline="always")
def _float_compiled(n):
    return lambda n: _bitcast_to_float(n)


_EXPONENT = 0x7FF0000000000000  # a float64's exponent field: all ones for inf and NaN


@njit(cache=True, inline="always")
def all_finite(a: np.ndarray) -> bool:
    """Whether no entry of the 1-D array ``a`` is NaN or infinite: no exponent field all
    ones, OR-ed over the entries' bits. Integer operations without an early exit, which
    LLVM widens; a test and a branch per entry (``math.isfinite``) cost a physics substep
    of the single env 44 of them."""
    n_bad = 0
    for i in range(a.shape[0]):
        n_bad += (_bits(a[i]) & _EXPONENT) == _EXPONENT
    return n_bad == 0


# pi/2 = PIO2_1 + PIO2_2 + PIO2_3 + PIO2_3T, the first three 33 bits each, so that j * PIO2_i
# is exact for |j| < 2^20 (fdlibm e_rem_pio2.c)
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_PIO2_3T = 8.47842766036889956997e-32
_TWO_OVER_PI = 6.36619772367581382433e-01
_REDUCE_LIMIT = 1.6e6  # rad; (2^20 - 1) pi/2 is 1.647e6
# fdlibm k_sin.c and k_cos.c: minimax polynomials on [-pi/4, pi/4], below 2^-58 relative
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


@njit(cache=True, inline="always", error_model="numpy")
def sincos(x: float) -> tuple[float, float]:
    """``(sin x, cos x)`` of an angle in rad."""
    if LIBM:
        return math.sin(x), math.cos(x)
    # a float quadrant count: converting a NaN to an integer is undefined
    j = np.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - j * _PIO2_1) - j * _PIO2_2) - j * _PIO2_3
    r -= j * _PIO2_3T
    z = r * r
    # the polynomials in Horner form, one fma a term
    s = fma(r * z, fma(z, fma(z, fma(z, fma(z, fma(z, _S6, _S5), _S4), _S3), _S2), _S1), r)
    # cos r = 1 - z/2 + z^2 C(z), summed as fdlibm does so that 1 - z/2 loses nothing
    hz = 0.5 * z
    w = 1.0 - hz
    cz = fma(z, fma(z, fma(z, fma(z, fma(z, _C6, _C5), _C4), _C3), _C2), _C1)
    c = w + fma(z * z, cz, (1.0 - w) - hz)
    q = j - 4.0 * np.floor(0.25 * j)
    # quadrant q: (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s)
    odd = (q == 1.0) | (q == 3.0)
    sn = select(odd, c, s)
    cn = select(odd, s, c)
    sn = select(q >= 2.0, -sn, sn)
    cn = select((q == 1.0) | (q == 2.0), -cn, cn)
    # past the exact reduction the result would be noise: NaN instead, which the env reports
    # as a numerical failure (no sea or pitch angle of an episode comes near)
    far = select(abs(x) < _REDUCE_LIMIT, 0.0, np.nan)
    return sn + far, cn + far


_LN2_HI = 6.93147180369123816490e-01  # ln 2 in two parts, fdlibm e_exp.c
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e+00
# fdlibm e_exp.c: e^r = 1 + r + r c / (2 - c), c = r - r^2 R(r^2) with this Remez polynomial R
_P1 = 1.66666666666666019037e-01
_P2 = -2.77777777770155933842e-03
_P3 = 6.61375632143793436117e-05
_P4 = -1.65339022054652515390e-06
_P5 = 4.13813679705723846039e-08
_EXP_MAX = 709.0  # exp overflows beyond 709.78
_EXP_MIN = -708.0  # and leaves the normal range below -708.4


@njit(cache=True, inline="always", error_model="numpy")
def exp(x: float) -> float:
    """e^x."""
    if LIBM:
        return math.exp(x)
    nan = x - x  # 0, or NaN for a NaN (which the clamp would turn into a number)
    x = fmin(fmax(x, _EXP_MIN), _EXP_MAX)
    j = np.floor(x * _INV_LN2 + 0.5)
    hi = x - j * _LN2_HI
    lo = j * _LN2_LO
    r = hi - lo
    z = r * r
    c = fma(-z, fma(z, fma(z, fma(z, fma(z, _P5, _P4), _P3), _P2), _P1), r)
    e = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
    return e * _float((int(j) + 1023) << 52) + nan


_LOG10_2HI = 3.01029995663611771306e-01  # log10(2) in two parts, fdlibm e_log10.c
_LOG10_2LO = 3.69423907715893078616e-13
_INV_LN10 = 4.34294481903251816668e-01
# fdlibm e_log.c: log(1 + f) = f - f^2/2 + s (f^2/2 + R(s^2)), s = f / (2 + f)
_LG1 = 6.666666666666735130e-01
_LG2 = 3.999999999940941908e-01
_LG3 = 2.857142874366239149e-01
_LG4 = 2.222219843214978396e-01
_LG5 = 1.818357216161805012e-01
_LG6 = 1.531383769920937332e-01
_LG7 = 1.479819860511658591e-01
_MANTISSA = (1 << 52) - 1
_SQRT2_MANTISSA = 0x6A09E667F3BCD  # the mantissa bits of sqrt(2)


@njit(cache=True, inline="always", error_model="numpy")
def log10(x: float) -> float:
    """log10 x of a positive normal number."""
    if LIBM:
        return math.log10(x)
    b = _bits(x)
    e = (b >> 52) - 1023
    m = b & _MANTISSA
    # mantissa in [sqrt(2)/2, sqrt(2)): above sqrt(2), halve it and count one more
    up = np.int64(m > _SQRT2_MANTISSA)
    e += up
    f = _float(m | ((1023 - up) << 52)) - 1.0
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * fma(w, fma(w, _LG6, _LG4), _LG2)
    t2 = z * fma(w, fma(w, fma(w, _LG7, _LG5), _LG3), _LG1)
    hfsq = 0.5 * f * f
    log1p_f = f - (hfsq - s * (hfsq + t1 + t2))
    return e * _LOG10_2LO + log1p_f * _INV_LN10 + e * _LOG10_2HI + (x - x)
