"""The ``uavbuoy`` command line: ``simulate`` writes the closed-loop trace as CSV, ``reproduce``
writes Table II and the figures."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pytest

from agents.cli import SIMULATE_COLUMNS, main

ROOT = Path(__file__).resolve().parents[1]
C1 = ROOT / "configs" / "scenarios" / "icra2021_c1.yaml"
HEADER_START = ("t,x_b,z_b,xdot_b,zdot_b,alpha,alpha_dot,theta_u,x_u,z_u,u1_cmd,u2_cmd,tension,"
                "V_bar,V_im")


def _simulate(tmp_path, capsys, *extra):
    out = tmp_path / "run" / "x.csv"
    rc = main(["simulate", str(C1), "--controller", "fsvc", "--out", str(out), *extra])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert captured.err == ""
    assert captured.out.strip() == f"wrote {out}"
    header = out.read_text().split("\n", 1)[0].split(",")
    return header, np.loadtxt(out, delimiter=",", skiprows=1)


@pytest.fixture(scope="module")
def icra_csv(tmp_path_factory):
    """``uavbuoy simulate icra2021_c1.yaml --controller fsvc`` (header, data)."""
    out = tmp_path_factory.mktemp("cli") / "c1_fsvc.csv"
    assert main(["simulate", str(C1), "--controller", "fsvc", "--out", str(out)]) == 0
    header = out.read_text().split("\n", 1)[0].split(",")
    return header, np.loadtxt(out, delimiter=",", skiprows=1)


def test_simulate_csv_layout(icra_csv):
    """Header starts t,x_b,...,V_bar,V_im; 30001 rows (60 s at 2 ms plus t = 0); z absolute with
    z_b(0) = 10.0625 m and z_u(0) = 15.01225 m; t from 0 to 60 s."""
    header, data = icra_csv
    assert ",".join(header).startswith(HEADER_START)
    assert tuple(header[: len(SIMULATE_COLUMNS)]) == SIMULATE_COLUMNS
    assert len(set(header)) == len(header)
    assert data.shape == (30001, len(header))
    col = {name: data[:, i] for i, name in enumerate(header)}
    assert col["z_b"][0] == 10.0625
    assert col["z_u"][0] == pytest.approx(15.0122475, abs=1e-7)
    assert col["t"][0] == 0.0 and col["t"][-1] == pytest.approx(60.0, abs=1e-9)
    np.testing.assert_allclose(np.diff(col["t"]), 0.002, atol=1e-12)


def test_simulate_csv_equals_closed_loop_trace(icra_csv, run_case):
    """Every column of the CSV equals the closed_loop trace bit for bit (%.17g round-trips)."""
    header, data = icra_csv
    tr, _ = run_case("C1", "icra2021", "fsvc")
    assert set(header) == set(tr.names)
    for i, name in enumerate(header):
        np.testing.assert_array_equal(data[:, i], tr[name], err_msg=name)


def test_simulate_profile_option(tmp_path, capsys, icra_csv, run_case):
    """``--profile default`` runs the default physics: the numbers change (x_b(60) moves by
    centimetres) and equal that profile's closed_loop trace."""
    header, data = _simulate(tmp_path, capsys, "--profile", "default")
    icra_header, icra = icra_csv
    assert header == icra_header
    col = {name: data[:, i] for i, name in enumerate(header)}
    tr, _ = run_case("C1", "default", "fsvc")
    for name in ("x_b", "z_b", "alpha", "u1_cmd", "tension"):
        np.testing.assert_array_equal(col[name], tr[name], err_msg=name)
    x_icra = icra[-1, header.index("x_b")]
    assert abs(col["x_b"][-1] - x_icra) > 1e-3
    # same initial conditions, different physics from the first step on
    assert col["z_b"][0] == 10.0625
    assert not np.array_equal(col["tension"], icra[:, header.index("tension")])


