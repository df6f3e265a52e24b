"""Discrete transfer functions as the model runs them (spec section 1, block semantics).

Coefficients come from :func:`scipy.signal.cont2discrete` (zero-order hold), the equivalent of
MATLAB's ``c2d``. States are kept in controllable canonical form, x_{k+1} = A x_k + e_1 u_k,
y_k = C x_k with C = b[1:], because the model's ``InitialStates`` are given in that form.
"""

from __future__ import annotations

import functools

import numpy as np
from numba import njit
from scipy import signal


def c2d_zoh(num: list[float], den: list[float], dt: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH discretisation of num(s)/den(s) at step ``dt`` (s): ``(b, a)`` with a[0] = 1."""
    b, a, _ = signal.cont2discrete((num, den), dt, method="zoh")
    b = np.atleast_1d(np.squeeze(b))
    b = np.concatenate([np.zeros(len(a) - len(b)), b]) if len(b) < len(a) else b
    return b / a[0], np.asarray(a) / a[0]


@functools.lru_cache(maxsize=64)
def lowpass_cascade(bandwidths: tuple[float, ...], dt: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH discretisation of prod_i 1 / (s / w_i + 1), bandwidths ``w_i`` in rad/s.

    Cached: resets and policy construction ask for the same few filters again and again. The
    arrays returned are shared; do not modify them."""
    den = np.array([1.0])
    for w in bandwidths:
        den = np.polymul(den, [1.0 / w, 1.0])
    return c2d_zoh([1.0], list(den), dt)


@njit(cache=True, inline="always")
def dtf1_step(b1: float, a1: float, x: float, u: float) -> tuple[float, float]:
    """First-order strictly proper filter b1 / (z + a1): returns ``(y_k, x_{k+1})``."""
    return b1 * x, -a1 * x + u


@njit(cache=True, inline="always")
def dtf2_step(
    b1: float, b2: float, a1: float, a2: float, x1: float, x2: float, u: float
) -> tuple[float, float, float]:
    """Second-order (b1 z + b2) / (z^2 + a1 z + a2): returns ``(y_k, x1_{k+1}, x2_{k+1})``."""
    return b1 * x1 + b2 * x2, -a1 * x1 - a2 * x2 + u, x1
