"""Bad scenario input: one clear line naming the key and what is allowed, exit status 2, no
traceback, and no output file (``uavbuoy simulate BAD.yaml --controller fsvc --out X.csv``)."""

from __future__ import annotations

import copy
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from agents.cli import main

ROOT = Path(__file__).resolve().parents[1]
C1 = ROOT / "configs" / "scenarios" / "icra2021_c1.yaml"


def _deep_update(base, update):
    out = copy.deepcopy(base)
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_update(out[key], value)
        else:
            out[key] = value
    return out


def _variant(tmp_path, update, name="bad.yaml"):
    """C1 with ``update`` merged in, written to ``tmp_path / name``."""
    data = _deep_update(yaml.safe_load(C1.read_text()), update)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def _bad_file(tmp_path, kind):
    if kind == "missing":
        return tmp_path / "no_such_scenario.yaml"
    path = tmp_path / f"{kind}.yaml"
    path.write_text({"invalid_yaml": "name: c1\nsea: [unclosed\n",
                     "not_a_mapping": "- a\n- b\n",
                     "empty": ""}[kind])
    return path



NO_BUG = ()
# (id, override of C1, dotted key the message must name, hint it must give, xfail marks)
CASES = [
    ("unknown_top_level_key", {"durration": 5.0}, "durration", "allowed: name, description",
     NO_BUG),
    ("unknown_sea_key", {"sea": {"componets": []}}, "sea.componets",
     "unknown key; allowed: components, current_tidal, current_wind", NO_BUG),
    ("unknown_initial_key", {"initial": {"alpah": 0.5}}, "initial.alpah",
     "unknown key; allowed: x_b, buoy_height_above_surface, alpha", NO_BUG),
    ("unknown_component_key", {"sea": {"components": [{"amplitude": 0.1, "period": 5,
                                                       "phse": 0.0}]}},
     "sea.components.0.phse", "unknown key; allowed: amplitude, period, direction, phase",
     NO_BUG),
    ("unknown_setpoint_key", {"setpoint": {"speed": [5.0, 3.0]}}, "setpoint.speed",
     "unknown key; allowed: times, speeds, filter_time_constant", NO_BUG),
    ("unknown_plant_key", {"plant": {"buoy": {"mas": 3}}}, "plant.buoy.mas",
     "allowed: added_mass_heave", NO_BUG),
    ("unknown_option", {"plant": {"options": {"integrater": "rk4"}}}, "plant.options.integrater",
     "allowed:", NO_BUG),
    ("duration_type", {"duration": "long"}, "duration", "valid number", NO_BUG),
    ("components_type", {"sea": {"components": 5}}, "sea.components", "valid tuple", NO_BUG),
    ("plant_not_mapping", {"plant": "heavy"}, "plant", "expected a mapping", NO_BUG),
    ("buoy_sinks", {"plant": {"buoy": {"mass": 60}}}, "plant.buoy.mass", "must be below",
     NO_BUG),
    ("negative_amplitude", {"sea": {"components": [{"amplitude": -0.1, "period": 5.0}]}},
     "sea.components.0.amplitude", "greater than or equal to 0", NO_BUG),
    ("negative_period", {"sea": {"components": [{"amplitude": 0.1, "period": -5.0}]}},
     "sea.components.0.period", "greater than 0", NO_BUG),
    ("zero_period", {"sea": {"components": [{"amplitude": 0.1, "period": 0}]}},
     "sea.components.0.period", "greater than 0", NO_BUG),
    ("bad_direction", {"sea": {"components": [{"amplitude": 0.1, "period": 5, "direction": 2}]}},
     "sea.components.0.direction", "should be -1 or 1", NO_BUG),
    ("zero_step", {"plant": {"options": {"dt": 0}}}, "plant.options.dt", "greater than 0",
     NO_BUG),
    ("negative_step", {"plant": {"options": {"dt": -0.002}}}, "plant.options.dt",
     "greater than 0", NO_BUG),
    ("zero_cable", {"plant": {"cable": {"length": 0}}}, "plant.cable.length", "greater than 0",
     NO_BUG),
    ("negative_cable", {"plant": {"cable": {"length": -7}}}, "plant.cable.length",
     "greater than 0", NO_BUG),
    ("unknown_integrator", {"plant": {"options": {"integrator": "rk45"}}},
     "plant.options.integrator", "'euler' or 'rk4'", NO_BUG),
    ("setpoint_too_fast", {"setpoint": {"speeds": [50, 3]}}, "setpoint.speeds",
     "allowed: 0 to 12.68 m/s", NO_BUG),
    ("setpoint_lengths", {"setpoint": {"speeds": [5.0]}}, "setpoint", "need the same", NO_BUG),
    ("alpha_out_of_range", {"initial": {"alpha": 2.0}}, "initial.alpha", "less than 1.57",
     NO_BUG),
    ("negative_duration", {"duration": -1.0}, "duration", "greater than 0", NO_BUG),
    ("nan_duration", {"duration": float("nan")}, "duration", "finite number", NO_BUG),
    ("unknown_profile", {"profile": "icra2022"}, "profile", "allowed: default, icra2021",
     NO_BUG),
]
# (id, hint, xfail marks); the files are made by _bad_file
FILE_CASES = [
    ("missing", "cannot read scenario file", NO_BUG),
    ("invalid_yaml", "not valid YAML", NO_BUG),
    ("not_a_mapping", "expected a mapping at the top level", NO_BUG),
    ("empty", "expected a mapping at the top level", NO_BUG),
]
UPDATES = {c[0]: c[1] for c in CASES}
ALL_IDS = [c[0] for c in CASES] + [c[0] for c in FILE_CASES]


