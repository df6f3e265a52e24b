"""Wave spectra and irregular (multi-component) sea states.

Two one-sided frequency spectra S(omega) (m^2 s/rad), parameterised by the significant wave
height H_s (m) and the peak period T_p (s), as DNV-RP-C205 "Environmental conditions and
environmental loads" (DNV GL, 2017/2019), section 3.5.5, writes them:

* Pierson-Moskowitz (Pierson & Moskowitz, J. Geophys. Res. 69(24), 1964), the fully developed
  wind sea: S_PM = 5/16 H_s^2 omega_p^4 omega^-5 exp(-5/4 (omega/omega_p)^-4).
* JONSWAP (Hasselmann et al., Dtsch. Hydrogr. Z. A8(12), 1973), a fetch-limited sea:
  S_J = A_gamma S_PM gamma^exp(-(omega - omega_p)^2 / (2 sigma^2 omega_p^2)), sigma = sigma_a
  for omega <= omega_p and sigma_b above.

with omega_p = 2 pi / T_p (rad/s). Both integrate to m_0 = H_s^2 / 16 (m^2), since H_s = H_m0 =
4 sqrt(m_0).

JONSWAP normalisation. DNV-RP-C205 gives A_gamma = 1 - 0.287 ln(gamma). Against the exact
integral it is off by +0.24 % at gamma = 3.3, -1.75 % at gamma = 7, -6.9 % at gamma = 10 and
turns negative for gamma > 32.6, so :func:`jonswap` normalises *numerically* by default
(``normalization="numerical"``: A_gamma from the quadrature of :func:`jonswap_normalization`, so
that the integral over 0 < omega < infinity is H_s^2 / 16 to about 1e-9); ``"dnv"`` keeps the
closed-form factor.

An :class:`IrregularSea` is the parameter set; :func:`synthesize` turns it, with the episode's
generator, into the :class:`~uavbuoy_gym.sea.Sea` of regular components that the kernels read.
The Stokes drift of the synthesized sea is then the per-component drift of
:func:`~uavbuoy_gym.sea.pack_sea`, whose sum approximates the spectral drift
:func:`stokes_drift_surface`.
"""

from __future__ import annotations

import functools
import math
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator
from pydantic.dataclasses import dataclass

from uavbuoy_gym.params import STRICT, Finite, NonNegative, Positive
from uavbuoy_gym.sea import Sea, WaveComponent

__all__ = [
    "IrregularSea",
    "discretize",
    "dnv_jonswap_normalization",
    "jonswap",
    "jonswap_normalization",
    "pierson_moskowitz",
    "spectral_density",
    "spectral_moment",
    "stokes_drift_surface",
    "synthesize",
]

#: points of the grids the spectra are integrated on (the equal-energy bin edges, the moments)
_GRID_POINTS = 16385


def _check_hs_tp(hs: float, tp: float) -> None:
    if not (math.isfinite(hs) and hs >= 0.0):
        raise ValueError(f"hs: significant wave height must be finite and >= 0 m, got {hs}")
    if not (math.isfinite(tp) and tp > 0.0):
        raise ValueError(f"tp: peak period must be finite and > 0 s, got {tp}")


def _pm_shape(x: np.ndarray) -> np.ndarray:
    """Dimensionless PM spectrum 5/16 x^-5 exp(-5/4 x^-4) of x = omega / omega_p; 0 for x <= 0."""
    out = np.zeros_like(x)
    pos = x > 0.0
    xp = x[pos]
    with np.errstate(over="ignore", under="ignore"):
        out[pos] = 5.0 / 16.0 * xp**-5 * np.exp(-1.25 * xp**-4)
    return out


def _peak_enhancement(x: np.ndarray, gamma: float, sigma_a: float, sigma_b: float) -> np.ndarray:
    """gamma^exp(-(x - 1)^2 / (2 sigma^2)) of x = omega / omega_p (-)."""
    sigma = np.where(x <= 1.0, sigma_a, sigma_b)
    return np.exp(math.log(gamma) * np.exp(-((x - 1.0) ** 2) / (2.0 * sigma**2)))


