"""The slack-capable elastic cable (uavbuoy_gym.cable): its rigid limit, unilateral tension,
energy through slack-taut transitions, free fall, step control and the PID's slack phase."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from agents.controllers import closed_loop
from agents.controllers.fsvc import FSVCGains
from uavbuoy_gym.cable import cable_tension, elastic_accelerations
from uavbuoy_gym.dynamics import mass_matrix
from uavbuoy_gym.layout import (
    N_OUTPUTS,
    S_OM,
    S_XB,
    S_XBD,
    S_XU,
    S_XUD,
    S_ZB,
    S_ZBD,
    S_ZU,
    S_ZUD,
    Y_AXIAL,
    Y_DIST,
    pack_plant,
)
from uavbuoy_gym.params import ModelOptions, PlantParams
from uavbuoy_gym.plant import initial_state, no_expansion, plant_advance, plant_outputs
from uavbuoy_gym.scenario import Scenario
from uavbuoy_gym.sea import WAVE_COLUMNS

#: the exact sea at every stage, for the plant step called directly
NO_EXPANSION = no_expansion()

NO_WAVES = np.zeros((0, WAVE_COLUMNS))


def elastic(plant: PlantParams, stiffness_factor: float = 1.0, **cable: float) -> PlantParams:
    """``plant`` with the elastic cable, its EA scaled by ``stiffness_factor``."""
    c = dataclasses.replace(
        plant.cable, axial_rigidity=plant.cable.axial_rigidity * stiffness_factor, **cable
    )
    return dataclasses.replace(plant, cable=c).with_options(cable="elastic")


def with_plant(sc: Scenario, plant: PlantParams) -> Scenario:
    return dataclasses.replace(sc, plant=plant)


# --- parameters ---------------------------------------------------------------------------

def test_default_tether_is_a_steel_wire_rope_of_the_stated_mass():
    p = elastic(PlantParams())
    # 0.5 kg over 7 m of steel (7850 kg/m^3) is 9.10 mm^2; at 100 GPa EA = 9.10e5 N
    assert p.cable.axial_rigidity == pytest.approx(9.0992e5, rel=1e-4)
    assert p.cable_stiffness == pytest.approx(1.29988e5, rel=1e-4)
    # axial mode: omega^2 = k (B + U + 2c) / (B U - c^2), B = 12.5 + 0.625 + 0.5/3, U = 1.8 + 0.5/3
    b, u, c = 12.5 + 0.625 + 0.5 / 3, 1.8 + 0.5 / 3, 0.5 / 6
    omega = math.sqrt(p.cable_stiffness * (b + u + 2 * c) / (b * u - c * c))
    assert p.cable_axial_omega == pytest.approx(omega, rel=1e-12)
    assert p.cable_axial_omega == pytest.approx(277.0, abs=0.1)
    assert p.cable_damping == pytest.approx(2 * 0.1 * p.cable_stiffness / omega, rel=1e-12)
    # the env's 2 ms step needs no substep at the default stiffness, three at 16x
    assert p.cable_substeps == 1
    assert elastic(PlantParams(), 16.0).cable_substeps == 3
    assert PlantParams().with_options(cable="rigid").cable_substeps == 1


def test_default_profile_cable_is_elastic_and_the_papers_rigid():
    from uavbuoy_gym.params import profile

    assert profile("default").options.cable == "elastic"
    assert profile("icra2021").options.cable == "rigid"


def test_elastic_cable_needs_rk4():
    with pytest.raises(ValueError, match=r"options\.cable: 'elastic' needs options\.integrator"):
        PlantParams(options=ModelOptions(integrator="euler", cable="elastic"))


def test_elastic_cable_needs_the_rod_inertia():
    with pytest.raises(ValueError, match="cable_inertia must be 'rod'"):
        PlantParams(options=ModelOptions(cable_inertia="authors", cable="elastic"))


def test_unknown_cable_model_is_refused():
    with pytest.raises(ValueError, match="cable"):
        ModelOptions(cable="chain")


def test_cable_mass_is_the_rigid_rods_at_full_length():
    """The consistent mass matrix of the two-node cable gives, at r = l, exactly the kinetic
    energy of the rigid model with the rod's lumped M_a and J_a."""
    p = elastic(PlantParams())
    mb, mu, c = p.cable_node_masses
    rng = np.random.default_rng(4)
    l = p.cable.length
    for _ in range(20):
        al, xbd, zbd, ald, thb = rng.uniform(-1, 1, 5)
        m = mass_matrix(thb, al, pack_plant(p))
        qd = np.array([xbd, zbd, ald])
        rigid = 0.5 * qd @ m @ qd
        vb = np.array([xbd, zbd])
        vu = vb + l * ald * np.array([-math.sin(al), math.cos(al)])
        mb11 = p.buoy.mass + p.buoy.added_mass_surge
        mb22 = p.buoy.mass + p.buoy.added_mass_heave
        s, co = math.sin(thb), math.cos(thb)
        buoy = np.array([[mb22 * s * s + mb11 * co * co, s * co * (mb22 - mb11)],
                         [s * co * (mb22 - mb11), mb11 * s * s + mb22 * co * co]])
        buoy += (mb - p.buoy.mass) * np.eye(2)
        two_node = 0.5 * vb @ buoy @ vb + c * vb @ vu + 0.5 * mu * vu @ vu
        assert two_node == pytest.approx(rigid, rel=1e-12)


