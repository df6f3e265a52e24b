"""Surge-velocity reference: a piecewise-constant setpoint V0 through 1 / (tau_f s + 1)^2
(paper eq_V_desired; spec 3.1).

For a piecewise-constant input the filter's response has a closed form, so the reference and
any preview of it are evaluated exactly at any time, and equal the model's ZOH transfer function
at its sample instants. The model subtracts the current (and all Stokes drift) before the filter
and adds it back after it.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from pydantic import model_validator
from pydantic.dataclasses import dataclass

from uavbuoy_gym.elementary import exp
from uavbuoy_gym.params import STRICT, NonNegative, Positive

__all__ = [
    "SpeedProfile", "pack_setpoint", "setpoint_rate", "setpoint_rate_sum", "setpoint_sum",
    "setpoint_value", "write_jumps",
]


@dataclass(frozen=True, config=STRICT)
class SpeedProfile:
    """Setpoint V0(t) = speeds[i] for times[i] <= t < times[i+1], filtered with tau_f."""

    times: tuple[NonNegative, ...] = (0.0, 30.0)  # switch times, the first at 0 (s)
    speeds: tuple[NonNegative, ...] = (5.0, 3.0)  # V0 after each switch (m/s)
    filter_time_constant: Positive = 3.0  # tau_f (s); the model uses 3, the paper prints 2

    @model_validator(mode="after")
    def _shape(self) -> SpeedProfile:
        if len(self.times) != len(self.speeds) or not self.times:
            raise ValueError(
                f"times and speeds need the same non-zero length, got {len(self.times)} "
                f"and {len(self.speeds)}"
            )
        if self.times[0] != 0.0:
            raise ValueError(f"times must start at 0 s, got {self.times[0]}")
        if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
            raise ValueError(f"times must increase strictly, got {list(self.times)}")
        return self


def pack_setpoint(
    profile: SpeedProfile, removed_before: float, added_after: float,
    initial_output: float | None = None,
) -> tuple[np.ndarray, float, float]:
    """Kernel form: ``(steps, offset, tau)`` with ``steps`` of shape ``(n, 2)`` = (time, jump).

    ``removed_before`` is the water velocity the model subtracts before the filter and
    ``added_after`` what it adds back (m/s). With ``initial_output=None`` the filter state starts
    at zero, so V-bar(0) = ``added_after`` (spec 3.1); otherwise the filter starts at rest at
    V-bar(0) = ``initial_output`` (m/s).
    """
    start = 0.0 if initial_output is None else initial_output - added_after
    steps = np.empty((len(profile.speeds), 2))
    offset = write_jumps(np.asarray(profile.times, dtype=float),
                         np.asarray(profile.speeds, dtype=float), removed_before, added_after,
                         start, steps.reshape(-1))
    return steps, offset, float(profile.filter_time_constant)


@njit(cache=True, error_model="numpy")
def write_jumps(times: np.ndarray, speeds: np.ndarray, removed_before: float,
                added_after: float, start: float, out: np.ndarray) -> float:
    """The (time, jump) pairs of :func:`pack_setpoint` into ``out`` (``2 n`` long): the
    switch times (s) and each speed's step from the one before (m/s), the first from the
    water velocity removed before the filter plus the filter's ``start`` (its output at rest
    minus ``added_after``, or 0 for a zero state). Returns the offset added after it (m/s)."""
    previous = removed_before + start
    for i in range(times.size):
        out[2 * i] = times[i]
        out[2 * i + 1] = speeds[i] - previous
        previous = speeds[i]
    return added_after + start


@njit(cache=True, error_model="numpy")
def setpoint_value(t: float, steps: np.ndarray, offset: float, tau: float) -> float:
    """Filtered reference V-bar(t) (m/s): offset + sum_i jump_i s(t - t_i), with the unit step
    response s(tau') = 1 - (1 + tau'/tau) exp(-tau'/tau) of 1/(tau s + 1)^2."""
    return setpoint_sum(t, steps[:, 0], steps[:, 1], offset, tau)


@njit(cache=True, error_model="numpy")
def setpoint_rate(t: float, steps: np.ndarray, tau: float) -> float:
    """Time derivative of :func:`setpoint_value` (m/s^2)."""
    return setpoint_rate_sum(t, steps[:, 0], steps[:, 1], tau)


# The two below take the switch times (s) and the jumps (m/s) as two 1-D views: the env's
# kernels read them as strided views of a workspace row, which costs less at every physics
# sample than reshaping the row into the (n, 2) array.

@njit(cache=True, inline="always")
def setpoint_sum(t: float, times: np.ndarray, jumps: np.ndarray, offset: float,
                 tau: float) -> float:
    """:func:`setpoint_value` with the steps as ``times, jumps`` (m/s)."""
    v = offset
    for i in range(times.shape[0]):
        r = (t - times[i]) / tau
        if r <= 0.0:
            break  # the switch times increase: the later ones have not happened yet
        v += jumps[i] * (1.0 - (1.0 + r) * exp(-r))
    return v


@njit(cache=True, inline="always")
def setpoint_rate_sum(t: float, times: np.ndarray, jumps: np.ndarray, tau: float) -> float:
    """:func:`setpoint_rate` with the steps as ``times, jumps`` (m/s^2)."""
    v = 0.0
    for i in range(times.shape[0]):
        r = (t - times[i]) / tau
        if r <= 0.0:
            break
        v += jumps[i] * r * exp(-r) / tau
    return v
