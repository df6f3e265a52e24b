"""What each ``icra2021``-vs-``default`` switch changes in Table II (the table of docs/profiles.md).

Each row flips one :class:`uavbuoy_gym.params.ModelOptions` switch from its ``icra2021`` value to
its ``default`` value, with every other switch left at ``icra2021``. It runs C1 and C2 under the
FSVC and the PID and reports the change of the two tracking-error columns of the paper's
Table II against the unmodified ``icra2021`` runs: mean |e_V| = mean |x_b' - V-bar| (cm/s) and
mean |e_z| = mean |z_u - z_u-bar| (cm), as :func:`agents.metrics.trace_metrics` computes them.
A last row flips every switch at once, which is the ``default`` profile.

The switches are found by comparing the two profiles, so a switch added to ``ModelOptions``
shows up here without editing this script (its description cells then read "(not described)").

Run from the repository root::

    python benchmarks/profile_differences.py            # the Markdown table, on stdout
    python benchmarks/profile_differences.py --absolute  # also the absolute metrics per row
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from agents.controllers import closed_loop
from agents.metrics import trace_metrics
from uavbuoy_gym.params import PROFILES, ModelOptions
from uavbuoy_gym.scenario import Scenario, load_scenario

__all__ = ["SWITCH_NOTES", "DiffRow", "differing_switches", "format_markdown", "main", "run"]

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = {
    "C1": REPO / "configs" / "scenarios" / "icra2021_c1.yaml",
    "C2": REPO / "configs" / "scenarios" / "icra2021_c2.yaml",
}
CONTROLLERS = ("fsvc", "pid")
METRICS = {"eV": "mean_abs_eV_cm_s", "ez": "mean_abs_ez_cm"}

#: switches that cannot be flipped alone, and what their row flips with them
REQUIRES: dict[str, dict[str, object]] = {"cable": {"integrator": "rk4", "cable_inertia": "rod"}}

#: switch -> (spec section / paper equation, why the default value is the consistent one)
SWITCH_NOTES: dict[str, tuple[str, str]] = {
    "cable": (
        "eq_dynamic_model_expended (r = l); issue: slack-capable cable",
        "The paper holds r = l and reports whatever tension that takes, negative included (the "
        "PID in C2). 'elastic' is a tension-only spring-damper of a steel wire rope of the "
        "stated mass (EA = 9.1e5 N, damping ratio 0.1), the UAV a free body while slack "
        "(uavbuoy_gym.cable). Its row also flips the integrator to rk4 and the cable inertia to "
        "'rod', which it needs (so its C1 cells are those two rows'). Where the cable stays taut "
        "it adds the static stretch T/k (0.04 mm) to e_z; the PID in C2 goes slack.",
    ),
    "integrator": (
        "spec 1, 11.1 (solver ode4 configured, every state a forward-Euler DiscreteIntegrator)",
        "The model has no continuous states, so ode4 never runs: every state is advanced by "
        "forward Euler at 2 ms, first-order in dt. RK4 at the same 2 ms integrates the same ODE "
        "to O(dt^4); the rotor lag is solved exactly in both.",
    ),
    "cable_inertia": (
        "spec 2.5, 11.8; eq_dynamic_model_expended (M_a, J_a) a-c",
        "The authors' .m has M_a = (m_u+m_c) l and J_a = m_u l^2 + m_u (l/2)^2 + m_u l/12 (m_u "
        "for m_c, l/12 for l^2/12) and gravity torque m_u g l cos(alpha). 'rod' is the paper's "
        "uniform cable, M_a = m_u l + m_c l/2, J_a = m_u l^2 + m_c l^2/3, torque M_a g cos(alpha): "
        "what the Lagrangian of a point UAV on a uniform rod gives.",
    ),
    "heave_friction": (
        "spec 2.6, 11.9; eq_buoy_body_damping (D_S,2)",
        "The model's 'z' selector has Indices = 1, so the heave skin friction is the surge one "
        "(D_S[1]) and D_S[2] is discarded. 'heave' uses D_S,2 from the heave relative velocity, "
        "as the paper defines it.",
    ),
    "friction_frame": (
        "spec 2.6, 11.11; eq_buoy_body_damping (D_b = R D'_b R^-1)",
        "M and D are rotated as R M' R^T, yet the model takes the body-frame velocity as R eta "
        "(instead of R^T eta) and the Reynolds numbers from earth-frame components. "
        "'consistent' uses R^T eta for both. Only matters when theta_b != 0 (C2).",
    ),
    "buoy_pitch_limit": (
        "spec 2.3, 11.12; eq_buoy_tilt_angle",
        "The model saturates theta_b = atan(sum A k cos phi) at +-0.15 rad; the paper has no "
        "clip. In C2 abs(theta_w) peaks at 0.152 rad (the bound atan(A_1 k_1 + A_2 k_2)), so the "
        "clip acts in under 1 % of the samples; in C1 theta_b = 0.",
    ),
    "buoy_pitch_zero_at_start": (
        "spec 2.3, 8 (IC block)",
        "An InitialCondition block forces theta_b(0) = 0 although the buoy sits on a sloped "
        "surface at t = 0; 'False' uses the slope at t = 0 too. Only the first step differs, and "
        "only in C2.",
    ),
    "tension": (
        "spec 2.9, 11.14; eq_UAV_polar_frame (first row)",
        "The model differentiates the UAV position twice numerically (gated off for t < 2T). "
        "'analytic' uses a_u . e_r = x_b'' c + z_b'' s - l alpha_dot^2 in the same UAV radial "
        "balance. The tension is an output only (not fed back, not read by either controller), "
        "so this cannot move e_V or e_z.",
    ),
    "motor_init": (
        "spec 2.10, 8, 11.3",
        "The thrust DTF initial state a/(1-a) W_0 makes the first applied thrust a W_0 = "
        "0.9704 W_0 = 19.40 N, a 0.59 N step at t = 0 from a rotor meant to hold W_0. 'steady' "
        "starts the lag at its steady state W_0.",
    ),
    "stokes_drift_height": (
        "spec 2.2, 8; eq_current (U_s)",
        "The .m evaluates U_s = A^2 omega k e^{2kz} at z = -Delta_h/2 = +0.03125 m, a point above "
        "the mean surface, where the drift exceeds its surface value (C2: 0.0774 / 0.0176 m/s "
        "against 0.0768 / 0.0171 m/s at z = 0). The default evaluates it at the mean surface. "
        "Changes V-bar(0), the initial buoy velocity and the water velocity; C1 has no waves.",
    ),
    "setpoint_drops_second_stokes": (
        "spec 3.1, 11.2; eq_V_desired, eq_current",
        "The model subtracts u_t+u_w+u_s+u_s2 before the V-bar filter but adds back only "
        "u_t+u_w+u_s, so V-bar settles at V0 - u_s2 (4.98 / 2.98 m/s in C2). 'False' adds back "
        "what it removed, so V-bar settles at V0. C1 has no waves.",
    ),
    "setpoint_starts_at_buoy_velocity": (
        "spec 3.1, 8; eq_V_desired",
        "The model's V-bar filter starts from zero state, so V-bar(0) = current + u_s whatever "
        "the buoy's initial surge velocity (current + u_s + u_s2 + orbital velocity): in C2 "
        "e_V(0) = u_s2 = 1.8 cm/s. 'True' starts the filter at rest at the buoy's initial "
        "velocity, so e_V(0) = 0 in any wave phase. In C1 both are 0. "
        "With the other switches at default, C2 already has V-bar(0) = V(0) (phase 0, no "
        "dropped drift), so this row adds nothing to the all-switches row.",
    ),
}


@dataclasses.dataclass(frozen=True)
class DiffRow:
    """One table row: the options run and the metrics of each (case, controller)."""

    label: str  # switch name, "(none)" for the icra2021 baseline, "(all)" for default
    icra_value: str
    default_value: str
    metrics: dict[tuple[str, str], dict[str, float]]  # (case, controller) -> {"eV", "ez"}


def differing_switches() -> list[str]:
    """Names of the ``ModelOptions`` fields where the two profiles differ, in field order."""
    a = PROFILES["icra2021"].options
    b = PROFILES["default"].options
    return [
        f.name for f in dataclasses.fields(ModelOptions) if getattr(a, f.name) != getattr(b, f.name)
    ]


def _with_options(sc: Scenario, **changes: object) -> Scenario:
    """``sc`` with some plant switches replaced (re-validated by the pydantic dataclass)."""
    return dataclasses.replace(sc, plant=sc.plant.with_options(**changes))


def _measure(
    cases: dict[str, Scenario], **changes: object
) -> dict[tuple[str, str], dict[str, float]]:
    """Table II errors of every (case, controller) with ``changes`` applied to the plant."""
    out = {}
    for case, sc in cases.items():
        sc2 = _with_options(sc, **changes)
        for ctrl in CONTROLLERS:
            m = trace_metrics(closed_loop(sc2, ctrl).columns, sc2.plant)
            out[(case, ctrl)] = {short: m[key] for short, key in METRICS.items()}
    return out


def run(scenarios: dict[str, Path] | None = None) -> list[DiffRow]:
    """Baseline, one row per differing switch, and the all-flipped row (see module docstring)."""
    cases = {c: load_scenario(p) for c, p in (scenarios or SCENARIOS).items()}
    for c, sc in cases.items():
        if sc.plant.options != PROFILES["icra2021"].options:
            raise ValueError(f"{c}: scenario is not under the icra2021 profile ({sc.profile!r})")
    icra = PROFILES["icra2021"].options
    dflt = PROFILES["default"].options
    switches = differing_switches()
    rows = [DiffRow("(none)", "", "", _measure(cases))]
    for name in switches:
        changes = {**REQUIRES.get(name, {}), name: getattr(dflt, name)}
        rows.append(DiffRow(name, repr(getattr(icra, name)), repr(getattr(dflt, name)),
                            _measure(cases, **changes)))
    everything = {name: getattr(dflt, name) for name in switches}
    flipped = dataclasses.replace(icra, **everything)
    if flipped != dflt:  # the differing fields are all there is to the default profile
        raise AssertionError("flipping every differing switch did not give the default options")
    rows.append(DiffRow("(all)", "icra2021", "default", _measure(cases, **everything)))
    return rows


def _fmt_delta(x: float) -> str:
    if x == 0.0:
        return "0"
    if abs(x) < 5e-4:
        return f"{x:+.0e}"
    return f"{x:+.3f}"


def _delta_cells(row: DiffRow, base: DiffRow) -> list[str]:
    cells = []
    for metric in METRICS:
        for case in SCENARIOS:
            pair = [
                _fmt_delta(row.metrics[(case, c)][metric] - base.metrics[(case, c)][metric])
                for c in CONTROLLERS
            ]
            cells.append(" / ".join(pair))
    return cells


def _abs_cells(row: DiffRow) -> list[str]:
    cells = []
    for metric in METRICS:
        for case in SCENARIOS:
            cells.append(" / ".join(f"{row.metrics[(case, c)][metric]:.3f}" for c in CONTROLLERS))
    return cells


def format_markdown(rows: list[DiffRow], absolute: bool = False) -> str:
    """The differences table (Markdown); with ``absolute`` also the absolute metrics per row."""
    base = rows[0]
    head = (
        "| switch | icra2021 | default | spec / paper | why the default is the consistent choice "
        "| Δ mean\\|e_V\\| C1 (cm/s) FSVC / PID | Δ mean\\|e_V\\| C2 (cm/s) FSVC / PID "
        "| Δ mean\\|e_z\\| C1 (cm) FSVC / PID | Δ mean\\|e_z\\| C2 (cm) FSVC / PID |\n"
        "|---|---|---|---|---|---|---|---|---|"
    )
    lines = [head]
    lines.append(
        "| *icra2021 baseline (absolute values)* | | | | | " + " | ".join(_abs_cells(base)) + " |"
    )
    for row in rows[1:-1]:
        where, why = SWITCH_NOTES.get(row.label, ("(not described)", "(not described)"))
        where, why = where.replace("|", "\\|"), why.replace("|", "\\|")  # keep the cells intact
        lines.append(
            f"| `{row.label}` | `{row.icra_value}` | `{row.default_value}` | {where} | {why} | "
            + " | ".join(_delta_cells(row, base)) + " |"
        )
    last = rows[-1]
    lines.append(
        "| **all of the above** (= `default` profile) | | | | | "
        + " | ".join(f"**{c}**" for c in _delta_cells(last, base)) + " |"
    )
    lines.append(
        "| *default profile (absolute values)* | | | | | " + " | ".join(_abs_cells(last)) + " |"
    )
    if absolute:
        lines.append("")
        lines.append(
            "| run | mean\\|e_V\\| C1 FSVC / PID | mean\\|e_V\\| C2 FSVC / PID "
            "| mean\\|e_z\\| C1 FSVC / PID | mean\\|e_z\\| C2 FSVC / PID |\n|---|---|---|---|---|"
        )
        for row in rows:
            lines.append(f"| {row.label} | " + " | ".join(_abs_cells(row)) + " |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table; returns the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--absolute", action="store_true",
                        help="also print the absolute metrics of every row")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    rows = run()
    print(format_markdown(rows, absolute=args.absolute))
    print(f"\n({4 * len(rows)} closed-loop runs of 60 s in {time.perf_counter() - t0:.1f} s)",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
