"""Sine and cosine together, exp and log10 as branch-free inline polynomials.

The C library's functions are calls the loop vectoriser cannot widen: with them the batched
plant step (:mod:`uavbuoy_gym.plant_batch`) would run one env after the other. These are
evaluated inline, with selects in place of branches, so that LLVM computes four envs per
instruction (AVX2). In the single-state step they lie on the derivative's dependency chain
(the sea's sine and decay feed the water-relative speed, whose log10 feeds the skin friction),
so each is built for a short chain of dependent operations:

* :func:`sincos` -- sin x and cos x from one reduction by pi/2 (two fused multiply-adds, the
  first exact), for |x| < 1.6e6 rad (a 1 rad/s wave component for 18 days); beyond, NaN. fdlibm's
  minimax polynomials, evaluated in Estrin's scheme;
* :func:`exp` -- 2^(j/128) e^r with |r| <= ln2 / 256: 2^(j/128) from a 128-entry table (its
  head's bits and its tail), e^r - 1 by a degree-5 Taylor polynomial, no division (the scheme
  of Tang 1989 that glibc's and ARM's optimized-routines exp use); the argument is clamped to
  [-708, 709] (no overflow to inf, no subnormal result);
* :func:`log10` -- k log10 2 + log10 c + log1p(r) / ln 10, with c and 1/c from a 128-entry
  table by the mantissa's top bits and r = x / (2^k c) - 1 (|r| < 1/128), log1p by a degree-8
  Taylor polynomial in Estrin's scheme, no division (the scheme of glibc's log); for positive
  normal numbers.

A NaN or infinite argument gives NaN. Each is within 2.3e-16 of the C library's, absolute
for sin and cos, relative for exp and log10: 1 ulp, log10 2 just below a power of two
(``tests/test_elementary.py`` pins the error on dense grids), and compiled code and the
Python function (``py_func``, struct in place of the bit casts) compute the same numbers. Under
``NUMBA_DISABLE_JIT=1`` they call :mod:`math` instead: that interpreted run is the reference the
compiled one is checked against (the same test: 10 s of the default env agree within 1e-7).
The tables are built at import from exact decimal arithmetic.
"""

from __future__ import annotations

import math
import struct
from decimal import Decimal, localcontext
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


# pi/2 to about 130 bits as the sum of four parts (fdlibm e_rem_pio2.c)
_PIO2 = (Fraction(1.57079632673412561417e+00) + Fraction(6.07710050630396597660e-11)
         + Fraction(2.02226624871116645580e-21) + Fraction(8.47842766036889956997e-32))
# in two doubles: x - j _PIO2_HI is exact in one fma (both lie on the grid of ulp(x) or
# finer and the difference is below 1), the rest leaves an error of j 1.5e-33 rad
_PIO2_HI = float(_PIO2)
_PIO2_LO = float(_PIO2 - Fraction(_PIO2_HI))
_TWO_OVER_PI = 6.36619772367581382433e-01
_REDUCE_LIMIT = 1.6e6  # rad: j below 2^20, the reduction's error below 2e-27 rad
#: 1.5 * 2^52: fma(x, c, _SHIFT) - _SHIFT is x c rounded to an integer, in two operations
_SHIFT = 6755399441055744.0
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
def _estrin6(z: float, z2: float, z4: float, c1: float, c2: float, c3: float, c4: float,
             c5: float, c6: float) -> float:
    # c1 + c2 z + ... + c6 z^5 in three levels of fma (Horner: five in a row)
    return fma(z4, fma(z, c6, c5), fma(z2, fma(z, c4, c3), fma(z, c2, c1)))


