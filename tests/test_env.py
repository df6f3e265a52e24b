"""The Gymnasium environment: API contracts, equivalence with the core runs, terminations."""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uavbuoy_gym
from agents.controllers import closed_loop
from agents.controllers.fsvc import FSVCGains
from agents.policies import FSVCPolicy, PIDPolicy
from uavbuoy_gym.envs import core
from uavbuoy_gym.envs.config import make_config, resolve_scenario
from uavbuoy_gym.envs.observation import measurement_from_observation
from uavbuoy_gym.layout import S_XB, S_XU, S_ZB, S_ZBD, S_ZU
from uavbuoy_gym.measurements import M_TENSION, M_ZU, M_ZU_REF, M_ZUD
from uavbuoy_gym.scenario import ConfigError

ENV_ID = uavbuoy_gym.ENV_ID
NO_TERMINATION = {
    "terminate_on_slack": False, "terminate_on_hanging": False,
    "terminate_on_fly_over": False, "terminate_on_uav_water": False,
}


def _run(env, policy, seed=0, options=None, max_steps=None, action=(-0.45, 0.0)):
    """Roll out ``policy`` (None: a fixed action); returns the infos and the last step."""
    obs, info = env.reset(seed=seed, options=options)
    if policy is not None:
        policy.reset()
    infos = [info]
    rewards = []
    for _ in range(max_steps or 10**9):
        a = policy.predict(obs)[0] if policy is not None else np.array(action)
        obs, r, term, trunc, info = env.step(a)
        infos.append(info)
        rewards.append(r)
        if term or trunc:
            break
    return infos, np.array(rewards), term, trunc


def test_registration_and_spec():
    """The env is namespaced, versioned, with a string entry point and a 3000-step limit."""
    spec = gym.spec(ENV_ID)
    assert spec.namespace == "uavbuoy" and spec.version == 0
    assert spec.entry_point == "uavbuoy_gym.envs.uavbuoy_env:UAVBuoyEnv"
    assert spec.max_episode_steps == 3000
    env = gym.make(ENV_ID)
    assert env.unwrapped.max_steps == 3000 and env.unwrapped.n_substeps == 10
    assert env.action_space.dtype == np.float32 and env.action_space.shape == (2,)
    assert env.observation_space.dtype == np.float64 and env.observation_space.shape == (30,)
    assert np.all(np.isfinite(env.observation_space.high))


def test_gymnasium_check_env_no_warnings():
    env = gym.make(ENV_ID)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    assert [str(w.message) for w in caught] == []


def test_sb3_check_env_no_warnings():
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(gym.make(ENV_ID), warn=True, skip_render_check=True)
    assert [str(w.message) for w in caught] == []


def test_passive_checker_clean_under_make():
    """gymnasium.make wraps the env in the passive checker: a few steps raise no warning."""
    env = gym.make(ENV_ID)
    env.action_space.seed(1)  # random actions can end an episode within a few steps
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.reset(seed=1)
        for _ in range(20):
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                env.reset()


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec(mode):
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode)
    obs, _ = venv.reset(seed=[3, 4])
    assert obs.shape == (2, 30)
    obs2, rew, term, trunc, info = venv.step(np.zeros((2, 2), dtype=np.float32))
    assert rew.shape == (2,) and not term.any() and np.all(np.isfinite(obs2))
    assert not np.array_equal(obs[0], obs[1])  # different seeds, different wave phases
    venv.close()


def test_same_seed_bit_identical_and_pickle():
    """Two envs with one seed give bit-identical episodes; a pickled env continues identically."""
    rng = np.random.default_rng(7)
    actions = rng.uniform(-0.3, 0.3, (300, 2)).astype(np.float32)
    actions[:, 0] = -0.45
    runs = []
    for _ in range(2):
        env = gym.make(ENV_ID, setpoint="random")
        obs, info = env.reset(seed=42)
        traj = [obs]
        for a in actions:
            obs, r, term, trunc, info = env.step(a)
            traj.append(np.append(obs, r))
            if term or trunc:
                obs, info = env.reset()
                traj.append(obs)
        runs.append(np.concatenate([np.ravel(x) for x in traj]))
    assert np.array_equal(runs[0], runs[1])
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=5)
    for a in actions[:20]:
        env.step(a)
    clone = pickle.loads(pickle.dumps(env))
    for a in actions[20:40]:
        o1 = env.step(a)[0]
        o2 = clone.step(a)[0]
        assert np.array_equal(o1, o2)