def pierson_moskowitz(omega: np.ndarray | float, hs: float, tp: float) -> np.ndarray:
    """Pierson-Moskowitz spectrum S(omega) (m^2 s/rad), one-sided, DNV-RP-C205 eq. (3.5.5.1).

    S_PM(omega) = 5/16 H_s^2 omega_p^4 omega^-5 exp(-5/4 (omega/omega_p)^-4), omega_p = 2 pi/T_p.

    Args:
        omega: circular frequencies (rad/s), any shape; omega <= 0 gives 0.
        hs: significant wave height H_s = 4 sqrt(m_0) (m), >= 0.
        tp: peak period T_p (s), > 0.

    Returns:
        S(omega) with the shape of ``omega`` (m^2 s/rad).
    """
    _check_hs_tp(hs, tp)
    omega_p = 2.0 * math.pi / tp
    x = np.asarray(omega, dtype=float) / omega_p
    # S(omega) d omega = H_s^2 s(x) dx with the dimensionless shape s, hence the 1 / omega_p
    return hs * hs / omega_p * _pm_shape(np.atleast_1d(x)).reshape(x.shape)


@functools.lru_cache(maxsize=256)
def jonswap_normalization(gamma: float, sigma_a: float = 0.07, sigma_b: float = 0.09) -> float:
    """Exact JONSWAP normalising factor A_gamma (-), by quadrature.

    A_gamma = m_0(PM) / integral of S_PM gamma^r d omega, so that the JONSWAP spectrum integrates
    to H_s^2 / 16. Written as 1 / (1 + 16 integral s_PM(x) (gamma^r(x) - 1) dx): the integrand
    vanishes outside a few sigma of the peak, where a Simpson rule on 1 - 12 sigma_a <= x <=
    1 + 12 sigma_b is accurate to about 1e-12. Compare :func:`dnv_jonswap_normalization`.
    """
    if not (math.isfinite(gamma) and gamma >= 1.0):
        raise ValueError(f"gamma: peak enhancement factor must be >= 1, got {gamma}")
    if not (sigma_a > 0.0 and sigma_b > 0.0):
        raise ValueError(f"sigma_a, sigma_b: spectral widths must be > 0, got {sigma_a}, {sigma_b}")
    if gamma == 1.0:
        return 1.0
    n = 4001  # odd, for Simpson
    x = np.linspace(max(1.0 - 12.0 * sigma_a, 1e-3), 1.0 + 12.0 * sigma_b, n)
    sigma = np.where(x <= 1.0, sigma_a, sigma_b)
    excess = np.expm1(math.log(gamma) * np.exp(-((x - 1.0) ** 2) / (2.0 * sigma**2)))
    f = _pm_shape(x) * excess
    h = x[1] - x[0]
    integral = h / 3.0 * (f[0] + f[-1] + 4.0 * f[1:-1:2].sum() + 2.0 * f[2:-1:2].sum())
    return 1.0 / (1.0 + 16.0 * integral)


def dnv_jonswap_normalization(gamma: float) -> float:
    """Closed-form A_gamma = 1 - 0.287 ln(gamma) (-), DNV-RP-C205 section 3.5.5.2.

    Approximate: its relative error in m_0 is +0.24 % at gamma = 3.3, -1.75 % at gamma = 7.
    """
    if not (math.isfinite(gamma) and gamma >= 1.0):
        raise ValueError(f"gamma: peak enhancement factor must be >= 1, got {gamma}")
    return 1.0 - 0.287 * math.log(gamma)


