"""Physics of the simulation core: hydrostatics, waves, inertia, tension, integrator order,
constraint margins, filter coefficients and power models, pinned against the spec
(shared/spec/icra2021-reference-model.md) and the paper's Table I."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

from agents.controllers.fsvc import F_AWT0, F_ZA1, F_ZA2, F_ZB1, F_ZB2, FSVCGains
from uavbuoy_gym.attitude import (
    G_A1,
    G_A21,
    G_A22,
    G_B1,
    G_B21,
    G_B22,
    G_KD,
    G_KP,
    PitchLoopGains,
)
from uavbuoy_gym.constraints import fly_over_margin, hanging_margin, taut_cable_margin
from uavbuoy_gym.dynamics import (
    accelerations as _accelerations_kernel,
)
from uavbuoy_gym.dynamics import (
    mass_matrix,
    solve_sym3,
    tension_buoy_side,
    tension_radial,
)
from uavbuoy_gym.energy import MomentumTheoryPower, ThrustProportionalPower, energy
from uavbuoy_gym.filters import lowpass_cascade
from uavbuoy_gym.hydro import immersion, ittc57
from uavbuoy_gym.layout import (
    N_MECH,
    N_OUTPUTS,
    S_OM,
    S_TH,
    S_XB,
    S_XBD,
    S_XU,
    S_XUD,
    S_ZB,
    S_ZBD,
    S_ZU,
    S_ZUD,
    Y_AWT,
    Y_AXIAL,
    Y_TENSION,
    Y_U1,
    Y_VIM,
    Y_VWX,
    Y_ZETA,
    pack_plant,
)
from uavbuoy_gym.params import PlantParams, profile
from uavbuoy_gym.plant import (
    initial_state,
    no_expansion,
    plant_advance,
    plant_outputs,
    settle_cable,
)
from uavbuoy_gym.sea import (
    WAVE_K,
    WAVE_OMEGA,
    WAVE_STOKES,
    Sea,
    WaveComponent,
    pack_sea,
    sea_kinematics,
    wavenumber,
)

#: the exact sea at every stage, for the plant step called directly
NO_EXPANSION = no_expansion()

G = 9.81
H = 10.0
PROFILES = ("icra2021", "default")


def accelerations(alpha, xbd, zbd, ald, theta_u, u1, u2, theta_b, v_im, a_wt, vwx, vwz, p):
    """``uavbuoy_gym.dynamics.accelerations`` with the buoy pitch as an angle, whether the
    kernel takes the angle or its sine and cosine."""
    names = inspect.signature(_accelerations_kernel.py_func).parameters
    pitch = (theta_b,) if "theta_b" in names else (math.sin(theta_b), math.cos(theta_b))
    return _accelerations_kernel(alpha, xbd, zbd, ald, theta_u, u1, u2, *pitch, v_im, a_wt,
                                 vwx, vwz, p)


# --------------------------------------------------------------------------------------
# hydrostatics


def test_design_immersion_is_a_quarter_of_the_volume():
    """Table I: m_b = rho V_b / 4, and with the centre 0.0625 m above the surface the immersed
    volume is exactly V_b / 4 (spec 2.4), so buoyancy rho g V_im equals the buoy weight."""
    p = PlantParams()
    b = p.buoy
    assert b.volume == pytest.approx(0.05, abs=1e-15)
    assert b.mass == pytest.approx(p.water.density * b.volume / 4.0, abs=1e-12)
    v_im, a_wt = immersion(H, H + b.height / 4.0, pack_plant(p))
    assert v_im == pytest.approx(b.volume / 4.0, abs=1e-15)
    assert p.water.density * p.water.gravity * v_im == pytest.approx(b.mass * p.water.gravity,
                                                                       abs=1e-9)
    # wetted area: bottom l_b h_b plus two long sides at depth h_b/4
    assert a_wt == pytest.approx(0.8 * 0.25 + 2 * 0.8 * 0.0625, abs=1e-15)
    assert a_wt == pytest.approx(0.30, abs=1e-15)


@pytest.mark.parametrize("rel", np.linspace(-0.3, 0.3, 25))
def test_immersion_formula_and_clamps(rel):
    """V_im = l_b h_b clip(zeta - z_b, +-h_b/2) + l_b h_b^2/2 in [0, V_b] and
    A_wt = l_b h_b + 2 l_b clip(zeta - z_b + h_b/2, 0, h_b) in [0.2, 0.6] m^2 (spec 2.4)."""
    p = pack_plant(PlantParams())
    lb, hb = 0.8, 0.25
    zeta, z_b = H + 0.37, H + 0.37 - rel  # rel = zeta - z_b
    v_im, a_wt = immersion(zeta, z_b, p)
    assert v_im == pytest.approx(lb * hb * min(max(rel, -hb / 2), hb / 2) + lb * hb * hb / 2,
                                 abs=1e-14)
    assert a_wt == pytest.approx(lb * hb + 2 * lb * min(max(rel + hb / 2, 0.0), hb), abs=1e-14)
    assert 0.0 <= v_im <= lb * hb * hb + 1e-15
    assert 0.2 - 1e-15 <= a_wt <= 0.6 + 1e-15


def test_immersion_limits():
    """Flown out of the water: V_im = 0, A_wt = 0.2 m^2; fully submerged: V_im = V_b = 0.05 m^3,
    A_wt = 0.6 m^2."""
    p = pack_plant(PlantParams())
    assert immersion(H, H + 1.0, p) == pytest.approx((0.0, 0.2), abs=1e-15)
    assert immersion(H, H - 1.0, p) == pytest.approx((0.05, 0.6), abs=1e-15)
    assert immersion(H, H + 0.125, p) == pytest.approx((0.0, 0.2), abs=1e-15)
    assert immersion(H, H - 0.125, p) == pytest.approx((0.05, 0.6), abs=1e-15)


@pytest.mark.parametrize("name", PROFILES)
def test_static_equilibrium_with_vertical_cable(name):
    """Still water, design immersion, cable vertical, UAV level holding (m_u + m_c) g: every
    acceleration of the equations of motion is zero (buoyancy carries exactly m_b g)."""
    p = profile(name)
    v = pack_plant(p)
    v_im, a_wt = immersion(H, H + 0.0625, v)
    u1 = (p.uav.mass + p.cable.mass) * G
    acc = accelerations(math.pi / 2, 0.0, 0.0, 0.0, 0.0, u1, 0.0, 0.0, v_im, a_wt, 0.0, 0.0, v)
    np.testing.assert_allclose(acc, 0.0, atol=1e-12)


@pytest.mark.parametrize("name", PROFILES)
def test_heave_thrust_and_hydrostatic_stiffness(name):
    """At the vertical-cable equilibrium (M23 = 0): 1 N extra thrust gives z_b'' = 1/M22 with
    M22 = m_b + a_33 + m_u + m_c = 27.3 kg, and lifting the buoy 1 cm gives
    z_b'' = -rho g l_b h_b 0.01 / M22 = -0.718681 m/s^2."""
    p = profile(name)
    v = pack_plant(p)
    m22 = 12.5 + 12.5 + 1.8 + 0.5
    u1 = (p.uav.mass + p.cable.mass) * G
    v_im, a_wt = immersion(H, H + 0.0625, v)
    acc = accelerations(math.pi / 2, 0, 0, 0, 0.0, u1 + 1.0, 0.0, 0.0, v_im, a_wt, 0, 0, v)
    assert acc[1] == pytest.approx(1.0 / m22, abs=1e-12)
    assert acc[0] == pytest.approx(0.0, abs=1e-12)
    v_im, a_wt = immersion(H, H + 0.0725, v)
    acc = accelerations(math.pi / 2, 0, 0, 0, 0.0, u1, 0.0, 0.0, v_im, a_wt, 0, 0, v)
    assert acc[1] == pytest.approx(-1000 * G * 0.8 * 0.25 * 0.01 / m22, abs=1e-12)
    assert acc[1] == pytest.approx(-0.7186813, abs=1e-7)


# --------------------------------------------------------------------------------------
# sea


def _one_wave(direction, amplitude=0.5, period=4.0, phase=0.3):
    sea = Sea((WaveComponent(amplitude, period, direction, phase),))
    return pack_sea(sea, G, 0.0)


def test_deep_water_dispersion():
    """k = omega^2 / g in the packed sea (spec 2.2): C2's components have k = 0.1238628 and
    0.4471448 rad/m."""
    sea = Sea((WaveComponent(0.75, 5.7), WaveComponent(0.135, 3.0, 1, math.pi),
               WaveComponent(0.2, 8.0, -1)))
    w = pack_sea(sea, G, 0.0)
    np.testing.assert_allclose(w[:, WAVE_K], w[:, WAVE_OMEGA] ** 2 / G, rtol=1e-15)
    np.testing.assert_allclose(w[:, WAVE_OMEGA], 2 * np.pi / np.array([5.7, 3.0, 8.0]),
                               rtol=1e-15)
    np.testing.assert_allclose(w[:2, WAVE_K], [0.12386284, 0.44714484], atol=1e-8)
    assert wavenumber(2.0, G) == pytest.approx(4.0 / G, rel=1e-15)


@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("x", [-3.0, 0.0, 12.5])
def test_surface_is_a_travelling_wave(direction, x):
    """zeta(x + c dt, t + dt) = zeta(x, t) with phase speed c = d g / omega: a deep-water wave
    travelling towards +x (d = +1, following sea) or -x (d = -1)."""
    w = _one_wave(direction)
    omega = 2 * math.pi / 4.0
    c = direction * G / omega
    for t in (0.0, 0.7, 3.1):
        z0 = sea_kinematics(w, 0.0, x, H, t, H)[0]
        for dt in (0.05, 0.4, 1.3):
            z1 = sea_kinematics(w, 0.0, x + c * dt, H, t + dt, H)[0]
            assert z1 == pytest.approx(z0, abs=1e-12)
        # and it is not standing still: the other direction does not give the same surface
        z_wrong = sea_kinematics(w, 0.0, x - c * 0.4, H, t + 0.4, H)[0]
        assert abs(z_wrong - z0) > 1e-3


@pytest.mark.parametrize("direction", [1, -1])
def test_orbital_velocity(direction):
    """Orbital speed omega A at the mean level and omega A e^{k (z - H)} below it; the slope
    angle is atan(A k cos phi) (spec 2.2)."""
    a, period, phase = 0.5, 4.0, 0.3
    w = _one_wave(direction, a, period, phase)
    omega = 2 * math.pi / period
    k = omega**2 / G
    drift = w[0, WAVE_STOKES]
    assert drift == pytest.approx(direction * a**2 * omega * k, rel=1e-14)
    for t in np.linspace(0.0, 4.0, 9):
        for x in (0.0, 2.0):
            zeta, vx, vz, thw = sea_kinematics(w, 0.0, x, H, t, H)
            assert math.hypot(vx - drift, vz) == pytest.approx(omega * a, rel=1e-13)
            phi = phase + omega * direction * t - k * x
            assert zeta == pytest.approx(H + a * math.sin(phi), abs=1e-13)
            assert vz == pytest.approx(direction * omega * a * math.cos(phi), abs=1e-13)
            assert thw == pytest.approx(math.atan(a * k * math.cos(phi)), abs=1e-14)
            _, vx1, vz1, _ = sea_kinematics(w, 0.0, x, H - 1.0, t, H)
            assert math.hypot(vx1 - drift, vz1) == pytest.approx(omega * a * math.exp(-k),
                                                                 rel=1e-13)


def test_current_adds_to_horizontal_velocity():
    """The lumped current U_l enters v_x only."""
    w = _one_wave(1)
    base = sea_kinematics(w, 0.0, 1.0, H, 0.5, H)
    cur = sea_kinematics(w, 0.35, 1.0, H, 0.5, H)
    assert cur[1] - base[1] == pytest.approx(0.35, abs=1e-14)
    assert (cur[0], cur[2], cur[3]) == (base[0], base[2], base[3])


def test_stokes_drift_c2(get_scenario):
    """C2 Stokes drift under the icra2021 profile (stokes_drift_height 0.03125 m):
    u_s = 0.0773982, u_s2 = 0.0175514 m/s (spec 2.2); at the mean level (default profile)
    A^2 omega k = 0.0768013, 0.0170677 m/s."""
    sc = get_scenario("C2", "icra2021")
    assert sc.plant.options.stokes_drift_height == 0.03125
    np.testing.assert_allclose(sc.stokes_drift(), [0.0773982, 0.0175514], atol=5e-8)
    d = get_scenario("C2", "default").stokes_drift()
    omega = 2 * np.pi / np.array([5.7, 3.0])
    a = np.array([0.75, 0.135])
    np.testing.assert_allclose(d, a**2 * omega**3 / G, rtol=1e-14)
    np.testing.assert_allclose(d, [0.0768013, 0.0170677], atol=5e-8)
    assert get_scenario("C1", "icra2021").stokes_drift().size == 0


# --------------------------------------------------------------------------------------
# inertia


@pytest.mark.parametrize("name", PROFILES)
def test_mass_matrix_symmetric_positive_definite(name):
    """M(theta_b, alpha) is symmetric and positive definite for |theta_b| <= 0.15 rad and
    alpha in (0, pi/2), and its buoy block is R M' R^T with M' = diag(13.125, 25) kg."""
    v = pack_plant(profile(name))
    m_rest = np.diag([12.5 + 0.625, 12.5 + 12.5])
    for th in np.linspace(-0.15, 0.15, 7):
        c, s = math.cos(th), math.sin(th)
        r = np.array([[c, s], [-s, c]])
        for al in np.linspace(0.01, math.pi / 2 - 0.01, 9):
            m = mass_matrix(th, al, v)
            np.testing.assert_array_equal(m, m.T)
            assert np.linalg.eigvalsh(m).min() > 1.0
            np.testing.assert_allclose(m[:2, :2] - 2.3 * np.eye(2), r @ m_rest @ r.T,
                                       atol=1e-13)


@pytest.mark.parametrize(
    ("name", "m_a", "j_a", "g_a"),
    [("icra2021", 16.1, 111.3, 12.6), ("default", 14.35, 96.366667, 14.35)],
)
def test_mass_matrix_cable_entries(name, m_a, j_a, g_a):
    """M_a, J_a and the alpha-row gravity moment: the authors' (m_u+m_c) l = 16.1,
    m_u l^2 + m_u (l/2)^2 + m_u l/12 = 111.3, m_u l = 12.6 (spec 2.5, 11.8); the paper's rod
    m_u l + m_c l/2 = 14.35, m_u l^2 + m_c l^2/3 = 96.37, M_a (default profile)."""
    p = profile(name)
    assert p.lumped_cable_mass_moment == pytest.approx(m_a, abs=1e-12)
    assert p.lumped_cable_inertia == pytest.approx(j_a, abs=1e-6)
    assert p.alpha_gravity_moment == pytest.approx(g_a, abs=1e-12)
    al = 0.6
    m = mass_matrix(0.0, al, pack_plant(p))
    assert m[0, 2] == pytest.approx(-m_a * math.sin(al), abs=1e-12)
    assert m[1, 2] == pytest.approx(m_a * math.cos(al), abs=1e-12)
    assert m[2, 2] == pytest.approx(j_a, abs=1e-6)
    assert m[0, 0] == pytest.approx(15.425, abs=1e-12)  # m_b + a_11 + m_u + m_c
    assert m[1, 1] == pytest.approx(27.3, abs=1e-12)  # m_b + a_33 + m_u + m_c
    assert m[0, 1] == 0.0


def test_solve_sym3_matches_numpy():
    """The cofactor solver of the compiled step agrees with numpy.linalg.solve."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        a = rng.normal(size=(3, 3))
        a = a @ a.T + 0.5 * np.eye(3)
        b = rng.normal(size=3)
        x = solve_sym3(a[0, 0], a[0, 1], a[0, 2], a[1, 1], a[1, 2], a[2, 2], *b)
        np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("name", PROFILES)