def test_simulate_unknown_controller_is_a_usage_error(tmp_path, capsys):
    """argparse rejects an unknown controller with status 2 and names the choices."""
    with pytest.raises(SystemExit) as exc:
        main(["simulate", str(C1), "--controller", "lqr", "--out", str(tmp_path / "x.csv")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'lqr'" in err and "fsvc" in err and "pid" in err
    assert not (tmp_path / "x.csv").exists()


#: the PID's slack time in the default profile's C2 (s) and its tolerance (s), as
#: tests/test_cable.py::test_slack_report_numbers pins it and says why (a chaotic episode)
SLACK_TIME_S = 7.47
SLACK_TIME_TOL_S = 0.02


def _check_table(path):
    rows = list(csv.DictReader(path.open()))
    assert list(rows[0]) == ["profile", "case", "controller", "metric", "ours", "paper"]
    # 2 profiles x 2 cases x 2 controllers x 12 metrics
    assert len(rows) == 96
    keys = {(r["profile"], r["case"], r["controller"], r["metric"]): r for r in rows}
    assert len(keys) == 96
    assert float(keys[("default", "C2", "pid", "slack_time_s")]["ours"]) == pytest.approx(
        SLACK_TIME_S, abs=SLACK_TIME_TOL_S)
    c1_fsvc = keys[("icra2021", "C1", "fsvc", "mean_abs_eV_cm_s")]
    assert float(c1_fsvc["ours"]) == pytest.approx(1.25324, abs=1e-5)
    assert float(c1_fsvc["paper"]) == 1.3
    c1_pid_z = keys[("icra2021", "C1", "pid", "mean_abs_ez_cm")]
    assert float(c1_pid_z["ours"]) == pytest.approx(16.5469, abs=1e-4)
    assert float(c1_pid_z["paper"]) == 16.1
    c2_pid_t = keys[("icra2021", "C2", "pid", "min_tension_N")]
    assert float(c2_pid_t["ours"]) == pytest.approx(-0.991896, abs=1e-5)
    assert c2_pid_t["paper"] == ""
    energy = keys[("icra2021", "C2", "fsvc", "energy_kJ")]
    assert float(energy["ours"]) == pytest.approx(57.2277, abs=1e-3)
    assert float(energy["paper"]) == 57.0
    return keys


def test_reproduce_without_figures(tmp_path, capsys):
    """``uavbuoy reproduce --no-figures``: table2.csv with 96 rows (profile x case x controller
    x metric, the paper's value beside V, z_u and energy), Table II and the slack report
    printed, no PNG."""
    assert main(["reproduce", "--no-figures", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "Table II, `icra2021` profile" in printed and "Table II, `default` profile" in printed
    assert "| C1 | 19.96 [20.0] | 1.25 [1.3] | 16.55 [16.1] | 1.77 [1.8] |" in printed
    slack = re.search(r"\| time the cable carries no tension \(s\) \| 0\.348 \(T < 0\) \| "
                      r"(\d+\.\d+) \(slack, in 14 phases\) \|", printed)
    assert slack, printed
    assert float(slack.group(1)) == pytest.approx(SLACK_TIME_S, abs=SLACK_TIME_TOL_S)
    _check_table(tmp_path / "table2.csv")
    assert not list(tmp_path.glob("*.png"))


def test_reproduce_with_figures(tmp_path, capsys):
    """``agents.reproduce.run(out, figures=True)``: table2.csv plus the four figure PNGs of
    Figs. 3-6 (about 2 s once the runs are compiled)."""
    from agents.reproduce import run

    rows = run(tmp_path, figures=True)
    assert len(rows) == 8
    _check_table(tmp_path / "table2.csv")
    names = sorted(p.name for p in tmp_path.glob("*.png"))
    assert names == ["fig3_velocity_altitude.png", "fig4_alpha_theta.png",
                     "fig5_constraints.png", "fig6_commands.png", "slack_pid_c2.png"]
    for name in names:
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    assert not list(tmp_path.glob("*.tmp"))
    capsys.readouterr()
