"""Run metrics: the paper's Table II columns plus constraint statistics, from a time series."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from uavbuoy_gym.constraints import fly_over_margin, hanging_margin, taut_cable_margin
from uavbuoy_gym.energy import MomentumTheoryPower, ThrustProportionalPower, energy
from uavbuoy_gym.layout import pack_plant
from uavbuoy_gym.params import PlantParams

__all__ = ["trace_metrics"]


def trace_metrics(
    cols: Mapping[str, np.ndarray], plant: PlantParams, tension_floor: float = 0.0
) -> dict[str, float]:
    """Metrics of one run.

    Tracking errors are mean absolute values over every sample (how the paper's Table II
    follows from the authors' traces): ``mean_abs_eV_cm_s`` = mean |x_b' - V-bar|,
    ``mean_abs_ez_cm`` = mean |z_u - z_u-bar|. Energies integrate the applied thrust through the
    two power models of :mod:`uavbuoy_gym.energy`. Violation times count the samples where a
    margin is not positive (s); the taut-cable margin is taken against ``tension_floor`` (N)
    and, with the elastic cable, is also gone whenever the cable's own force is zero (slack:
    the tension at the UAV then still carries the cable's weight). ``max_cable_force_N`` and
    ``min_stretch_m`` (min of r - l; negative: slack by that much) describe the cable itself.
    """
    t = np.asarray(cols["t"])
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    p = pack_plant(plant)
    tension = np.asarray(cols["tension"])
    taut = taut_cable_margin(tension, tension_floor)
    force = np.asarray(cols.get("cable_force", tension))
    if plant.options.cable == "elastic":
        taut = np.minimum(taut, force)
    stretch = np.asarray(cols.get("r", np.full(len(t), plant.cable.length))) - plant.cable.length
    hang = hanging_margin(tension, np.asarray(cols["alpha"]), p)
    fly = fly_over_margin(np.asarray(cols["immersion_ratio"]), 0.0)
    return {
        "mean_abs_eV_cm_s": 100.0 * float(np.mean(np.abs(cols["xdot_b"] - cols["V_bar"]))),
        "mean_abs_ez_cm": 100.0 * float(np.mean(np.abs(cols["z_u"] - cols["z_u_ref"]))),
        "energy_kJ": energy(t, cols["u1"], ThrustProportionalPower()) / 1e3,
        "energy_momentum_kJ": energy(t, cols["u1"], MomentumTheoryPower()) / 1e3,
        "min_tension_N": float(tension.min()),
        "min_immersion": float(np.min(cols["immersion_ratio"])),
        "max_immersion": float(np.max(cols["immersion_ratio"])),
        "slack_time_s": dt * int(np.count_nonzero(taut <= 0.0)),
        "hanging_time_s": dt * int(np.count_nonzero(hang <= 0.0)),
        "fly_over_time_s": dt * int(np.count_nonzero(fly <= 0.0)),
        "max_cable_force_N": float(force.max()),
        "min_stretch_m": float(stretch.min()),
    }
