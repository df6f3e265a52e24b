"""``uavbuoy sweep``: grid expansion, the output contract, parallel = serial, kill -9 and
resume, failing and crashing units, refusals of bad configs, the Ray backend."""

from __future__ import annotations

import argparse
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from agents import sweep as sw
from agents.artifacts import PRETRAINED_DIR
from agents.evaluation import EPISODE_COLUMNS, EvalSpec, evaluate
from uavbuoy_gym.scenario import ConfigError
from uavbuoy_gym.sea_states import SEA_STATES

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "configs" / "sweeps" / "smoke.yaml"
SEA_STATES_CFG = ROOT / "configs" / "sweeps" / "sea_states.yaml"
SHIPPED = ("ppo_direct", "ppo_residual")


def _read(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def _text_without(path: Path, column: str) -> list[str]:
    """The CSV's lines without ``column`` (the git commit may move while the tests run)."""
    with path.open() as fh:
        rows = list(csv.reader(fh))
    i = rows[0].index(column)
    return [",".join(r[:i] + r[i + 1:]) for r in rows]


def _config(tmp_path: Path, update: dict, name: str = "sweep.yaml",
            merge_grid: bool = True) -> Path:
    """The smoke config with ``update`` (its ``grid`` merged into the smoke grid, or
    replacing it)."""
    data = yaml.safe_load(SMOKE.read_text())
    grid = {**data["grid"], **update.get("grid", {})} if merge_grid else update.get("grid", {})
    data.update(update)
    data["grid"] = grid
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _cli(argv: list[str]) -> int:
    """What ``uavbuoy sweep`` does: the options, ConfigError -> one line and status 2."""
    parser = argparse.ArgumentParser(prog="uavbuoy")
    sub = parser.add_subparsers(dest="command", required=True)
    sw.add_sweep_arguments(sub.add_parser("sweep"))
    args = parser.parse_args(argv)
    try:
        return sw.sweep_from_args(args)
    except ConfigError as exc:
        print(f"uavbuoy: error: {exc}", file=sys.stderr)
        return 2


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    """The smoke sweep, uninterrupted, in this process (one worker)."""
    out = tmp_path_factory.mktemp("smoke") / "out"
    sweep = sw.load_sweep(SMOKE)
    result = sw.run_sweep(sweep, out, workers=1, progress=False)
    return sweep, out, result


# --- the grid -------------------------------------------------------------------------------

def test_grid_expansion():
    sweep = sw.load_sweep(SMOKE)
    assert sweep.axes == ["sea_state", "target_speed"]
    assert [c.params for c in sweep.cells] == [
        {"sea_state": 1, "target_speed": 3.0}, {"sea_state": 1, "target_speed": 5.0},
        {"sea_state": 3, "target_speed": 3.0}, {"sea_state": 3, "target_speed": 5.0}]
    assert [c.id for c in sweep.cells] == ["c0000", "c0001", "c0002", "c0003"]
    assert len(sweep.units()) == 8 and sweep.n_episodes == 16 and sweep.seeds == [0, 1]
    sc = sweep.cells[2].scenario
    assert (sc["sea"]["hs"], sc["sea"]["tp"]) == (SEA_STATES[3].hs_nominal,
                                                  SEA_STATES[3].tp_nominal)
    assert sc["sea"]["spectrum"] == "jonswap" and sc["sea"]["n_components"] == 8
    assert sc["setpoint"]["times"] == [0.0] and sc["setpoint"]["speeds"] == [3.0]
    assert sc["duration"] == 3.0
    assert sweep.cells[0].terminate is False and sweep.cells[0].profile == "default"


def test_axis_order_in_yaml_does_not_matter(tmp_path):
    """Cells are numbered in a fixed axis order, so reordering the YAML keeps ids and hash."""
    a = sw.load_sweep(SMOKE)
    path = _config(tmp_path, {"grid": {"target_speed": [3.0, 5], "sea_state": [1, 3]}},
                   merge_grid=False)
    b = sw.load_sweep(path)
    assert [c.params for c in a.cells] == [c.params for c in b.cells]
    assert a.config_hash == b.config_hash


def test_every_axis(tmp_path):
    """direction, current, hs/tp/gamma/spectrum and a dotted env option each shape the cells."""
    path = _config(tmp_path, {"grid": {
        "hs": [0.5], "tp": [6.0], "gamma": [1.0, 3.3], "spectrum": ["pierson_moskowitz"],
        "direction": [1, -1], "current": [0.0, 0.5], "target_speed": [4],
        "env": {"termination.tension_floor": [0.0, 1.0], "control_frequency": [50]}}},
        merge_grid=False)
    sweep = sw.load_sweep(path)
    assert len(sweep.cells) == 2 * 2 * 2 * 2
    assert sweep.axes[:8] == ["spectrum", "hs", "tp", "gamma", "direction", "current",
                              "target_speed", "env.control_frequency"]
    c = next(c for c in sweep.cells if c.params["direction"] == -1
             and c.params["current"] == 0.5 and c.params["env.termination.tension_floor"] == 1.0)
    sea = c.scenario["sea"]
    assert (sea["hs"], sea["tp"], sea["direction"], sea["current_tidal"]) == (0.5, 6.0, -1, 0.5)
    assert c.env_kwargs["termination"] == {"tension_floor": 1.0}
    # a regular base sea stays regular: direction flips its components
    path = _config(tmp_path, {"grid": {"direction": [-1], "current": [0.25]}, "sea": {}},
                   "regular.yaml", merge_grid=False)
    (cell,) = sw.load_sweep(path).cells
    assert [c["direction"] for c in cell.scenario["sea"]["components"]] == [-1, -1]
    assert cell.scenario["sea"]["current_tidal"] == 0.25


def test_shipped_sea_states_config():
    """configs/sweeps/sea_states.yaml: 6 sea states x 5 speeds, with FSVC/PID at least."""
    sweep = sw.load_sweep(SEA_STATES_CFG, policies=["fsvc", "pid"])
    assert len(sweep.cells) == 30 and len(sweep.units()) == 60
    assert sweep.axis_values == {"sea_state": [0, 1, 2, 3, 4, 5],
                                 "target_speed": [2.0, 3.0, 4.0, 5.0, 6.0]}
    assert sweep.duration == 30.0 and len(sweep.seeds) >= 3
    assert (sweep.heatmap_x, sweep.heatmap_y) == ("target_speed", "sea_state")
    if all((PRETRAINED_DIR / n).is_dir() for n in SHIPPED):
        full = sw.load_sweep(SEA_STATES_CFG)
        assert [p.label for p in full.policies] == ["fsvc", "pid", *SHIPPED]


def test_shipped_cable_config():
    """configs/sweeps/cable.yaml sweeps the cable model as an env option, both values in every
    sea state."""
    sweep = sw.load_sweep(ROOT / "configs" / "sweeps" / "cable.yaml")
    assert len(sweep.cells) == 8 and [p.label for p in sweep.policies] == ["fsvc", "pid"]
    assert sweep.axis_values["env.cable"] == ["rigid", "elastic"]
    assert {c.env_kwargs["cable"] for c in sweep.cells} == {"rigid", "elastic"}
    assert sweep.heatmap_x == "env.cable" and sweep.duration == 60.0


# --- the outputs ----------------------------------------------------------------------------

def test_outputs_and_columns(smoke_run):
    sweep, out, result = smoke_run
    for name in ("sweep.json", "episodes.csv", "summary.csv", "summary.md"):
        assert (out / name).is_file()
    for metric in ("mean_abs_eV_cm_s", "violation_rate"):
        for pol in ("fsvc", "pid"):
            assert (out / f"heatmap_{metric}_{pol}.png").stat().st_size > 1000
    assert sorted(p.name for p in (out / "cells").iterdir()) == [
        f"c000{i}.yaml" for i in range(4)]
    assert len(list((out / "journal").glob("*.json"))) == 8
    rows = _read(out / "episodes.csv")
    assert list(rows[0]) == [*EPISODE_COLUMNS, "sea_state", "target_speed", *sw.PROVENANCE_COLUMNS]
    assert len(rows) == 16 and not any(r["error"] for r in rows)
    # grid order: cell, then policy, then seed
    assert [(r["cell"], r["policy"], r["seed"]) for r in rows[:5]] == [
        ("c0000", "fsvc", "0"), ("c0000", "fsvc", "1"), ("c0000", "pid", "0"),
        ("c0000", "pid", "1"), ("c0001", "fsvc", "0")]
    assert {r["config_hash"] for r in rows} == {sweep.config_hash}
    assert rows[0]["uavbuoy_gym_version"] and rows[0]["sea_state"] == "1"
    summary = _read(out / "summary.csv")
    assert len(summary) == 8
    for col in ("cell", "sea_state", "target_speed", "policy", "episodes", "errors",
                "mean_abs_eV_cm_s_mean", "mean_abs_eV_cm_s_std", "violation_rate",
                "success_rate"):
        assert col in summary[0]
    md = (out / "summary.md").read_text()
    assert "| c0003 | 3 | 5 | pid |" in md and "## violation_rate, fsvc" in md
    assert result.failed_units == 0 and result.ran_units == 8


def test_cell_is_evaluated_like_uavbuoy_evaluate(smoke_run):
    """A cell's rows are what ``evaluate`` gives for the cell's scenario file."""
    sweep, out, _ = smoke_run
    rows, _ = evaluate(EvalSpec(policies=["pid"], scenarios=[str(out / "cells" / "c0002.yaml")],
                                seeds=[0, 1], terminate=False,
                                env_kwargs={"episode_duration": 3.0}))
    mine = [r for r in _read(out / "episodes.csv") if r["cell"] == "c0002" and r["policy"] == "pid"]
    for a, b in zip(rows, mine, strict=True):
        assert float(b["mean_abs_eV_cm_s"]) == pytest.approx(a["mean_abs_eV_cm_s"], rel=1e-5)
        assert b["phases"] == a["phases"]
        assert int(b["n_violations"]) == a["n_violations"]


def test_one_and_two_workers_agree(smoke_run, tmp_path):
    sweep, out, _ = smoke_run
    res = sw.run_sweep(sw.load_sweep(SMOKE), tmp_path / "two", workers=2, progress=False)
    assert res.ran_units == 8
    assert (_text_without(tmp_path / "two" / "episodes.csv", "git_commit")
            == _text_without(out / "episodes.csv", "git_commit"))


def test_rerun_skips_journaled_units(smoke_run):
    sweep, out, _ = smoke_run
    before = (out / "episodes.csv").read_text()
    res = sw.run_sweep(sweep, out, workers=2, progress=False)
    assert (res.ran_units, res.skipped_units) == (0, 8)
    assert (out / "episodes.csv").read_text() == before


def test_other_config_refused(smoke_run, tmp_path):
    _, out, _ = smoke_run
    other = sw.load_sweep(_config(tmp_path, {"seeds": 3}))
    listing = sorted(p.name for p in out.rglob("*"))
    with pytest.raises(ConfigError, match=r"different sweep config.*differs in: seeds"):
        sw.run_sweep(other, out, progress=False)
    assert sorted(p.name for p in out.rglob("*")) == listing
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="not a sweep folder"):
        sw.run_sweep(other, foreign, progress=False)


