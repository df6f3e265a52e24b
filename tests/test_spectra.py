"""Wave spectra, irregular-sea synthesis and the sea-state presets (uavbuoy_gym.spectra,
uavbuoy_gym.sea_states)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.signal import welch
from scipy.special import gamma as gamma_function

from uavbuoy_gym.sea import WAVE_AMPLITUDE, WAVE_STOKES, Sea, pack_sea, surface_elevation
from uavbuoy_gym.sea_states import SEA_STATES, fully_developed_tp, preset
from uavbuoy_gym.spectra import (
    IrregularSea,
    discretize,
    dnv_jonswap_normalization,
    jonswap,
    jonswap_normalization,
    pierson_moskowitz,
    spectral_moment,
    stokes_drift_surface,
    synthesize,
)

G = 9.81
FINE = np.linspace(1e-3, 40.0, 400_001)  # rad/s; the omega^-5 tail beyond is < 1e-7 of m_0
HS_TP = [(0.3, 3.0), (1.0, 6.0), (2.0, 8.0), (3.25, 12.0)]


def elevation(sea_array: np.ndarray, t: np.ndarray) -> np.ndarray:
    """zeta(0, t) - H = sum A sin(sigma + d omega t), the convention of uavbuoy_gym.sea."""
    zeta = np.zeros_like(t)
    for a, om, _k, d, phase, _us in sea_array:
        zeta += a * np.sin(phase + d * om * t)
    return zeta


# ---------------------------------------------------------------------------------- spectra


@pytest.mark.parametrize("hs,tp", HS_TP)
@pytest.mark.parametrize("gamma", [None, 1.0, 3.3, 7.0])
def test_spectrum_integrates_to_hs_squared_over_16(hs: float, tp: float, gamma: float | None):
    s = pierson_moskowitz(FINE, hs, tp) if gamma is None else jonswap(FINE, hs, tp, gamma)
    m0 = np.trapezoid(s, FINE)
    assert m0 == pytest.approx(hs**2 / 16.0, rel=1e-4)  # the brief asks 1 %


def test_dnv_normalization_error_is_pinned():
    # m_0 with A_gamma = 1 - 0.287 ln gamma, relative to H_s^2/16: above 1 % at gamma = 7, hence
    # the numerical normalisation
    errors = {g: dnv_jonswap_normalization(g) / jonswap_normalization(g) - 1.0 for g in (3.3, 7)}
    assert errors[3.3] == pytest.approx(+0.002416, abs=2e-5)
    assert errors[7] == pytest.approx(-0.017535, abs=2e-5)
    assert jonswap_normalization(3.3) == pytest.approx(0.655760, abs=1e-6)
    assert jonswap_normalization(7.0) == pytest.approx(0.449404, abs=1e-6)
    m0 = np.trapezoid(jonswap(FINE, 2.0, 8.0, 7.0, normalization="dnv"), FINE)
    assert m0 / (2.0**2 / 16.0) - 1.0 == pytest.approx(-0.017535, abs=1e-4)


@pytest.mark.parametrize("gamma", [None, 1.0, 3.3, 7.0])
def test_spectrum_peaks_at_omega_p(gamma: float | None):
    hs, tp = 2.0, 8.0
    omega_p = 2.0 * math.pi / tp
    omega = np.linspace(0.2, 3.0, 280_001)
    s = pierson_moskowitz(omega, hs, tp) if gamma is None else jonswap(omega, hs, tp, gamma)
    assert omega[np.argmax(s)] == pytest.approx(omega_p, abs=2 * (omega[1] - omega[0]))


def test_pm_peak_value_and_scalar_input():
    hs, tp = 2.0, 8.0
    omega_p = 2.0 * math.pi / tp
    # S(omega_p) = 5/16 H_s^2 / omega_p e^{-5/4}
    assert float(pierson_moskowitz(omega_p, hs, tp)) == pytest.approx(
        5.0 / 16.0 * hs**2 / omega_p * math.exp(-1.25), rel=1e-12
    )
    assert pierson_moskowitz(omega_p, hs, tp).shape == ()
    assert np.all(pierson_moskowitz(np.array([-1.0, 0.0]), hs, tp) == 0.0)


def test_jonswap_gamma_one_is_pierson_moskowitz():
    for norm in ("numerical", "dnv"):
        np.testing.assert_allclose(
            jonswap(FINE, 1.5, 7.0, 1.0, normalization=norm),
            pierson_moskowitz(FINE, 1.5, 7.0),
            rtol=1e-13,
            atol=0.0,
        )


def test_spectral_moments_of_the_sea():
    pm = IrregularSea("pierson_moskowitz", 2.0, 8.0)
    # over the band (0.5, 3) omega_p the PM cumulative exp(-5/4 x^-4) gives m_0 exactly
    band = math.exp(-1.25 / 3.0**4) - math.exp(-1.25 / 0.5**4)
    assert spectral_moment(pm, 0) == pytest.approx(band * pm.m0, rel=1e-6)
    assert spectral_moment(pm, 0, within_band=False) == pytest.approx(pm.m0, rel=1e-9)
    js = IrregularSea("jonswap", 2.0, 8.0, gamma=3.3)
    assert spectral_moment(js, 0, within_band=False) == pytest.approx(js.m0, rel=1e-9)
    assert spectral_moment(js, 0) / js.m0 == pytest.approx(0.98996, abs=1e-5)


# ---------------------------------------------------------------------------- discretisation


def test_equal_energy_components():
    sea = IrregularSea("jonswap", 2.0, 8.0, n_components=64)
    omega, amplitude = discretize(sea)
    lo, hi = sea.band
    assert np.all(np.diff(omega) > 0) and lo < omega[0] and omega[-1] < hi
    assert np.all(amplitude == amplitude[0])  # equal variance per bin
    assert np.sum(amplitude**2 / 2.0) == pytest.approx(spectral_moment(sea, 0), rel=1e-8)


def test_random_frequency_components_one_per_bin():
    sea = IrregularSea("jonswap", 2.0, 8.0, n_components=50, discretisation="random_frequency")
    omega, amplitude = discretize(sea, np.random.default_rng(3))
    lo, hi = sea.band
    width = (hi - lo) / 50
    np.testing.assert_array_equal(np.floor((omega - lo) / width), np.arange(50))
    np.testing.assert_allclose(
        amplitude, np.sqrt(2.0 * jonswap(omega, 2.0, 8.0, 3.3) * width), rtol=1e-12
    )


@pytest.mark.parametrize("discretisation", ["equal_energy", "random_frequency"])
def test_same_seed_same_sea_other_seed_other_phases(discretisation: str):
    sea = IrregularSea("jonswap", 1.0, 7.0, n_components=16, discretisation=discretisation)
    a = synthesize(sea, np.random.default_rng(42))
    assert a == synthesize(sea, np.random.default_rng(42))
    b = synthesize(sea, np.random.default_rng(43))
    phases_a = np.array([c.phase for c in a.components])
    phases_b = np.array([c.phase for c in b.components])
    assert np.all(phases_a != phases_b)
    assert np.all((-math.pi <= phases_a) & (phases_a < math.pi))
    periods_differ = [c.period for c in a.components] != [c.period for c in b.components]
    assert periods_differ == (discretisation == "random_frequency")


def test_synthesized_sea_carries_direction_and_current():
    sea = IrregularSea("jonswap", 1.0, 7.0, direction=-1, current_tidal=0.3, current_wind=-0.1)
    out = synthesize(sea, np.random.default_rng(0))
    assert len(out.components) == 32
    assert {c.direction for c in out.components} == {-1}
    assert out.current == pytest.approx(0.2)
    assert stokes_drift_surface(sea, G) < 0.0
    assert np.all(pack_sea(out, G, 0.0)[:, WAVE_STOKES] < 0.0)


def test_synthesize_wants_a_generator():
    with pytest.raises(TypeError, match="rng"):
        synthesize(IrregularSea("jonswap", 1.0, 7.0), 42)  # type: ignore[arg-type]


# ------------------------------------------------------------------------ long-record check


@pytest.mark.parametrize(
    "spectrum,discretisation,seed",
    [
        ("jonswap", "equal_energy", 0),
        ("jonswap", "equal_energy", 1),
        ("jonswap", "equal_energy", 2),
        ("jonswap", "random_frequency", 0),
        ("pierson_moskowitz", "equal_energy", 0),
        ("pierson_moskowitz", "random_frequency", 1),
    ],
)
def test_long_record_variance_and_peak_period(spectrum: str, discretisation: str, seed: int):
    hs, tp = 2.0, 8.0
    sea = IrregularSea(
        spectrum,
        hs,
        tp,
        n_components=200,
        discretisation=discretisation,  # type: ignore[arg-type]
    )
    waves = pack_sea(synthesize(sea, np.random.default_rng(seed)), G, 0.0)
    t = np.arange(0.0, 3 * 3600.0, 0.1)  # 3 h at 10 Hz
    zeta = elevation(waves, t)
    # 1 % of m_0 lies above the band (1.5 % for PM): a few % of H_s^2/16, 1.5 % of the band's
    assert zeta.var() == pytest.approx(hs**2 / 16.0, rel=0.03)
    assert zeta.var() == pytest.approx(spectral_moment(sea, 0), rel=0.015)
    f, p = welch(zeta, fs=10.0, nperseg=4096 if spectrum == "jonswap" else 2048)
    assert 1.0 / f[np.argmax(p)] == pytest.approx(tp, rel=0.10)


def test_elevation_convention_matches_the_kernel():
    sea = synthesize(IrregularSea("jonswap", 1.0, 6.0, n_components=8), np.random.default_rng(5))
    waves = pack_sea(sea, G, 0.0)
    t = np.array([0.0, 1.3, 17.0, 250.0])
    kernel = [surface_elevation(waves, 0.0, float(ti), 10.0) - 10.0 for ti in t]
    np.testing.assert_allclose(elevation(waves, t), kernel, rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------------------ Stokes drift


def test_full_range_stokes_drift_is_analytic_for_pm():
    hs, tp = 2.0, 8.0
    omega_p = 2.0 * math.pi / tp
    # 2/g 5/16 H_s^2 omega_p^4 int omega^-2 exp(-5/4 omega_p^4 omega^-4) = ... Gamma(1/4) / 4
    exact = 2.0 / G * 5.0 / 16.0 * hs**2 * omega_p**4 * (1.25 * omega_p**4) ** -0.25
    exact *= gamma_function(0.25) / 4.0
    sea = IrregularSea("pierson_moskowitz", hs, tp)
    assert stokes_drift_surface(sea, G, within_band=False) == pytest.approx(exact, rel=1e-7)
    # the omega^-2 tail: the default band holds 61 % of the surface drift
    assert stokes_drift_surface(sea, G) / exact == pytest.approx(0.61234, abs=1e-4)


def test_component_stokes_drift_converges_to_the_spectral_drift():
    base = IrregularSea("pierson_moskowitz", 2.0, 8.0)
    spectral = stokes_drift_surface(base, G)
    errors = []
    for n in (8, 32, 128, 512):
        sea = IrregularSea("pierson_moskowitz", 2.0, 8.0, n_components=n)
        drift = pack_sea(synthesize(sea, np.random.default_rng(0)), G, 0.0)[:, WAVE_STOKES]
        errors.append(drift.sum() / spectral - 1.0)
    # equal energy: deterministic, from below (components at the energy centroids), ~N^-2
    assert errors == pytest.approx([-3.42e-2, -4.63e-3, -3.61e-4, -2.35e-5], rel=0.02)
    # random frequency: a stratified Monte Carlo estimate, unbiased, its spread ~ N^-1.5
    spread = {}
    for n in (32, 512):
        sea = IrregularSea("jonswap", 2.0, 8.0, n_components=n, discretisation="random_frequency")
        spectral = stokes_drift_surface(sea, G)
        rel = np.array(
            [
                pack_sea(synthesize(sea, np.random.default_rng(seed)), G, 0.0)[:, WAVE_STOKES].sum()
                / spectral
                - 1.0
                for seed in range(40)
            ]
        )
        assert abs(rel.mean()) < 3.0 * rel.std() / math.sqrt(rel.size)
        spread[n] = rel.std()
    assert spread[32] == pytest.approx(0.025, rel=0.3)
    assert spread[512] == pytest.approx(4.3e-4, rel=0.3)


# ----------------------------------------------------------------------------------- presets


def test_sea_state_table():
    expected = {  # code: (hs_range, hs_nominal, tp_range, tp_nominal)
        2: ((0.1, 0.5), 0.3, (3.3, 12.8), 7.5),
        3: ((0.5, 1.25), 0.875, (5.0, 14.8), 7.5),
        4: ((1.25, 2.5), 1.875, (6.1, 15.2), 8.8),
        5: ((2.5, 4.0), 3.25, (8.3, 15.5), 9.7),
    }
    assert sorted(SEA_STATES) == [0, 1, 2, 3, 4, 5]
    for code, (hs_range, hs_nominal, tp_range, tp_nominal) in expected.items():
        row = SEA_STATES[code]
        assert (row.code, row.hs_range, row.hs_nominal) == (code, hs_range, hs_nominal)
        assert (row.tp_range, row.tp_nominal) == (tp_range, tp_nominal)
    for code, row in SEA_STATES.items():
        assert row.code == code
        assert row.hs_range[0] <= row.hs_nominal <= row.hs_range[1]
        assert row.hs_nominal == pytest.approx(sum(row.hs_range) / 2.0)
        assert row.tp_range[0] <= row.tp_nominal <= row.tp_range[1]
    assert SEA_STATES[0].hs_range == (0.0, 0.0) and SEA_STATES[1].hs_range == (0.0, 0.1)
    assert fully_developed_tp(1.0) == pytest.approx(4.9996, abs=1e-4)  # T_p = 5.00 sqrt(H_s)
    assert SEA_STATES[1].tp_nominal == pytest.approx(1.118, abs=1e-3)
    assert SEA_STATES[1].tp_range[0] == pytest.approx(0.805, abs=1e-3)  # 3.6 sqrt(H_s)


def test_preset_builds_the_irregular_sea():
    sea = preset(4)
    assert (sea.spectrum, sea.hs, sea.tp, sea.gamma) == ("jonswap", 1.875, 8.8, 3.3)
    pm = preset(3, "pierson_moskowitz", n_components=10, direction=-1)
    assert (pm.spectrum, pm.hs, pm.n_components) == ("pierson_moskowitz", 0.875, 10)
    assert pm.direction == -1
    assert preset(5, hs=3.0, tp=SEA_STATES[5].tp_wind_sea).tp == pytest.approx(9.013, abs=1e-3)
    assert preset(np.int64(2)).hs == 0.3


def test_code_zero_is_a_flat_sea():
    sea = synthesize(preset(0), np.random.default_rng(0))
    waves = pack_sea(sea, G, 0.0)
    assert waves.shape == (32, 6)  # same shape as any other code
    assert np.all(waves[:, WAVE_AMPLITUDE] == 0.0) and np.all(waves[:, WAVE_STOKES] == 0.0)
    assert stokes_drift_surface(preset(0), G) == 0.0


# -------------------------------------------------------------------------------- bad inputs


@pytest.mark.parametrize(
    "fields,name",
    [
        ({"hs": -0.1}, "hs"),
        ({"tp": 0.0}, "tp"),
        ({"tp": -5.0}, "tp"),
        ({"gamma": 0.9}, "gamma"),
        ({"n_components": 0}, "n_components"),
        ({"omega_range": (3.0, 0.5)}, "omega_range"),
        ({"discretisation": "midpoint"}, "discretisation"),
        ({"direction": 0}, "direction"),
        ({"hs_typo": 1.0}, "hs_typo"),
    ],
)
def test_bad_irregular_sea_names_the_field(fields: dict, name: str):
    kwargs = {"spectrum": "jonswap", "hs": 1.0, "tp": 7.0, **fields}
    with pytest.raises(ValidationError, match=name):
        IrregularSea(**kwargs)


def test_bad_spectrum_arguments_name_the_argument():
    with pytest.raises(ValueError, match="hs"):
        pierson_moskowitz(FINE, -1.0, 8.0)
    with pytest.raises(ValueError, match="tp"):
        jonswap(FINE, 1.0, 0.0)
    with pytest.raises(ValueError, match="gamma"):
        jonswap(FINE, 1.0, 8.0, gamma=0.5)
    with pytest.raises(ValueError, match="normalization"):
        jonswap(FINE, 1.0, 8.0, normalization="exact")  # type: ignore[arg-type]


@pytest.mark.parametrize("code", [6, -1, 2.0, "3", True])
def test_unknown_code_lists_the_allowed(code: object):
    with pytest.raises(ValueError, match=r"allowed codes: 0, 1, 2, 3, 4, 5"):
        preset(code)  # type: ignore[arg-type]


def test_bad_preset_override_names_the_field():
    with pytest.raises(ValidationError, match="gamma"):
        preset(3, gamma=0.5)
    with pytest.raises(ValidationError, match="wave_height"):
        preset(3, wave_height=1.0)


def test_pack_sea_columns_are_each_components_numbers():
    """pack_sea fills its columns at once (an env packs a sea at every reset): each row is
    exactly what the component's own formulas give, omega = 2 pi / T, k = omega^2 / g and
    the Stokes drift d A^2 omega k exp(2 k z)."""
    sea = synthesize(IrregularSea("jonswap", 1.5, 5.7, gamma=3.3, direction=-1),
                     np.random.default_rng(3))
    g, height = 9.81, 0.0625
    packed = pack_sea(sea, g, height)
    assert packed.shape == (32, 6)
    for row, c in zip(packed, sea.components, strict=True):
        omega = 2.0 * math.pi / c.period
        k = omega * omega / g
        assert tuple(row) == (c.amplitude, omega, k, c.direction, c.phase,
                              c.direction * c.amplitude**2 * omega * k * np.exp(2.0 * k * height))
    assert pack_sea(Sea(), g, height).shape == (0, 6)
