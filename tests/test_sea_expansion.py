"""The sea of a control step from its moments (uavbuoy_gym.sea_expansion) against the exact sums
of uavbuoy_gym.sea.sea_point, pointwise and along env trajectories."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import uavbuoy_gym
from uavbuoy_gym.envs.config import scenario_dir
from uavbuoy_gym.scenario import load_scenario
from uavbuoy_gym.sea import WAVE_AMPLITUDE, WAVE_K, WAVE_OMEGA, WAVE_PHASE, sea_point
from uavbuoy_gym.sea_expansion import (
    DISPLACEMENT_LIMIT,
    EXPANSION_SIZE,
    LANES_SIZE,
    MIN_COMPONENTS,
    PHASE_LIMIT,
    X_ON,
    expand_sea,
    expanded_sea_point,
)

ENV_ID = uavbuoy_gym.ENV_ID
CLEARANCE = 0.25  # half the buoy's height (m)


def _sea(n_components: int = 32, seed: int = 0):
    """A packed JONSWAP sea (irregular_c2's spectrum with ``n_components``), its gravity and
    mean level."""
    sc = load_scenario(scenario_dir() / "irregular_c2.yaml")
    sc = dataclasses.replace(sc, sea=dataclasses.replace(sc.sea, n_components=n_components))
    sc = sc.realize(np.random.default_rng(seed))
    return sc.packed_sea(), sc.plant.water.gravity, sc.plant.water.mean_level


def _scales(waves: np.ndarray, height: float) -> np.ndarray:
    # sum |A|, |A omega e^(k h)| (both velocities) and |A k|: what each sum's error is
    # measured against
    a, om, k = waves[:, WAVE_AMPLITUDE], waves[:, WAVE_OMEGA], waves[:, WAVE_K]
    v = np.sum(np.abs(a * om * np.exp(k * height)))
    return np.array([np.sum(np.abs(a)), v, v, np.sum(np.abs(a * k))])


def _stages(rng, waves, x0, z0, t0, n, phase, displacement):
    """``n`` points (x, z, t) about the reference whose |dt| omega_max and
    k_max (|dx| + |dh|) are at most ``phase`` and ``displacement``."""
    om_max, k_max = np.max(waves[:, WAVE_OMEGA]), np.max(waves[:, WAVE_K])
    dt = rng.uniform(-1.0, 1.0, n) * phase / om_max
    share = rng.uniform(0.0, 1.0, n)
    sign = rng.choice([-1.0, 1.0], (2, n))
    dx = sign[0] * share * displacement / k_max
    dz = sign[1] * (1.0 - share) * displacement / k_max
    return x0 + dx, z0 + dz, t0 + dt


@pytest.mark.parametrize(("phase", "displacement", "bound"), [
    (PHASE_LIMIT, DISPLACEMENT_LIMIT, 2e-12),  # the limits: the truncation bound 1.3e-12
    (0.027, 0.07, 1e-13),  # the largest the residual agent's training steps reach
])
def test_expansion_equals_the_exact_sums_within_its_limits(phase, displacement, bound):
    """At stages up to the limits, elevation, velocities and slope from the expansion differ
    from sea_point's sums by less than ``bound`` times the sum of the terms' magnitudes, for a
    32-component sea, buoys at and below the mean level and in a crest, at several times."""
    waves, g, h = _sea()
    rng = np.random.default_rng(1)
    m = np.zeros(EXPANSION_SIZE)
    worst = 0.0
    for x0, dz0, t0 in [(0.0, 0.0, 0.0), (37.2, -0.3, 11.5), (-5.0, 0.4, 59.9),
                        (250.0, 0.1, 30.0)]:
        z0 = h + dz0
        expand_sea(m, waves, True, x0, z0, t0, h, CLEARANCE, g)
        assert m[X_ON] == 1.0
        scale = _scales(waves, dz0)
        xs, zs, ts = _stages(rng, waves, x0, z0, t0, 200, phase, displacement)
        for x, z, t in zip(xs, zs, ts, strict=True):
            got = np.array(expanded_sea_point(m, waves, 0.3, x, z, t, h, CLEARANCE, g))
            want = np.array(sea_point(waves, 0.3, x, z, t, h, CLEARANCE))
            worst = max(worst, float(np.max(np.abs(got - want) / scale)))
    assert worst < bound
    assert worst > 0.0  # the expansion, not the exact sums, answered


def test_lane_sums_are_the_scalar_sums():
    """An expansion that carries its lanes (the single-state step's, EXPANSION_SIZE +
    LANES_SIZE floats) answers with the vector sums (lane_sums), an expansion without them
    with the scalar ones: the same numbers, at stages up to the limits and at several
    references."""
    waves, g, h = _sea()
    rng = np.random.default_rng(5)
    plain, laned = np.zeros(EXPANSION_SIZE), np.zeros(EXPANSION_SIZE + LANES_SIZE)
    off_exact = 0  # stages where the expansion, not the exact sums, answered
    for x0, dz0, t0 in [(0.0, 0.0, 0.0), (37.2, -0.3, 11.5), (250.0, 0.1, 30.0)]:
        z0 = h + dz0
        for m in (plain, laned):
            expand_sea(m, waves, True, x0, z0, t0, h, CLEARANCE, g)
        assert np.array_equal(laned[:EXPANSION_SIZE], plain)
        assert np.any(laned[EXPANSION_SIZE:] != 0.0)
        xs, zs, ts = _stages(rng, waves, x0, z0, t0, 100, PHASE_LIMIT, DISPLACEMENT_LIMIT)
        for x, z, t in zip(xs, zs, ts, strict=True):
            got = expanded_sea_point(laned, waves, 0.3, x, z, t, h, CLEARANCE, g)
            want = expanded_sea_point(plain, waves, 0.3, x, z, t, h, CLEARANCE, g)
            assert got == want, (x, z, t)
            off_exact += got != sea_point(waves, 0.3, x, z, t, h, CLEARANCE)
    assert off_exact > 100  # (elsewhere the two round to the same numbers)
    # the lanes are what answers: moments changed in them alone change the sums (at the
    # last reference itself, a stage the expansion takes)
    want = expanded_sea_point(plain, waves, 0.3, x0, z0, t0, h, CLEARANCE, g)
    assert expanded_sea_point(laned, waves, 0.3, x0, z0, t0, h, CLEARANCE, g) == want
    laned[EXPANSION_SIZE:] *= 2.0
    doubled = expanded_sea_point(laned, waves, 0.3, x0, z0, t0, h, CLEARANCE, g)
    assert doubled[0] - h == pytest.approx(2.0 * (want[0] - h), rel=1e-12)
    assert doubled[2] == pytest.approx(2.0 * want[2], rel=1e-12)


def test_stages_outside_the_limits_take_the_exact_sums():
    """A stage past either limit, or a NaN one, is exactly sea_point."""
    waves, g, h = _sea()
    m = np.zeros(EXPANSION_SIZE)
    expand_sea(m, waves, True, 3.0, h, 4.0, h, CLEARANCE, g)
    om_max, k_max = np.max(waves[:, WAVE_OMEGA]), np.max(waves[:, WAVE_K])
    for x, z, t in [(3.0, h, 4.0 + 1.01 * PHASE_LIMIT / om_max),
                    (3.0 + 1.01 * DISPLACEMENT_LIMIT / k_max, h, 4.0),
                    (3.0, h - 1.01 * DISPLACEMENT_LIMIT / k_max, 4.0),
                    (np.nan, h, 4.0)]:
        got = expanded_sea_point(m, waves, 0.3, x, z, t, h, CLEARANCE, g)
        want = sea_point(waves, 0.3, x, z, t, h, CLEARANCE)
        np.testing.assert_array_equal(got, want)
    # and inside them the expansion answers, to its truncation
    x, z, t = 3.0 + 0.5 * DISPLACEMENT_LIMIT / k_max, h, 4.0 + 0.5 * PHASE_LIMIT / om_max
    got = np.array(expanded_sea_point(m, waves, 0.3, x, z, t, h, CLEARANCE, g))
    want = np.array(sea_point(waves, 0.3, x, z, t, h, CLEARANCE))
    assert not np.array_equal(got, want)
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-11)


@pytest.mark.parametrize("case", ["few components", "off", "not deep water"])
def test_expansion_stays_off_where_it_does_not_hold(case):
    """Seas of fewer than MIN_COMPONENTS components, ``on=False`` and a component off the
    deep-water relation k = omega^2 / g leave the expansion off: every stage is sea_point."""
    waves, g, h = _sea(MIN_COMPONENTS - 1 if case == "few components" else 32)
    if case == "not deep water":
        waves = waves.copy()
        waves[5, WAVE_K] *= 1.0 + 1e-9
    m = np.zeros(EXPANSION_SIZE)
    expand_sea(m, waves, case != "off", 3.0, h, 4.0, h, CLEARANCE, g)
    assert m[X_ON] == 0.0
    got = expanded_sea_point(m, waves, 0.3, 3.01, h, 4.001, h, CLEARANCE, g)
    np.testing.assert_array_equal(got, sea_point(waves, 0.3, 3.01, h, 4.001, h, CLEARANCE))


RESIDUAL = {"scenario": "irregular_c2", "action_mode": "residual", "setpoint": "random",
            "observe_cable": True, "tension_guard": {"enabled": True, "tension": 10.0},
            "residual_thrust_range": 30.0, "residual_pitch_range": 0.7}


@pytest.mark.parametrize(("kwargs", "bound"), [(RESIDUAL, 1e-6),
                                               ({"scenario": "irregular_c2"}, 1e-9)])
def test_env_with_the_expansion_follows_the_exact_sea(kwargs, bound):
    """Ten seconds (500 control steps) of the irregular-sea env, with the residual agent's
    settings and with the direct action, taking the sea from its expansion stay as close to
    the same env summing it exactly as that env with its wave phases nudged by 1e-13 rad: the
    expansion's differences, 1e-14 of the sea's scale, are round-off that the closed loop
    amplifies like any other (to 1e-7 of the observations in 10 s under the residual
    agent's reference and guard). Observation differences are relative to each entry's
    magnitude (at least 1); the envs reward and end alike."""
    envs = [gym.make(ENV_ID, sea_expansion=on, episode_duration=10.0, **kwargs)
            for on in (True, False, False)]
    rng = np.random.default_rng(2)
    for env in envs:
        env.reset(seed=4)
    envs[2].unwrapped._waves[0][:, WAVE_PHASE] += 1e-13
    expansion = nudge = 0.0
    for k in range(500):
        a = np.clip(rng.normal(0.0, 0.2, 2), -1, 1).astype(np.float32)
        (o, r, end, cut, _), (o_ref, r_ref, end_ref, cut_ref, _), (o_nudged, *_) = (
            env.step(a) for env in envs)
        scale = np.maximum(np.abs(o_ref), 1.0)
        expansion = max(expansion, float(np.max(np.abs(o - o_ref) / scale)))
        nudge = max(nudge, float(np.max(np.abs(o_nudged - o_ref) / scale)))
        assert abs(r - r_ref) <= bound * max(abs(r_ref), 1.0), k
        assert (end, cut) == (end_ref, cut_ref), k
        if end or cut:
            break
    assert k == 499 and cut  # the whole episode: its time limit, no early end
    assert 0.0 < expansion < bound
    assert expansion <= 3.0 * nudge
