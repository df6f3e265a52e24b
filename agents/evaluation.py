"""``uavbuoy evaluate``: policies head to head on the same scenarios, seeds and sea draws.

A policy is ``fsvc``, ``pid`` or a trained agent (a shipped name in ``agents/pretrained`` or a
run folder). Every policy runs every scenario on the same seeds; a seed fixes the wave phases
and the setpoint draw, so all policies meet the same seas. Results:

* ``episodes.csv`` -- one row per policy x scenario x seed, with at least ``policy, scenario,
  seed, mean_abs_eV_cm_s, mean_abs_ez_cm, energy_kJ, n_violations, termination_reason``;
* ``summary.csv`` / ``summary.json`` / ``summary.md`` -- per policy x scenario: mean, std,
  worst case and CVaR (mean of the worst 10 %) of the errors, success and violation rates;
* ``timeseries_<scenario>.png`` (the first seed, like the paper's Fig. 3) and
  ``bars_<metric>.png`` (mean +- std across seeds).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import uavbuoy_gym
from agents.artifacts import (
    AgentError,
    LoadedAgent,
    check_compatible,
    load_agent,
    resolve_agent,
)
from agents.files import write_text_atomic
from agents.policies import FSVCPolicy, PIDPolicy
from uavbuoy_gym.energy import ThrustProportionalPower
from uavbuoy_gym.envs.config import make_config, resolve_scenario
from uavbuoy_gym.feasibility import feasible_speed_range
from uavbuoy_gym.scenario import ConfigError, read_yaml

__all__ = ["EPISODE_COLUMNS", "EvalSpec", "evaluate", "run"]

REFERENCE_POLICIES = {"fsvc": FSVCPolicy, "pid": PIDPolicy}
#: env options an agent brings from its training (they shape its observation and action)
AGENT_ENV_KEYS = ("action_mode", "residual_reference", "residual_thrust_range",
                  "residual_pitch_range", "thrust_range", "pitch_range", "torque_range",
                  "preview_horizons", "observation_clip", "observe_cable", "control_frequency",
                  "tension_guard")
EPISODE_COLUMNS = (
    "policy", "scenario", "seed", "phases", "mean_abs_eV_cm_s", "mean_abs_ez_cm", "energy_kJ",
    "min_tension_N", "min_immersion", "n_violations", "n_slack_cable", "n_buoy_hanging",
    "n_fly_over", "n_uav_water_contact", "n_guard_steps", "termination_reason", "success",
    "return",
    "duration_s", "feasible", "v_min", "v_max",
)
NO_TERMINATION = {"terminate_on_slack": False, "terminate_on_hanging": False,
                  "terminate_on_fly_over": False, "terminate_on_uav_water": False}


@dataclass
class EvalSpec:
    """What to evaluate.

    A scenario is a name or YAML path, optionally suffixed ``:fixed`` to keep its own wave
    phases (one episode, whatever the seeds) instead of drawing them from each seed.
    """

    policies: list[str]
    scenarios: list[str]
    seeds: list[int]
    fixed_phases: bool = False  # use every scenario's own phases instead of drawing them
    terminate: bool = True  # constraints end episodes (else they are only counted)
    profile: str = "default"
    env_kwargs: dict[str, Any] = field(default_factory=dict)  # for every policy

    def cases(self) -> list[tuple[str, str, bool, list[int]]]:
        """(label, scenario, fixed phases, seeds) of every scenario entry."""
        out = []
        for entry in self.scenarios:
            name, _, mode = entry.partition(":")
            if mode not in ("", "fixed", "random"):
                raise ConfigError(f"scenario {entry!r}: unknown suffix {mode!r}; allowed: "
                                  ":fixed, :random")
            fixed = mode == "fixed" or (self.fixed_phases and mode != "random")
            label = Path(name).stem + (" (fixed phases)" if fixed and not self.fixed_phases
                                       else "")
            out.append((label, name, fixed, [self.seeds[0]] if fixed else list(self.seeds)))
        return out


@dataclass
class _Policy:
    name: str
    env_kwargs: dict[str, Any]
    agent: LoadedAgent | None = None


def _resolve_policies(names: Sequence[str]) -> list[_Policy]:
    """Check every policy before any work; agents' folders must load."""
    out = []
    seen = set()
    for name in names:
        if name in seen:
            raise ConfigError(f"policy {name!r} given twice")
        seen.add(name)
        if name in REFERENCE_POLICIES:
            out.append(_Policy(name, {}))
            continue
        try:
            folder = resolve_agent(name)
            agent = load_agent(str(folder))
        except AgentError as exc:
            raise ConfigError(str(exc)) from None
        kw = {k: v for k, v in agent.env_kwargs.items() if k in AGENT_ENV_KEYS}
        label = folder.name if folder.parent.name == "pretrained" else name
        out.append(_Policy(label, kw, agent))
    return out


