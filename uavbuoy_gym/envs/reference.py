"""The residual mode's reference policy: found by name among the installed entry points, and
asked for its commands at every step.

A reference policy (``agents.policies.FSVCPolicy`` and ``PIDPolicy`` are the shipped ones) is
an entry point of group :data:`REFERENCE_POLICY_GROUP` whose ``for_env(env)`` builds it for an
env and which has ``initial_state(n)`` (controller states of ``n`` fresh episodes, float64) and
``commands(obs, state)`` (thrust in N and pitch in rad, ``(batch, 2)``, of a batch of
observations; updates ``state``). It may also have ``bind_commands(obs, state)``, the same as
a call without arguments (see :func:`bind_reference`), and ``bind_update(ws, obs, state, rows,
cfg, entries)``, the whole of :func:`bind_update` as one call or None. An env asks through
:func:`bind_update`.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib.metadata import entry_points
from typing import Any

import numpy as np

from uavbuoy_gym.envs.core import bind, show_reference
from uavbuoy_gym.scenario import ConfigError

__all__ = ["REFERENCE_POLICY_GROUP", "bind_reference", "bind_update", "commands_call",
           "load_reference_policy"]

REFERENCE_POLICY_GROUP = "uavbuoy_gym.reference_policies"


def load_reference_policy(name: str, env: Any) -> Any:
    """The reference policy ``name`` (an entry point of group ``uavbuoy_gym.reference_policies``,
    e.g. ``fsvc`` from ``agents``), built for ``env``."""
    found = {ep.name: ep for ep in entry_points(group=REFERENCE_POLICY_GROUP)}
    if name not in found:
        raise ConfigError(
            f"residual_reference: unknown reference policy {name!r}; allowed: "
            f"{', '.join(sorted(found)) or '(none installed)'}"
        )
    return found[name].load().for_env(env)


def bind_reference(reference: Any, obs: np.ndarray, state: np.ndarray
                   ) -> tuple[Callable[[], None], np.ndarray]:
    """``(call, cmd)``: ``call()`` writes ``reference``'s commands of the observations
    ``obs`` (with controller states ``state``, updated) into ``cmd`` (thrust N, pitch rad),
    reading both arrays as they are then: the policy's ``bind_commands`` where it has one
    (bound compiled code, :meth:`agents.policies.ReferencePolicy.bind_commands`), else
    :func:`commands_call`."""
    if hasattr(reference, "bind_commands"):
        return reference.bind_commands(obs, state)
    return commands_call(reference, obs, state)


def commands_call(reference: Any, obs: np.ndarray, state: np.ndarray
                  ) -> tuple[Callable[[], None], np.ndarray]:
    """:func:`bind_reference` through ``reference.commands`` and a copy into ``cmd``."""
    cmd = np.zeros((np.atleast_2d(obs).shape[0], 2))

    def call() -> None:
        cmd[:] = reference.commands(obs, state)

    return call, cmd


def bind_update(reference: Any, ws: np.ndarray, obs: np.ndarray, state: np.ndarray,
                rows: np.ndarray, cfg: np.ndarray, entries: tuple[int, int]
                ) -> Callable[[], None]:
    """An env's reference update of the envs ``rows`` as one call without arguments:
    ``reference``'s commands of the observations ``obs`` (:func:`bind_reference`), then
    :func:`uavbuoy_gym.envs.core.show_reference` of them into the workspace ``ws`` and the
    observation ``entries``, bound to these arrays' types with its arguments made once. The
    arrays are read as they are at each call (the env changes them in place). A policy's own
    ``bind_update`` (one compiled call, :meth:`agents.policies.ReferencePolicy.bind_update`)
    is taken where it gives one."""
    if hasattr(reference, "bind_update"):
        update = reference.bind_update(ws, obs, state, rows, cfg, entries)
        if update is not None:
            return update
    commands, cmd = bind_reference(reference, obs, state)
    args = (ws, obs, cmd, rows, cfg, *entries)
    show = bind(show_reference, args)

    def update() -> None:
        commands()
        show(*args)

    return update