@njit(cache=True, inline="always", error_model="numpy")
def sincos(x: float) -> tuple[float, float]:
    """``(sin x, cos x)`` of an angle in rad."""
    if LIBM:
        return math.sin(x), math.cos(x)
    # the quadrant count j as a float: converting a NaN to an integer is undefined
    j = fma(x, _TWO_OVER_PI, _SHIFT) - _SHIFT
    r = fma(-j, _PIO2_LO, fma(-j, _PIO2_HI, x))
    # past the exact reduction the result would be noise: NaN instead, which the env reports
    # as a numerical failure (no sea or pitch angle of an episode comes near); added where
    # the polynomials run, not after them
    far = select(abs(x) < _REDUCE_LIMIT, 0.0, np.nan)
    z = r * r
    z2 = z * z
    z4 = z2 * z2
    s = fma(r * z, _estrin6(z, z2, z4, _S1, _S2, _S3, _S4, _S5, _S6), r + far)
    # cos r = 1 - z/2 + z^2 C(z), summed as fdlibm does so that 1 - z/2 loses nothing
    hz = 0.5 * z
    w = 1.0 - hz
    cz = _estrin6(z, z2, z4, _C1, _C2, _C3, _C4, _C5, _C6)
    c = w + fma(z2, cz, ((1.0 - w) - hz) + far)
    q = j - 4.0 * np.floor(0.25 * j)
    # quadrant q: (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s)
    odd = (q == 1.0) | (q == 3.0)
    sn = select(odd, c, s)
    cn = select(odd, s, c)
    sn = select(q >= 2.0, -sn, sn)
    cn = select((q == 1.0) | (q == 2.0), -cn, cn)
    return sn, cn


_EXP_BITS = 7  # a table of 2^7 entries
_EXP_N = 1 << _EXP_BITS


def _exp_table() -> tuple[np.ndarray, np.ndarray]:
    """2^(i/128) = h (1 + t) for i < 128: the bits of h, 2^(i/128) rounded, and t."""
    head = np.empty(_EXP_N, dtype=np.int64)
    tail = np.empty(_EXP_N)
    with localcontext() as ctx:
        ctx.prec = 50
        for i in range(_EXP_N):
            exact = (Decimal(i) / _EXP_N * Decimal(2).ln()).exp()
            h = float(exact)
            head[i] = _bits(h)
            tail[i] = float((exact - Decimal(h)) / Decimal(h))
    return head, tail


_EXP_HEAD, _EXP_TAIL = _exp_table()
_SHIFT_BITS = _bits(_SHIFT)
_N_OVER_LN2 = _EXP_N / math.log(2.0)
# ln2 / 128 in two parts: kd _LN2N_HI and kd _LN2N_LO taken off x by one fma each
with localcontext() as _ctx:
    _ctx.prec = 50
    _LN2N_HI = float(Decimal(2).ln() / _EXP_N)
    _LN2N_LO = float(Decimal(2).ln() / _EXP_N - Decimal(_LN2N_HI))
# e^r - 1 = r + r^2 (1/2 + r/6 + r^2/24 + r^3/120): for |r| <= ln2/256 the next term is
# below 6e-19
_E3 = 1.0 / 6.0
_E4 = 1.0 / 24.0
_E5 = 1.0 / 120.0
_EXP_MAX = 709.0  # exp overflows beyond 709.78
_EXP_MIN = -708.0  # and leaves the normal range below -708.4


@njit(cache=True, inline="always", error_model="numpy")
def exp(x: float) -> float:
    """e^x."""
    if LIBM:
        return math.exp(x)
    nan = x - x  # 0, or NaN for a NaN (which the clamp would turn into a number)
    x = fmin(fmax(x, _EXP_MIN), _EXP_MAX)
    kd = fma(x, _N_OVER_LN2, _SHIFT)
    k = _bits(kd) - _SHIFT_BITS  # round(128 x / ln2), from the low bits
    kd -= _SHIFT
    r = fma(kd, -_LN2N_LO, fma(kd, -_LN2N_HI, x))
    i = k & (_EXP_N - 1)
    # 2^(k/128) = 2^((k - i)/128) 2^(i/128): the first in the exponent field of the second,
    # by a left shift (AVX2 widens no arithmetic right shift of int64)
    scale = _float(_EXP_HEAD[i] + ((k - i) << (52 - _EXP_BITS)))
    r2 = r * r
    t = _EXP_TAIL[i] + r + r2 * fma(r2, fma(r, _E5, _E4), fma(r, _E3, 0.5))
    return fma(scale, t, scale) + nan