def _make_env(policy: _Policy, scenario: str, spec: EvalSpec, fixed: bool) -> gym.Env:
    kwargs: dict[str, Any] = {**spec.env_kwargs, **policy.env_kwargs}
    kwargs.update(scenario=scenario, profile=spec.profile, random_phases=not fixed)
    if not spec.terminate:
        kwargs["termination"] = {**kwargs.get("termination", {}), **NO_TERMINATION}
    return gym.make(uavbuoy_gym.ENV_ID, max_episode_steps=-1, **kwargs)


def _predictor(policy: _Policy, env: gym.Env) -> Any:
    """The predictor of ``policy`` in ``env``: the agent (checked against the env's spaces) or
    a fresh reference controller for the env."""
    if policy.agent is not None:
        try:
            check_compatible(policy.agent.meta, env, policy.agent.folder)
        except AgentError as exc:
            raise ConfigError(str(exc)) from None
        return policy.agent
    return REFERENCE_POLICIES[policy.name].for_env(env)


def _episode(env: gym.Env, policy: Any, seed: int, record: bool) -> tuple[dict[str, Any],
                                                                         dict[str, np.ndarray]]:
    obs, info = env.reset(seed=seed)
    phases = info["sea_phases"]
    v_min, v_max = feasible_speed_range(env.unwrapped.scenario,
                                        env.unwrapped.config.termination.tension_floor)
    # the setpoint's targets must lie in the sea state's feasible range (flagged, not enforced)
    feasible = all(v_min <= v <= v_max for v in info["setpoint_speeds"])
    state = None
    start = np.ones(1, dtype=bool)
    total = 0.0
    series: dict[str, list[float]] = {k: [] for k in ("t", "V", "V_bar", "z_u", "tension",
                                                       "immersion", "u1")} if record else {}
    while True:
        if record:
            for k in series:
                series[k].append(info[k])
        action, state = policy.predict(obs[None, :], state=state, episode_start=start,
                                       deterministic=True)
        start[:] = False
        obs, reward, term, trunc, info = env.step(np.asarray(action)[0])
        total += reward
        if term or trunc:
            break
    if record:
        for k in series:
            series[k].append(info[k])
    n_viol = sum(int(info[k]) for k in ("n_slack_cable", "n_buoy_hanging", "n_fly_over",
                                        "n_uav_water_contact"))
    row = {
        "seed": seed,
        "phases": " ".join(f"{p:.6f}" for p in phases),
        "mean_abs_eV_cm_s": info["mean_abs_eV_cm_s"],
        "mean_abs_ez_cm": info["mean_abs_ez_cm"],
        "energy_kJ": ThrustProportionalPower().watts_per_newton * info["thrust_impulse_Ns"] / 1e3,
        "min_tension_N": info["min_tension"],
        "min_immersion": info["min_immersion"],
        "n_violations": n_viol,
        "n_slack_cable": int(info["n_slack_cable"]),
        "n_buoy_hanging": int(info["n_buoy_hanging"]),
        "n_fly_over": int(info["n_fly_over"]),
        "n_uav_water_contact": int(info["n_uav_water_contact"]),
        "n_guard_steps": int(info["n_guard_steps"]),  # steps the tension guard changed
        "termination_reason": info["termination_reason"] or ("time_limit" if trunc else ""),
        "success": bool(info.get("is_success", False)),
        "return": total,
        "duration_s": info["t"],
        "feasible": feasible,
        "v_min": v_min,
        "v_max": v_max,
    }
    return row, {k: np.asarray(v) for k, v in series.items()}


