"""What a slack cable does: the PID in case C2 on the rigid cable (tension goes negative, the
paper's violation) beside the same run on the elastic, slack-capable cable.

``uavbuoy reproduce`` prints :func:`format_slack_report` and writes :func:`slack_figure`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from agents.controllers import closed_loop
from uavbuoy_gym.scenario import Scenario
from uavbuoy_gym.simulation import Trace

__all__ = ["SlackStudy", "format_slack_report", "slack_figure", "slack_metrics", "slack_study"]

#: the window the report and the figure show (s): the start-up where the PID lets go
WINDOW = (0.0, 8.0)


@dataclasses.dataclass(frozen=True)
class SlackStudy:
    """The same closed-loop run on the rigid and on the elastic cable."""

    controller: str
    rigid: Trace
    elastic: Trace
    cable_length: float  # l (m)


def slack_study(scenario: Scenario, controller: str = "pid") -> SlackStudy:
    """Run ``scenario`` under ``controller`` with both cable models (default gains)."""
    runs = {
        cable: closed_loop(
            dataclasses.replace(scenario, plant=scenario.plant.with_options(cable=cable)),
            controller,
        )
        for cable in ("rigid", "elastic")
    }
    return SlackStudy(controller, runs["rigid"], runs["elastic"], scenario.plant.cable.length)


def _intervals(mask: np.ndarray, t: np.ndarray) -> list[tuple[float, float]]:
    edges = np.diff(np.concatenate(([0], mask.astype(int), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(float(t[a]), float(t[b - 1])) for a, b in zip(starts, ends, strict=True)]


def slack_metrics(study: SlackStudy) -> dict[str, float]:
    """Numbers of the report: negative tension of the rigid cable, slack phases, slack
    distance, snap loads and the buoy's speed while slack on the elastic one."""
    r, e = study.rigid, study.elastic
    t = e["t"]
    dt = float(t[1] - t[0])
    negative = r["tension"] < 0.0
    slack = e["cable_force"] <= 0.0
    phases = _intervals(slack, t)
    first = phases[0] if phases else (np.nan, np.nan)
    in_first = (t >= first[0]) & (t <= first[1])
    return {
        "rigid_min_tension_N": float(r["tension"].min()),
        "rigid_negative_s": dt * int(negative.sum()),
        "rigid_first_negative_s": float(r["t"][np.argmax(negative)]) if negative.any() else np.nan,
        "elastic_slack_s": dt * int(slack.sum()),
        "elastic_slack_phases": float(len(phases)),
        "elastic_first_slack_s": first[0],
        "elastic_first_slack_end_s": first[1],
        "elastic_max_slack_cm": 100.0 * float(max(0.0, (study.cable_length - e["r"]).max())),
        "elastic_max_force_N": float(e["cable_force"].max()),
        "elastic_uav_tension_while_slack_N": float(np.median(e["tension"][slack]))
        if slack.any() else np.nan,
        "buoy_speed_first_slack_min": float(e["xdot_b"][in_first].min()) if phases else np.nan,
        "buoy_speed_first_slack_max": float(e["xdot_b"][in_first].max()) if phases else np.nan,
        "rigid_mean_abs_eV_cm_s": 100.0 * float(np.mean(np.abs(r["xdot_b"] - r["V_bar"]))),
        "elastic_mean_abs_eV_cm_s": 100.0 * float(np.mean(np.abs(e["xdot_b"] - e["V_bar"]))),
    }


def format_slack_report(study: SlackStudy, case: str = "C2") -> str:
    """The report as Markdown."""
    m = slack_metrics(study)
    name = study.controller.upper()
    return "\n".join([
        f"{name} in {case}, `default` profile: rigid cable beside the slack-capable one\n",
        "| quantity | rigid cable | elastic cable |",
        "|---|---|---|",
        f"| tension at the UAV, minimum (N) | {m['rigid_min_tension_N']:.2f} "
        f"| {min(study.elastic['tension']):.2f} |",
        f"| time the cable carries no tension (s) | {m['rigid_negative_s']:.3f} (T < 0) "
        f"| {m['elastic_slack_s']:.3f} (slack, in {m['elastic_slack_phases']:.0f} phases) |",
        f"| first loss of tension (s) | {m['rigid_first_negative_s']:.3f} "
        f"| {m['elastic_first_slack_s']:.3f} to {m['elastic_first_slack_end_s']:.3f} |",
        f"| largest slack l - r (cm) | - | {m['elastic_max_slack_cm']:.1f} |",
        f"| largest cable force (N) | {max(study.rigid['tension']):.1f} "
        f"| {m['elastic_max_force_N']:.1f} (snap) |",
        f"| buoy speed in the first slack phase (m/s) | - "
        f"| {m['buoy_speed_first_slack_min']:.2f} to {m['buoy_speed_first_slack_max']:.2f} |",
        f"| mean abs e_V over 60 s (cm/s) | {m['rigid_mean_abs_eV_cm_s']:.2f} "
        f"| {m['elastic_mean_abs_eV_cm_s']:.2f} |",
        "",
        "The rigid model holds r = l and reports the negative tension that takes; the elastic "
        "cable goes slack instead (its force is zero, the tension at the UAV is the share of the "
        f"cable's weight it carries, {m['elastic_uav_tension_while_slack_N']:.2f} N), the buoy "
        "coasts on, and the cable snaps taut again with a load many times the towing tension.",
    ])


def slack_figure(study: SlackStudy, path: Path, case: str = "C2") -> Path:
    """Tension, distance and buoy speed over :data:`WINDOW`, both cables (PNG)."""
    import matplotlib.pyplot as plt

    from agents.figures import save_figure  # selects the Agg backend

    r, e = study.rigid, study.elastic
    win = (e["t"] >= WINDOW[0]) & (e["t"] <= WINDOW[1])
    t = e["t"][win]
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    axes[0].plot(t, r["tension"][win], label="rigid: tension", color="tab:blue")
    axes[0].plot(t, e["cable_force"][win], label="elastic: cable force", color="tab:red")
    axes[0].plot(t, e["tension"][win], label="elastic: tension at the UAV", color="tab:orange",
                 lw=0.8)
    axes[0].axhline(0.0, color="k", lw=0.5)
    axes[0].set_ylim(-5, 80)
    axes[0].set_ylabel("force (N)")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[1].plot(t, 100.0 * (e["r"][win] - study.cable_length), color="tab:red")
    axes[1].axhline(0.0, color="k", lw=0.5)
    axes[1].set_ylabel("r - l (cm)")
    axes[2].plot(t, r["xdot_b"][win], label="rigid", color="tab:blue")
    axes[2].plot(t, e["xdot_b"][win], label="elastic", color="tab:red")
    axes[2].plot(t, e["V_bar"][win], label="V-bar", color="k", ls="--", lw=0.8)
    axes[2].set_ylabel("buoy speed (m/s)")
    axes[2].set_xlabel("t (s)")
    axes[2].legend(loc="lower right", fontsize=8)
    fig.suptitle(f"{study.controller.upper()} in {case}: rigid vs slack-capable cable")
    return save_figure(fig, path, dpi=110)

