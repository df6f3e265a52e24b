"""The feasible tow-speed range, checked against closed-loop simulation at its edges."""

from __future__ import annotations

import dataclasses
import math

import pytest

from agents.controllers import closed_loop
from uavbuoy_gym.feasibility import (
    feasible_speed_range,
    orbital_velocity_amplitude,
    steady_tension,
)
from uavbuoy_gym.setpoint import SpeedProfile


def _constant_speed(scenario, v, duration=50.0):
    return dataclasses.replace(scenario, setpoint=SpeedProfile((0.0,), (v,), 3.0),
                               duration=duration)


def test_numbers(get_scenario):
    c1 = get_scenario("C1", "default")
    c2 = get_scenario("C2", "default")
    assert orbital_velocity_amplitude(c1) == 0.0
    # C2: omega A summed over the two components
    assert orbital_velocity_amplitude(c2) == pytest.approx(
        2 * math.pi / 5.7 * 0.75 + 2 * math.pi / 3.0 * 0.135, rel=1e-12)
    assert feasible_speed_range(c1) == pytest.approx((1.766, 12.677), abs=1e-3)
    assert feasible_speed_range(c2) == pytest.approx((2.969, 11.662), abs=1e-3)
    # the authors' lumping puts no cable weight on the UAV end: a higher V_min
    assert feasible_speed_range(get_scenario("C1", "icra2021"))[0] > feasible_speed_range(c1)[0]


@pytest.mark.parametrize("v", [1.94, 2.54])
def test_steady_tension_matches_simulation(get_scenario, v):
    """Calm water, the FSVC at a constant setpoint: the tension after the transient equals the
    quasi-steady prediction to 0.05 N (measured 5.594 vs 5.603, 7.974 vs 7.940 N)."""
    sc = _constant_speed(get_scenario("C1", "default"), v)
    tr = closed_loop(sc, "fsvc")
    settled = tr["tension"][tr["t"] > 30.0]
    assert settled.mean() == pytest.approx(steady_tension(v, sc.plant), abs=0.05)


@pytest.mark.parametrize(("offset", "taut"), [(-0.5, False), (0.5, True)])
def test_c2_edges(get_scenario, offset, taut):
    """In C2's waves, 0.5 m/s under V_min the tension dips below the 5 N floor once the tow has
    settled; 0.5 m/s over it, it never does."""
    base = get_scenario("C2", "default")
    v_min, _ = feasible_speed_range(base)
    tr = closed_loop(_constant_speed(base, v_min + offset), "fsvc")
    settled = tr["tension"][tr["t"] > 30.0]
    assert bool(settled.min() > 5.0) == taut