def test_accelerations_satisfy_the_equations_of_motion(name):
    """At a generic state, M q'' equals U - C q' - D eta - G written out by hand (spec 2.8),
    with the damping the hydro module gives (checked independently through the heave row at
    theta_b = 0, where D12 = 0)."""
    p = profile(name)
    v = pack_plant(p)
    al, xbd, zbd, ald, th, u1, u2 = 0.7, 3.1, -0.2, 0.15, 0.45, 23.0, 0.1
    v_im, a_wt = immersion(H, H + 0.03, v)
    vwx, vwz = 0.4, 0.25
    xdd, zdd, add, thdd = accelerations(al, xbd, zbd, ald, th, u1, u2, 0.0, v_im, a_wt,
                                        vwx, vwz, v)
    m = mass_matrix(0.0, al, v)
    qdd = np.array([xdd, zdd, add])
    ma, ga = p.lumped_cable_mass_moment, p.alpha_gravity_moment
    eta_x, eta_z = xbd - vwx, zbd - vwz
    # surge damping D11 at theta_b = 0: ITTC skin friction on |eta_x| plus b_11 = 0
    re = max(0.8 * abs(eta_x) / 1.787e-6, 5e4)
    d11 = abs(eta_x) * a_wt * 500.0 * ittc57(re)
    if name == "icra2021":  # heave friction copied from surge (spec 2.6 selector bug)
        d22 = d11 + p.buoy.radiation_damping_heave
    else:
        re_z = max(0.8 * abs(eta_z) / 1.787e-6, 5e4)
        d22 = abs(eta_z) * a_wt * 500.0 * ittc57(re_z) + p.buoy.radiation_damping_heave
    rhs = np.array([
        u1 * math.sin(th) + ma * math.cos(al) * ald**2 - d11 * eta_x,
        u1 * math.cos(th) + 1000 * G * v_im + ma * math.sin(al) * ald**2 - d22 * eta_z
        - (12.5 + 1.8 + 0.5) * G,
        u1 * 7.0 * math.cos(th + al) - ga * G * math.cos(al),
    ])
    np.testing.assert_allclose(m @ qdd, rhs, rtol=1e-12, atol=1e-10)
    assert thdd == pytest.approx(u2 / 0.03, rel=1e-15)


