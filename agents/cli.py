"""The ``uavbuoy`` command line: ``simulate`` and ``reproduce``.

A user mistake (a bad scenario file, an unknown option) prints one line naming the problem and
exits with status 2; nothing is half-written.
"""

from __future__ import annotations

import argparse
import io
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from agents.files import write_text_atomic
from uavbuoy_gym.params import PROFILES
from uavbuoy_gym.scenario import ConfigError, load_scenario

__all__ = ["main", "simulate_to_csv"]

#: columns ``uavbuoy simulate`` writes first (the rest follow)
SIMULATE_COLUMNS = (
    "t", "x_b", "z_b", "xdot_b", "zdot_b", "alpha", "alpha_dot", "theta_u", "x_u", "z_u",
    "u1_cmd", "u2_cmd", "tension", "V_bar", "V_im",
)


def simulate_to_csv(
    scenario_path: str | Path, controller: str, out: str | Path, profile: str | None = None
) -> Path:
    """Run one scenario and write its time series at every physics step to ``out`` (CSV)."""
    from agents.controllers import closed_loop

    sc = load_scenario(scenario_path)
    if profile is not None and profile != sc.profile:
        sc = sc.with_profile(profile)
    trace = closed_loop(sc, controller)
    names = list(SIMULATE_COLUMNS) + [n for n in trace.names if n not in SIMULATE_COLUMNS]
    data = np.column_stack([trace[n] for n in names])
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    np.savetxt(buf, data, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
    write_text_atomic(out, buf.getvalue())
    return out


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="uavbuoy", description="Tethered UAV-buoy system of Kourani & Daher (ICRA 2021)."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="run one scenario and write its time series as CSV")
    sim.add_argument("scenario", help="scenario YAML file, e.g. configs/scenarios/icra2021_c1.yaml")
    sim.add_argument("--controller", required=True, choices=("fsvc", "pid"))
    sim.add_argument("--profile", choices=sorted(PROFILES), default=None,
                     help="physics profile (default: the scenario's)")
    sim.add_argument("--out", required=True, help="output CSV file")

    rep = sub.add_parser("reproduce", help="Table II and Figs. 3-6 of the paper")
    rep.add_argument("--out", default="out/reproduce", help="output folder (default: %(default)s)")
    rep.add_argument("--no-figures", action="store_true", help="skip the figures")

    from agents.evaluation import add_evaluate_arguments

    ev = sub.add_parser("evaluate", help="policies head to head over scenarios and seeds")
    add_evaluate_arguments(ev)

    from agents.training import add_train_arguments

    tr = sub.add_parser("train", help="train an SB3 agent from a configs/train YAML file")
    add_train_arguments(tr)

    from agents.sweep import add_sweep_arguments

    sw = sub.add_parser("sweep", help="a grid of sea states, speeds and env options")
    add_sweep_arguments(sw)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``uavbuoy`` console script; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "simulate":
            path = simulate_to_csv(args.scenario, args.controller, args.out, args.profile)
            print(f"wrote {path}")
        elif args.command == "reproduce":
            from agents.reproduce import run

            run(args.out, figures=not args.no_figures)
        elif args.command == "evaluate":
            from agents.evaluation import evaluate_from_args

            return evaluate_from_args(args)
        elif args.command == "train":
            from agents.training import train_from_args

            return train_from_args(args)
        elif args.command == "sweep":
            from agents.sweep import sweep_from_args

            return sweep_from_args(args)
    except ConfigError as exc:
        print(f"uavbuoy: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