def jonswap(
    omega: np.ndarray | float,
    hs: float,
    tp: float,
    gamma: float = 3.3,
    sigma_a: float = 0.07,
    sigma_b: float = 0.09,
    *,
    normalization: Literal["numerical", "dnv"] = "numerical",
) -> np.ndarray:
    """JONSWAP spectrum S(omega) (m^2 s/rad), one-sided, DNV-RP-C205 eq. (3.5.5.2).

    S_J(omega) = A_gamma S_PM(omega) gamma^exp(-(omega - omega_p)^2 / (2 sigma^2 omega_p^2)).

    Args:
        omega: circular frequencies (rad/s), any shape; omega <= 0 gives 0.
        hs: significant wave height (m), >= 0.
        tp: peak period (s), > 0.
        gamma: peak enhancement factor (-), >= 1; 1 gives Pierson-Moskowitz. DNV-RP-C205 gives
            3.3 as the average and 1 <= gamma <= 7 as the usual range.
        sigma_a: spectral width below the peak (-). sigma_b: above the peak (-).
        normalization: ``"numerical"`` (default) uses the exact A_gamma of
            :func:`jonswap_normalization`, so that the integral is H_s^2 / 16; ``"dnv"`` the
            closed form 1 - 0.287 ln(gamma) of :func:`dnv_jonswap_normalization`.

    Returns:
        S(omega) with the shape of ``omega`` (m^2 s/rad).
    """
    _check_hs_tp(hs, tp)
    if normalization == "numerical":
        a_gamma = jonswap_normalization(float(gamma), float(sigma_a), float(sigma_b))
    elif normalization == "dnv":
        if not (sigma_a > 0.0 and sigma_b > 0.0):
            raise ValueError(f"sigma_a, sigma_b: must be > 0, got {sigma_a}, {sigma_b}")
        a_gamma = dnv_jonswap_normalization(float(gamma))
    else:
        raise ValueError(f"normalization: 'numerical' or 'dnv', got {normalization!r}")
    omega_p = 2.0 * math.pi / tp
    x = np.atleast_1d(np.asarray(omega, dtype=float) / omega_p)
    s = _pm_shape(x) * _peak_enhancement(x, gamma, sigma_a, sigma_b)
    return (a_gamma * hs * hs / omega_p * s).reshape(np.shape(omega))


Ratio = Annotated[float, Field(gt=0, allow_inf_nan=False)]


@dataclass(frozen=True, config=STRICT)
class IrregularSea:
    """A long-crested irregular sea: a spectrum, its discretisation, and the current.

    Discretisation into ``n_components`` regular waves on omega_range[0] omega_p <= omega <=
    omega_range[1] omega_p (:func:`discretize`):

    * ``"equal_energy"``: the band is split into N bins of equal variance m_0,band / N; each
      component sits at its bin's energy centroid (the S-weighted mean frequency) with
      A_n = sqrt(2 m_0,band / N), the exact variance of its bin, i.e. sqrt(2 S_n d omega_n) with
      S_n the bin mean of S. The frequencies are fixed by the spectrum (only the phases are
      random) and are not harmonically related, so the record does not repeat within a long
      window; components crowd where S is large.
    * ``"random_frequency"``: the band is split into N bins of equal width d omega; one
      frequency is drawn uniformly inside each bin from the episode generator, with
      A_n = sqrt(2 S(omega_n) d omega). The expected variance is m_0,band exactly, and the random
      frequencies break the 2 pi / d omega repetition of a midpoint grid.

    The discretised band leaves out the spectral tails: for the default (0.5, 3.0) that is
    1.53 % of m_0 for Pierson-Moskowitz and about A_gamma times that (1.0 % at gamma = 3.3) for
    JONSWAP, all of it above the band.
    """

    spectrum: Literal["pierson_moskowitz", "jonswap"]  # spectral form
    hs: NonNegative  # H_s, significant wave height 4 sqrt(m_0) (m)
    tp: Positive  # T_p, peak period (s)
    gamma: Annotated[float, Field(ge=1, allow_inf_nan=False)] = 3.3  # JONSWAP peak factor (-)
    sigma_a: Ratio = 0.07  # JONSWAP spectral width below the peak (-)
    sigma_b: Ratio = 0.09  # JONSWAP spectral width above the peak (-)
    n_components: Annotated[int, Field(ge=1)] = 32  # N, number of regular components (-)
    omega_range: tuple[Ratio, Ratio] = (0.5, 3.0)  # discretised band, multiples of omega_p (-)
    discretisation: Literal["equal_energy", "random_frequency"] = "equal_energy"  # scheme
    direction: Literal[-1, 1] = 1  # d: +1 travels towards +x (following sea), -1 head sea
    current_tidal: Finite = 0.0  # u_t, tidal current along x (m/s)
    current_wind: Finite = 0.0  # u_w, wind-driven current along x (m/s)

    @model_validator(mode="after")
    def _band(self) -> IrregularSea:
        lo, hi = self.omega_range
        if lo >= hi:
            raise ValueError(f"omega_range: lower end {lo} must be below the upper end {hi}")
        return self

    @property
    def omega_peak(self) -> float:
        """Peak frequency omega_p = 2 pi / T_p (rad/s)."""
        return 2.0 * math.pi / self.tp

    @property
    def band(self) -> tuple[float, float]:
        """The discretised band (omega_lo, omega_hi) (rad/s)."""
        return self.omega_range[0] * self.omega_peak, self.omega_range[1] * self.omega_peak

    @property
    def m0(self) -> float:
        """Spectral variance H_s^2 / 16 (m^2)."""
        return self.hs * self.hs / 16.0