# --------------------------------------------------------------------------------------
# tension


def test_tension_radial_by_hand():
    """T = u1 sin(alpha + theta_u) - m_u (x'' cos a + z'' sin a - l a'^2 + g sin a)
    (UAV radial balance, spec 2.9), for the default profile's analytic tension."""
    p = profile("default")
    assert p.options.tension == "analytic"
    v = pack_plant(p)
    u1, al, th, xdd, zdd, ald = 22.0, 0.8, 0.4, 0.3, -0.2, 0.12
    radial = xdd * math.cos(al) + zdd * math.sin(al) - 7.0 * ald**2
    by_hand = u1 * math.sin(al + th) - 1.8 * (
        xdd * math.cos(al) + zdd * math.sin(al) - 7.0 * ald**2 + G * math.sin(al))
    assert tension_radial(u1, al, th, radial, v) == pytest.approx(by_hand, abs=1e-12)
    assert by_hand == pytest.approx(7.901253, abs=1e-6)
    # hovering UAV at rest: T = u1 sin(a + th) - m_u g sin a
    assert tension_radial(u1, al, th, 0.0, v) == pytest.approx(
        u1 * math.sin(al + th) - 1.8 * G * math.sin(al), abs=1e-12)


def test_tension_buoy_side_at_steady_tow():
    """Paper eq_buoy_cable_tension_X at zero acceleration, theta_b = 0: T = D11 V_r / cos a;
    at 5 m/s, A_wt = 0.3 m^2, alpha = 45 deg: D11 = 2.973 N s/m and T = 21.0 N, the authors'
    steady-state T-hat (spec 3.3)."""
    v = pack_plant(profile("default"))
    al, vr, a_wt = math.pi / 4, 5.0, 0.3
    d11 = vr * a_wt * 500.0 * ittc57(0.8 * vr / 1.787e-6)
    t = tension_buoy_side(0.0, 0.0, al, 0.0, vr, 0.0, a_wt, v)
    assert t == pytest.approx(d11 * vr / math.cos(al), rel=1e-13)
    assert d11 == pytest.approx(2.973, abs=1e-3)
    assert t == pytest.approx(21.02, abs=0.01)


