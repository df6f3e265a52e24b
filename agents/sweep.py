"""``uavbuoy sweep``: a grid of sea states, speeds and env options, every policy on every cell.

A sweep config (YAML, see ``configs/sweeps``) names a base scenario and a grid::

    base_scenario: icra2021_c2     # a name in configs/scenarios or a YAML path
    duration: 30.0                 # episode length (s); default: the base scenario's
    policies: [fsvc, pid, ppo_direct, ppo_residual]   # as for ``uavbuoy evaluate``
    seeds: 5                       # seeds 0..4, or a list such as [0, 7, 9]
    fixed_phases: false            # true: the scenarios' own phases, one episode per cell
    sea: {n_components: 32}        # fixed IrregularSea fields of the irregular cells
    env: {terminate: false}        # fixed env options (any UAVBuoy-v0 keyword, plus
                                   # ``terminate``; ``profile`` defaults to "default")
    grid:                          # the axes; the cells are their Cartesian product
      sea_state: [0, 1, 2, 3, 4, 5]        # WMO code -> uavbuoy_gym.sea_states.preset
      target_speed: [2.0, 3.0, 4.0]        # constant setpoint V0 (m/s): times [0], speeds [v]
      direction: [1, -1]                   # +1 following sea, -1 head sea
      current: [0.0, 0.5]                  # tidal current along x (m/s)
      hs: [...]; tp: [...]; gamma: [...]; spectrum: [jonswap, pierson_moskowitz]
      env: {control_frequency: [25, 50], termination.tension_floor: [0.0, 1.0]}
    heatmap: {x: target_speed, y: sea_state, metrics: [mean_abs_eV_cm_s, violation_rate]}

``sea_state``, ``hs``, ``tp``, ``gamma``, ``spectrum`` (or ``sea``) make a cell's sea an
irregular one: the preset's H_s and T_p (or the base scenario's irregular sea, or the given
``hs``/``tp``), overridden by the axes; the base sea's current and direction carry over. On a
regular base sea, ``direction`` flips every component and ``current`` sets ``current_tidal``.
Every cell's scenario is built as a mapping and validated with
:func:`uavbuoy_gym.scenario.scenario_from_dict` (under the env's physics profile) before any
work, and every env option with :func:`uavbuoy_gym.envs.config.make_config`; every policy is
loaded with :func:`agents.evaluation._resolve_policies` and checked against one env per
distinct set of env options. A bad config is one line naming the key (``uavbuoy: error: ...``,
status 2), and nothing is written.

A *unit* of work is one cell x one policy x all seeds, run exactly as ``uavbuoy evaluate`` runs
a scenario (:func:`agents.evaluation._make_env`, ``_predictor``, ``_episode``). The output
folder holds:

* ``sweep.json`` -- the config, its hash (of everything that determines the results, the base
  scenario's content and the agents' files included) and the provenance at creation;
* ``cells/<cell>.yaml`` -- every cell's scenario (``uavbuoy evaluate --scenario`` reruns one);
* ``journal/<cell>__<policy>.json`` -- one file per finished unit, written atomically
  (``os.replace``) by the main process, with its rows (a failed episode is a row whose
  ``error`` is set), worker pid and time;
* ``episodes.csv`` -- rebuilt from the journal in grid order (cell, policy, seed): evaluate's
  columns, one column per swept parameter, then ``error, cell, config_hash,
  uavbuoy_gym_version, git_commit``;
* ``summary.csv`` / ``summary.md`` -- per cell x policy: :func:`agents.evaluation.summarize`
  plus ``errors`` and ``violation_rate``;
* ``heatmap_<metric>_<policy>.png`` -- the metric over the two heatmap axes (mean over any
  other axis and the seeds).

Resume: rerunning the same command skips the journaled units (``--retry-failed`` reruns those
with an error); a folder made by another config is refused. Units run in a local process pool
(``--workers``, default all cores; spawned workers, one torch thread each) or on Ray
(``--backend ray [--address auto|HOST:PORT]``). A worker that dies takes nothing with it: the
units it was running are rerun alone, and one that kills its worker again is recorded as an
error.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import dataclasses
import functools
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import re
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import ValidationError

import uavbuoy_gym
from agents.evaluation import (
    AGENT_ENV_KEYS,
    EPISODE_COLUMNS,
    EvalSpec,
    _csv_text,
    _episode,
    _make_env,
    _Policy,
    _predictor,
    _resolve_policies,
    summarize,
)
from agents.files import write_text_atomic
from uavbuoy_gym.envs.config import EnvConfig, make_config, scenario_dir
from uavbuoy_gym.scenario import (
    ConfigError,
    format_validation_error,
    read_yaml,
    scenario_from_dict,
)
from uavbuoy_gym.sea_states import SEA_STATES, preset
from uavbuoy_gym.spectra import IrregularSea

__all__ = [
    "PROVENANCE_COLUMNS",
    "Cell",
    "Sweep",
    "SweepResult",
    "add_sweep_arguments",
    "episode_columns",
    "load_sweep",
    "main",
    "run_sweep",
    "sweep_from_args",
]

#: the scenario axes, in the order that numbers the cells (whatever the YAML's order)
SCENARIO_AXES = ("sea_state", "spectrum", "hs", "tp", "gamma", "direction", "current",
                 "target_speed")
_SEA_AXES = ("sea_state", "spectrum", "hs", "tp", "gamma")
_TOP_KEYS = ("description", "base_scenario", "duration", "policies", "seeds", "fixed_phases",
             "sea", "env", "grid", "heatmap")
#: env options a sweep sets itself
_ENV_RESERVED = {"scenario": "use base_scenario", "episode_duration": "use duration",
                 "random_phases": "use fixed_phases", "render_mode": "a sweep does not render"}
_ENV_EXTRA = ("terminate",)  # the evaluation harness's switch, not an env keyword
#: columns after evaluate's and the swept parameters'
PROVENANCE_COLUMNS = ("error", "cell", "config_hash", "uavbuoy_gym_version", "git_commit")
_NON_METRICS = ("policy", "scenario", "seed", "phases", "termination_reason")
_RATES = ("violation_rate", "success_rate")
_DEFAULT_HEATMAP_METRICS = ("mean_abs_eV_cm_s", "violation_rate")
_LABELS = {"mean_abs_eV_cm_s": "mean |e_V| (cm/s)", "mean_abs_ez_cm": "mean |e_z| (cm)",
           "energy_kJ": "energy (kJ)", "violation_rate": "episodes with a violation (-)",
           "success_rate": "success rate (-)", "sea_state": "WMO sea state",
           "target_speed": "target speed (m/s)", "current": "tidal current (m/s)",
           "hs": "H_s (m)", "tp": "T_p (s)", "direction": "direction (+1 following, -1 head)"}
SWEEP_FILE = "sweep.json"


def _error(source: str, msg: str) -> ConfigError:
    return ConfigError(f"{source}: {msg}")


# ------------------------------------------------------------------------------------------
# the config

@dataclass(frozen=True)
class Cell:
    """One grid point: its swept values, its scenario mapping and its env options."""

    id: str
    params: dict[str, Any]  # column name -> value, in axis order
    scenario: dict[str, Any]  # validated with scenario_from_dict
    profile: str
    terminate: bool
    env_kwargs: dict[str, Any]  # for every policy (an agent's training options win)

    @property
    def label(self) -> str:
        """``sea_state=3, target_speed=4.0``."""
        return ", ".join(f"{k}={v}" for k, v in self.params.items()) or "(no axes)"

    def scenario_yaml(self) -> str:
        """The scenario as YAML text."""
        return yaml.safe_dump(_plain(self.scenario), sort_keys=False)


@dataclass(frozen=True)
class PolicyRef:
    """A policy as the outputs name it and as a worker loads it."""

    label: str  # as in the config (shipped agents: their folder name)
    ref: str  # fsvc, pid, or the agent folder's absolute path
    slug: str  # for file names
    fixed_env: dict[str, Any]  # env options the agent brings from its training
    files: str | None  # digest of an agent's files (None for fsvc, pid)


@dataclass(frozen=True)
class Unit:
    """One cell x one policy x all seeds: the grain of the journal."""

    cell: Cell
    policy: PolicyRef

    @property
    def key(self) -> str:
        """Journal key, ``c0003__fsvc``."""
        return f"{self.cell.id}__{self.policy.slug}"


@dataclass
class Sweep:
    """A validated, expanded sweep config."""

    source: str  # the config file
    config: dict[str, Any]  # what the hash covers
    config_hash: str
    axes: list[str]  # swept parameter columns, in cell-numbering order
    axis_values: dict[str, list[Any]]
    cells: list[Cell]
    policies: list[PolicyRef]
    seeds: list[int]
    fixed_phases: bool
    duration: float
    heatmap_x: str | None
    heatmap_y: str | None
    heatmap_metrics: list[str]
    notes: list[str] = field(default_factory=list)  # printed before running

    def units(self) -> list[Unit]:
        """Every cell x policy, cells outer: the order of episodes.csv."""
        return [Unit(c, p) for c in self.cells for p in self.policies]

    @property
    def n_episodes(self) -> int:
        """Episodes in the whole sweep."""
        return len(self.cells) * len(self.policies) * len(self.seeds)


def _plain(obj: Any) -> Any:
    """Tuples to lists, recursively (for YAML and JSON)."""
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(where: str, v: Any, *, lo: float | None = None, lo_open: bool = False,
            what: str = "") -> float:
    if not _is_number(v) or not math.isfinite(v):
        raise ConfigError(f"{where}: expected a finite number{what}, got {v!r}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ConfigError(f"{where}: must be {'>' if lo_open else '>='} {lo:g}{what}, got {v!r}")
    return float(v)


def _check_axis_value(axis: str, where: str, v: Any) -> Any:
    """A grid value of a scenario axis, normalised (numbers to float)."""
    if axis == "sea_state":
        if isinstance(v, bool) or not isinstance(v, int) or v not in SEA_STATES:
            allowed = ", ".join(str(c) for c in sorted(SEA_STATES))
            raise ConfigError(f"{where}: unknown WMO sea-state code {v!r}; allowed: {allowed}")
        return int(v)
    if axis == "spectrum":
        allowed = ("jonswap", "pierson_moskowitz")
        if v not in allowed:
            raise ConfigError(f"{where}: unknown spectrum {v!r}; allowed: {', '.join(allowed)}")
        return v
    if axis == "direction":
        if isinstance(v, bool) or v not in (1, -1):
            raise ConfigError(f"{where}: must be 1 (following sea) or -1 (head sea), got {v!r}")
        return int(v)
    if axis == "hs":
        return _number(where, v, lo=0.0, what=" (m)")
    if axis == "tp":
        return _number(where, v, lo=0.0, lo_open=True, what=" (s)")
    if axis == "gamma":
        return _number(where, v, lo=1.0)
    if axis == "current":
        return _number(where, v, what=" (m/s)")
    if axis == "target_speed":
        return _number(where, v, lo=0.0, what=" (m/s)")
    raise AssertionError(axis)


def _axis_list(where: str, raw: Any) -> list[Any]:
    values = list(raw) if isinstance(raw, (list, tuple)) else [raw]
    if isinstance(raw, dict):
        raise ConfigError(f"{where}: expected a list of values, got a mapping")
    if not values:
        raise ConfigError(f"{where}: empty axis; give at least one value")
    return values


def _no_duplicates(where: str, values: list[Any]) -> None:
    seen: list[Any] = []
    for v in values:
        if any(type(v) is type(s) and v == s for s in seen):
            raise ConfigError(f"{where}: {v!r} given twice")
        seen.append(v)


def _env_key_ok(where: str, key: str) -> None:
    """``key`` (possibly dotted into a nested option) is an env option a sweep may set."""
    if not isinstance(key, str):
        raise ConfigError(f"{where}: option names are strings, got {key!r}")
    head, _, rest = key.partition(".")
    if head in _ENV_RESERVED:
        raise ConfigError(f"{where}.{key}: set by the sweep ({_ENV_RESERVED[head]})")
    names = [f.name for f in dataclasses.fields(EnvConfig)]
    allowed = [n for n in names if n not in _ENV_RESERVED] + list(_ENV_EXTRA)
    if head not in allowed:
        raise ConfigError(f"{where}.{key}: unknown env option; allowed: {', '.join(allowed)}")
    if rest:
        default = getattr(EnvConfig(), head, None)
        if not dataclasses.is_dataclass(default):
            raise ConfigError(f"{where}.{key}: {head} has no fields")
        sub = [f.name for f in dataclasses.fields(default)]
        if rest not in sub:
            raise ConfigError(f"{where}.{key}: unknown key; allowed: {', '.join(sub)}")


def _set_option(env: dict[str, Any], key: str, value: Any) -> None:
    head, _, rest = key.partition(".")
    if rest:
        sub = dict(env.get(head) or {})
        sub[rest] = value
        env[head] = sub
    else:
        env[head] = value


def _split_env(source: str, env: dict[str, Any], duration: float,
               base_path: str) -> tuple[str, bool, dict[str, Any]]:
    """(profile, terminate, env keywords) of one set of env options, validated."""
    env = dict(env)
    profile = env.pop("profile", "default")
    terminate = env.pop("terminate", True)
    if not isinstance(terminate, bool):
        raise ConfigError(f"{source}: terminate: expected true or false, got {terminate!r}")
    kwargs = {**env, "episode_duration": duration}
    try:
        make_config(scenario=base_path, profile=profile, **kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    return profile, terminate, kwargs


def _base_scenario(source: str, ref: Any) -> tuple[str, str, dict[str, Any]]:
    """(label, path, raw mapping) of the base scenario."""
    if not isinstance(ref, str) or not ref:
        raise _error(source, f"base_scenario: expected a scenario name or YAML path, got {ref!r}")
    path = Path(ref)
    if path.suffix not in (".yaml", ".yml"):
        path = scenario_dir() / f"{ref}.yaml"
        if not path.is_file():
            known = sorted(p.stem for p in scenario_dir().glob("*.yaml"))
            raise _error(source, f"base_scenario: unknown scenario {ref!r}; allowed: "
                         f"{', '.join(known)} or a path to a YAML file")
    try:
        raw = read_yaml(path, "base_scenario", str(path))
    except ConfigError as exc:
        raise _error(source, str(exc)) from None
    try:
        scenario_from_dict(raw, str(path))
    except ConfigError as exc:
        raise _error(source, f"base_scenario: {exc}") from None
    return path.stem, str(path.resolve()), raw


def _cell_sea(base_sea: dict[str, Any], sea_fixed: dict[str, Any],
              values: dict[str, Any]) -> dict[str, Any]:
    """The sea mapping of one cell (raises ValueError/ValidationError on bad values)."""
    irregular_base = "spectrum" in base_sea
    want_irregular = irregular_base or bool(sea_fixed) or any(a in values for a in _SEA_AXES)
    if not want_irregular:  # the base's regular components
        sea = copy.deepcopy(base_sea)
        if "direction" in values:
            sea["components"] = [{**c, "direction": values["direction"]}
                                 for c in sea.get("components", [])]
        if "current" in values:
            sea["current_tidal"] = values["current"]
        return sea
    if irregular_base:
        fields = dict(base_sea)
    else:
        comps = base_sea.get("components") or []
        fields = {"current_tidal": base_sea.get("current_tidal", 0.0),
                  "current_wind": base_sea.get("current_wind", 0.0),
                  "direction": comps[0].get("direction", 1) if comps else 1}
    fields.update(sea_fixed)
    for axis, name in (("spectrum", "spectrum"), ("gamma", "gamma"), ("direction", "direction"),
                       ("current", "current_tidal")):
        if axis in values:
            fields[name] = values[axis]
    if "sea_state" in values:
        fields.pop("hs", None)
        fields.pop("tp", None)
        for k in ("hs", "tp"):
            if k in values:
                fields[k] = values[k]
        return dataclasses.asdict(preset(values["sea_state"], **fields))
    for k in ("hs", "tp"):
        if k in values:
            fields[k] = values[k]
    missing = [k for k in ("hs", "tp") if k not in fields]
    if missing:
        raise ValueError(f"sea.{missing[0]}: an irregular sea needs hs and tp: sweep "
                         "sea_state, or give grid.hs and grid.tp (or sea: {hs, tp})")
    fields.setdefault("spectrum", "jonswap")
    return fields


def _build_cell(where: str, cell_id: str, params: dict[str, Any], scen_values: dict[str, Any],
                env: dict[str, Any], *, base_label: str, base_path: str,
                base_raw: dict[str, Any], sea_fixed: dict[str, Any], duration: float) -> Cell:
    """One cell, validated: scenario mapping (under its profile) and env options; errors
    start with ``where``."""
    label = ", ".join(f"{k}={v}" for k, v in params.items()) or "(no axes)"
    profile, terminate, kwargs = _split_env(where, env, duration, base_path)
    m = copy.deepcopy(base_raw)
    try:
        m["sea"] = _cell_sea(dict(base_raw.get("sea") or {}), sea_fixed, scen_values)
    except ValidationError as exc:
        raise ConfigError(f"{where}: {format_validation_error(exc, 'sea', IrregularSea)}") \
            from None
    except ValueError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    if "target_speed" in scen_values:
        tau = (base_raw.get("setpoint") or {}).get("filter_time_constant", 3.0)
        m["setpoint"] = {"times": [0.0], "speeds": [scen_values["target_speed"]],
                         "filter_time_constant": tau}
    m["name"] = f"{base_label}_{cell_id}"
    m["description"] = f"sweep cell {cell_id} of {base_label}: {label}"
    m["duration"] = duration
    sc = scenario_from_dict(m, where)
    if profile is not None and profile != sc.profile:
        try:
            sc.with_profile(profile)  # what the env will do: the checks under that profile
        except ValidationError as exc:
            raise ConfigError(f"{where}: profile {profile}: "
                              f"{format_validation_error(exc)}") from None
    return Cell(cell_id, params, _plain(m), profile, terminate, kwargs)


def _axis_of(key: str, axes: list[str]) -> str | None:
    """The grid axis that sets a scenario or env key, if it is swept."""
    if key.startswith("setpoint"):
        candidates = ["target_speed"]
    elif key.startswith("sea."):
        sub = key[4:].partition(".")[0]
        candidates = {"hs": ["hs", "sea_state"], "tp": ["tp", "sea_state"],
                      "components": ["direction"], "current_tidal": ["current"]}.get(sub, [sub])
    else:
        candidates = [f"env.{key}", *(a for a in axes if a.startswith(f"env.{key}."))]
    return next((a for a in candidates if a in axes), None)


def _file_digest(folder: Path) -> str:
    h = hashlib.sha256()
    for name in sorted(os.listdir(folder)):
        p = folder / name
        if p.is_file() and name in ("meta.json", "model.zip", "vecnormalize.pkl"):
            h.update(name.encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def _resolve(source: str, names: list[Any]) -> tuple[list[PolicyRef], dict[str, _Policy]]:
    """Every policy loaded now (an unreadable model is a config error)."""
    refs: list[PolicyRef] = []
    loaded: dict[str, _Policy] = {}
    slugs: set[str] = set()
    for i, name in enumerate(names):
        if not isinstance(name, str) or not name:
            raise _error(source, f"policies.{i}: expected a policy name, got {name!r}")
        try:
            (pol,) = _resolve_policies([name])
        except ConfigError as exc:
            raise _error(source, f"policies.{i}: {exc}") from None
        except Exception as exc:  # a corrupt model.zip raises whatever its reader raises
            raise _error(source, f"policies.{i}: {name!r}: cannot load the agent "
                         f"({type(exc).__name__}: {' '.join(str(exc).split())})") from None
        if pol.name in loaded:
            raise _error(source, f"policies.{i}: {pol.name!r} given twice")
        ref = name if pol.agent is None else str(pol.agent.folder.resolve())
        slug = re.sub(r"[^A-Za-z0-9_.-]+", "_", pol.name).strip("_.") or "policy"
        if slug in slugs:
            slug = f"{slug}_{i}"
        slugs.add(slug)
        files = None if pol.agent is None else _file_digest(pol.agent.folder)
        refs.append(PolicyRef(pol.name, ref, slug, dict(pol.env_kwargs), files))
        loaded[pol.name] = pol
        _POLICIES.setdefault(f"{ref}@{files}", pol)  # an in-process run loads it once
    return refs, loaded


def _read_config(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    data = read_yaml(path, str(path), "the sweep config")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got "
                          f"{type(data).__name__}")
    return data


def load_sweep(path: str | Path, policies: Sequence[str] | None = None,
               data: dict[str, Any] | None = None) -> Sweep:
    """Read, validate and expand a sweep config; every check happens here, nothing is written.

    Args:
        path: the YAML file (also the name in messages).
        policies: replace the config's ``policies`` (``--policy``).
        data: the parsed config, instead of reading ``path``.

    Raises:
        ConfigError: one line naming the offending key.
    """
    source = str(path)
    data = dict(_read_config(path) if data is None else data)
    for key in data:
        if key not in _TOP_KEYS:
            raise _error(source, f"{key}: unknown key; allowed: {', '.join(_TOP_KEYS)}")
    grid = data.get("grid") or {}
    if not isinstance(grid, dict):
        raise _error(source, f"grid: expected a mapping of axes, got {type(grid).__name__}")
    grid = dict(grid)
    for key in ("policies", "seeds"):  # accepted as grid axes too
        if key in grid:
            if key in data:
                raise _error(source, f"grid.{key}: also given at the top level; give it once")
            data[key] = grid.pop(key)
    allowed_axes = (*SCENARIO_AXES, "env", "policies", "seeds")
    for key in grid:
        if key not in allowed_axes:
            raise _error(source, f"grid.{key}: unknown axis; allowed: {', '.join(allowed_axes)}")

    base_label, base_path, base_raw = _base_scenario(source,
                                                     data.get("base_scenario", "icra2021_c2"))
    duration = data.get("duration", base_raw.get("duration", 60.0))
    duration = _number(f"{source}: duration", duration, lo=0.0, lo_open=True, what=" (s)")
    fixed_phases = data.get("fixed_phases", False)
    if not isinstance(fixed_phases, bool):
        raise _error(source, f"fixed_phases: expected true or false, got {fixed_phases!r}")
    seeds_raw = data.get("seeds", 5)
    if isinstance(seeds_raw, bool):
        raise _error(source, f"seeds: expected a count or a list of seeds, got {seeds_raw!r}")
    if isinstance(seeds_raw, int):
        if seeds_raw < 1:
            raise _error(source, f"seeds: must be a positive count, got {seeds_raw}")
        seeds = list(range(seeds_raw))
    elif isinstance(seeds_raw, list) and seeds_raw:
        for i, s in enumerate(seeds_raw):
            if isinstance(s, bool) or not isinstance(s, int) or s < 0:
                raise _error(source, f"seeds.{i}: expected a seed >= 0, got {s!r}")
        _no_duplicates(f"{source}: seeds", seeds_raw)
        seeds = list(seeds_raw)
    else:
        raise _error(source, f"seeds: expected a count or a non-empty list, got {seeds_raw!r}")
    if fixed_phases:
        seeds = seeds[:1]

    # fixed irregular-sea fields
    sea_fixed = data.get("sea") or {}
    if not isinstance(sea_fixed, dict):
        raise _error(source, f"sea: expected a mapping of IrregularSea fields, got {sea_fixed!r}")
    sea_names = [f.name for f in dataclasses.fields(IrregularSea)]
    for key in sea_fixed:
        if key not in sea_names:
            raise _error(source, f"sea.{key}: unknown key; allowed: {', '.join(sea_names)}")
        axis = {"current_tidal": "current"}.get(key, key)
        if axis in grid:
            raise _error(source, f"sea.{key}: also swept as grid.{axis}; give it once")

    # fixed env options
    env_fixed = data.get("env") or {}
    if not isinstance(env_fixed, dict):
        raise _error(source, f"env: expected a mapping of env options, got {env_fixed!r}")
    env_base: dict[str, Any] = {}
    for key, value in env_fixed.items():
        _env_key_ok(f"{source}: env", key)
        _set_option(env_base, key, copy.deepcopy(value))
    if env_base.get("setpoint") == "random" and "target_speed" in grid:
        raise _error(source, "env.setpoint: 'random' would replace grid.target_speed")

    # the axes, in canonical order
    axis_values: dict[str, list[Any]] = {}
    scen_axes: list[str] = []
    for axis in SCENARIO_AXES:
        if axis in grid:
            where = f"{source}: grid.{axis}"
            vals = [_check_axis_value(axis, f"{where}.{i}", v)
                    for i, v in enumerate(_axis_list(where, grid[axis]))]
            _no_duplicates(where, vals)
            axis_values[axis] = vals
            scen_axes.append(axis)
    env_axes: list[str] = []
    env_grid = grid.get("env") or {}
    if not isinstance(env_grid, dict):
        raise _error(source, f"grid.env: expected a mapping of env options, got {env_grid!r}")
    for key in sorted(env_grid):
        _env_key_ok(f"{source}: grid.env", key)
        if key in env_fixed:
            raise _error(source, f"grid.env.{key}: also fixed under env; give it once")
        where = f"{source}: grid.env.{key}"
        vals = _axis_list(where, env_grid[key])
        _no_duplicates(where, vals)
        col = f"env.{key}"
        axis_values[col] = [_plain(v) for v in vals]
        env_axes.append(key)
    if "random" in axis_values.get("env.setpoint", []) and "target_speed" in axis_values:
        raise _error(source, "grid.env.setpoint: 'random' would replace grid.target_speed")
    axes = list(axis_values)

    build = functools.partial(_build_cell, base_label=base_label, base_path=base_path,
                              base_raw=base_raw, sea_fixed=dict(sea_fixed), duration=duration)

    def cell_of(cell_id: str, combo: dict[str, Any], where: str | None = None) -> Cell:
        scen = {a: combo[a] for a in scen_axes}
        env = copy.deepcopy(env_base)
        for key in env_axes:
            _set_option(env, key, combo[f"env.{key}"])
        label = ", ".join(f"{k}={v}" for k, v in combo.items()) or "(no axes)"
        return build(where or f"{source}: cell {cell_id} ({label})", cell_id, combo, scen, env)

    # the first cell, then each other axis value with the other axes at their first value, so
    # that a bad value is named by its axis; then every combination
    width = max(4, len(str(math.prod(len(v) for v in axis_values.values()) - 1)))
    first = {a: v[0] for a, v in axis_values.items()}
    label = ", ".join(f"{k}={v}" for k, v in first.items()) or "(no axes)"
    where = f"{source}: cell c{0:0{width}d} ({label})"
    try:
        cell_of("check", first, where)
    except ConfigError as exc:
        detail = str(exc).removeprefix(f"{where}: ")
        axis = _axis_of(detail.split(":", 1)[0], axes)
        if axis is None:
            raise
        raise _error(source, f"grid.{axis}.0 = {first[axis]!r}: {detail}") from None
    for axis in axes:
        for i, v in enumerate(axis_values[axis][1:], 1):
            cell_of("check", {**first, axis: v}, f"{source}: grid.{axis}.{i} = {v!r}")
    combos = list(itertools.product(*(axis_values[a] for a in axes)))
    cells = [cell_of(f"c{i:0{width}d}", dict(zip(axes, combo, strict=True)))
             for i, combo in enumerate(combos)]

    # policies, and one env per distinct set of env options for each
    names = list(policies) if policies else data.get("policies")
    if not names:
        raise _error(source, "policies: no policy given (fsvc, pid, a shipped agent or a run "
                     "folder)")
    if not isinstance(names, list):
        raise _error(source, f"policies: expected a list, got {names!r}")
    refs, loaded = _resolve(source, names)
    notes = _check_envs(source, cells, refs, loaded, base_path, fixed_phases, axes, env_fixed)

    heat_x, heat_y, metrics = _heatmap_spec(source, data.get("heatmap"), axes, axis_values)
    config = {
        "base_scenario": {"name": base_label, "content": _plain(base_raw)},
        "duration": duration,
        "policies": [{"label": r.label, "files": r.files} for r in refs],
        "seeds": seeds,
        "fixed_phases": fixed_phases,
        "sea": _plain(sea_fixed),
        "env": _plain(env_fixed),
        "grid": {a: axis_values[a] for a in axes},
    }
    digest = hashlib.sha256(json.dumps(config, sort_keys=True, separators=(",", ":"),
                                       default=str).encode()).hexdigest()[:16]
    return Sweep(source, config, digest, axes, axis_values, cells, refs, seeds, fixed_phases,
                 duration, heat_x, heat_y, metrics, notes)


def _check_envs(source: str, cells: list[Cell], refs: list[PolicyRef],
                loaded: dict[str, _Policy], base_path: str, fixed_phases: bool,
                axes: list[str], env_fixed: dict[str, Any]) -> list[str]:
    """Build one env per policy and distinct env options: the physics-rate check, the agents'
    spaces, the reference controllers' action mode. Returns notes for the user."""
    seen: set[str] = set()
    for cell in cells:
        sig = json.dumps([cell.profile, cell.terminate, cell.env_kwargs], sort_keys=True,
                         default=str)
        if sig in seen:
            continue
        seen.add(sig)
        spec = EvalSpec(policies=[], scenarios=[base_path], seeds=[0], terminate=cell.terminate,
                        profile=cell.profile, env_kwargs=dict(cell.env_kwargs))
        for ref in refs:
            try:
                env = _make_env(loaded[ref.label], base_path, spec, fixed_phases)
            except ConfigError as exc:
                axis = _axis_of(str(exc).split(":", 1)[0], list(cell.params))
                where = f"grid.{axis} = {cell.params[axis]!r}: " if axis else "env."
                raise _error(source, f"{where}{exc}") from None
            try:
                _predictor(loaded[ref.label], env)
            except (ConfigError, ValueError) as exc:
                raise _error(source, f"policies: {ref.label} cannot run cell {cell.id} "
                             f"({cell.label}): {exc}") from None
            finally:
                env.close()
    notes = []
    swept = {a.removeprefix("env.").partition(".")[0] for a in axes if a.startswith("env.")}
    fixed = {k.partition(".")[0] for k in env_fixed}
    for ref in refs:
        for key in sorted((swept | fixed) & set(AGENT_ENV_KEYS) & set(ref.fixed_env)):
            notes.append(f"note: {ref.label} runs with its training {key}="
                         f"{ref.fixed_env[key]!r}; the sweep's env.{key} does not apply to it")
    return notes


