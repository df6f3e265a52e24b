"""Reproduction of the paper: the authors' C1 traces (shared/reference), Table II, the slack
cable of C2-PID and the energy column, under the ``icra2021`` profile."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from agents.paper import TABLE_II, TRACE_C1_PID_ZU_CM
from agents.reference import load_reference

CONTROLLERS = ("fsvc", "pid")

# issue thresholds (max abs deviation from the authors' traces over 60 s at 10 ms)
POSITIONS = ("x_b", "z_b", "x_u", "z_u")
VELOCITIES = ("xdot_b", "zdot_b", "alpha_dot")
ANGLES = ("alpha", "theta_u", "theta_cmd")
FORCES = ("u1_cmd", "tension")
ISSUE_LIMITS = {**dict.fromkeys(POSITIONS, 1e-4), **dict.fromkeys(VELOCITIES, 1e-5),
                **dict.fromkeys(ANGLES, 1e-6), **dict.fromkeys(FORCES, 1e-4)}

# measured max abs deviations (fsvc, pid); the regression bounds below sit above them
MEASURED = {
    "x_b": (2.22e-8, 2.16e-8), "z_b": (1.5e-12, 1.4e-12), "x_u": (2.22e-8, 2.16e-8),
    "z_u": (1.8e-11, 6.4e-11), "xdot_b": (5.6e-10, 5.5e-10), "zdot_b": (1.3e-12, 5.3e-13),
    "alpha_dot": (4.0e-12, 5.2e-12), "alpha": (3.8e-12, 1.3e-11), "theta_u": (6.5e-11, 7.7e-11),
    "theta_cmd": (2.4e-10, 1.18e-8), "u1_cmd": (6.4e-9, 1.0e-7), "u2_cmd": (1.0e-8, 4.2e-7),
    "tension": (5.4e-8, 4.7e-8), "V_bar": (5.6e-10, 5.6e-10), "V_im": (3.0e-13, 2.8e-13),
}
REGRESSION_LIMITS = {
    **dict.fromkeys(POSITIONS, 1e-6), **dict.fromkeys(VELOCITIES, 1e-8),
    "alpha": 1e-8, "theta_u": 1e-8, "theta_cmd": 1e-7,  # PID theta_cmd: 1.18e-8
    "u1_cmd": 1e-6, "tension": 1e-6, "u2_cmd": 2e-6, "V_bar": 1e-8, "V_im": 1e-10,
}


@pytest.fixture(scope="module", params=CONTROLLERS)
def traces(request, run_case):
    """(controller, our C1 icra2021 trace at 2 ms, the authors' trace at 10 ms)."""
    ref = load_reference(request.param)
    if ref is None:
        pytest.skip("the authors' C1 traces (shared/reference/C1_simulink_traces.npz, or "
                    "$UAVBUOY_REFERENCE_DIR) are not available")
    tr, _ = run_case("C1", "icra2021", request.param)
    return request.param, tr, ref


def _deviations(tr, ref):
    np.testing.assert_array_equal(tr["t"][::5], ref["t"])
    return {k: float(np.max(np.abs(tr[k][::5] - ref[k]))) for k in REGRESSION_LIMITS}


def test_c1_matches_authors_traces(traces):
    """C1, 60 s from the initial conditions, every 5th sample against the authors' 10 ms
    traces: <= 1e-4 m in positions, 1e-5 m/s in velocities, 1e-6 rad in angles, 1e-4 N in
    u_1c and the tension (the issue's thresholds)."""
    _, tr, ref = traces
    assert len(ref["t"]) == 6001 and len(tr["t"]) == 30001
    dev = _deviations(tr, ref)
    bad = {k: dev[k] for k, lim in ISSUE_LIMITS.items() if not dev[k] <= lim}
    assert not bad, bad


def test_c1_regression_bounds(traces):
    """Tighter regression bounds on the same comparison: 1e-6 m, 1e-8 m/s, 1e-8 rad (1e-7 for
    the pitch command), 1e-6 N; measured about 2.2e-8 m, 5.6e-10 m/s, 7.7e-11 rad (1.2e-8 for
    the PID's pitch command), 1.0e-7 N."""
    ctrl, tr, ref = traces
    dev = _deviations(tr, ref)
    bad = {k: (dev[k], lim) for k, lim in REGRESSION_LIMITS.items() if not dev[k] <= lim}
    assert not bad, bad
    # the comparison is not vacuous: the deviations are where they were measured
    i = CONTROLLERS.index(ctrl)
    assert dev["x_b"] == pytest.approx(MEASURED["x_b"][i], rel=0.2)


# --------------------------------------------------------------------------------------
# initial values (spec section 8); these need no reference file


@pytest.mark.parametrize(
    ("case", "controller", "u1c0"),
    [("C1", "fsvc", 21.364), ("C1", "pid", 19.994), ("C2", "fsvc", 21.277), ("C2", "pid", 20.018)],
)
def test_initial_values(run_case, case, controller, u1c0):
    """Spec 8: u_1c(0) = 21.364 / 19.994 / 21.277 / 20.018 N, T(0) = 6.066 N, applied thrust
    a W_0 = 19.4029 N, theta_u(0) = 0.4882136 rad, z_b(0) = 10.0625 m; the FSVC's T-hat(0) = 5 N
    and alpha-bar(0) = 45.179 deg (the authors' altitude-filter initial state)."""
    tr, _ = run_case(case, "icra2021", controller)
    assert tr["u1_cmd"][0] == pytest.approx(u1c0, abs=5e-4)
    assert tr["tension"][0] == pytest.approx(6.066, abs=5e-4)
    assert tr["u1"][0] == pytest.approx(19.4029, abs=5e-5)
    assert tr["theta_u"][0] == pytest.approx(0.4882136, abs=5e-8)
    assert tr["z_b"][0] == pytest.approx(10.0625, abs=1e-12)
    assert tr["alpha"][0] == pytest.approx(math.pi / 4, abs=1e-15)
    if controller == "fsvc":
        assert tr["T_hat"][0] == 5.0
        assert math.degrees(tr["alpha_bar"][0]) == pytest.approx(45.1794, abs=1e-4)
    if case == "C2":  # buoy at rest relative to the water (spec 8)
        assert tr["xdot_b"][0] == pytest.approx(0.0949495, abs=5e-8)
        assert tr["zdot_b"][0] == pytest.approx(0.5439916, abs=5e-8)
        assert tr["V_bar"][0] == pytest.approx(0.0773982, abs=5e-8)  # V-bar(0) = u_s
        # V-bar -> V0 - u_s2 (spec 3.1); at 60 s the 5 -> 3 step (30 s, tau 3 s) has
        # (1 + 10) e^-10 of its 2 m/s left
        assert tr["V_bar"][-1] == pytest.approx(3.0 - 0.0175514 + 2 * 11 * math.exp(-10),
                                                abs=1e-6)
    else:
        assert tr["xdot_b"][0] == 0.0 and tr["V_bar"][0] == 0.0


# --------------------------------------------------------------------------------------
# Table II

# our icra2021 values: (case, controller) -> (V err cm/s, z_u err cm, energy kJ, min T N)
OURS = {
    ("C1", "pid"): (19.957589, 16.546867, 57.131045, 2.481292),
    ("C1", "fsvc"): (1.253243, 1.770508, 57.970601, 3.012640),
    ("C2", "pid"): (25.584082, 34.632704, 56.057568, -0.991896),
    ("C2", "fsvc"): (1.970505, 4.756684, 57.227722, 2.873787),
}
CELLS = list(OURS)


@pytest.mark.parametrize(("case", "controller"), CELLS)
def test_table2_tracking_errors(run_case, case, controller):
    """Mean |x_b' - V-bar| (cm/s) and mean |z_u - z_u-bar| (cm) round to the paper's Table II
    at 0.1, except C1-PID z_u (paper 16.1, the authors' traces 16.55, spec 10); pinned to 1e-3:
    C1 PID 19.9576 / 16.5469, FSVC 1.25324 / 1.77051; C2 PID 25.5841 / 34.6327,
    FSVC 1.97051 / 4.75668."""
    _, m = run_case(case, "icra2021", controller)
    v, z = m["mean_abs_eV_cm_s"], m["mean_abs_ez_cm"]
    paper = TABLE_II[(case, controller)]
    assert round(v, 1) == pytest.approx(paper["V"], abs=1e-9)
    if (case, controller) == ("C1", "pid"):
        assert 16.5 <= z <= 16.6
        assert z == pytest.approx(TRACE_C1_PID_ZU_CM, abs=0.005)
    else:
        assert round(z, 1) == pytest.approx(paper["z_u"], abs=1e-9)
    want_v, want_z, _, _ = OURS[(case, controller)]
    assert v == pytest.approx(want_v, abs=1e-3)
    assert z == pytest.approx(want_z, abs=1e-3)


@pytest.mark.parametrize(("case", "controller"), CELLS)
def test_table2_energy(run_case, case, controller):
    """Energy at 33 W/N of applied thrust within 0.5 % of the paper's column (measured
    57.13 / 57.97 / 56.06 / 57.23 kJ against 57.2 / 58.1 / 56.1 / 57.0, at most 0.40 %)."""
    _, m = run_case(case, "icra2021", controller)
    e = m["energy_kJ"]
    assert e == pytest.approx(TABLE_II[(case, controller)]["energy"], rel=0.005)
    assert e == pytest.approx(OURS[(case, controller)][2], abs=1e-3)


def test_c2_pid_slack_cable(run_case):
    """C2-PID: minimum tension -0.99 N and T < 0 for 0.736 s in all (368 samples, spec 2.9);
    pinned within two samples."""
    tr, m = run_case("C2", "icra2021", "pid")
    assert m["min_tension_N"] == pytest.approx(-0.99, abs=0.005)
    assert m["min_tension_N"] == pytest.approx(-0.991896, abs=1e-4)
    n_slack = int(np.count_nonzero(tr["tension"] < 0.0))
    assert abs(n_slack - 368) <= 2
    assert m["slack_time_s"] == pytest.approx(0.736, abs=2 * 0.002 + 1e-12)
    assert m["hanging_time_s"] == 0.0 and m["fly_over_time_s"] == 0.0


@pytest.mark.parametrize(("case", "controller"), [c for c in CELLS if c != ("C2", "pid")])
def test_cable_stays_taut(run_case, case, controller):
    """Every other run keeps T > 0 throughout; minima 2.4813 (C1 PID), 3.0126 (C1 FSVC),
    2.8738 N (C2 FSVC). Immersion stays within 19-29 % of the volume (spec 12)."""
    _, m = run_case(case, "icra2021", controller)
    assert m["min_tension_N"] == pytest.approx(OURS[(case, controller)][3], abs=1e-4)
    assert m["slack_time_s"] == 0.0
    assert m["min_immersion"] >= 0.19 and m["max_immersion"] <= 0.29


# regression pins of the default (physically consistent) profile, measured: with its elastic,
# slack-capable cable, and with the rigid one
DEFAULT_PROFILE = {
    ("default", "C1", "pid"): (19.488165, 19.349832, 61.504462),
    ("default", "C1", "fsvc"): (1.303398, 1.639873, 62.401224),
    ("default", "C2", "pid"): (41.164865, 42.692876, 61.453368),
    ("default", "C2", "fsvc"): (2.011765, 5.306327, 62.395405),
    ("default-rigid", "C1", "pid"): (19.489015, 19.350782, 61.504684),
    ("default-rigid", "C1", "fsvc"): (1.303509, 1.636282, 62.401227),
    ("default-rigid", "C2", "pid"): (25.013488, 35.688848, 60.565399),
    ("default-rigid", "C2", "fsvc"): (2.011831, 5.304413, 62.395419),
}
#: the PID's C2 run on the elastic cable goes slack and snaps taut again for 7.47 s, which
#: makes it chaotic: changes at the rounding level move it. Replacing the C library's
#: sin/cos/exp/log10 by the polynomials of uavbuoy_gym.elementary moved its mean |e_V| by
#: 0.17 %; their Horner steps as fused multiply-adds and the elastic cable's divisions as
#: multiplications by reciprocals by 0.62 % (41.027 -> 40.773 cm/s, z_u error -0.66 %,
#: energy +0.07 %); exp and log10 from tables and the polynomials in Estrin's scheme by
#: 0.96 % (-> 41.165 cm/s, z_u error +1.01 %, energy -0.10 %). Every other pinned run kept
#: its six digits each time. Its spread at the rounding level is thus about +-1 %.
DEFAULT_PROFILE_REL = {("default", "C2", "pid"): 2e-2}


@pytest.mark.parametrize(("profile", "case", "controller"), list(DEFAULT_PROFILE))
def test_default_profile_table2_regression(run_case, profile, case, controller):
    """Regression pins of Table II under the default profile (rod cable, heave friction, RK4),
    elastic and rigid cable: V and z_u errors and energy to 1e-3 relative (2e-2 for the chaotic
    slack run, DEFAULT_PROFILE_REL). The cable model
    matters only where the cable goes slack: the PID in C2 (slack 7.47 s in all, against
    0.348 s of negative tension on the rigid cable)."""
    _, m = run_case(case, profile, controller)
    v, z, e = DEFAULT_PROFILE[(profile, case, controller)]
    rel = DEFAULT_PROFILE_REL.get((profile, case, controller), 1e-3)
    assert m["mean_abs_eV_cm_s"] == pytest.approx(v, rel=rel)
    assert m["mean_abs_ez_cm"] == pytest.approx(z, rel=rel)
    assert m["energy_kJ"] == pytest.approx(e, rel=rel)


# --------------------------------------------------------------------------------------
# numba cache of the closed-loop runner

_CACHE_PROBE = textwrap.dedent(
    """
    import gc, sys
    import numba.core.caching as caching

    if sys.argv[2] == "gc":  # a collection can happen at any allocation; make it happen here
        _dump = caching.IndexDataCacheFile._dump
        def dump(self, obj):
            gc.collect()
            return _dump(self, obj)
        caching.IndexDataCacheFile._dump = dump
    from agents.controllers import closed_loop
    from uavbuoy_gym.scenario import load_scenario
    sc = load_scenario(sys.argv[1])
    for ctrl in ("fsvc", "pid"):
        closed_loop(sc, ctrl, duration=0.01)
    print("ok")
    """
)


class RunnerCacheCrashError(AssertionError):
    """The closed-loop runner died in numba's cache with ReferenceError."""


@pytest.mark.slow
def test_runner_survives_a_populated_numba_cache(tmp_path):
    """A closed-loop run in a process that finds another process's entries in the numba cache
    must not crash (it did, intermittently, while the runner's disk cache was on: its index
    kept weak references to the law dispatchers; with NUMBA_FUNCTION_CACHE_SIZE=1 plus a
    collection while the index is saved it crashed every time)."""
    c1 = Path(__file__).resolve().parents[1] / "configs" / "scenarios" / "icra2021_c1.yaml"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    first = subprocess.run([sys.executable, "-c", _CACHE_PROBE, str(c1), "plain"], env=env,
                           capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr[-2000:]  # a fresh cache: nothing stale yet
    env["NUMBA_FUNCTION_CACHE_SIZE"] = "1"
    second = subprocess.run([sys.executable, "-c", _CACHE_PROBE, str(c1), "gc"], env=env,
                            capture_output=True, text=True, timeout=300)
    if "ReferenceError: underlying object has vanished" in second.stderr:
        raise RunnerCacheCrashError(second.stderr[-1500:])
    assert second.returncode == 0, second.stderr[-2000:]
    assert second.stdout.strip() == "ok"
