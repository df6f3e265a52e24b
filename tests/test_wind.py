"""Wind with gusts on the UAV through aerodynamic drag."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from agents.controllers import closed_loop
from agents.metrics import trace_metrics
from uavbuoy_gym.dynamics import accelerations, mass_matrix, uav_drag
from uavbuoy_gym.layout import P_AERO_KX, P_AERO_KZ, P_WIND_ON
from uavbuoy_gym.scenario import ConfigError, scenario_from_dict
from uavbuoy_gym.wind import Gust, Wind, wind_speed

C1 = {"name": "c1_wind", "profile": "default", "duration": 20.0}


def test_drag_constants_and_gusts():
    sc = scenario_from_dict({**C1, "wind": {"mean": 3.0, "gusts": [
        {"amplitude": 1.5, "period": 4.0, "phase": 0.5}]}})
    p = sc.packed_plant()
    assert p[P_WIND_ON] == 1.0
    assert p[P_AERO_KX] == pytest.approx(0.5 * 1.225 * 0.2 * 0.0331, rel=1e-12)
    assert p[P_AERO_KZ] == pytest.approx(0.5 * 1.225 * 0.2 * 0.05, rel=1e-12)
    for t in (0.0, 1.3, 7.0):
        assert wind_speed(t, p) == pytest.approx(3.0 + 1.5 * math.sin(2 * math.pi * t / 4 + 0.5))
    assert scenario_from_dict(C1).packed_plant()[P_WIND_ON] == 0.0


def test_drag_opposes_relative_air_velocity_and_enters_as_generalised_force():
    sc = scenario_from_dict({**C1, "wind": {"mean": 0.0}})
    p = sc.packed_plant()
    al, xbd, zbd, ald = 0.8, 4.0, 0.3, 0.2
    fx, fz = uav_drag(al, xbd, zbd, ald, 0.0, p)
    vx = xbd - 7.0 * math.sin(al) * ald
    vz = zbd + 7.0 * math.cos(al) * ald
    assert fx == pytest.approx(-p[P_AERO_KX] * vx * abs(vx)) and fx < 0
    assert fz == pytest.approx(-p[P_AERO_KZ] * vz * abs(vz)) and fz < 0
    # the accelerations differ from the drag-free ones by M^-1 J^T F
    args = (al, xbd, zbd, ald, 0.3, 25.0, 0.0, 0.0, 1.0, 0.0125, 0.3, 0.0, 0.0)
    with_drag = np.array(accelerations(*args, p, 0.0)[:3])
    p_off = p.copy()
    p_off[P_WIND_ON] = 0.0
    without = np.array(accelerations(*args, p_off, 0.0)[:3])
    q_force = np.array([fx, fz, 7.0 * (math.cos(al) * fz - math.sin(al) * fx)])
    expected = np.linalg.solve(mass_matrix(0.0, al, p), q_force)
    np.testing.assert_allclose(with_drag - without, expected, rtol=1e-9, atol=1e-12)


def test_head_and_tail_wind_change_the_fsvc_effort():
    """C1 under the FSVC, 20 s: a 10 m/s head wind costs thrust, a tail wind saves it
    (measured 23.093, 22.879, 22.837 kJ)."""
    base = scenario_from_dict(C1)
    energy = {}
    for name, wind in (("none", None), ("head", Wind(mean=-10.0)), ("tail", Wind(mean=10.0))):
        sc = dataclasses.replace(base, wind=wind)
        energy[name] = trace_metrics(closed_loop(sc, "fsvc").columns, sc.plant)["energy_kJ"]
    assert energy["head"] > energy["none"] > energy["tail"]
    assert energy["head"] == pytest.approx(23.093, abs=0.005)
    assert energy["none"] == pytest.approx(22.879, abs=0.005)


def test_bad_wind_is_named():
    with pytest.raises(ConfigError, match=r"wind.gusts.0.amplitude"):
        scenario_from_dict({**C1, "wind": {"gusts": [{"amplitude": -1, "period": 3}]}})
    with pytest.raises(ConfigError, match=r"wind.gusts"):
        scenario_from_dict({**C1, "wind": {"gusts": [{"amplitude": 1, "period": 3}] * 5}})
    with pytest.raises(ConfigError, match=r"wind.speed: unknown key; allowed: mean, gusts"):
        scenario_from_dict({**C1, "wind": {"speed": 3}})
    assert Gust(1.0, 2.0).phase == 0.0