def _heatmap_spec(source: str, raw: Any, axes: list[str],
                  values: dict[str, list[Any]]) -> tuple[str | None, str | None, list[str]]:
    raw = raw or {}
    if not isinstance(raw, dict):
        raise _error(source, f"heatmap: expected a mapping (x, y, metrics), got {raw!r}")
    for key in raw:
        if key not in ("x", "y", "metrics"):
            raise _error(source, f"heatmap.{key}: unknown key; allowed: x, y, metrics")
    multi = [a for a in axes if len(values[a]) > 1]
    x, y = raw.get("x"), raw.get("y")
    if x is None and y is None:  # default: first swept axis up, last one across
        y = multi[0] if len(multi) > 1 else None
        x = multi[-1] if multi else None
    elif x is None:
        x = next((a for a in reversed(multi) if a != y), None)
        if x is None:
            raise _error(source, "heatmap.x: needed (no other axis has several values)")
    elif y is None:
        y = next((a for a in multi if a != x), None)
    for key, v in (("x", x), ("y", y)):
        if v is not None and v not in axes:
            raise _error(source, f"heatmap.{key}: {v!r} is not a grid axis; allowed: "
                         f"{', '.join(axes) or '(none)'}")
    if x is not None and x == y:
        raise _error(source, f"heatmap: x and y are both {x!r}")
    metrics = raw.get("metrics", list(_DEFAULT_HEATMAP_METRICS))
    allowed = [c for c in EPISODE_COLUMNS if c not in _NON_METRICS] + list(_RATES)
    if not isinstance(metrics, list):
        raise _error(source, f"heatmap.metrics: expected a list, got {metrics!r}")
    for i, m in enumerate(metrics):
        if m not in allowed:
            raise _error(source, f"heatmap.metrics.{i}: unknown metric {m!r}; allowed: "
                         f"{', '.join(allowed)}")
    return x, y, list(metrics)