@pytest.mark.parametrize("case", ["C1", "C2"])
def test_analytic_tension_matches_twice_differenced_uav_position(run_case, case):
    """Along a default-profile FSVC run, the analytic tension equals the UAV radial balance
    with the UAV acceleration from central second differences of the logged x_u, z_u.
    Measured: max 8.3e-5 N (C1, at t = 0.5 s where alpha-bar'' switches on), 4.3e-5 N (C2);
    RMS 1.4e-6 N and 2.0e-6 N."""
    tr, _ = run_case(case, "default-rigid", "fsvc")
    dt = 0.002
    xu, zu = tr["x_u"], tr["z_u"]
    ax = (xu[2:] - 2 * xu[1:-1] + xu[:-2]) / dt**2
    az = (zu[2:] - 2 * zu[1:-1] + zu[:-2]) / dt**2
    al, th, u1 = tr["alpha"][1:-1], tr["theta_u"][1:-1], tr["u1"][1:-1]
    t_fd = u1 * np.sin(al + th) - 1.8 * (ax * np.cos(al) + az * np.sin(al) + G * np.sin(al))
    diff = t_fd - tr["tension"][1:-1]
    assert np.max(np.abs(diff)) < 2e-4
    assert np.sqrt(np.mean(diff**2)) < 5e-6
    late = tr["t"][1:-1] >= 1.0
    assert np.max(np.abs(diff[late])) < 2e-5  # measured 7.0e-6 (C1), 7.3e-6 (C2)
    # the comparison has teeth: a 1 % error in the radial acceleration would show
    assert np.max(np.abs(1.8 * 0.01 * (ax * np.cos(al) + az * np.sin(al)))) > 1e-3


