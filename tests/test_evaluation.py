"""The evaluation harness: the episodes.csv contract, fairness of seeds, shipped agents,
refusals of agents that do not fit."""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from agents.artifacts import PRETRAINED_DIR
from agents.cli import main
from agents.evaluation import EPISODE_COLUMNS, EvalSpec, evaluate

SHIPPED = ("ppo_direct", "ppo_residual")
SHORT = {"episode_duration": 4.0}


def _read(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def test_episodes_csv_contract(tmp_path):
    """One row per policy x scenario x seed with the fixed columns; the CLI exits 0."""
    out = tmp_path / "ev"
    cfg = tmp_path / "ev.yaml"
    cfg.write_text("env_kwargs: {episode_duration: 4.0}\n")
    status = main(["evaluate", "--policy", "fsvc", "--policy", "pid", "--scenario",
                   "icra2021_c2", "--scenario", "icra2021_c1:fixed", "--seeds", "3",
                   "--config", str(cfg), "--out", str(out), "--no-plots"])
    assert status == 0
    rows = _read(out / "episodes.csv")
    assert list(rows[0])[: len(EPISODE_COLUMNS)] == list(EPISODE_COLUMNS)
    required = ["policy", "scenario", "seed", "mean_abs_eV_cm_s", "mean_abs_ez_cm", "energy_kJ",
                "n_violations", "termination_reason"]
    assert all(c in rows[0] for c in required)
    # 2 policies x (3 seeds of C2 + 1 fixed-phase C1)
    assert len(rows) == 8
    assert {(r["policy"], r["scenario"], r["seed"]) for r in rows} >= {
        ("fsvc", "icra2021_c2", "0"), ("pid", "icra2021_c2", "2"),
        ("fsvc", "icra2021_c1 (fixed phases)", "0")}
    for name in ("summary.csv", "summary.json", "summary.md"):
        assert (out / name).is_file()


def test_same_seeds_same_seas_for_every_policy():
    rows, _ = evaluate(EvalSpec(policies=["fsvc", "pid"], scenarios=["icra2021_c2"],
                                seeds=[4, 5], env_kwargs=SHORT))
    by = {(r["policy"], r["seed"]): r["phases"] for r in rows}
    assert by[("fsvc", 4)] == by[("pid", 4)] and by[("fsvc", 5)] == by[("pid", 5)]
    assert by[("fsvc", 4)] != by[("fsvc", 5)]


def test_fsvc_numbers_pinned():
    """The FSVC on the paper's C2 phases, default profile, 50 Hz (also in the README)."""
    rows, _ = evaluate(EvalSpec(policies=["fsvc"], scenarios=["icra2021_c2:fixed"], seeds=[0],
                                terminate=False))
    r = rows[0]
    assert r["mean_abs_eV_cm_s"] == pytest.approx(2.01, abs=0.01)
    assert r["n_violations"] == 0 and r["termination_reason"] == "time_limit"


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_agent_folder(name):
    folder = PRETRAINED_DIR / name
    for f in ("model.zip", "vecnormalize.pkl", "config.yaml", "meta.json", "training_curve.png"):
        assert (folder / f).is_file(), f


@pytest.mark.parametrize(("name", "e_v", "guarded"), [("ppo_direct", 6.492, False),
                                                      ("ppo_residual", 2.707, True)])
def test_evaluate_shipped_agents(name, e_v, guarded, tmp_path):
    """The shipped agents over the first 4 s of C1 (the start-up, where the errors are largest;
    the FSVC gives 9.67 cm/s there): their mean |e_V| pinned, no violation. The residual agent
    runs under the tension guard it was trained with, which acts in the start-up's tension dip
    (below 10 N in the first second).

    Other CPUs round torch's kernels (matrix products, tanh) otherwise: scaling either
    agent's actions by 1 + k 6e-8 (float32's rounding, k = -2 ... 4), or by independent
    factors within 1 +- 2.4e-7 at every step (six draws), moves these errors by 1e-4 at
    most. (The direct agent shipped before this one was chaotic there, 14.16-14.31
    cm/s under the same nudges.)"""
    assert name in SHIPPED
    rows, _ = evaluate(EvalSpec(policies=[name], scenarios=["icra2021_c1:fixed"], seeds=[0],
                                env_kwargs=SHORT))
    assert rows[0]["policy"] == name and rows[0]["duration_s"] == pytest.approx(4.0)
    assert rows[0]["mean_abs_eV_cm_s"] == pytest.approx(e_v, abs=1e-3)
    assert rows[0]["n_violations"] == 0
    assert (rows[0]["n_guard_steps"] > 0) == guarded


def test_refuses_agent_without_normalisation(tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(PRETRAINED_DIR / "ppo_direct", broken)
    (broken / "vecnormalize.pkl").unlink()
    status = subprocess.run(
        [sys.executable, "-m", "agents.cli", "evaluate", "--policy", str(broken), "--scenario",
         "icra2021_c1", "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert status.returncode == 2
    assert "vecnormalize" in status.stderr and "Traceback" not in status.stderr
    assert not (tmp_path / "o").exists()


def test_refuses_unknown_policy_and_scenario(capsys, tmp_path):
    assert main(["evaluate", "--policy", "nope", "--scenario", "icra2021_c1",
                 "--out", str(tmp_path / "o")]) == 2
    assert "shipped agents: " in capsys.readouterr().err
    assert main(["evaluate", "--policy", "fsvc", "--scenario", "nowhere",
                 "--out", str(tmp_path / "o")]) == 2
    assert "unknown scenario 'nowhere'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