# --- unilateral tension --------------------------------------------------------------------

@pytest.mark.parametrize("stretch", [-0.5, -1e-9, 0.0, 1e-6, 1e-3])
@pytest.mark.parametrize("rate", [-2.0, 0.0, 2.0])
def test_tension_is_a_tension_only_spring_damper(stretch, rate):
    p = pack_plant(elastic(PlantParams()))
    pp = elastic(PlantParams())
    l = pp.cable.length
    al = 0.6
    dx, dz = (l + stretch) * math.cos(al), (l + stretch) * math.sin(al)
    t, r, rd = cable_tension(dx, dz, rate * math.cos(al), rate * math.sin(al), p)
    assert r == pytest.approx(l + stretch, abs=1e-12)
    assert rd == pytest.approx(rate, abs=1e-12)
    expected = 0.0 if stretch <= 0 else max(0.0, pp.cable_stiffness * stretch
                                             + pp.cable_damping * rate)
    assert t == pytest.approx(expected, rel=1e-9, abs=1e-9)
    assert t >= 0.0


@pytest.fixture(scope="module")
def pid_c2(run_case):
    return run_case("C2", "default-rigid", "pid")[0], run_case("C2", "default", "pid")[0]


def test_pid_c2_goes_slack_and_the_force_is_zero_then(pid_c2):
    rigid, el = pid_c2
    l = 7.0
    slack = el["r"] <= l
    # the rigid model's tension goes negative (the paper's C2 violation) ...
    assert rigid["tension"].min() < -0.5
    # ... the elastic cable goes slack instead, for over a second, and carries nothing then
    assert slack.sum() * 0.002 > 1.0
    assert np.all(el["cable_force"][slack] == 0.0)
    assert el["cable_force"].min() >= 0.0
    # while taut the force is the spring-damper's
    taut = ~slack
    assert np.all(el["cable_force"][taut] >= 0.0)
    assert (el["r"][taut] - l).max() < 0.05


def test_slack_report_numbers(get_scenario):
    """The report ``uavbuoy reproduce`` prints: 0.348 s of negative tension on the rigid cable
    against 7.47 s of slack in 14 phases, snaps above 1 kN, the UAV 2.65 m inside the cable
    length at worst.

    The snaps make the elastic run sensitive: a change of the step's arithmetic at the rounding
    level (1e-16) was measured to move the slack time by 6 ms and the largest snap by 0.07 %,
    so those two are pinned to a few times that; the rigid numbers agree to 1e-11. 1-ulp
    nudges of the sea's amplitudes or Stokes drift move the slack time over 7.464-7.474 s, and
    CPUs differ by as much (7.470 s on an Intel Xeon, 7.468 s on an AMD EPYC): with AVX-512
    numpy's float64 exp and sin need not round as the C library does (on the AVX2 EPYC they
    agree with it).
    """
    from agents.slack_report import slack_metrics, slack_study

    m = slack_metrics(slack_study(get_scenario("C2", "default")))
    assert m["rigid_negative_s"] == pytest.approx(0.348)
    assert m["rigid_min_tension_N"] == pytest.approx(-0.5859, abs=1e-4)
    assert m["elastic_slack_s"] == pytest.approx(7.47, abs=0.02)
    assert m["elastic_slack_phases"] == 14
    assert m["elastic_first_slack_s"] == pytest.approx(0.47, abs=0.005)
    assert m["elastic_max_force_N"] == pytest.approx(1171.6, rel=3e-3)
    assert m["elastic_max_slack_cm"] == pytest.approx(265.0, abs=0.1)
    # while slack the UAV still carries part of the cable's weight: (m_c/2) g sin(alpha) order
    assert 1.0 < m["elastic_uav_tension_while_slack_N"] < 2.5
    assert m["elastic_mean_abs_eV_cm_s"] > 1.5 * m["rigid_mean_abs_eV_cm_s"]