def test_replay_from_info():
    """The phases and setpoint in info replay an episode exactly through reset(options)."""
    env = gym.make(ENV_ID, setpoint="random")
    obs, info = env.reset(seed=11)
    acts = [np.array([-0.4, 0.05 * np.sin(0.1 * k)]) for k in range(100)]
    first = [env.step(a)[0] for a in acts]
    options = {"phases": info["sea_phases"],
               "setpoint": {"times": info["setpoint_times"], "speeds": info["setpoint_speeds"]}}
    obs2, info2 = env.reset(seed=999, options=options)
    assert np.array_equal(obs, obs2)
    second = [env.step(a)[0] for a in acts]
    assert np.array_equal(np.array(first), np.array(second))
    speeds = info["setpoint_speeds"]
    assert all(3.0 <= v <= 6.0 for v in speeds) and info["setpoint_times"][0] == 0.0


@pytest.mark.parametrize("controller", ["fsvc", "pid"])
def test_env_reproduces_core_run(controller):
    """icra2021 profile, control step = physics step: the env under the policy gives the core
    closed-loop trajectory to 1e-9 (the tension, a double difference of a 300 m position,
    to 1e-6 N)."""
    env = gym.make(ENV_ID, scenario="icra2021_c1", profile="icra2021", control_frequency=500,
                   random_phases=False, max_episode_steps=-1)
    gains = FSVCGains.authors() if controller == "fsvc" else None
    policy = (FSVCPolicy if controller == "fsvc" else PIDPolicy).for_env(env, gains=gains)
    infos, _, term, trunc = _run(env, policy)
    assert trunc and not term and len(infos) == 30001
    sc = resolve_scenario(make_config(scenario="icra2021_c1", profile="icra2021"))
    ref = closed_loop(sc, controller)
    for key, col, offset in (("V", "xdot_b", 0.0), ("alpha", "alpha", 0.0),
                             ("theta_u", "theta_u", 0.0), ("z_u", "z_u", 10.0)):
        ours = np.array([i[key] for i in infos]) + offset
        assert np.max(np.abs(ours - ref[col])) < 1e-9, key
    tension = np.array([i["tension"] for i in infos])
    assert np.max(np.abs(tension - ref["tension"])) < 1e-6
    paper = {"fsvc": 1.253, "pid": 19.958}[controller]
    assert infos[-1]["mean_abs_eV_cm_s"] == pytest.approx(paper, abs=1e-3)


@pytest.mark.parametrize("case", ["icra2021_c1", "icra2021_c2"])
def test_fsvc_default_profile_50hz_runs_without_terminating(case):
    """Default profile at 50 Hz: the FSVC completes the paper's cases (measured mean |e_V|
    1.31 and 2.01 cm/s, min tension 4.45 and 4.62 N)."""
    env = gym.make(ENV_ID, scenario=case, random_phases=False)
    infos, _, term, trunc = _run(env, FSVCPolicy.for_env(env))
    assert trunc and not term
    last = infos[-1]
    expected = {"icra2021_c1": (1.31, 4.45), "icra2021_c2": (2.01, 4.62)}[case]
    assert last["mean_abs_eV_cm_s"] == pytest.approx(expected[0], abs=0.01)
    assert last["min_tension"] == pytest.approx(expected[1], abs=0.01)
    assert last["is_success"]


def test_residual_with_zero_action_is_the_fsvc():
    """Residual mode with a zero correction follows the FSVC's commands exactly."""
    env_r = gym.make(ENV_ID, action_mode="residual", random_phases=False)
    env_f = gym.make(ENV_ID, random_phases=False)
    pol = FSVCPolicy.for_env(env_f)
    obs_r, _ = env_r.reset(seed=0)
    obs_f, _ = env_f.reset(seed=0)
    pol.reset()
    n = env_r.unwrapped.observation_index
    assert env_r.observation_space.shape == (32,)
    for _ in range(200):
        a, _ = pol.predict(obs_f)
        # the two paths round differently at 1e-16; the stiff elastic cable carries that on
        assert obs_r[n["ref_action_0"]] == pytest.approx(a[0], abs=1e-10)
        assert obs_r[n["ref_action_1"]] == pytest.approx(a[1], abs=1e-10)
        obs_r, *_ = env_r.step(np.zeros(2, dtype=np.float32))
        obs_f, *_ = env_f.step(a)
        assert np.array_equal(obs_r[:30], obs_f[:30]) or np.allclose(obs_r[:28], obs_f[:28],
                                                                      atol=1e-10)


