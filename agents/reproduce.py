"""``uavbuoy reproduce``: cases C1 and C2 under the FSVC and the PID, Table II beside the paper's,
under the ``icra2021`` profile and the ``default`` one, a CSV of the table and Figs. 3-6, and
the PID's slack phase in C2 on the rigid and on the slack-capable cable."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

from agents.controllers import closed_loop
from agents.files import write_text_atomic
from agents.metrics import trace_metrics
from agents.paper import TABLE_II
from agents.slack_report import format_slack_report, slack_figure, slack_study
from uavbuoy_gym.scenario import Scenario, load_scenario
from uavbuoy_gym.simulation import Trace

__all__ = ["CASES", "ReproductionRow", "format_table", "run"]

CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs" / "scenarios"
CASES = {"C1": "icra2021_c1.yaml", "C2": "icra2021_c2.yaml"}
CONTROLLERS = ("pid", "fsvc")
PROFILES = ("icra2021", "default")
_METRIC_KEYS = {"V": "mean_abs_eV_cm_s", "z_u": "mean_abs_ez_cm", "energy": "energy_kJ"}


@dataclass(frozen=True)
class ReproductionRow:
    """One (profile, case, controller) run and its metrics."""

    profile: str
    case: str
    controller: str
    metrics: dict[str, float]
    trace: Trace


def case_scenario(case: str, profile: str, scenario_dir: Path = CONFIG_DIR) -> Scenario:
    """The scenario of ``case`` ("C1", "C2") under physics ``profile``."""
    sc = load_scenario(scenario_dir / CASES[case])
    return sc if sc.profile == profile else sc.with_profile(profile)


def run_all(scenario_dir: Path = CONFIG_DIR) -> list[ReproductionRow]:
    """Every profile x case x controller."""
    rows = []
    for prof in PROFILES:
        for case in CASES:
            sc = case_scenario(case, prof, scenario_dir)
            for ctrl in CONTROLLERS:
                tr = closed_loop(sc, ctrl)
                metrics = trace_metrics(tr.columns, sc.plant)
                rows.append(ReproductionRow(prof, case, ctrl, metrics, tr))
    return rows


def format_table(rows: list[ReproductionRow], profile: str) -> str:
    """Table II as Markdown for one profile; the paper's value in brackets after each cell."""
    head = (
        f"Table II, `{profile}` profile (ours [paper])\n\n"
        "| case | V err PID (cm/s) | V err FSVC (cm/s) | z_u err PID (cm) | z_u err FSVC (cm) "
        "| energy PID (kJ) | energy FSVC (kJ) | min T PID (N) | min T FSVC (N) |\n"
        "|---|---|---|---|---|---|---|---|---|"
    )
    lines = [head]
    by = {(r.case, r.controller): r.metrics for r in rows if r.profile == profile}
    for case in CASES:
        cells = []
        for metric in ("V", "z_u", "energy"):
            for ctrl in CONTROLLERS:
                ours = by[(case, ctrl)][_METRIC_KEYS[metric]]
                digits = 2
                cells.append(f"{ours:.{digits}f} [{TABLE_II[(case, ctrl)][metric]}]")
        for ctrl in CONTROLLERS:
            cells.append(f"{by[(case, ctrl)]['min_tension_N']:.2f}")
        lines.append(f"| {case} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def shipped_agents() -> tuple[str, ...]:
    """Names of the trained agents shipped in ``agents/pretrained``."""
    from agents.artifacts import META_FILE, PRETRAINED_DIR

    if not PRETRAINED_DIR.is_dir():
        return ()
    return tuple(sorted(p.name for p in PRETRAINED_DIR.iterdir() if (p / META_FILE).is_file()))


def env_rows(policies: tuple[str, ...] | None = None) -> list[dict[str, object]]:
    """The paper's cases through the env: ``default`` profile, 50 Hz control, the cases' own
    wave phases, terminations off so that violations are counted, one episode each; the FSVC,
    the PID and the shipped agents unless ``policies`` says otherwise."""
    from agents.evaluation import EvalSpec, evaluate

    if policies is None:
        policies = CONTROLLERS + shipped_agents()
    spec = EvalSpec(policies=list(policies), scenarios=[str(CONFIG_DIR / f) for f in
                                                        CASES.values()],
                    seeds=[0], fixed_phases=True, terminate=False)
    rows, _ = evaluate(spec)
    return rows


def format_env_table(rows: list[dict[str, object]]) -> str:
    """Table II at 50 Hz through the env (ours [paper])."""
    names = {Path(f).stem: case for case, f in CASES.items()}
    lines = [
        "Table II through the env, `default` profile, 50 Hz control, terminations off "
        "(ours [paper])\n",
        "| case | policy | V err (cm/s) | z_u err (cm) | energy (kJ) | min T (N) "
        "| steps with a violation |",
        "|---|---|---|---|---|---|---|",
    ]
    order = {"pid": 0, "fsvc": 1}
    for r in sorted(rows, key=lambda r: (str(r["scenario"]), order.get(str(r["policy"]), 2))):
        case = names[str(r["scenario"])]
        paper = TABLE_II.get((case, str(r["policy"])), {})
        cells = [
            f"{r[col]:.2f}" + (f" [{paper[key]}]" if key in paper else "")
            for col, key in (("mean_abs_eV_cm_s", "V"), ("mean_abs_ez_cm", "z_u"),
                             ("energy_kJ", "energy"))
        ]
        lines.append(f"| {case} | {r['policy']} | " + " | ".join(cells) +
                     f" | {r['min_tension_N']:.2f} | {r['n_violations']} |")
    return "\n".join(lines)


def energy_note() -> str:
    """Which power model gives the energy column, and how it relates to the paper's."""
    return (
        "Energy: P = 33.0 W/N x applied thrust (uavbuoy_gym.energy.ThrustProportionalPower), "
        "a slope fitted to the paper's four energies, whose own model (Morbidi et al. 2016) "
        "cannot be recovered (spec 10); hover momentum theory (4 x 10-inch rotors, figure of "
        "merit 0.6) gives the energy_momentum_kJ column of the CSV."
    )


def write_table_csv(rows: list[ReproductionRow], path: Path) -> None:
    """One line per profile x case x controller x metric, with the paper's value."""
    out = []
    for r in rows:
        for metric, value in r.metrics.items():
            paper = ""
            for short, key in _METRIC_KEYS.items():
                if key == metric:
                    paper = TABLE_II[(r.case, r.controller)][short]
            out.append([r.profile, r.case, r.controller, metric, f"{value:.6g}", paper])
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["profile", "case", "controller", "metric", "ours", "paper"])
    w.writerows(out)
    write_text_atomic(path, buf.getvalue())


def run(out_dir: str | Path = "out/reproduce", figures: bool = True) -> list[ReproductionRow]:
    """Run everything, print the tables, write ``table2.csv`` and the figures into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = run_all()
    for prof in PROFILES:
        print(format_table(rows, prof))
        print()
    erows = env_rows()
    print(format_env_table(erows))
    print()
    print(energy_note())
    print()
    study = slack_study(case_scenario("C2", "default"), "pid")
    print(format_slack_report(study))
    write_table_csv(rows, out / "table2.csv")
    from agents.evaluation import EPISODE_COLUMNS, _csv_text

    write_text_atomic(out / "table2_env_50hz.csv", _csv_text(erows, EPISODE_COLUMNS))
    if figures:
        from agents.figures import paper_figures

        for path in paper_figures(rows, out):
            print(f"wrote {path}")
        print(f"wrote {slack_figure(study, out / 'slack_pid_c2.png')}")
    print(f"wrote {out / 'table2.csv'}")
    return rows
