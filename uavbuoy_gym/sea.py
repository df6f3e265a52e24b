"""Linear deep-water waves, Stokes drift and current (paper eq_water_surface_elevation,
eq_wave_vel, eq_current; spec section 2.2).

A :class:`Sea` is a parameter (the components and currents); its phases are what an episode
draws. :func:`pack_sea` turns it into the float array the compiled kernels read, one row per
component with the columns ``WAVE_*``.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from numba import njit
from pydantic import Field
from pydantic.dataclasses import dataclass

from uavbuoy_gym.elementary import exp, fmin, sincos
from uavbuoy_gym.params import STRICT, Finite, NonNegative, Positive

__all__ = [
    "Sea",
    "WaveComponent",
    "pack_sea",
    "sea_kinematics",
    "sea_point",
    "stokes_drift",
    "wavenumber",
]

# columns of a packed sea array (one row per wave component)
WAVE_AMPLITUDE, WAVE_OMEGA, WAVE_K, WAVE_DIRECTION, WAVE_PHASE, WAVE_STOKES = range(6)
WAVE_COLUMNS = 6


@dataclass(frozen=True, config=STRICT)
class WaveComponent:
    """One regular wave component."""

    amplitude: NonNegative  # A_n, amplitude (m)
    period: Positive  # 2 pi / omega_n, period (s)
    direction: Literal[-1, 1] = 1  # d_n: +1 travels towards +x (following sea), -1 head sea
    phase: Annotated[float, Field(allow_inf_nan=False)] = 0.0  # sigma_n, phase (rad)

    @property
    def omega(self) -> float:
        """Circular frequency omega_n (rad/s)."""
        return 2.0 * math.pi / self.period


@dataclass(frozen=True, config=STRICT)
class Sea:
    """A sea state: wave components plus the lumped current U_l of eq_current."""

    components: tuple[WaveComponent, ...] = ()
    current_tidal: Finite = 0.0  # u_t, tidal current along x (m/s)
    current_wind: Finite = 0.0  # u_w, wind-driven current along x (m/s)

    @property
    def current(self) -> float:
        """Lumped current U_l = u_t + u_w (m/s)."""
        return self.current_tidal + self.current_wind

    def with_phases(self, phases: np.ndarray) -> Sea:
        """The same sea with the component phases replaced (rad)."""
        if len(phases) != len(self.components):
            raise ValueError(f"{len(phases)} phases for {len(self.components)} components")
        comps = tuple(
            WaveComponent(c.amplitude, c.period, c.direction, float(p))
            for c, p in zip(self.components, phases, strict=True)
        )
        return Sea(comps, self.current_tidal, self.current_wind)


def wavenumber(omega: np.ndarray | float, gravity: float) -> np.ndarray | float:
    """Deep-water dispersion relation k = omega^2 / g (rad/m)."""
    return omega * omega / gravity


def stokes_drift(
    amplitude: np.ndarray | float,
    omega: np.ndarray | float,
    k: np.ndarray | float,
    direction: np.ndarray | float,
    height: float,
) -> np.ndarray | float:
    """Stokes drift d A^2 omega k exp(2 k z) of a component, evaluated at height z (m/s)."""
    return direction * amplitude**2 * omega * k * np.exp(2.0 * k * height)


def pack_sea(sea: Sea, gravity: float, stokes_height: float) -> np.ndarray:
    """Float array ``(n_components, WAVE_COLUMNS)`` for the compiled kernels."""
    comps = sea.components
    out = np.zeros((len(comps), WAVE_COLUMNS))
    if not comps:
        return out
    # column by column: an env packs a sea at every reset (the same numbers as component by
    # component, numpy's exp giving the same on arrays as on scalars)
    amplitude = np.array([c.amplitude for c in comps])
    direction = np.array([c.direction for c in comps], dtype=float)
    omega = 2.0 * math.pi / np.array([c.period for c in comps])
    k = wavenumber(omega, gravity)
    out[:, WAVE_AMPLITUDE] = amplitude
    out[:, WAVE_OMEGA] = omega
    out[:, WAVE_K] = k
    out[:, WAVE_DIRECTION] = direction
    out[:, WAVE_PHASE] = [c.phase for c in comps]
    out[:, WAVE_STOKES] = stokes_drift(amplitude, omega, k, direction, stokes_height)
    return out


@njit(cache=True, error_model="numpy")
def sea_kinematics(
    waves: np.ndarray, current: float, x: float, z: float, t: float, mean_level: float
) -> tuple[float, float, float, float]:
    """:func:`sea_point` with the slope as an angle: ``(zeta, v_x, v_z, theta_w)``."""
    zeta, vx, vz, slope = sea_point(waves, current, x, z, t, mean_level)
    return zeta, vx, vz, math.atan(slope)


@njit(cache=True, inline="always")
def sea_point(
    waves: np.ndarray, current: float, x: float, z: float, t: float, mean_level: float,
    clearance: float = np.inf,
) -> tuple[float, float, float, float]:
    """Surface and water velocity at a point.

    Args:
        waves: packed sea, ``(n, WAVE_COLUMNS)``.
        current: lumped current U_l (m/s).
        x: horizontal position (m); z: height of the point, absolute (m); t: time (s).
        mean_level: H, absolute height of the mean water level (m).
        clearance: the decay exp(k (z - H)) is taken at most at sum(A) + ``clearance`` above
            H (m), i.e. never higher than a body of that half-height above the highest crest
            can still be wet. A buoy in the water is never there, so the result is unchanged;
            a buoy thrown out of the water (a fly-over, a snap of the slack-capable cable)
            no longer meets orbital velocities that grow as exp(k z) with its height, which
            short waves (k ~ 15 rad/m) turn into a runaway.

    Returns:
        ``(zeta, v_x, v_z, slope)``: absolute surface elevation at x (m,
        eq_water_surface_elevation), water velocity with current and Stokes drift (m/s,
        eq_wave_vel + eq_current) where the decay uses z - H as the model does (spec 2.2), and
        sum A k cos phi, the tangent of the buoy pitch of eq_buoy_tilt_angle (-).
    """
    zeta = mean_level
    vx = current
    vz = 0.0
    slope = 0.0
    height = fmin(z - mean_level, crest_height(waves, clearance))
    for n in range(waves.shape[0]):
        w = waves[n]
        dzeta, dvx, dvz, dslope = sea_component(
            w[WAVE_AMPLITUDE], w[WAVE_OMEGA], w[WAVE_K], w[WAVE_DIRECTION], w[WAVE_PHASE],
            w[WAVE_STOKES], x, height, t)
        zeta += dzeta
        vx += dvx
        vz += dvz
        slope += dslope
    return zeta, vx, vz, slope


@njit(cache=True, inline="always")
def crest_height(waves: np.ndarray, clearance: float) -> float:
    """sum(A) + ``clearance`` (m): the highest height above the mean level at which
    :func:`sea_point` evaluates the decay."""
    crest = clearance
    for n in range(waves.shape[0]):
        crest += abs(waves[n, WAVE_AMPLITUDE])
    return crest


@njit(cache=True, inline="always")
def sea_component(a: float, om: float, k: float, d: float, phase: float, stokes: float,
                  x: float, height: float, t: float) -> tuple[float, float, float, float]:
    """One component's share of :func:`sea_point`: the columns ``WAVE_*`` of its row, at
    ``x`` (m), ``height`` above the mean level (m, already capped) and time ``t`` (s). Returns
    its elevation (m), its water velocity with Stokes drift (m/s) and its slope A k cos phi."""
    s, c = sincos(wave_phase(om, k, d, phase, x, t))
    decay = exp(k * height)
    return a * s, stokes + d * om * a * s * decay, d * om * a * c * decay, a * k * c


@njit(cache=True, inline="always")
def surface_elevation(waves: np.ndarray, x: float, t: float, mean_level: float) -> float:
    """Absolute surface elevation zeta(x, t) (m), eq_water_surface_elevation."""
    zeta = mean_level
    for n in range(waves.shape[0]):
        w = waves[n]
        zeta += w[WAVE_AMPLITUDE] * surface_sine(w[WAVE_OMEGA], w[WAVE_K], w[WAVE_DIRECTION],
                                                 w[WAVE_PHASE], x, t)
    return zeta


@njit(cache=True, inline="always")
def wave_phase(om: float, k: float, d: float, phase: float, x: float, t: float) -> float:
    """phi = sigma + d omega t - k x of one component at ``x`` (m) and ``t`` (s) (rad)."""
    return phase + om * (d * t) - k * x


@njit(cache=True, inline="always")
def surface_sine(om: float, k: float, d: float, phase: float, x: float, t: float) -> float:
    """sin phi of one component at ``x`` (m) and ``t`` (s): its elevation over its amplitude."""
    return sincos(wave_phase(om, k, d, phase, x, t))[0]