def test_pid_c2_slack_phase_report(pid_c2):
    """What happens while slack: the UAV drops towards the buoy, the buoy coasts, and the
    cable snaps taut with a load far above the towing tension."""
    rigid, el = pid_c2
    t = el["t"]
    first = t[np.argmax(el["r"] <= 7.0)]
    assert 0.4 < first < 0.8  # the rigid tension crosses zero at 0.6 s
    window = (t > 0.0) & (t < 6.0)
    assert el["cable_force"][window].max() > 50.0  # snap load, N
    assert rigid["tension"][window].max() < 20.0
    assert (7.0 - el["r"][window]).max() > 0.01  # the slack distance, m


# --- rigid limit ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def stiffness_study(get_scenario):
    """FSVC runs of C1 and C2 with EA x 1, 4, 16 against the rigid cable."""
    out = {}
    g = FSVCGains.steady_start()
    for case in ("C1", "C2"):
        sc = get_scenario(case, "default-rigid")
        rigid = closed_loop(sc, "fsvc", g)
        errs = []
        for f in (1.0, 4.0, 16.0):
            el = closed_loop(with_plant(sc, elastic(sc.plant, f)), "fsvc", g)
            errs.append({c: float(np.abs(el[c] - rigid[c]).max())
                         for c in ("x_b", "xdot_b", "z_u", "alpha", "tension")})
            assert el["cable_force"].min() > 0.0  # the FSVC keeps it taut throughout
        out[case] = errs
    return out


@pytest.mark.parametrize("case", ["C1", "C2"])
def test_elastic_cable_converges_to_the_rigid_one(stiffness_study, case):
    """The static stretch T / k lifts the UAV by O(1/k): the altitude error falls 4x per 4x
    stiffness. The tension differs by the axial mode's ringing, whose force amplitude falls as
    k^-1/2 at a fixed damping ratio."""
    errs = stiffness_study[case]
    z = [e["z_u"] for e in errs]
    rates_z = np.log(np.array(z[:-1]) / np.array(z[1:])) / math.log(4.0)
    assert np.all(rates_z > 0.85) and np.all(rates_z < 1.1), rates_z
    tension = [e["tension"] for e in errs]
    rates_t = np.log(np.array(tension[:-1]) / np.array(tension[1:])) / math.log(4.0)
    assert np.all(rates_t > 0.45) and np.all(rates_t < 0.75), rates_t
    for c in ("x_b", "xdot_b", "alpha"):
        assert errs[2][c] < errs[0][c]
    assert errs[0]["x_b"] < 1e-4  # 0.1 mm over the 60 s tow at the default stiffness
    assert errs[2]["z_u"] < 2e-5


# --- energy, free fall ---------------------------------------------------------------------

def _conservative_plant(damping_ratio: float = 0.0, **cable: float) -> PlantParams:
    """No water damping, no cable damping (by default), RK4 at 0.1 ms."""
    p = PlantParams()
    buoy = dataclasses.replace(p.buoy, radiation_damping_surge=0.0,
                               radiation_damping_heave=0.0,
                               skin_friction_coefficients=(0.0, 0.0))
    p = dataclasses.replace(p, buoy=buoy,
                            cable=dataclasses.replace(p.cable, damping_ratio=damping_ratio,
                                                      **cable))
    return p.with_options(cable="elastic", friction_law="constant", dt=1e-4)