def evaluate(spec: EvalSpec, progress: bool = False) -> tuple[list[dict[str, Any]],
                                                             dict[tuple[str, str], Any]]:
    """Run every policy x scenario x seed; returns the episode rows and, per policy and
    scenario, the time series of the first seed."""
    policies = _resolve_policies(spec.policies)
    cases = spec.cases()
    for _, sc, _, _ in cases:  # fail on a bad scenario before any episode
        resolve_scenario(make_config(scenario=sc, profile=spec.profile))
    rows, series = [], {}
    for pol in policies:
        for sc_name, sc, fixed, seeds in cases:
            env = _make_env(pol, sc, spec, fixed)
            predictor = _predictor(pol, env)
            for i, seed in enumerate(seeds):
                row, ts = _episode(env, predictor, seed, record=(i == 0))
                rows.append({"policy": pol.name, "scenario": sc_name, **row})
                if i == 0:
                    series[(pol.name, sc_name)] = ts
                if progress:
                    print(f"  {pol.name:>12s} {sc_name:>14s} seed {seed:3d}: "
                          f"|e_V| {row['mean_abs_eV_cm_s']:6.2f} cm/s, "
                          f"violations {row['n_violations']}", file=sys.stderr)
            env.close()
    return rows, series


def _cvar(values: np.ndarray, frac: float = 0.1) -> float:
    k = max(1, math.ceil(frac * len(values)))
    return float(np.mean(np.sort(values)[-k:]))