# --- fault tolerance ------------------------------------------------------------------------

def _sweep_cmd(config: Path, out: Path, workers: int = 2) -> list[str]:
    return [sys.executable, "-m", "agents.sweep", str(config), "--out", str(out),
            "--workers", str(workers), "--no-progress", "--no-plots"]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def test_kill_9_and_resume(smoke_run, tmp_path):
    """kill -9 the sweep after some units are journaled; the same command finishes it without
    recomputing them, and episodes.csv is the uninterrupted run's."""
    _, ref, _ = smoke_run
    out = tmp_path / "killed"
    journal = out / "journal"
    proc = subprocess.Popen(_sweep_cmd(SMOKE, out), cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.is_dir() and len(list(journal.glob("*.json"))) >= 2:
            break
        time.sleep(0.01)
    assert proc.poll() is None, "the sweep finished before it could be killed"
    running = [int(p.read_text() or 0) for p in (journal / ".running").iterdir()]
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    kept = {p.name: p.read_bytes() for p in journal.glob("*.json")}
    assert 2 <= len(kept) < 8, f"{len(kept)} units journaled at the kill"
    assert not (out / "episodes.csv").exists()
    # the orphaned workers notice and exit
    workers = {json.loads(b)["pid"] for b in kept.values()} | set(running)
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in workers if p) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(p) for p in workers if p), "orphaned sweep workers are still running"

    done = subprocess.run(_sweep_cmd(SMOKE, out), cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"ran {8 - len(kept)} units, {len(kept)} were journaled" in done.stdout
    for name, data in kept.items():  # finished units were not recomputed
        assert (journal / name).read_bytes() == data
    assert (_text_without(out / "episodes.csv", "git_commit")
            == _text_without(ref / "episodes.csv", "git_commit"))


def test_killed_worker_is_survived(smoke_run, tmp_path):
    """A worker killed mid-unit breaks the pool; its units are rerun and nothing is lost."""
    _, ref, _ = smoke_run
    out = tmp_path / "crash"
    markers = out / "journal" / ".running"
    proc = subprocess.Popen(_sweep_cmd(SMOKE, out), cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and time.monotonic() < deadline and proc.poll() is None:
        for m in markers.glob("*") if markers.is_dir() else []:
            try:
                pid = int(m.read_text())
                os.kill(pid, signal.SIGKILL)
            except (OSError, ValueError):
                continue
            killed = pid
            break
        time.sleep(0.01)
    stdout, stderr = proc.communicate(timeout=300)
    assert killed is not None, "no worker was seen running a unit"
    assert proc.returncode == 0, stderr
    assert (_text_without(out / "episodes.csv", "git_commit")
            == _text_without(ref / "episodes.csv", "git_commit"))


def _inject(monkeypatch, action):
    """Make PID's episodes on cell c0001 fail with ``action``."""
    real = sw._episode

    def episode(env, policy, seed, record):
        if env.unwrapped.scenario.name.endswith("c0001") and type(policy).__name__ == "PIDPolicy":
            action()
        return real(env, policy, seed, record)

    monkeypatch.setattr(sw, "_episode", episode)


def test_failing_unit_is_recorded(smoke_run, tmp_path, monkeypatch, capsys):
    _, ref, _ = smoke_run

    def boom():
        raise RuntimeError("injected failure")

    _inject(monkeypatch, boom)
    out = tmp_path / "fail"
    status = _cli(["sweep", str(SMOKE), "--out", str(out), "--workers", "1", "--no-progress",
                   "--no-plots"])
    assert status == 1
    assert "1 units recorded errors" in capsys.readouterr().err
    rows = _read(out / "episodes.csv")
    bad = [r for r in rows if r["error"]]
    assert [(r["cell"], r["policy"], r["seed"]) for r in bad] == [
        ("c0001", "pid", "0"), ("c0001", "pid", "1")]
    assert bad[0]["error"] == "RuntimeError: injected failure" and bad[0]["mean_abs_eV_cm_s"] == ""
    assert len(rows) == 16
    summary = {(r["cell"], r["policy"]): r for r in _read(out / "summary.csv")}
    failed = summary[("c0001", "pid")]
    assert (failed["errors"], failed["episodes"]) == ("2", "0")
    entry = json.loads((out / "journal" / "c0001__pid.json").read_text())
    assert "injected failure" in entry["traceback"]
    # fixed, --retry-failed reruns just that unit
    monkeypatch.undo()
    assert _cli(["sweep", str(SMOKE), "--out", str(out), "--workers", "1", "--no-progress",
                 "--no-plots", "--retry-failed"]) == 0
    assert "ran 1 units, 7 were journaled" in capsys.readouterr().out
    assert (_text_without(out / "episodes.csv", "git_commit")
            == _text_without(ref / "episodes.csv", "git_commit"))


def test_unit_that_kills_its_worker_is_recorded(tmp_path, monkeypatch):
    """A unit whose worker dies twice (in the pool, then alone) is an error; the rest runs."""
    _inject(monkeypatch, lambda: os._exit(3))
    res = sw.run_sweep(sw.load_sweep(SMOKE), tmp_path / "died", workers=2, progress=False,
                       plots=False, start_method="fork")  # fork: the workers see the patch
    bad = [r for r in res.rows if r["error"]]
    assert {(r["cell"], r["policy"]) for r in bad} == {("c0001", "pid")}
    assert bad[0]["error"].startswith("WorkerDied")
    assert len(res.rows) == 16 and res.failed_units == 1


# --- refusals -------------------------------------------------------------------------------

def _bad_agent(tmp_path: Path, corrupt: bool) -> str:
    folder = tmp_path / ("corrupt_agent" if corrupt else "no_model_agent")
    folder.mkdir()
    (folder / "meta.json").write_text(json.dumps({"algo": "ppo", "env_id": "uavbuoy/UAVBuoy-v0"}))
    if corrupt:
        (folder / "model.zip").write_bytes(b"this is not a zip file")
    return str(folder)


BAD = {
    "unknown key": ({"speeds": [1]}, "speeds: unknown key"),
    "unknown axis": ({"grid": {"speed": [3.0]}}, "grid.speed: unknown axis"),
    "empty axis": ({"grid": {"sea_state": [1], "target_speed": []}},
                   "grid.target_speed: empty axis"),
    "unknown policy": ({"policies": ["fsvc", "nosuch"]}, "policies.1: policy 'nosuch'"),
    "sea state 7": ({"grid": {"sea_state": [1, 7]}},
                    "grid.sea_state.1: unknown WMO sea-state code 7"),
    "negative speed": ({"grid": {"target_speed": [3.0, -1.0]}},
                       "grid.target_speed.1: must be >= 0"),
    "speed beyond thrust": ({"grid": {"target_speed": [40.0]}},
                            "grid.target_speed.0 = 40.0: setpoint.speeds.0: 40.0 m/s is beyond"),
    "duplicate value": ({"grid": {"target_speed": [3, 3.0]}}, "grid.target_speed: 3.0 given twice"),
    "unknown env option": ({"env": {"terminate": False, "frequency": 5}},
                           "env.frequency: unknown env option"),
    "bad env value": ({"grid": {"env": {"control_frequency": [50, -5]}}},
                      "grid.env.control_frequency.1 = -5: control_frequency"),
    "physics rate": ({"env": {"control_frequency": 30}},
                     "env.control_frequency: 30.0 Hz is not the physics rate"),
    "reserved env option": ({"env": {"episode_duration": 5}},
                            "env.episode_duration: set by the sweep (use duration)"),
    "bad heatmap metric": ({"heatmap": {"metrics": ["speed"]}},
                           "heatmap.metrics.0: unknown metric 'speed'"),
    "irregular without tp": ({"grid": {"hs": [1.0]}, "sea": {}, "base_scenario": "icra2021_c1"},
                             "sea.tp: an irregular sea"),
    "bad seeds": ({"seeds": 0}, "seeds: must be a positive count"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_config_refused(case, tmp_path, capsys):
    update, message = BAD[case]
    config = _config(tmp_path, update, merge_grid=case != "irregular without tp")
    out = tmp_path / "out"
    assert _cli(["sweep", str(config), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("uavbuoy: error: ") and err.count("\n") == 1, err
    assert message in err, err
    assert not out.exists()


@pytest.mark.parametrize("corrupt", [False, True], ids=["missing_model", "corrupt_model"])
def test_unreadable_model_refused(corrupt, tmp_path, capsys):
    config = _config(tmp_path, {"policies": ["fsvc", _bad_agent(tmp_path, corrupt)]})
    out = tmp_path / "out"
    assert _cli(["sweep", str(config), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "policies.1: " in err and err.count("\n") == 1, err
    assert ("cannot load the agent" if corrupt else "model.zip is missing") in err
    assert not out.exists()


def test_dry_run_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    assert _cli(["sweep", str(SMOKE), "--out", str(out), "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert "4 cells x 2 policies x 2 seeds = 16 episodes" in text and "c0003: sea_state=3" in text
    assert not out.exists()


# --- Ray ------------------------------------------------------------------------------------

def test_ray_backend(smoke_run, tmp_path):
    ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'ray[default]')")
    _, ref, _ = smoke_run
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        res = sw.run_sweep(sw.load_sweep(SMOKE), tmp_path / "ray", backend="ray",
                           progress=False, plots=False)
    finally:
        ray.shutdown()
    assert res.ran_units == 8 and res.failed_units == 0
    assert (_text_without(tmp_path / "ray" / "episodes.csv", "git_commit")
            == _text_without(ref / "episodes.csv", "git_commit"))