def _buoyancy_potential(z: np.ndarray, p: PlantParams) -> np.ndarray:
    """-rho g integral of V_im dz_b for a calm sea at mean level H (J)."""
    lb, h = p.buoy.length, p.buoy.height
    zeta = p.water.mean_level
    zl, zh = zeta - h / 2, zeta + h / 2
    band = np.clip(z, zl, zh)
    # integral of clip(zeta - z, -h/2, h/2) dz, continuous across the clamps
    g = (h / 2) * np.minimum(z, zl) + (zeta * band - band**2 / 2) - (zeta * zl - zl**2 / 2)
    g -= (h / 2) * np.maximum(z - zh, 0.0)
    return -p.water.density * p.water.gravity * lb * h * (g + h / 2 * z)


def _open_loop(p: PlantParams, s: np.ndarray, seconds: float, u1: float = 0.0):
    packed = pack_plant(p)
    y = np.zeros(N_OUTPUTS)
    states, outs = [], []
    for _ in range(round(seconds / p.options.dt)):
        plant_outputs(s, packed, NO_WAVES, 0.0, y, True, NO_EXPANSION)
        states.append(s.copy())
        outs.append(y.copy())
        plant_advance(s, packed, NO_WAVES, 0.0, u1, 0.0, y, True, NO_EXPANSION)
    return np.array(states), np.array(outs)


def _slack_start(p: PlantParams, vz_uav: float) -> np.ndarray:
    l = p.cable.length
    zb = p.water.mean_level + 0.0625
    s = initial_state(p, (0.0, zb, 1.2), (0.0, 0.0, 0.0), 0.0, 0.0, 0.0)
    s[S_XU] = (l - 0.3) * math.cos(1.2)
    s[S_ZU] = zb + (l - 0.3) * math.sin(1.2)
    s[S_XUD], s[S_ZUD] = 0.5, vz_uav
    return s


@pytest.mark.parametrize(("dt", "tolerance"), [(1e-4, 2e-6), (2e-3, 1e-2)])
def test_energy_is_conserved_through_slack_taut_transitions(dt, tolerance):
    """Undamped and unforced (no thrust, water damping or cable damping): the UAV is thrown
    up on a slack cable, jerks the buoy, falls and swings through several slack-taut
    transitions. RK4 with the transition steps refined keeps the energy within ``tolerance``
    of the largest kinetic energy: 2e-6 at 0.1 ms, 1 % at the env's 2 ms (there one
    step of 2 ms spans a fifth of the 23 ms axial period of the snap)."""
    p = _conservative_plant().with_options(dt=dt)
    s = _slack_start(p, 4.0)
    st, out = _open_loop(p, s, 6.0)
    mb, mu, c = p.cable_node_masses
    g = p.water.gravity
    ma11 = p.buoy.mass + p.buoy.added_mass_surge + (mb - p.buoy.mass)
    ma22 = p.buoy.mass + p.buoy.added_mass_heave + (mb - p.buoy.mass)
    vb = st[:, [S_XBD, S_ZBD]]
    vu = st[:, [S_XUD, S_ZUD]]
    kinetic = (0.5 * (ma11 * vb[:, 0] ** 2 + ma22 * vb[:, 1] ** 2)
               + c * np.sum(vb * vu, axis=1) + 0.5 * mu * np.sum(vu**2, axis=1)
               + 0.5 * p.uav.inertia * st[:, S_OM] ** 2)
    m_c = p.cable.mass
    stretch = np.maximum(out[:, Y_DIST] - p.cable.length, 0.0)
    potential = (g * (p.buoy.mass + m_c / 2) * st[:, S_ZB]
                 + g * (p.uav.mass + m_c / 2) * st[:, S_ZU]
                 + 0.5 * p.cable_stiffness * stretch**2
                 + _buoyancy_potential(st[:, S_ZB], p))
    energy = kinetic + potential
    taut = out[:, Y_AXIAL] > 0
    transitions = np.count_nonzero(np.diff(taut.astype(int)) == 1)
    assert transitions >= 3  # slack -> taut at least three times
    assert out[:, Y_AXIAL].max() > 100.0  # real jerks, not grazing contacts
    drift = np.abs(energy - energy[0]).max() / kinetic.max()
    assert drift < tolerance


