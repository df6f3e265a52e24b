"""The paper's controllers as compiled control laws with their gains.

:func:`closed_loop` runs one of them on a scenario at the physics step, as the authors'
model does; the policy classes in :mod:`agents.policies` wrap the same laws for the env.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from agents.controllers.fsvc import FSVCGains, fsvc_initial_state, fsvc_law
from agents.controllers.pid import PIDGains, pid_initial_state, pid_law
from uavbuoy_gym.scenario import Scenario
from uavbuoy_gym.simulation import Trace, simulate

__all__ = ["CONTROLLERS", "FSVCGains", "PIDGains", "closed_loop"]

CONTROLLERS = ("fsvc", "pid")


@dataclass(frozen=True)
class _Law:
    law: object
    initial_state: object
    outputs: tuple[str, ...]


_LAWS = {
    "fsvc": _Law(fsvc_law, fsvc_initial_state, ("T_hat", "alpha_bar", "u_T", "u_alpha")),
    "pid": _Law(pid_law, pid_initial_state, ("U1", "U3")),
}


def closed_loop(
    scenario: Scenario,
    controller: Literal["fsvc", "pid"],
    gains: FSVCGains | PIDGains | None = None,
    duration: float | None = None,
) -> Trace:
    """Simulate ``scenario`` under the FSVC or the PID, control step = physics step.

    ``gains=None`` takes the authors' variants, :class:`FSVCGains` or :class:`PIDGains`.
    """
    if controller not in _LAWS:
        raise ValueError(f"unknown controller {controller!r}; allowed: {', '.join(CONTROLLERS)}")
    spec = _LAWS[controller]
    if gains is None:
        # the authors' variants, so that the icra2021 profile reproduces their traces
        gains = FSVCGains() if controller == "fsvc" else PIDGains()
    packed = gains.pack(scenario.plant, scenario.plant.options.dt)
    return simulate(scenario, spec.law, packed, spec.initial_state(), spec.outputs,
                    duration=duration)