@pytest.mark.parametrize(
    ("case", "controller", "rms"),
    [("C1", "fsvc", 7.27e-4), ("C1", "pid", 1.33e-3), ("C2", "fsvc", 1.25e-3),
     ("C2", "pid", 1.69e-3)],
)
def test_authors_tension_vs_analytic(run_case, case, controller, rms):
    """Under icra2021 the tension is the authors' doubly backward-differenced UAV balance; it
    differs from the analytic l alpha'^2 form by RMS 7e-4 / 1.3e-3 / 1.2e-3 / 1.7e-3 N (spec 12;
    ours 7.27e-4 / 1.33e-3 / 1.25e-3 / 1.69e-3)."""
    tr, _ = run_case(case, "icra2021", controller)
    al = tr["alpha"]
    radial = tr["xddot_b"] * np.cos(al) + tr["zddot_b"] * np.sin(al) - 7.0 * tr["alpha_dot"] ** 2
    t_an = tr["u1"] * np.sin(al + tr["theta_u"]) - 1.8 * (radial + G * np.sin(al))
    d = (t_an - tr["tension"])[2:]
    assert np.sqrt(np.mean(d**2)) == pytest.approx(rms, rel=0.02)
    assert np.max(np.abs(d)) < 0.05  # spec 12: at most 4.7e-2 N