def spectral_density(sea: IrregularSea, omega: np.ndarray | float) -> np.ndarray:
    """The spectrum S(omega) of ``sea`` (m^2 s/rad) at circular frequencies ``omega`` (rad/s)."""
    if sea.spectrum == "pierson_moskowitz":
        return pierson_moskowitz(omega, sea.hs, sea.tp)
    return jonswap(omega, sea.hs, sea.tp, sea.gamma, sea.sigma_a, sea.sigma_b)


def _trapezoid_cumulative(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    out = np.empty_like(y)
    out[0] = 0.0
    np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(x), out=out[1:])
    return out


def spectral_moment(sea: IrregularSea, order: int, *, within_band: bool = True) -> float:
    """Spectral moment m_n = integral of omega^n S(omega) d omega (m^2 (rad/s)^n).

    Args:
        sea: the sea state.
        order: n, 0 <= n <= 3 (higher moments of an omega^-5 tail diverge over the full range).
        within_band: integrate over the discretised band :attr:`IrregularSea.band` (what the
            synthesized components converge to) rather than 0 < omega < infinity.
    """
    if order < 0 or (order > 3 and not within_band):
        raise ValueError(f"order: 0..3 over the full range (0..any within the band), got {order}")
    if within_band:
        omega = np.linspace(*sea.band, _GRID_POINTS)
        return float(np.trapezoid(omega**order * spectral_density(sea, omega), omega))
    # 0 < omega < infinity through x = omega_p / omega: the integrand omega^n S omega_p / x^2 is
    # bounded for n <= 3 and nil for x > 4 (omega < omega_p / 4, a factor exp(-320))
    omega_p = sea.omega_peak
    x = np.linspace(1e-9, 4.0, _GRID_POINTS)
    omega = omega_p / x
    integrand = omega**order * spectral_density(sea, omega) * omega_p / x**2
    return float(np.trapezoid(integrand, x))


def stokes_drift_surface(sea: IrregularSea, g: float, *, within_band: bool = True) -> float:
    """Surface Stokes drift of the spectrum, d integral of 2 omega^3 / g S(omega) d omega (m/s).

    The continuous form of the per-component d A_n^2 omega_n k_n of
    :func:`uavbuoy_gym.sea.stokes_drift` at z = 0, with A_n^2 = 2 S d omega and k = omega^2 / g
    (e.g. Kenyon, J. Geophys. Res. 74(28), 1969; Breivik et al., J. Phys. Oceanogr. 44, 2014,
    eq. 2), signed by the wave direction d.

    Args:
        sea: the sea state. g: gravitational acceleration (m/s^2).
        within_band: over the discretised band (default; the sum over the synthesized
            components converges to this as N grows) or over 0 < omega < infinity. The omega^-2
            tail of omega^3 S carries much of the full-range drift: for Pierson-Moskowitz the
            default band (0.5, 3) omega_p holds 61 % of it (66 % for JONSWAP
            with gamma = 3.3).
    """
    if not g > 0.0:
        raise ValueError(f"g: gravitational acceleration must be > 0, got {g}")
    return sea.direction * 2.0 / g * spectral_moment(sea, 3, within_band=within_band)