# ------------------------------------------------------------------------------------------
# the worker side

@dataclass(frozen=True)
class _Task:
    key: str
    cell_id: str
    scenario_path: str  # DIR/cells/<cell>.yaml
    scenario_text: str  # its content, for a process that cannot read that file
    policy_label: str
    policy_ref: str
    policy_files: str | None
    seeds: tuple[int, ...]
    fixed_phases: bool
    terminate: bool
    profile: str
    env_kwargs: dict[str, Any]
    marker_dir: str | None  # where the worker says which task it runs (local pool only)


_POLICIES: dict[str, _Policy] = {}


def _init_worker(parent: int) -> None:
    """Pool workers: ignore Ctrl-C (the main process stops them), one thread for torch, and
    exit when the main process is gone (a ``kill -9`` of it must not leave them waiting)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(var, "1")

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, daemon=True, name="sweep-parent-watch").start()


def _policy(ref: str, files: str | None, label: str) -> _Policy:
    """A policy, loaded once per process (an agent whose files changed is loaded again)."""
    key = f"{ref}@{files}"
    if key not in _POLICIES:
        (_POLICIES[key],) = _resolve_policies([ref])
    pol = _POLICIES[key]
    if pol.agent is not None:
        import torch

        torch.set_num_threads(1)  # the same arithmetic whatever the number of workers
    return dataclasses.replace(pol, name=label)


def _scenario_file(task: _Task) -> str:
    """The cell's scenario file: the sweep folder's copy, or (on a Ray node that does not see
    that folder) one written under the temporary directory, named by its content."""
    try:
        if Path(task.scenario_path).read_text() == task.scenario_text:
            return task.scenario_path
    except OSError:
        pass
    folder = Path(tempfile.gettempdir()) / f"uavbuoy-sweep-cells-{os.getuid()}"
    folder.mkdir(exist_ok=True)
    path = folder / f"{hashlib.sha256(task.scenario_text.encode()).hexdigest()[:20]}.yaml"
    if not path.is_file():
        write_text_atomic(path, task.scenario_text)
    return str(path)


def _one_line(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:500]


def _run_task(task: _Task) -> dict[str, Any]:
    """Run one unit (every seed) and return its journal entry's rows; any failure becomes an
    ``error`` row, never an exception."""
    if task.marker_dir:
        with contextlib.suppress(OSError):
            Path(task.marker_dir, task.key).write_text(str(os.getpid()))
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    tracebacks: list[str] = []

    def failed(seed: int, exc: BaseException) -> dict[str, Any]:
        tracebacks.append(traceback.format_exc())
        return {"policy": task.policy_label, "scenario": task.cell_id, "seed": seed,
                "error": _one_line(exc)}

    env = None
    try:
        path = _scenario_file(task)
        pol = _policy(task.policy_ref, task.policy_files, task.policy_label)
        spec = EvalSpec(policies=[task.policy_label], scenarios=[path], seeds=list(task.seeds),
                        fixed_phases=task.fixed_phases, terminate=task.terminate,
                        profile=task.profile, env_kwargs=dict(task.env_kwargs))
        env = _make_env(pol, path, spec, task.fixed_phases)
        predictor = _predictor(pol, env)
    except Exception as exc:
        rows = [failed(s, exc) for s in task.seeds]
    else:
        for seed in task.seeds:
            try:
                row, _ = _episode(env, predictor, seed, record=False)
                rows.append({"policy": task.policy_label, "scenario": task.cell_id, **row,
                             "error": ""})
            except Exception as exc:
                rows.append(failed(seed, exc))
    finally:
        if env is not None:
            with contextlib.suppress(Exception):
                env.close()
    return {"key": task.key, "rows": _plain(rows), "traceback": tracebacks[0] if tracebacks
            else None, "elapsed_s": time.perf_counter() - t0, "pid": os.getpid()}


def _failed_entry(task: _Task, why: str) -> dict[str, Any]:
    rows = [{"policy": task.policy_label, "scenario": task.cell_id, "seed": s, "error": why}
            for s in task.seeds]
    return {"key": task.key, "rows": rows, "traceback": None, "elapsed_s": None, "pid": None}


# ------------------------------------------------------------------------------------------
# backends

class _Progress:
    """tqdm when installed, else a counter on stderr (at most every 2 s)."""

    def __init__(self, total: int, done: int, enabled: bool) -> None:
        self.total, self.n, self.enabled = total, done, enabled
        self.t0, self.start, self.last = time.monotonic(), done, 0.0
        self.bar = None
        if enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                pass
            else:
                self.bar = tqdm(total=total, initial=done, unit="unit", desc="sweep",
                                file=sys.stderr, dynamic_ncols=True)

    def update(self) -> None:
        self.n += 1
        if self.bar is not None:
            self.bar.update(1)
        elif self.enabled and (time.monotonic() - self.last > 2.0 or self.n == self.total):
            self.last = time.monotonic()
            spent = self.last - self.t0
            rate = (self.n - self.start) / spent if spent > 0 else 0.0
            eta = (self.total - self.n) / rate if rate > 0 else float("nan")
            print(f"sweep: {self.n}/{self.total} units ({self.n / self.total:.0%}), "
                  f"{spent:.0f} s elapsed, ETA {eta:.0f} s", file=sys.stderr)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _run_inline(tasks: list[_Task], done: Callable[[_Task, dict[str, Any]], None]) -> None:
    for t in tasks:
        done(t, _run_task(t))


def _run_pool(tasks: list[_Task], workers: int, done: Callable[[_Task, dict[str, Any]], None],
              start_method: str, marker_dir: Path) -> None:
    """A process pool; after a worker dies, the units it may have been running (those with a
    marker) run alone, so that only a unit that kills its worker again is recorded as failed."""
    ctx = multiprocessing.get_context(start_method)
    remaining = list(tasks)
    fruitless = 0

    def pool(n: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_init_worker,
                                   initargs=(os.getpid(),))

    while remaining:
        broken = False
        ex = pool(min(workers, len(remaining)))
        try:
            futures = {ex.submit(_run_task, t): t for t in remaining}
            pending = set(futures)
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in finished:
                    t = futures[fut]
                    try:
                        entry = fut.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    except Exception as exc:  # e.g. a task that cannot be sent
                        entry = _failed_entry(t, _one_line(exc))
                    done(t, entry)
                    remaining.remove(t)
        except BaseException:
            _stop_pool(ex)
            raise
        ex.shutdown(wait=True)
        if not broken:
            break
        suspects = [t for t in remaining if (marker_dir / t.key).exists()]
        fruitless = 0 if suspects else fruitless + 1
        if fruitless >= 3:
            raise RuntimeError("sweep: worker processes keep dying before starting a unit")
        for t in suspects:
            alone = pool(1)
            try:
                entry = alone.submit(_run_task, t).result()
            except BrokenProcessPool:
                entry = _failed_entry(t, "WorkerDied: the worker process died while running "
                                      "this unit (twice: killed or crashed)")
            except BaseException:
                _stop_pool(alone)
                raise
            alone.shutdown(wait=True)
            done(t, entry)
            remaining.remove(t)


def _stop_pool(ex: ProcessPoolExecutor) -> None:
    """Cancel what is queued and end the workers now (their current units are lost, and rerun
    on resume)."""
    processes = list(getattr(ex, "_processes", {}).values())  # no public handle on them
    ex.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        with contextlib.suppress(Exception):
            p.terminate()
    for p in processes:
        with contextlib.suppress(Exception):
            p.join(5)


def _run_ray(tasks: list[_Task], workers: int, address: str | None,
             done: Callable[[_Task, dict[str, Any]], None]) -> None:
    """Ray tasks (one CPU each) on a local instance (``num_cpus=workers``) or a cluster."""
    import logging

    import ray

    started = False
    if not ray.is_initialized():
        opts: dict[str, Any] = {"address": address} if address else {"num_cpus": workers}
        ray.init(**opts, include_dashboard=False, logging_level=logging.WARNING,
                 log_to_driver=False)
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=1)(_run_task)
        refs = {remote.remote(t): t for t in tasks}
        pending = list(refs)
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for r in ready:
                    t = refs[r]
                    try:
                        entry = ray.get(r)
                    except ray.exceptions.RayError as exc:
                        entry = _failed_entry(t, _one_line(exc))
                    done(t, entry)
        except BaseException:
            for r in pending:
                with contextlib.suppress(Exception):
                    ray.cancel(r, force=True)
            raise
    finally:
        if started:
            ray.shutdown()


# ------------------------------------------------------------------------------------------
# the folder, the journal, the outputs

@dataclass
class SweepResult:
    """What a finished sweep wrote."""

    out: Path
    rows: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    failed_units: int
    ran_units: int
    skipped_units: int
    files: list[Path]


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    import fcntl

    fh = (out / ".lock").open("w")
    try:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise ConfigError(f"{out}: another sweep is running on this folder") from None
        yield
    finally:
        fh.close()


def _check_folder(out: Path, sweep: Sweep) -> dict[str, Any] | None:
    """The folder's sweep.json if it belongs to this sweep; refuses any other folder."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder")
    meta_path = out / SWEEP_FILE
    if meta_path.is_file():
        try:
            meta = json.loads(meta_path.read_text())
        except (OSError, ValueError) as exc:
            raise ConfigError(f"--out {out}: unreadable {SWEEP_FILE} ({exc})") from None
        if meta.get("config_hash") != sweep.config_hash:
            old = meta.get("config", {})
            changed = sorted(k for k in set(old) | set(sweep.config)
                             if old.get(k) != sweep.config.get(k))
            raise ConfigError(
                f"--out {out}: made by a different sweep config ({meta.get('source')}, hash "
                f"{meta.get('config_hash')}; this one {sweep.source} has hash "
                f"{sweep.config_hash}; differs in: {', '.join(changed) or '?'}); use another "
                f"--out, or delete {out} to start over")
        return meta
    if out.is_dir() and any(out.iterdir()):
        raise ConfigError(f"--out {out}: exists, is not empty and holds no {SWEEP_FILE}: not a "
                          "sweep folder; give a new or empty folder")
    return None