def test_uav_falls_freely_while_slack():
    """Without cable mass a slack UAV is a free body: a parabola under gravity, RK4 exact."""
    p = _conservative_plant(mass=0.0).with_options(dt=0.002)
    s = _slack_start(p, 1.0)
    x0, z0, vx0, vz0 = s[S_XU], s[S_ZU], s[S_XUD], s[S_ZUD]
    st, out = _open_loop(p, s, 0.3)
    assert np.all(out[:, Y_DIST] < p.cable.length)  # slack throughout
    t = np.arange(len(st)) * 0.002
    g = p.water.gravity
    np.testing.assert_allclose(st[:, S_ZU], z0 + vz0 * t - 0.5 * g * t**2, rtol=0, atol=1e-11)
    np.testing.assert_allclose(st[:, S_XU], x0 + vx0 * t, rtol=0, atol=1e-11)
    np.testing.assert_allclose(st[:, S_ZUD], vz0 - g * t, rtol=0, atol=1e-11)
    # the buoy, unconnected, stays in its hydrostatic rest
    np.testing.assert_allclose(st[:, S_XB], st[0, S_XB], atol=1e-12)


def test_slack_uav_with_cable_mass_carries_half_the_cable_weight():
    """With cable mass the slack UAV node is m_u + m_c/3 carrying (m_u + m_c/2) g, coupled
    to the buoy by m_c/6: its free acceleration solves the two-node equations."""
    p = elastic(PlantParams())
    packed = pack_plant(p)
    g = p.water.gravity
    # buoy at rest in calm water at equilibrium with half the cable weight; UAV slack
    out = elastic_accelerations(0.0, 10.0, 3.0, 13.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                0.0, 1.0, (p.buoy.mass + p.cable.mass / 2) / p.water.density,
                                0.2, 0.0, 0.0, packed)
    xbdd, zbdd, xudd, zudd, _, tension, r, _, _ = out
    assert r < p.cable.length and tension == 0.0
    assert xbdd == pytest.approx(0.0, abs=1e-12) and xudd == pytest.approx(0.0, abs=1e-12)
    mb, mu, c = p.cable_node_masses
    mb22 = mb + p.buoy.added_mass_heave
    m = np.array([[mb22, c], [c, mu]])
    f = np.array([0.0, -(p.uav.mass + p.cable.mass / 2) * g])
    expect = np.linalg.solve(m, f)
    assert zbdd == pytest.approx(expect[0], rel=1e-12)
    assert zudd == pytest.approx(expect[1], rel=1e-12)
    assert zudd / -g == pytest.approx(1.0425, abs=1e-4)  # 4 % faster than g


def test_stiff_cable_substeps_stay_stable():
    """At 100x the default EA the step splits itself (omega h <= 1) and the snap of a slack
    start stays bounded."""
    p = _conservative_plant(damping_ratio=0.1).with_options(dt=0.002)
    p = elastic(p, 100.0)
    assert p.cable_substeps == 6  # omega_max = 2781 rad/s
    st, out = _open_loop(p, _slack_start(p, 4.0), 3.0)
    assert np.all(np.isfinite(st))
    assert (out[:, Y_DIST] - p.cable.length).max() < 0.01


# --- through the env -----------------------------------------------------------------------

ENV_ID = "uavbuoy/UAVBuoy-v0"
NO_TERMINATION = {"terminate_on_slack": False, "terminate_on_hanging": False,
                  "terminate_on_fly_over": False, "terminate_on_uav_water": False}


def test_ten_minutes_of_random_actions_stay_finite():
    """Uniform random thrust and pitch for 600 s, no termination: the UAV throws the cable
    slack and snaps it taut thousands of times; nothing diverges."""
    import gymnasium as gym

    env = gym.make(ENV_ID, episode_duration=600.0, max_episode_steps=30000,
                   termination=NO_TERMINATION)
    assert env.unwrapped.scenario.plant.options.cable == "elastic"
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    slack, worst, steps = 0, 0.0, 0
    term = trunc = False
    while not (term or trunc):
        obs, _, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        assert np.all(np.isfinite(obs))
        slack += info["cable_slack"]
        worst = max(worst, info["cable_force"])
        steps += 1
    assert trunc and not term and steps == 30000 and info["t"] == pytest.approx(600.0)
    assert slack > 10000  # slack most of the time ...
    assert 1e3 < worst < 1e5  # ... with kilonewton snaps, bounded