_LOG10_2HI = 3.01029995663611771306e-01  # log10(2) in two parts, fdlibm e_log10.c: the
_LOG10_2LO = 3.69423907715893078616e-13  # first ends in 13 zero bits, k _LOG10_2HI is exact
_INV_LN10 = 4.34294481903251816668e-01
_LOG_BITS = 7  # a table of 2^7 entries
#: the bits of 0.6875: x = 2^k z with z in [0.6875, 1.375), the top bits of z - 0.6875's
#: mantissa bits the table's index
_LOG_OFF = 0x3FE6000000000000
_LOG_SHIFT = 52 - _LOG_BITS
_EXPONENT_FIELD = -(1 << 52)  # 0xFFF0000000000000 as an int64
_LOG_BIAS = (1024 << 52) - _LOG_OFF
_TWO52_BITS = 0x4330000000000000  # the bits of 2^52


def _log_table() -> np.ndarray:
    """For each interval i of z: 1/c, c near its centre, and -log10(1/c) in two parts, the
    first on the grid of 2^-41 (where k _LOG10_2HI lies: their sum is exact)."""
    table = np.empty((1 << _LOG_BITS, 3))
    with localcontext() as ctx:
        ctx.prec = 50
        for i in range(1 << _LOG_BITS):
            lo = _float(_LOG_OFF + (i << _LOG_SHIFT))
            hi = _float(_LOG_OFF + ((i + 1) << _LOG_SHIFT))
            # the two intervals beside 1 take c = 1: there log10 x is small, and a
            # log10 c of its own size would cancel
            inv_c = 1.0 if 1.0 in (lo, hi) else 1.0 / ((lo + hi) / 2.0)
            exact = -Decimal(inv_c).log10()
            head = float((exact * 2**41).to_integral_value()) / 2**41
            table[i] = inv_c, head, float(exact - Decimal(head))
    return table


_LOG_TABLE = _log_table()
# log1p(r) = r + r^2 (L2 + L3 r + ... + L8 r^6), L_n = (-1)^(n+1) / n, here times 1/ln10;
# for |r| < 1/128 the next term is below 2^-59 relative
_L2, _L3, _L4, _L5, _L6, _L7, _L8 = ((-1.0) ** (n + 1) / n * _INV_LN10 for n in range(2, 9))


@njit(cache=True, inline="always", error_model="numpy")
def log10(x: float) -> float:
    """log10 x of a positive normal number."""
    if LIBM:
        return math.log10(x)
    b = _bits(x)
    # u = bits(x) - bits(0.6875) + (1024 << 52): the exponent field of u is k + 1024 >= 0,
    # and shifts with masks stay logical (AVX2 widens those, not arithmetic ones)
    u = b + _LOG_BIAS
    i = (u >> _LOG_SHIFT) & ((1 << _LOG_BITS) - 1)
    z = _float(b - ((u & _EXPONENT_FIELD) - (1024 << 52)))
    r = fma(z, _LOG_TABLE[i, 0], -1.0)  # z / c - 1, |r| < 1/128
    r2 = r * r
    r4 = r2 * r2
    q = fma(r4, fma(r2, _L8, fma(r, _L7, _L6)), fma(r2, fma(r, _L5, _L4), fma(r, _L3, _L2)))
    # k as a float from 2^52 + (k + 1024): integer-to-float conversion has no AVX2 form
    kf = _float(((u >> 52) & 0xFFF) | _TWO52_BITS) - (2.0**52 + 1024.0)
    head = fma(kf, _LOG10_2HI, _LOG_TABLE[i, 1])  # exact: the table's grid
    lo = fma(kf, _LOG10_2LO, _LOG_TABLE[i, 2]) + (x - x)  # NaN for NaN or inf
    rh = r * _INV_LN10
    rl = fma(r, _INV_LN10, -rh)  # r / ln10 = rh + rl (to the constant's own error)
    return head + (rh + fma(r2, q, rl + lo))