@functools.lru_cache(maxsize=64)
def _equal_energy_bins(unit: IrregularSea) -> tuple[np.ndarray, float]:
    """Energy centroids (rad/s) of the equal-energy bins of an H_s = 1 m sea, and the variance
    of one bin (m^2). Cached: the scheme is deterministic, only the phases change per episode."""
    n = unit.n_components
    lo, hi = unit.band
    grid = np.linspace(lo, hi, max(_GRID_POINTS, 64 * n + 1))
    s = spectral_density(unit, grid)
    energy = _trapezoid_cumulative(s, grid)  # cumulative variance (m^2)
    first = _trapezoid_cumulative(grid * s, grid)  # cumulative first moment (m^2 rad/s)
    total = energy[-1]
    edges = np.interp(np.linspace(0.0, total, n + 1), energy, grid)
    edges[0], edges[-1] = lo, hi
    # the cumulative integrals are piecewise linear in omega between grid points, so
    # interpolating them at the edges gives the bin integrals consistently
    omega = np.diff(np.interp(edges, grid, first)) / np.diff(np.interp(edges, grid, energy))
    omega.flags.writeable = False
    return omega, float(total / n)


def discretize(
    sea: IrregularSea, rng: np.random.Generator | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies (rad/s) and amplitudes (m) of the components, ascending in frequency.

    ``"random_frequency"`` draws ``n_components`` uniforms from ``rng`` (required then);
    ``"equal_energy"`` is deterministic and draws nothing. See :class:`IrregularSea`.
    """
    n = sea.n_components
    lo, hi = sea.band
    # the shape of S does not depend on H_s: discretise the H_s = 1 m spectrum and scale A by H_s,
    # so that H_s = 0 gives well-defined frequencies with zero amplitudes
    unit = IrregularSea(
        sea.spectrum, 1.0, sea.tp, sea.gamma, sea.sigma_a, sea.sigma_b, n, sea.omega_range
    )
    if sea.discretisation == "random_frequency":
        if rng is None:
            raise ValueError("random_frequency discretisation needs the generator rng")
        width = (hi - lo) / n
        omega = lo + (np.arange(n) + rng.random(n)) * width
        amplitude = sea.hs * np.sqrt(2.0 * spectral_density(unit, omega) * width)
        return omega, amplitude
    omega, variance = _equal_energy_bins(unit)
    return omega.copy(), np.full(n, sea.hs * math.sqrt(2.0 * variance))


def synthesize(sea: IrregularSea, rng: np.random.Generator) -> Sea:
    """The regular-wave :class:`~uavbuoy_gym.sea.Sea` of an irregular sea, for one episode.

    Components ascend in frequency; each has the amplitude of :func:`discretize`, the period
    2 pi / omega_n, the sea's direction and a phase uniform in [-pi, pi). The draws from ``rng``
    are, in order: the N in-bin uniforms of ``"random_frequency"`` (none for ``"equal_energy"``),
    then the N phases. The same generator state gives the identical Sea. H_s = 0 gives N
    components of zero amplitude (the shape of the packed array does not change).
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng: a numpy.random.Generator (np.random.default_rng(seed)), got {rng!r}")
    omega, amplitude = discretize(sea, rng)
    phase = rng.uniform(-math.pi, math.pi, sea.n_components)
    components = tuple(
        WaveComponent(float(a), float(2.0 * math.pi / w), sea.direction, float(p))
        for a, w, p in zip(amplitude, omega, phase, strict=True)
    )
    return Sea(components, sea.current_tidal, sea.current_wind)