def _pid_episode(**kwargs):
    import gymnasium as gym

    from agents.policies import PIDPolicy

    env = gym.make(ENV_ID, scenario="icra2021_c2", random_phases=False, **kwargs)
    pol = PIDPolicy.for_env(env)
    obs, _ = env.reset(seed=0)
    pol.reset()
    infos = []
    while True:
        obs, _, term, trunc, info = env.step(pol.predict(obs)[0])
        infos.append(info)
        if term or trunc:
            return term, trunc, infos


def test_slack_terminates_by_default_and_is_a_cost_when_allowed():
    term, _, infos = _pid_episode()
    assert term and infos[-1]["termination_reason"] == "slack_cable"
    assert infos[-1]["cable_slack"] == 1.0 or infos[-1]["cost_slack_cable"] == 1.0
    # allowed: the episode runs on (the snaps then lift the buoy: eq. 6 hanging, allowed too)
    term, trunc, infos = _pid_episode(termination=NO_TERMINATION)
    assert trunc and not term and len(infos) == 3000
    cost = np.array([i["cost_slack_cable"] for i in infos])
    slack = np.array([i["cable_slack"] for i in infos])
    force = np.array([i["cable_force"] for i in infos])
    stretch = np.array([i["cable_stretch"] for i in infos])
    assert slack.sum() > 100 and np.all(cost[slack == 1.0] == 1.0)
    # slack: no force, the distance below the length (or above it by the damper's clamp)
    assert np.all(force[slack == 1.0] == 0.0) and np.all(stretch[slack == 1.0] < 1e-3)
    assert np.all(force[slack == 0.0] > 0.0) and stretch.min() < -1.0
    assert infos[-1]["n_slack_cable"] == cost.sum()


def test_rigid_cable_option_and_its_info():
    import gymnasium as gym

    env = gym.make(ENV_ID, cable="rigid")
    assert env.unwrapped.scenario.plant.options.cable == "rigid"
    _, info = env.reset(seed=0)
    assert info["cable_stretch"] == 0.0 and info["cable_force"] == info["tension"]


def test_render_state_shows_the_slack_cable():
    import gymnasium as gym

    env = gym.make(ENV_ID, scenario="icra2021_c2", random_phases=False,
                   termination={"terminate_on_slack": False})
    from agents.policies import PIDPolicy

    pol = PIDPolicy.for_env(env)
    obs, _ = env.reset(seed=0)
    states = []
    for _ in range(300):
        obs, *_ = env.step(pol.predict(obs)[0])
        states.append(env.unwrapped.render_state())
    slack = [s for s in states if s.cable_slack]
    assert slack and all(s.distance < 7.001 for s in slack)
    taut = [s for s in states if not s.cable_slack]
    assert taut and all(s.distance > 7.0 for s in taut)
    s = slack[-1]
    x_u, z_u = s.uav_position
    assert math.hypot(x_u - s.x_b, z_u - s.z_b) == pytest.approx(s.distance)


# --- a buoy thrown out of the water ---------------------------------------------------------

def test_wave_kinematics_above_the_crest_are_capped():
    """sea_point takes the decay exp(k (z - H)) at most at sum(A) + clearance above H: a wet
    buoy sees exactly the model's kinematics, an airborne one no runaway."""
    from uavbuoy_gym.sea import Sea, WaveComponent, pack_sea, sea_point

    sea = Sea((WaveComponent(0.05, 1.1, 1, 0.3), WaveComponent(0.02, 0.8, 1, 1.0)))
    waves = pack_sea(sea, 9.81, 0.0)
    for z in (9.5, 10.0, 10.0625, 10.19):  # wet: at most h_b/2 above the highest crest
        assert sea_point(waves, 0.0, 1.0, z, 2.0, 10.0, 0.125) == \
            sea_point(waves, 0.0, 1.0, z, 2.0, 10.0)
    cap = sea_point(waves, 0.0, 1.0, 10.0 + 0.07 + 0.125, 2.0, 10.0)
    for z in (10.5, 13.0, 100.0):
        assert sea_point(waves, 0.0, 1.0, z, 2.0, 10.0, 0.125) == pytest.approx(cap, abs=1e-15)
    assert sea_point(waves, 0.0, 1.0, 13.0, 2.0, 10.0)[2] > 1e9 * cap[2]  # uncapped