def _simulate(path, out, capsys):
    rc = main(["simulate", str(path), "--controller", "fsvc", "--out", str(out)])
    captured = capsys.readouterr()
    return rc, captured.out, captured.err


def _check_one_line_error(rc, out_text, err, out_csv):
    assert rc == 2
    assert out_text == ""
    assert "Traceback" not in err
    assert err.startswith("uavbuoy: error: ")
    assert err.endswith("\n") and err.count("\n") == 1, err  # one line
    assert not out_csv.exists()
    assert not any(out_csv.parent.glob("*.tmp"))


@pytest.mark.parametrize(
    ("update", "key", "hint"),
    [pytest.param(u, k, h, id=i, marks=m) for i, u, k, h, m in CASES],
)
def test_bad_value_is_reported(tmp_path, capsys, update, key, hint):
    """The message is one line that names the file, the dotted key and the allowed range or
    type; the exit status is 2 and no CSV is written."""
    path = _variant(tmp_path, update)
    out_csv = tmp_path / "out" / "x.csv"
    rc, out_text, err = _simulate(path, out_csv, capsys)
    _check_one_line_error(rc, out_text, err, out_csv)
    assert str(path) in err
    assert f" {key}" in err or f"{key}:" in err or f"{key}[" in err, err
    assert hint in err, err


@pytest.mark.parametrize(
    ("case_id", "hint"), [pytest.param(i, h, id=i, marks=m) for i, h, m in FILE_CASES]
)
def test_bad_file_is_reported(tmp_path, capsys, case_id, hint):
    """Missing file, invalid YAML, a YAML that is not a mapping: one line naming the file."""
    path = _bad_file(tmp_path, case_id)
    out_csv = tmp_path / "out" / "x.csv"
    rc, out_text, err = _simulate(path, out_csv, capsys)
    _check_one_line_error(rc, out_text, err, out_csv)
    assert str(path) in err
    assert hint in err


@pytest.mark.parametrize("case_id", ALL_IDS)
def test_every_bad_input_exits_2_without_output(tmp_path, capsys, case_id):
    """Every bad input above, including those whose message is still defective: status 2, an
    ``uavbuoy: error:`` message on stderr, no traceback, nothing on stdout, no CSV."""
    if case_id in UPDATES:
        path = _variant(tmp_path, UPDATES[case_id])
    else:
        path = _bad_file(tmp_path, case_id)
    out_csv = tmp_path / "out" / "x.csv"
    rc, out_text, err = _simulate(path, out_csv, capsys)
    assert rc == 2
    assert out_text == ""
    assert err.startswith("uavbuoy: error: ") and "Traceback" not in err
    assert not out_csv.exists()


def test_existing_output_is_left_alone(tmp_path, capsys):
    """A bad scenario does not truncate or replace an existing output file."""
    out_csv = tmp_path / "x.csv"
    out_csv.write_text("previous\n")
    rc, _, _ = _simulate(_variant(tmp_path, {"duration": "long"}), out_csv, capsys)
    assert rc == 2
    assert out_csv.read_text() == "previous\n"


def _console_script():
    exe = Path(sys.executable).with_name("uavbuoy")
    if exe.exists():
        return str(exe)
    found = shutil.which("uavbuoy")
    if found is None:
        pytest.skip("the uavbuoy console script is not installed")
    return found


def test_console_script_exit_status(tmp_path):
    """The installed ``uavbuoy`` script, as a subprocess: exit status 2, a one-line message
    naming sea.components.0.amplitude on stderr, no traceback, no CSV."""
    path = _variant(tmp_path, {"sea": {"components": [{"amplitude": -0.1, "period": 5.0}]}})
    out_csv = tmp_path / "out" / "x.csv"
    proc = subprocess.run(
        [_console_script(), "simulate", str(path), "--controller", "fsvc", "--out", str(out_csv)],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stdout == ""
    assert proc.stderr.count("\n") == 1
    assert "sea.components.0.amplitude" in proc.stderr
    assert "greater than or equal to 0" in proc.stderr
    assert not out_csv.exists()