def _read_journal(folder: Path, config_hash: str) -> dict[str, dict[str, Any]]:
    entries = {}
    for p in sorted(folder.glob("*.json")):
        try:
            entry = json.loads(p.read_text())
        except (OSError, ValueError):
            print(f"uavbuoy sweep: warning: unreadable journal file {p}; rerunning its unit",
                  file=sys.stderr)
            continue
        if entry.get("config_hash") == config_hash and entry.get("key") == p.stem:
            entries[p.stem] = entry
    return entries


def _write_json(path: Path, obj: Any) -> None:
    """Atomically, and on disk before it replaces anything."""
    write_text_atomic(path, json.dumps(obj, indent=1, sort_keys=True, default=str), durable=True)


def _provenance() -> dict[str, Any]:
    from agents.artifacts import provenance

    prov = provenance()
    commit = prov.get("git_commit")
    if commit and prov.get("git_dirty"):
        commit += "-dirty"
    return {"uavbuoy_gym_version": uavbuoy_gym.__version__, "git_commit": commit or "",
            "provenance": prov}


def run_sweep(sweep: Sweep, out: str | Path, *, workers: int | None = None,
              backend: str = "local", address: str | None = None, progress: bool = True,
              plots: bool = True, retry_failed: bool = False,
              start_method: str = "spawn") -> SweepResult:
    """Run the units not yet journaled in ``out`` and write the outputs from the journal.

    Args:
        sweep: from :func:`load_sweep`.
        out: the sweep folder (created; resumed if it holds this sweep's journal).
        workers: parallel units (default ``os.cpu_count()``); 1 runs them in this process.
        backend: ``"local"`` (process pool) or ``"ray"``.
        address: Ray cluster address (``auto``, ``HOST:PORT``); default a local instance.
        progress: progress bar on stderr.
        plots: write the heatmaps.
        retry_failed: rerun journaled units that have an error row.
        start_method: multiprocessing start method of the pool (``spawn``: torch and threads
            in this process cannot leak into the workers).

    Raises:
        ConfigError: ``out`` belongs to another sweep, or is not a sweep folder.
    """
    out = Path(out)
    workers = workers or os.cpu_count() or 1
    if backend not in ("local", "ray"):
        raise ConfigError(f"--backend: unknown backend {backend!r}; allowed: local, ray")
    meta = _check_folder(out, sweep)
    out.mkdir(parents=True, exist_ok=True)
    with _locked(out):
        prov = _provenance()
        if meta is None:
            _write_json(out / SWEEP_FILE, {
                "config_hash": sweep.config_hash, "source": sweep.source,
                "config": sweep.config, "axes": sweep.axes,
                "cells": {c.id: c.params for c in sweep.cells},
                "policies": {p.label: p.slug for p in sweep.policies},
                "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), **prov,
            })
        elif meta.get("git_commit") != prov["git_commit"]:
            print(f"uavbuoy sweep: note: resuming a sweep started at commit "
                  f"{meta.get('git_commit')!r}, now {prov['git_commit']!r}", file=sys.stderr)
        cells_dir = out / "cells"
        journal = out / "journal"
        markers = journal / ".running"
        for d in (cells_dir, journal, markers):
            d.mkdir(exist_ok=True)
        for c in sweep.cells:
            path = cells_dir / f"{c.id}.yaml"
            text = c.scenario_yaml()
            if not path.is_file() or path.read_text() != text:
                write_text_atomic(path, text)
        for stale in markers.iterdir():
            stale.unlink(missing_ok=True)
        for stale in journal.glob("*.tmp"):
            stale.unlink(missing_ok=True)

        entries = _read_journal(journal, sweep.config_hash)
        units = sweep.units()

        def needs_run(u: Unit) -> bool:
            e = entries.get(u.key)
            return e is None or (retry_failed and any(r.get("error") for r in e["rows"]))

        todo = [u for u in units if needs_run(u)]
        for note in sweep.notes:
            print(note, file=sys.stderr)
        where = (f"{workers} local worker{'s' * (workers > 1)}" if backend == "local"
                 else f"Ray ({address or f'local instance, {workers} CPUs'})")
        if progress:
            print(f"sweep {sweep.source}: {len(sweep.cells)} cells x {len(sweep.policies)} "
                  f"policies = {len(units)} units ({sweep.n_episodes} episodes of "
                  f"{sweep.duration:g} s); {len(units) - len(todo)} journaled, {len(todo)} to "
                  f"run on {where}", file=sys.stderr)
        tasks = [_Task(u.key, u.cell.id, str((cells_dir / f"{u.cell.id}.yaml").resolve()),
                       u.cell.scenario_yaml(), u.policy.label, u.policy.ref,
                       u.policy.files, tuple(sweep.seeds), sweep.fixed_phases, u.cell.terminate,
                       u.cell.profile, u.cell.env_kwargs,
                       str(markers) if backend == "local" else None) for u in todo]
        bar = _Progress(len(units), len(units) - len(todo), progress)

        def done(task: _Task, entry: dict[str, Any]) -> None:
            entry = {**entry, "config_hash": sweep.config_hash,
                     "uavbuoy_gym_version": prov["uavbuoy_gym_version"],
                     "git_commit": prov["git_commit"]}
            _write_json(journal / f"{task.key}.json", entry)
            (markers / task.key).unlink(missing_ok=True)
            entries[task.key] = entry
            bar.update()

        try:
            if not tasks:
                pass
            elif backend == "ray":
                _run_ray(tasks, workers, address, done)
            elif workers == 1 or len(tasks) == 1:
                _run_inline(tasks, done)
            else:
                _run_pool(tasks, workers, done, start_method, markers)
        finally:
            bar.close()
        rows = _episode_rows(sweep, entries)
        summary = _summary(sweep, rows)
        files = _write_outputs(out, sweep, rows, summary, plots)
    failed = sum(any(r.get("error") for r in entries[u.key]["rows"]) for u in units)
    return SweepResult(out, rows, summary, failed, len(todo), len(units) - len(todo), files)