# --------------------------------------------------------------------------------------
# integrator order


def _open_loop(sc, dt, integrator, duration=1.0, u1c=21.0, record=False):
    """``sc`` (C2 sea, default profile) with the buoy towed at 2 m/s and constant commands
    (u1c, 0): the mechanical state at ``duration`` and optionally per-step outputs."""
    p = sc.plant.with_options(dt=dt, integrator=integrator)
    q0, qd0 = sc.initial_buoy()
    theta0, w0 = sc.initial_pitch_and_thrust()
    s = initial_state(p, q0, (2.0, qd0[1], qd0[2]), theta0, 0.0, w0)
    v, waves = pack_plant(p), sc.packed_sea()
    settle_cable(s, v, waves, 0.0)
    y = np.zeros(N_OUTPUTS)
    rows = []
    for _ in range(round(duration / dt)):
        plant_outputs(s, v, waves, 0.0, y, True, NO_EXPANSION)
        if record:
            rows.append((y[Y_VIM], s[S_XBD] - y[Y_VWX], y[Y_U1], y[Y_ZETA] - s[S_ZB],
                         y[Y_AWT], y[Y_TENSION], y[Y_AXIAL]))
        plant_advance(s, v, waves, 0.0, u1c, 0.0, y, True, NO_EXPANSION)
    if p.options.cable == "elastic":
        return s[ELASTIC_MECH].copy(), np.array(rows)
    return s[:N_MECH].copy(), np.array(rows)


#: the integrated states of the elastic cable
ELASTIC_MECH = [S_XB, S_ZB, S_XU, S_ZU, S_XBD, S_ZBD, S_XUD, S_ZUD, S_TH, S_OM]


@pytest.fixture(scope="module")
def c2_default(get_scenario):
    """Case C2 under the default profile (RK4) with the rigid cable."""
    return get_scenario("C2", "default-rigid")


@pytest.fixture(scope="module")
def fine_solution(c2_default):
    """RK4 at dt = 0.25 ms, the reference of the convergence tests."""
    return _open_loop(c2_default, 0.00025, "rk4", record=True)


def test_convergence_regime_is_smooth(fine_solution):
    """The open-loop run stays clear of every clip and kink of the right-hand side: immersion
    strictly inside (0, V_b), surge relative speed above the Reynolds floor (0.112 m/s) and away
    from zero, thrust inside [0, 80] N."""
    _, rows = fine_solution
    v_im, eta_x, u1, rel = rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3]
    assert v_im.min() > 0.0105 and v_im.max() < 0.0131  # measured 0.01067 .. 0.01293
    assert np.all(np.abs(rel) < 0.125 - 0.05)
    assert eta_x.min() > 1.7  # measured 1.790
    assert u1.min() > 19.9 and u1.max() < 21.0