SEA_STATE_1 = """
name: sea_state_1
description: WMO sea state 1 at 2 m/s (cell c0005 of configs/sweeps/sea_states.yaml)
profile: default
duration: 30.0
sea: {spectrum: jonswap, hs: 0.05, tp: 1.1179480365512307, gamma: 3.3, n_components: 32,
      omega_range: [0.5, 3.0], discretisation: equal_energy, direction: 1}
setpoint: {times: [0.0], speeds: [2.0], filter_time_constant: 3.0}
initial: {x_b: 0.0, buoy_height_above_surface: 0.0625, alpha: 0.7853981633974483}
"""


def test_short_waves_and_slack_snaps_do_not_diverge(tmp_path):
    """WMO sea state 1 (waves 0.4-2 m long, the buoy's own size) under the FSVC: snaps of the
    slack cable throw the buoy out of the water. With the capped kinematics every episode runs
    its 30 s (3 of these 5 seeds ended in numerical_failure before)."""
    import gymnasium as gym

    from agents.policies import FSVCPolicy

    path = tmp_path / "sea_state_1.yaml"
    path.write_text(SEA_STATE_1)
    env = gym.make(ENV_ID, scenario=str(path), episode_duration=30.0, max_episode_steps=1500,
                   termination=NO_TERMINATION)
    pol = FSVCPolicy.for_env(env)
    airborne = []
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        pol.reset()
        n, steps = 0, 0
        term = trunc = False
        while not (term or trunc):
            obs, _, term, trunc, info = env.step(pol.predict(obs)[0])
            n += info["immersion"] == 0.0
            steps += 1
        assert trunc and not term and steps == 1500, (seed, info["termination_reason"])
        airborne.append(n)
    # the buoy did leave the water; in which seeds is chaotic (the snaps amplify rounding: a
    # rounding-level change of the step once turned 5 of 5 seeds into 4 of 5)
    assert sum(n > 0 for n in airborne) >= 3, airborne


@pytest.mark.parametrize("mode, n_obs", [("thrust_pitch", 32), ("residual", 34)])
def test_observe_cable_appends_the_cable_state(mode, n_obs):
    """``observe_cable=True`` adds the rope's force and r - l as the last two entries (after
    the residual mode's), scaled by 20 N and 1 m; the env still passes Gymnasium's checker."""
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV_ID, observe_cable=True, action_mode=mode, scenario="icra2021_c2",
                   random_phases=False, termination=NO_TERMINATION)
    u = env.unwrapped
    assert env.observation_space.shape == (n_obs,)
    assert list(u.observation_index)[-2:] == ["cable_force", "cable_stretch"]
    obs, info = env.reset(seed=0)
    assert obs[-2] == pytest.approx(info["cable_force"] / 20.0, rel=1e-12)
    assert obs[-1] == pytest.approx(info["cable_stretch"], rel=1e-12, abs=1e-15)
    slack = []
    for _ in range(150):  # a hard pull-down: thrust cut, the cable goes slack
        obs, _, _, _, info = env.step(np.array([-1.0, 0.0], dtype=np.float32))
        # snaps exceed the 50 x 20 N clip of the observation
        assert obs[-2] == pytest.approx(min(info["cable_force"] / 20.0, 50.0), rel=1e-12,
                                        abs=1e-15)
        assert obs[-1] == pytest.approx(info["cable_stretch"], rel=1e-12, abs=1e-15)
        if info["cable_slack"] == 1.0:
            slack.append(obs[-2:].copy())
    assert all(f == 0.0 and d < 1e-3 for f, d in slack)
    assert slack or mode == "residual"  # the FSVC under a -15 N correction keeps it taut
    check_env(gym.make(ENV_ID, observe_cable=True, action_mode=mode).unwrapped,
              skip_render_check=True)
    plain = gym.make(ENV_ID, action_mode=mode)
    assert plain.observation_space.shape == (n_obs - 2,)