def _episode_rows(sweep: Sweep, entries: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for u in sweep.units():
        e = entries[u.key]
        for r in e["rows"]:
            rows.append({**r, **u.cell.params, "error": r.get("error", ""), "cell": u.cell.id,
                         "config_hash": sweep.config_hash,
                         "uavbuoy_gym_version": e.get("uavbuoy_gym_version", ""),
                         "git_commit": e.get("git_commit", "")})
    return rows


def episode_columns(sweep: Sweep) -> list[str]:
    """The columns of episodes.csv."""
    return [*EPISODE_COLUMNS, *sweep.axes, *PROVENANCE_COLUMNS]


def _summary(sweep: Sweep, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    by: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        by.setdefault((r["cell"], r["policy"]), []).append(r)
    out = []
    for u in sweep.units():
        sel = by.get((u.cell.id, u.policy.label), [])
        ok = [r for r in sel if not r.get("error")]
        agg: dict[str, Any] = {"cell": u.cell.id, **u.cell.params, "policy": u.policy.label,
                               "episodes": len(ok), "errors": len(sel) - len(ok)}
        if ok:
            s = summarize(ok)[0]
            agg.update({k: v for k, v in s.items() if k not in ("policy", "scenario",
                                                                "episodes")})
            agg["violation_rate"] = float(np.mean([r["n_violations"] > 0 for r in ok]))
        out.append(agg)
    return out


def _columns(rows: list[dict[str, Any]]) -> list[str]:
    cols: dict[str, None] = {}
    for r in rows:
        cols.update(dict.fromkeys(r))
    return list(cols)


def _grid_values(sweep: Sweep, rows: list[dict[str, Any]], policy: str,
                 metric: str) -> tuple[list[Any], list[Any], np.ndarray]:
    """(y values, x values, the metric's mean over seeds and other axes)."""
    xs = sweep.axis_values[sweep.heatmap_x] if sweep.heatmap_x else [None]
    ys = sweep.axis_values[sweep.heatmap_y] if sweep.heatmap_y else [None]
    grid = np.full((len(ys), len(xs)), np.nan)
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            sel = [r for r in rows if r["policy"] == policy and not r.get("error")
                   and (sweep.heatmap_x is None or r[sweep.heatmap_x] == x)
                   and (sweep.heatmap_y is None or r[sweep.heatmap_y] == y)]
            if not sel:
                continue
            if metric == "violation_rate":
                v = [r["n_violations"] > 0 for r in sel]
            elif metric == "success_rate":
                v = [bool(r["success"]) for r in sel]
            else:
                v = [r[metric] for r in sel]
            grid[i, j] = float(np.mean(np.asarray(v, dtype=float)))
    return ys, xs, grid


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.3g}"
    return "" if v is None else str(v)


def _markdown(sweep: Sweep, summary: list[dict[str, Any]], rows: list[dict[str, Any]]) -> str:
    lines = [f"# Sweep `{sweep.source}`", "",
             f"Config hash `{sweep.config_hash}`; {len(sweep.cells)} cells x "
             f"{len(sweep.policies)} policies, seeds {sweep.seeds}, {sweep.duration:g} s "
             f"episodes.", ""]
    head = ["cell", *sweep.axes, "policy", "episodes", "errors", "mean abs e_V (cm/s)",
            "mean abs e_z (cm)", "energy (kJ)", "violation rate", "success", "ends"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for a in summary:
        if a["episodes"]:
            metrics = [f"{a['mean_abs_eV_cm_s_mean']:.2f} +- {a['mean_abs_eV_cm_s_std']:.2f}",
                       f"{a['mean_abs_ez_cm_mean']:.2f} +- {a['mean_abs_ez_cm_std']:.2f}",
                       f"{a['energy_kJ_mean']:.3f}", f"{a['violation_rate']:.0%}",
                       f"{a['success_rate']:.0%}", a["termination_reasons"]]
        else:
            metrics = [""] * 6
        cells = [a["cell"], *(_fmt(a[k]) for k in sweep.axes), a["policy"], str(a["episodes"]),
                 str(a["errors"]), *metrics]
        lines.append("| " + " | ".join(cells) + " |")
    if sweep.heatmap_x is not None:
        for metric in sweep.heatmap_metrics:
            for pol in sweep.policies:
                ys, xs, grid = _grid_values(sweep, rows, pol.label, metric)
                lines += ["", f"## {metric}, {pol.label}", "",
                          f"| {sweep.heatmap_y or ''} \\ {sweep.heatmap_x} | "
                          + " | ".join(_fmt(x) for x in xs) + " |",
                          "|" + "---|" * (len(xs) + 1)]
                for y, row in zip(ys, grid, strict=True):
                    lines.append(f"| {_fmt(y)} | " + " | ".join(_fmt(v) for v in row) + " |")
    return "\n".join(lines) + "\n"


def _heatmaps(sweep: Sweep, rows: list[dict[str, Any]], out: Path) -> list[Path]:
    import matplotlib.pyplot as plt

    from agents.figures import save_figure  # selects the Agg backend

    paths = []
    others = [a for a in sweep.axes if a not in (sweep.heatmap_x, sweep.heatmap_y)
              and len(sweep.axis_values[a]) > 1]
    for metric in sweep.heatmap_metrics:
        grids = {p.label: _grid_values(sweep, rows, p.label, metric) for p in sweep.policies}
        finite = np.concatenate([g[2][np.isfinite(g[2])] for g in grids.values()])
        if metric in _RATES:
            lo, hi = 0.0, 1.0
        else:
            lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        for pol in sweep.policies:
            ys, xs, grid = grids[pol.label]
            fig, ax = plt.subplots(figsize=(1.1 * len(xs) + 2.5, 0.6 * len(ys) + 1.8))
            im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", vmin=lo,
                           vmax=hi if hi > lo else lo + 1e-9)
            for i in range(len(ys)):
                for j in range(len(xs)):
                    v = grid[i, j]
                    ax.text(j, i, "err" if math.isnan(v) else f"{v:.3g}", ha="center",
                            va="center", fontsize=8,
                            color="white" if math.isnan(v) or v < lo + 0.5 * (hi - lo)
                            else "black")
            ax.set_xticks(range(len(xs)), [_fmt(x) for x in xs])
            ax.set_yticks(range(len(ys)), [_fmt(y) for y in ys])
            ax.set_xlabel(_LABELS.get(sweep.heatmap_x or "", sweep.heatmap_x or ""))
            ax.set_ylabel(_LABELS.get(sweep.heatmap_y or "", sweep.heatmap_y or ""))
            title = f"{pol.label}: {_LABELS.get(metric, metric)}"
            if others:
                title += f" (mean over {', '.join(others)})"
            ax.set_title(title, fontsize=9)
            fig.colorbar(im, ax=ax)
            paths.append(save_figure(fig, out / f"heatmap_{metric}_{pol.slug}.png", dpi=90))
    return paths


def _write_outputs(out: Path, sweep: Sweep, rows: list[dict[str, Any]],
                   summary: list[dict[str, Any]], plots: bool) -> list[Path]:
    files = [out / "episodes.csv", out / "summary.csv", out / "summary.md"]
    write_text_atomic(files[0], _csv_text(rows, episode_columns(sweep)))
    write_text_atomic(files[1], _csv_text(summary, _columns(summary)))
    write_text_atomic(files[2], _markdown(sweep, summary, rows))
    if plots and sweep.heatmap_x is not None:
        files += _heatmaps(sweep, rows, out)
    return files


# ------------------------------------------------------------------------------------------
# command line

def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {n}")
    return n


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``uavbuoy sweep``."""
    parser.add_argument("config", help="sweep YAML file, e.g. configs/sweeps/sea_states.yaml")
    parser.add_argument("--out", required=True, help="output folder (rerun to resume)")
    parser.add_argument("--workers", type=_positive_int, default=None,
                        help="parallel units (default: all cores; 1: in this process)")
    parser.add_argument("--backend", choices=("local", "ray"), default="local",
                        help="local process pool (default) or Ray")
    parser.add_argument("--address", default=None,
                        help="Ray cluster: auto or HOST:PORT (default: a local Ray instance)")
    parser.add_argument("--policy", action="append", default=[],
                        help="replace the config's policies (repeatable)")
    parser.add_argument("--retry-failed", action="store_true",
                        help="rerun journaled units that recorded an error")
    parser.add_argument("--dry-run", action="store_true",
                        help="validate and list the grid; run and write nothing")
    parser.add_argument("--no-plots", action="store_true", help="skip the heatmaps")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def sweep_from_args(args: argparse.Namespace) -> int:
    """``uavbuoy sweep``; returns the exit status (1 when some unit recorded an error, 130 when
    interrupted). A bad config raises :class:`ConfigError` before anything is written."""
    if args.address and args.backend != "ray":
        raise ConfigError("--address: only with --backend ray")
    if args.backend == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise ConfigError("--backend ray: ray is not installed (pip install "
                              "'ray[default]')") from None
    sweep = load_sweep(args.config, policies=args.policy or None)
    if args.dry_run:
        print(f"{sweep.source}: {len(sweep.cells)} cells x {len(sweep.policies)} policies x "
              f"{len(sweep.seeds)} seeds = {sweep.n_episodes} episodes of {sweep.duration:g} s; "
              f"config hash {sweep.config_hash}")
        for c in sweep.cells:
            print(f"  {c.id}: {c.label}")
        for note in sweep.notes:
            print(note)
        return 0
    try:
        res = run_sweep(sweep, args.out, workers=args.workers, backend=args.backend,
                        address=args.address, progress=not args.no_progress,
                        plots=not args.no_plots, retry_failed=args.retry_failed)
    except KeyboardInterrupt:
        n = len(list((Path(args.out) / "journal").glob("*.json")))
        print(f"\nuavbuoy sweep: interrupted; {n} of {len(sweep.units())} units are journaled "
              f"in {args.out}; rerun the same command to resume", file=sys.stderr)
        return 130
    n_err = sum(bool(r.get("error")) for r in res.rows)
    print(f"wrote {res.out}: episodes.csv ({len(res.rows)} rows), summary.csv, summary.md"
          f"{f', {len(res.files) - 3} heatmaps' if len(res.files) > 3 else ''}; ran "
          f"{res.ran_units} units, {res.skipped_units} were journaled")
    if res.failed_units:
        print(f"uavbuoy sweep: {res.failed_units} units recorded errors ({n_err} episodes); see "
              f"the error column of episodes.csv", file=sys.stderr)
        return 1
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m agents.sweep`` (what ``uavbuoy sweep`` runs)."""
    parser = argparse.ArgumentParser(prog="uavbuoy sweep", description=__doc__.splitlines()[0])
    add_sweep_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return sweep_from_args(args)
    except ConfigError as exc:
        print(f"uavbuoy: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    from agents.sweep import main as _main  # the module's own functions, not __main__'s copies

    sys.exit(_main())