def test_bad_actions():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    for bad in ([np.nan, 0.0], [0.0, np.inf]):
        with pytest.raises(ValueError, match="NaN or inf"):
            env.step(np.array(bad))
    # anything but two numbers, broadcasting included (one number would act as both)
    for bad in (np.zeros(3), [0.5], np.float32(0.5), np.zeros((1, 2)), [[0.0], [0.0]], "ab"):
        with pytest.raises(ValueError, match="2 numbers"):
            env.step(bad)
    # a list or tuple of two is the same action as the array (and the refused ones above
    # stepped nothing: a twin reset alike agrees)
    twin = gym.make(ENV_ID)
    twin.reset(seed=0)
    for action in ([-0.45, 0.1], (-0.4, 0.0)):
        obs, *_ = env.step(action)
        obs_twin, *_ = twin.step(np.array(action))
        assert np.array_equal(obs, obs_twin)
    # out of range is clipped: +5 acts as +1
    e1, e2 = gym.make(ENV_ID), gym.make(ENV_ID)
    e1.reset(seed=3)
    e2.reset(seed=3)
    o1 = e1.step(np.array([5.0, -7.0]))[0]
    o2 = e2.step(np.array([1.0, -1.0]))[0]
    assert np.array_equal(o1, o2)
    idx = e1.unwrapped.observation_index
    assert o1[idx["prev_action_0"]] == 1.0 and o1[idx["prev_action_1"]] == -1.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"contol_frequency": 50}, "contol_frequency: unknown option"),
        ({"control_frequency": 33}, "control_frequency"),
        ({"control_frequency": -1}, "control_frequency: Input should be greater than 0"),
        ({"action_mode": "torque"}, "action_mode"),
        ({"scenario": "nope"}, "unknown scenario 'nope'; allowed: icra2021_c1"),
        ({"reward": {"velocty": 1}}, "reward.velocty: unknown key"),
        ({"termination": {"tension_floor": "high"}}, "termination.tension_floor"),
    ],
)
def test_bad_options_are_named(kwargs, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(")):
        gym.make(ENV_ID, **kwargs)


def test_config_file_and_override(tmp_path):
    path = tmp_path / "env.yaml"
    path.write_text("control_frequency: 100\nscenario: icra2021_c1\n")
    env = gym.make(ENV_ID, config=str(path), episode_duration=10.0, max_episode_steps=1000)
    u = env.unwrapped
    assert u.n_substeps == 5 and u.max_steps == 1000 and u.scenario.name == "icra2021_c1"


def test_termination_reasons():
    """Zero thrust slackens the cable; full thrust straight up lifts the buoy (hanging);
    a non-finite state ends the episode as numerical failure with a finite observation."""
    env = gym.make(ENV_ID, random_phases=False)
    env.reset(seed=0)
    for _ in range(200):
        _, r, term, trunc, info = env.step(np.array([-1.0, 0.0]))
        if term:
            break
    assert term and info["termination_reason"] == "slack_cable" and info["cost_slack_cable"] == 1
    assert r < -90 and info["is_success"] is False
    env.reset(seed=0)
    for _ in range(200):
        _, r, term, trunc, info = env.step(np.array([1.0, -0.6]))
        if term:
            break
    assert term and info["termination_reason"] in ("buoy_hanging", "fly_over")
    u = gym.make(ENV_ID).unwrapped
    obs0, _ = u.reset(seed=0)
    u._ws[0, S_ZBD] = np.nan
    obs, r, term, trunc, info = u.step(np.zeros(2))
    assert term and info["termination_reason"] == "numerical_failure"
    assert np.all(np.isfinite(obs)) and np.array_equal(obs, obs0)


@pytest.mark.parametrize("cable", ["elastic", "rigid"])
def test_uav_water_contact_ends_the_episode_where_the_uav_meets_the_sea(cable):
    """With the other constraints not terminating and no thrust, the UAV falls onto the sea.
    The episode ends as uav_water_contact at the first step whose end finds the UAV's
    clearance (the observation's) at or below the floor, 0 m: the substeps check the surface
    under the UAV only once a crest could reach it. Env 0 of the vector env, four rows in a
    block (the widened step for the elastic cable), ends at the same step, the same way."""
    kw = {"cable": cable, "termination": {"terminate_on_slack": False,
                                          "terminate_on_hanging": False,
                                          "terminate_on_fly_over": False}}
    env = gym.make(ENV_ID, **kw).unwrapped
    vec = gym.make_vec(ENV_ID, num_envs=4, threads=False, **kw)
    env.reset(seed=3)
    vec.reset(seed=3)
    i = env.observation_index["uav_clearance"]
    scale = env.observation_table()[i][2]
    clearances = []
    for k in range(400):
        obs, _, term, trunc, info = env.step(np.array([-1.0, 0.0], dtype=np.float32))
        v_obs, _, v_term, _, v_info = vec.step(np.tile(np.float32([-1.0, 0.0]), (4, 1)))
        assert v_term[0] == term and np.array_equal(v_obs[0], obs), k
        clearances.append(obs[i] * scale)
        if term or trunc:
            break
    assert term and info["termination_reason"] == "uav_water_contact"
    assert v_info["termination_reason"][0] == "uav_water_contact"
    assert clearances[-1] <= 0.0 < min(clearances[:-1]) and len(clearances) > 20


def test_step_info_holds_every_output_under_its_key():
    """A step's info has one key per kernel output of the info block (the row's first N_INFO
    entries, in INFO_KEYS' order) and termination_reason, each with the value of its column;
    the end of an episode adds is_success. Reward, ends and reason follow the block."""
    assert core.O_COST == 0
    assert sorted((core.O_REWARD, core.O_TERMINATED, core.O_TRUNCATED, core.O_REASON)) == list(
        range(len(core.INFO_KEYS), core.N_OUT))
    u = gym.make(ENV_ID).unwrapped
    u.reset(seed=0)
    _, _, term, trunc, info = u.step(np.array([-0.45, 0.0]))
    assert not (term or trunc)
    assert list(info) == [*core.INFO_KEYS, "termination_reason"]
    assert [info[k] for k in core.INFO_KEYS] == u._out[0, :core.N_INFO].tolist()
    assert info["termination_reason"] is None
    for _ in range(200):
        _, _, term, _, info = u.step(np.array([-1.0, 0.0]))
        if term:
            break
    assert list(info) == [*core.INFO_KEYS, "termination_reason", "is_success"]
    assert info["termination_reason"] == "slack_cable" and info["is_success"] is False


@pytest.mark.parametrize("n_envs", [1, 4])
def test_a_zero_divisor_ends_the_episode_as_numerical_failure(n_envs):
    """The UAV put exactly on the buoy (the cable's direction is then 0/0) ends that episode as
    a numerical failure, in the single env and in the vector env's widened step (4 envs), and
    leaves the other envs running: every kernel divides under numpy's error model, so a zero
    divisor gives NaN for the finiteness check, never a ZeroDivisionError out of step()."""
    from uavbuoy_gym.envs.vector_env import UAVBuoyVectorEnv

    env = gym.make(ENV_ID).unwrapped if n_envs == 1 else UAVBuoyVectorEnv(n_envs, threads=False)
    env.reset(seed=0)
    row = env._ws[n_envs - 1]
    row[core.W_S + S_XU] = row[core.W_S + S_XB]
    row[core.W_S + S_ZU] = row[core.W_S + S_ZB]
    if n_envs == 1:
        _, _, term, _, info = env.step(np.zeros(2, np.float32))
        assert term and info["termination_reason"] == "numerical_failure"
        return
    _, _, term, trunc, infos = env.step(np.zeros((n_envs, 2), np.float32))
    assert term.tolist() == [False] * (n_envs - 1) + [True] and not trunc.any()
    assert infos["termination_reason"][-1] == "numerical_failure"


def test_every_kernel_divides_under_numpys_error_model():
    """Each compiled function of both packages states numpy's error model itself (inline ones
    take their caller's). One that does not inherits the model of whichever caller compiles it
    first, so that a fresh compile and a cached one could disagree on whether a zero divisor
    raises ZeroDivisionError or gives the NaN that the env reports as numerical failure (a
    fresh CI compile raised where the cached kernels had not)."""
    import importlib
    import pkgutil

    from numba.core.registry import CPUDispatcher

    import agents

    unstated, checked = [], 0
    modules = [*pkgutil.walk_packages(uavbuoy_gym.__path__, "uavbuoy_gym."),
               *pkgutil.walk_packages(agents.__path__, "agents.")]
    for info in modules:
        try:
            module = importlib.import_module(info.name)
        except ImportError:  # an optional extra that is not installed: nothing of it runs
            continue
        for name, obj in vars(module).items():
            if (isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == info.name
                    and obj.targetoptions.get("inline") != "always"):
                checked += 1
                if obj.targetoptions.get("error_model") != "numpy":
                    unstated.append(f"{info.name}.{name}")
    assert not unstated
    assert checked >= 35  # the plant, the batched step, the env kernels, the laws (39 now)


def test_violations_counted_when_not_terminating():
    env = gym.make(ENV_ID, random_phases=False, termination=NO_TERMINATION, episode_duration=4,
                   max_episode_steps=200)
    infos, rewards, term, trunc = _run(env, None, max_steps=200, action=(-1.0, 0.0))
    last = infos[-1]
    assert trunc and not term
    assert last["n_slack_cable"] >= 50  # no thrust: slack in 73 of 200 steps (measured)
    assert sum(i["cost"] for i in infos[1:]) == sum(
        last[k] for k in ("n_slack_cable", "n_buoy_hanging", "n_fly_over", "n_uav_water_contact"))


def test_observation_table_and_scales():
    env = gym.make(ENV_ID)
    obs, info = env.reset(seed=0)
    u = env.unwrapped
    idx = u.observation_index
    assert len(u.observation_table()) == len(obs)
    assert obs[idx["tension"]] * 20.0 == pytest.approx(info["tension"], rel=1e-12)
    assert obs[idx["e_V"]] == pytest.approx(info["V"] - info["V_bar"], abs=1e-12)
    assert obs[idx["alpha"]] == pytest.approx(np.pi / 4)
    assert obs[idx["immersion"]] == pytest.approx(0.25, abs=1e-12)


def test_policy_predict_batch_equals_single_and_evaluate_policy():
    evaluation = pytest.importorskip("stable_baselines3.common.evaluation")
    env = gym.make(ENV_ID, random_phases=False, episode_duration=5.0, max_episode_steps=250)
    pol = FSVCPolicy.for_env(env)
    obs, _ = env.reset(seed=0)
    batch = np.stack([obs, obs])
    a_batch, state = pol.predict(batch, episode_start=np.array([True, True]))
    a_single, _ = FSVCPolicy.for_env(env).predict(obs)
    assert np.array_equal(a_batch[0], a_single) and np.array_equal(a_batch[1], a_single)
    assert state.shape == (2, 8)
    mean, std = evaluation.evaluate_policy(pol, env, n_eval_episodes=2, warn=False)
    assert np.isfinite(mean) and std == pytest.approx(0.0, abs=1e-9)
    assert mean > 0.9 * 250 * 1.0  # the FSVC tracks well: velocity reward near 1 per step


def test_render_rgb_array():
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (400, 600, 3) and frame.dtype == np.uint8
    assert frame.std() > 10  # a drawn scene, not a blank image


def test_irregular_sea_episodes_replay_and_differ():
    """An irregular scenario draws 32 components per episode from the seed; info replays it."""
    env = gym.make(ENV_ID, scenario="irregular_c2")
    obs, info = env.reset(seed=3)
    comps = np.array(info["sea_components"])
    assert comps.shape == (32, 4)
    # equal-energy discretisation: every component carries m0/32 of Hs = 1.5 m
    m0 = (1.5 / 4) ** 2
    assert np.sum(comps[:, 0] ** 2 / 2) == pytest.approx(m0 * 0.99, rel=0.01)
    obs_again, _ = env.reset(seed=3)
    assert np.array_equal(obs, obs_again)
    obs_other, info_other = env.reset(seed=4)
    assert not np.array_equal(np.array(info_other["sea_phases"]), comps[:, 3])
    replay, _ = env.reset(seed=99, options={"components": info["sea_components"]})
    assert np.array_equal(obs, replay)
    with pytest.raises(ValueError, match="31 components given, this env has 32"):
        env.reset(options={"components": info["sea_components"][:31]})


GUARD = {"enabled": True, "tension": 10.0, "backward_pitch": 0.2, "forward_pitch": 0.15,
         "altitude_gain": 2.0, "altitude_damping": 1.0}


@pytest.mark.parametrize("mode", ["thrust_pitch", "residual"])
def test_tension_guard_floors(mode):
    """Below T_g the applied pitch is at least the floor linear in T (-0.2 rad at T_g,
    +0.15 at 0) and the thrust at least ((m_u + m_c) g - k_z e_z - d_z zdot_u) / cos(theta),
    from the measurements the observation shows; above the floors the commands are the
    action's (in residual mode: the reference's plus the correction). The observation's
    previous action stays the agent's."""
    env = gym.make(ENV_ID, action_mode=mode, random_phases=False,
                   tension_guard={**GUARD, "tension": 1000.0}, termination=NO_TERMINATION)
    u = env.unwrapped
    cfg = u.config
    ix, sc = u.observation_index, u.observation_scales
    plant = u.scenario.plant
    weight = (plant.uav.mass + plant.cable.mass) * plant.water.gravity
    lo, hi = cfg.thrust_range
    obs, info = env.reset(seed=0)
    counts = [0, 0]
    for k in range(100):
        m = measurement_from_observation(obs[None], ix, sc)[0]
        t = m[M_TENSION]
        assert 0.0 < t < 1000.0
        floor = -0.2 * t / 1000.0 + 0.15 * (1.0 - t / 1000.0)
        a = np.array([-1.0, -1.0] if k % 2 == 0 else [1.0, 1.0])
        if mode == "residual":
            r0 = lo + (obs[ix["ref_action_0"]] + 1.0) * 0.5 * (hi - lo)
            r1 = obs[ix["ref_action_1"]] * cfg.pitch_range
            c0 = min(max(r0 + cfg.residual_thrust_range * a[0], lo), hi)
            c1 = min(max(r1 + cfg.residual_pitch_range * a[1], -cfg.pitch_range),
                     cfg.pitch_range)
        else:
            c0, c1 = lo + (a[0] + 1.0) * 0.5 * (hi - lo), a[1] * cfg.pitch_range
        theta = max(c1, floor)
        lift = min((weight - 2.0 * (m[M_ZU] - m[M_ZU_REF]) - 1.0 * m[M_ZUD]) / np.cos(theta), hi)
        want = (max(c0, lift), theta)
        obs, _, _, _, info = env.step(a.astype(np.float32))
        got = (u._ws[0, core.W_CMD], u._ws[0, core.W_CMD + 1])
        assert got == (pytest.approx(want[0], rel=1e-12), pytest.approx(want[1], abs=1e-12))
        changed = want != (c0, c1)
        assert info["guard_active"] == float(changed)
        counts[k % 2] += changed
        assert obs[ix["prev_action_0"]] == a[0] and obs[ix["prev_action_1"]] == a[1]
    # full back is guarded every time; full forward with full thrust never
    assert counts[0] == 50 and info["n_guard_steps"] == sum(counts)
    if mode == "thrust_pitch":
        assert counts[1] == 0


def test_tension_guard_off_and_above_threshold_changes_nothing():
    """Off, or on with the cable well taut (the paper's C1 under the FSVC stays above 4 N, so
    a 1 N threshold never acts), the episode is bit for bit the unguarded one."""
    runs = []
    for guard in ({}, {"enabled": True, "tension": 1.0}):
        env = gym.make(ENV_ID, scenario="icra2021_c1", random_phases=False, tension_guard=guard,
                       episode_duration=10.0, max_episode_steps=500)
        infos, rewards, *_ = _run(env, FSVCPolicy.for_env(env))
        runs.append((rewards, [i["tension"] for i in infos]))
        assert infos[-1]["n_guard_steps"] == 0.0
    assert np.array_equal(runs[0][0], runs[1][0]) and runs[0][1] == runs[1][1]


def test_tension_guard_keeps_the_fsvc_taut_on_irregular_seed_14():
    """Seed 14 of the irregular C2 sea: the FSVC alone lets the cable go slack after the 30 s
    step-down (measured: 20 control steps with a violation); with the 10 N guard it does not."""
    counts = []
    for guard in ({}, GUARD):
        env = gym.make(ENV_ID, scenario="irregular_c2", termination=NO_TERMINATION,
                       tension_guard=guard, episode_duration=40.0, max_episode_steps=2000)
        infos, *_ = _run(env, FSVCPolicy.for_env(env), seed=14)
        last = infos[-1]
        counts.append(sum(last[k] for k in ("n_slack_cable", "n_buoy_hanging", "n_fly_over",
                                            "n_uav_water_contact")))
    assert counts[0] > 0 and counts[1] == 0, counts


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"action_mode": "thrust_torque", "tension_guard": {"enabled": True}},
     "tension_guard: needs a pitch command"),
    ({"tension_guard": {"enabled": True, "forward_pitch": 1.0}},
     "tension_guard.forward_pitch: 1.0 rad is beyond pitch_range"),
    ({"tension_guard": {"enabled": True, "tension": -1.0}}, "tension_guard.tension"),
    ({"tension_guard": {"tenson": 5.0}}, "tension_guard.tenson: unknown key"),
])
def test_tension_guard_bad_options(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        gym.make(ENV_ID, **kwargs)