@pytest.mark.parametrize(
    ("integrator", "order_range", "err_2ms"),
    [("rk4", (3.5, 4.5), 1.2427e-10), ("euler", (0.8, 1.2), 2.3924e-3)],
)
def test_integrator_convergence_order(c2_default, fine_solution, integrator, order_range,
                                      err_2ms):
    """Observed order log2(err(2h)/err(h)) for h = 4, 2, 1 ms against RK4 at 0.25 ms after 1 s
    (max abs over the mechanical states). Measured RK4 4.04, 4.02 (errors 2.04e-9, 1.24e-10,
    7.7e-12); forward Euler 1.04, 1.02 (4.92e-3, 2.39e-3, 1.18e-3)."""
    ref, _ = fine_solution
    errs = [np.max(np.abs(_open_loop(c2_default, h, integrator)[0] - ref))
            for h in (0.004, 0.002, 0.001)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    for order in orders:
        assert order_range[0] <= order <= order_range[1], (errs, orders)
    assert errs[1] == pytest.approx(err_2ms, rel=0.1)


def test_elastic_cable_integrator_order(get_scenario):
    """The same open-loop run with the elastic cable (taut throughout: smooth): RK4 order 4 in
    the positions of the buoy and the UAV for h = 2, 1, 0.5 ms against 0.0625 ms. Measured
    1.55e-8, 9.59e-10, 5.94e-11 m: orders 4.01, 4.01. The UAV's velocity carries the axial
    mode's ringing (277 rad/s, omega h = 0.55 at 2 ms) and is not yet asymptotic there
    (3.9e-7, 1.5e-8, 2.2e-9 m/s); at 4 ms the step splits itself in two."""
    sc = get_scenario("C2", "default")
    assert sc.plant.options.cable == "elastic"
    ref, rows = _open_loop(sc, 0.0000625, "rk4", record=True)
    assert rows[:, 6].min() > 4.0  # taut throughout: the cable's force stays above 4 N
    errs = [np.max(np.abs(_open_loop(sc, h, "rk4")[0][:4] - ref[:4]))
            for h in (0.002, 0.001, 0.0005)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    for order in orders:
        assert 3.8 <= order <= 4.3, (errs, orders)
    assert errs[0] == pytest.approx(1.55e-8, rel=0.05)


# --------------------------------------------------------------------------------------
# constraints


def test_taut_cable_margin_sign():
    """T - floor: positive when taut beyond the floor, zero at it, negative when slack."""
    assert taut_cable_margin(7.5, 5.0) == pytest.approx(2.5)
    assert taut_cable_margin(5.0, 5.0) == 0.0
    assert taut_cable_margin(-0.99, 0.0) == pytest.approx(-0.99)
    np.testing.assert_allclose(taut_cable_margin(np.array([1.0, 0.0, -1.0]), 0.0),
                               [1.0, 0.0, -1.0])


def test_hanging_margin_sign():
    """(m_b + m_c) g / sin(alpha) - T: 127.53 N / sin(alpha) is where the cable lifts the buoy."""
    v = pack_plant(PlantParams())
    al = 0.7
    limit = (12.5 + 0.5) * G / math.sin(al)
    assert limit == pytest.approx(197.9610, abs=1e-4)
    assert hanging_margin(20.0, al, v) == pytest.approx(limit - 20.0, abs=1e-12)
    assert hanging_margin(limit, al, v) == 0.0
    assert hanging_margin(limit + 3.0, al, v) == pytest.approx(-3.0, abs=1e-12)
    arr = hanging_margin(np.array([0.0, limit, 2 * limit]), np.full(3, al), v)
    assert arr[0] > 0 and arr[1] == 0.0 and arr[2] < 0


def test_fly_over_margin_sign():
    """V_im / V_b - floor: positive while immersed, zero at the floor, negative below."""
    assert fly_over_margin(0.25, 0.0) == pytest.approx(0.25)
    assert fly_over_margin(0.0, 0.0) == 0.0
    assert fly_over_margin(0.05, 0.1) == pytest.approx(-0.05)
    arr = fly_over_margin(np.array([0.2, 0.1, 0.0]), 0.1)
    assert arr[0] > 0 and arr[1] == 0.0 and arr[2] < 0


# --------------------------------------------------------------------------------------
# filters and gains


def test_pitch_loop_filter_coefficients():
    """PitchLoopGains().pack(J_u = 0.03, T = 2 ms): gains 10 / 6.5 and the c2d ZOH filters of
    spec 6, Am1 = [1, -0.92311635], Bm1 = [0, 0.07688365], Am2 = [1, -1.81003678, 0.81873075],
    Bm2 = [0, 0.00449183, 0.00420214]."""
    g = PitchLoopGains().pack(0.03, 0.002)
    assert (g[G_KP], g[G_KD]) == (10.0, 6.5)
    assert g[G_A1] == pytest.approx(-0.92311635, abs=1e-8)
    assert g[G_B1] == pytest.approx(0.07688365, abs=1e-8)
    assert g[G_A21] == pytest.approx(-1.81003678, abs=1e-8)
    assert g[G_A22] == pytest.approx(0.81873075, abs=1e-8)
    assert g[G_B21] == pytest.approx(0.00449183, abs=1e-8)
    assert g[G_B22] == pytest.approx(0.00420214, abs=1e-8)
    # unit DC gain of both filters
    assert g[G_B1] / (1 + g[G_A1]) == pytest.approx(1.0, abs=1e-12)
    assert (g[G_B21] + g[G_B22]) / (1 + g[G_A21] + g[G_A22]) == pytest.approx(1.0, abs=1e-12)


def test_fsvc_altitude_filter_coefficients():
    """FSVC z_b filter 1/(s/20 + 1)^2 at 2 ms (spec 3.2): AmZ = [1, -1.92157888, 0.92311635],
    BmZ = [0, 7.7898e-4, 7.5848e-4]; its authors' initial state 6534.79 gives output
    10.047029 m for z_b = 10.0625 m (the spec rounds it to 10.04704; the authors' alpha-bar(0)
    = 45.17936 deg implies 10.047029). Nominal wetted area A_wt,0 = 0.30 m^2 (spec 3.3)."""
    g = FSVCGains().pack(profile("icra2021"), 0.002)
    assert g[F_ZA1] == pytest.approx(-1.92157888, abs=1e-8)
    assert g[F_ZA2] == pytest.approx(0.92311635, abs=1e-8)
    assert g[F_ZB1] == pytest.approx(7.7898e-4, abs=5e-9)
    assert g[F_ZB2] == pytest.approx(7.5848e-4, abs=5e-9)
    ssum = 1 + g[F_ZA1] + g[F_ZA2]
    bsum = g[F_ZB1] + g[F_ZB2]
    x0 = (1 - ssum) / bsum * 10.0625
    assert x0 == pytest.approx(6534.789, abs=1e-3)
    assert bsum * x0 == pytest.approx(10.047029, abs=1e-6)
    assert g[F_AWT0] == pytest.approx(0.30, abs=1e-14)


def test_velocity_reference_filter_coefficients():
    """1/(3 s + 1)^2 at 2 ms (spec 3.1): AmV = [1, -1.99866711, 0.99866756],
    BmV = [0, 2.22123e-7, 2.22025e-7]."""
    b, a = lowpass_cascade((1 / 3, 1 / 3), 0.002)
    np.testing.assert_allclose(a, [1.0, -1.99866711, 0.99866756], atol=1e-8)
    np.testing.assert_allclose(b, [0.0, 2.22123e-7, 2.22025e-7], atol=5e-12)


@pytest.mark.parametrize("name", PROFILES)
def test_rotor_decay(name):
    """exp(-T / T_m) = exp(-0.002 * 15) = 0.9704455 (spec 2.10), derived from dt."""
    p = profile(name)
    assert p.motor_decay == pytest.approx(math.exp(-0.03), rel=1e-15)
    assert p.motor_decay == pytest.approx(0.9704455, abs=1e-7)
    assert p.with_options(dt=0.001).motor_decay == pytest.approx(math.exp(-0.015), rel=1e-15)


# --------------------------------------------------------------------------------------
# energy


def test_thrust_proportional_energy():
    """33 W/N x 29 N for 60 s = 57.42 kJ; negative thrust draws no power."""
    t = np.linspace(0.0, 60.0, 30001)
    model = ThrustProportionalPower()
    assert energy(t, np.full_like(t, 29.0), model) == pytest.approx(57420.0, rel=1e-12)
    assert energy(t, np.full_like(t, -3.0), model) == 0.0
    ramp = np.linspace(0.0, 40.0, t.size)
    assert energy(t, ramp, model) == pytest.approx(33.0 * 20.0 * 60.0, rel=1e-12)


def test_momentum_theory_power():
    """Hover momentum theory: P proportional to thrust^1.5 (ratio 2^1.5 for double thrust);
    4 x 10-inch rotors, FM 0.6: 369.364 W at 29 N."""
    model = MomentumTheoryPower()
    p1, p2 = model.power(np.array([29.0, 58.0]))
    assert p2 / p1 == pytest.approx(2.0**1.5, rel=1e-12)
    by_hand = 4 * (29.0 / 4) ** 1.5 / (0.6 * math.sqrt(2 * 1.225 * math.pi * 0.127**2))
    assert p1 == pytest.approx(by_hand, rel=1e-12)
    assert p1 == pytest.approx(369.364, abs=1e-3)
    with_load = MomentumTheoryPower(avionics_power=15.0).power(np.array([29.0]))[0]
    assert with_load == pytest.approx(p1 + 15.0, rel=1e-12)