def summarize(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per policy x scenario aggregates."""
    out = []
    keys = sorted({(r["policy"], r["scenario"]) for r in rows},
                  key=lambda k: ([r["policy"] for r in rows].index(k[0]), k[1]))
    for pol, sc in keys:
        sel = [r for r in rows if r["policy"] == pol and r["scenario"] == sc]
        agg: dict[str, Any] = {"policy": pol, "scenario": sc, "episodes": len(sel)}
        for m in ("mean_abs_eV_cm_s", "mean_abs_ez_cm", "energy_kJ", "return"):
            v = np.array([r[m] for r in sel], dtype=float)
            agg[f"{m}_mean"] = float(v.mean())
            agg[f"{m}_std"] = float(v.std())
            if m.startswith("mean_abs"):
                agg[f"{m}_worst"] = float(v.max())
                agg[f"{m}_cvar10"] = _cvar(v)
        agg["min_tension_N"] = float(min(r["min_tension_N"] for r in sel))
        agg["min_immersion"] = float(min(r["min_immersion"] for r in sel))
        agg["violation_steps"] = int(sum(r["n_violations"] for r in sel))
        agg["episodes_with_violation"] = int(sum(r["n_violations"] > 0 for r in sel))
        agg["success_rate"] = float(np.mean([r["success"] for r in sel]))
        reasons: dict[str, int] = {}
        for r in sel:
            reasons[r["termination_reason"]] = reasons.get(r["termination_reason"], 0) + 1
        agg["termination_reasons"] = ", ".join(f"{k}: {v}" for k, v in sorted(reasons.items()))
        out.append(agg)
    return out


def markdown_table(summary: list[dict[str, Any]]) -> str:
    """The summary as a Markdown table."""
    head = ("| scenario | policy | episodes | mean abs e_V (cm/s) | worst / CVaR10 | "
            "mean abs e_z (cm) | energy (kJ) | min T (N) | min V_im/V_b | episodes with "
            "violation | success | ends |\n|---|---|---|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for a in sorted(summary, key=lambda a: a["scenario"]):
        lines.append(
            f"| {a['scenario']} | {a['policy']} | {a['episodes']} | "
            f"{a['mean_abs_eV_cm_s_mean']:.2f} +- {a['mean_abs_eV_cm_s_std']:.2f} | "
            f"{a['mean_abs_eV_cm_s_worst']:.2f} / {a['mean_abs_eV_cm_s_cvar10']:.2f} | "
            f"{a['mean_abs_ez_cm_mean']:.2f} +- {a['mean_abs_ez_cm_std']:.2f} | "
            f"{a['energy_kJ_mean']:.2f} | {a['min_tension_N']:.2f} | {a['min_immersion']:.3f} | "
            f"{a['episodes_with_violation']} | {a['success_rate']:.0%} | "
            f"{a['termination_reasons']} |"
        )
    return "\n".join(lines)


def _csv_text(rows: list[dict[str, Any]], columns: Sequence[str]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def plot_results(rows: list[dict[str, Any]], series: dict[tuple[str, str], Any],
                 out: Path) -> list[Path]:
    """Time-series overlays (first seed) and per-metric bar charts with error bars."""
    import matplotlib.pyplot as plt

    from agents.figures import save_figure  # selects the Agg backend

    paths = []
    for sc in sorted({k[1] for k in series}):
        fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
        for (pol, s), ts in series.items():
            if s != sc:
                continue
            axes[0].plot(ts["t"], ts["V"], lw=1, label=pol)
            axes[1].plot(ts["t"], ts["z_u"], lw=1, label=pol)
            axes[2].plot(ts["t"], ts["tension"], lw=1, label=pol)
            axes[3].plot(ts["t"], ts["immersion"], lw=1, label=pol)
        ts0 = next(v for (p, s), v in series.items() if s == sc)
        axes[0].plot(ts0["t"], ts0["V_bar"], "k--", lw=0.8, label="V-bar")
        for ax, lab in zip(axes, ("V (m/s)", "z_u above MSL (m)", "T (N)", "V_im/V_b (-)"),
                           strict=True):
            ax.set_ylabel(lab)
            ax.grid(alpha=0.3)
        axes[2].axhspan(min(0.0, axes[2].get_ylim()[0]), 0.0, color="red", alpha=0.15)
        axes[3].axhspan(min(0.0, axes[3].get_ylim()[0]), 0.0, color="red", alpha=0.15)
        axes[0].legend(fontsize=8)
        axes[0].set_title(f"{sc}, first seed")
        axes[-1].set_xlabel("t (s)")
        slug = re.sub(r'[^A-Za-z0-9]+', '_', sc).strip('_')
        paths.append(save_figure(fig, out / f"timeseries_{slug}.png"))
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    for metric, label in (("mean_abs_eV_cm_s", "mean |e_V| (cm/s)"),
                          ("mean_abs_ez_cm", "mean |e_z| (cm)"), ("energy_kJ", "energy (kJ)")):
        fig, ax = plt.subplots(figsize=(8, 4))
        width = 0.8 / max(1, len(policies))
        for i, pol in enumerate(policies):
            means, stds = [], []
            for sc in scenarios:
                v = [r[metric] for r in rows if r["policy"] == pol and r["scenario"] == sc]
                means.append(np.mean(v))
                stds.append(np.std(v))
            x = np.arange(len(scenarios)) + i * width
            ax.bar(x, means, width, yerr=stds, capsize=3, label=pol)
        ax.set_xticks(np.arange(len(scenarios)) + 0.4 - width / 2, scenarios)
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
        ax.grid(axis="y", alpha=0.3)
        paths.append(save_figure(fig, out / f"bars_{metric}.png"))
    return paths


def run(spec: EvalSpec, out_dir: str | Path, plots: bool = True,
        progress: bool = False) -> list[dict[str, Any]]:
    """Evaluate and write the results into ``out_dir``; returns the summary."""
    out = Path(out_dir)
    rows, series = evaluate(spec, progress=progress)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(rows)
    write_text_atomic(out / "episodes.csv", _csv_text(rows, EPISODE_COLUMNS))
    write_text_atomic(out / "summary.csv", _csv_text(summary, list(summary[0])))
    write_text_atomic(out / "summary.json", json.dumps(
        {"spec": spec.__dict__, "summary": summary}, indent=2, default=str))
    table = markdown_table(summary)
    write_text_atomic(out / "summary.md", table + "\n")
    if plots:
        plot_results(rows, series, out)
    print(table)
    return summary


# --- command line --------------------------------------------------------------------------

def add_evaluate_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``uavbuoy evaluate``."""
    parser.add_argument("--policy", action="append", default=[],
                        help="fsvc, pid, a shipped agent name or a run folder (repeatable)")
    parser.add_argument("--scenario", action="append", default=[],
                        help="scenario name or YAML file (repeatable)")
    parser.add_argument("--seeds", type=int, default=None, help="seeds 0..N-1 (default 5)")
    parser.add_argument("--seed-start", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--fixed-phases", action="store_true",
                        help="use the scenario's wave phases instead of drawing them")
    parser.add_argument("--no-terminate", action="store_true",
                        help="count constraint violations without ending episodes")
    parser.add_argument("--profile", default="default", choices=("default", "icra2021"))
    parser.add_argument("--config", help="YAML file with the same keys (policies, scenarios, "
                        "seeds, fixed_phases, terminate, profile, env_kwargs)")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--no-plots", action="store_true")


def spec_from_args(args: argparse.Namespace) -> EvalSpec:
    """An :class:`EvalSpec` from the command line (and ``--config``)."""
    data: dict[str, Any] = {}
    if args.config:
        data = read_yaml(args.config, "--config", args.config) or {}
        if not isinstance(data, dict):
            raise ConfigError(f"--config: {args.config} must hold a mapping of evaluate options")
        allowed = {"policies", "scenarios", "seeds", "seed_start", "fixed_phases", "terminate",
                   "profile", "env_kwargs"}
        unknown = set(data) - allowed
        if unknown:
            raise ConfigError(f"{args.config}: {sorted(unknown)[0]}: unknown key; allowed: "
                              f"{', '.join(sorted(allowed))}")
    policies = args.policy or data.get("policies") or []
    scenarios = args.scenario or data.get("scenarios") or []
    if not policies:
        raise ConfigError("no policy given: use --policy fsvc|pid|AGENT (repeatable)")
    if not scenarios:
        raise ConfigError("no scenario given: use --scenario NAME_OR_FILE (repeatable)")
    n = args.seeds if args.seeds is not None else data.get("seeds", 5)
    if not isinstance(n, int) or n < 1:
        raise ConfigError(f"--seeds must be a positive integer, got {n!r}")
    start = args.seed_start or data.get("seed_start", 0)
    return EvalSpec(
        policies=list(policies), scenarios=list(scenarios),
        seeds=list(range(start, start + n)),
        fixed_phases=args.fixed_phases or bool(data.get("fixed_phases", False)),
        terminate=not args.no_terminate and bool(data.get("terminate", True)),
        profile=data.get("profile", args.profile),
        env_kwargs=dict(data.get("env_kwargs", {})),
    )


def evaluate_from_args(args: argparse.Namespace) -> int:
    """``uavbuoy evaluate``; returns the exit status."""
    spec = spec_from_args(args)
    run(spec, args.out, plots=not args.no_plots, progress=True)
    return 0
