"""The natively batched vector env: equal to N single envs, Gymnasium vector conventions, SB3."""

from __future__ import annotations

import functools
import pickle

import gymnasium as gym
import numba
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import uavbuoy_gym
from uavbuoy_gym.envs import core
from uavbuoy_gym.envs.config import scenario_dir
from uavbuoy_gym.envs.vector_env import UAVBuoyVectorEnv
from uavbuoy_gym.plant_batch import MIN_ROWS
from uavbuoy_gym.scenario import ConfigError
from uavbuoy_gym.sea import WAVE_PHASE

ENV_ID = uavbuoy_gym.ENV_ID


def _assert_same_step(r1, r2, k):
    for x, y in zip(r1[:4], r2[:4], strict=True):
        assert np.array_equal(x, y), k
    assert set(r1[4]) == set(r2[4]), (k, set(r1[4]) ^ set(r2[4]))
    for key, a2 in r2[4].items():
        a1 = r1[4][key]
        if a2.dtype == object:
            assert list(a1) == list(a2), (k, key)
        else:
            assert a1.dtype == a2.dtype and np.array_equal(a1, a2), (k, key)


@pytest.mark.parametrize(("kwargs", "min_ends"), [
    ({"setpoint": "random"}, 10), ({"action_mode": "residual"}, 2),
    ({"setpoint": "random", "observe_cable": True, "cable": "elastic"}, 10),
    ({"cable": "rigid"}, 10),
    # the irregular sea's stages from its expansion: widened (expand_seas) and single-row
    # (start_expansion) alike, through every reset
    ({"scenario": "irregular_c2", "setpoint": "random"}, 10),
    ({"scenario": "irregular_c2", "action_mode": "residual", "setpoint": "random",
      "observe_cable": True, "tension_guard": {"enabled": True, "tension": 10.0},
      "residual_thrust_range": 30.0, "residual_pitch_range": 0.7,
      "episode_duration": 4.0, "max_episode_steps": 200}, 24),
    # the guard keeps random corrections from ending episodes: 4 s ones end by the time limit
    ({"action_mode": "residual", "tension_guard": {"enabled": True, "tension": 20.0},
      "episode_duration": 4.0, "max_episode_steps": 200}, 24),
])
def test_batched_equals_sync_vector_env_across_autoresets(kwargs, min_ends):
    """Observations, rewards, terminations, truncations and every info array are identical to
    SyncVectorEnv over the single env with the same seeds, across many autoresets. Sixteen
    envs on two threads are two blocks of eight rows, wide enough for the widened plant step
    (uavbuoy_gym.plant_batch.MIN_ROWS), which the single env, one row, does not take."""
    n = 16
    threads = numba.get_num_threads()
    numba.set_num_threads(min(2, threads))  # the env cuts its blocks by the threads it has
    try:
        native = gym.make_vec(ENV_ID, num_envs=n, **kwargs)
    finally:
        numba.set_num_threads(threads)
    assert n // max(native.unwrapped._blocks, 1) >= MIN_ROWS
    sync = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync", **kwargs)
    assert isinstance(native, UAVBuoyVectorEnv)
    o1, i1 = native.reset(seed=10)
    o2, i2 = sync.reset(seed=10)
    assert np.array_equal(o1, o2) and set(i1) == set(i2)
    rng = np.random.default_rng(0)
    ends = guarded = 0
    for k in range(700):
        a = np.clip(rng.normal([-0.45, 0.0], [0.2, 0.3], (n, 2)), -1, 1).astype(np.float32)
        r1 = native.step(a)
        r2 = sync.step(a)
        _assert_same_step(r1, r2, k)
        ends += int((r1[2] | r1[3]).sum())
        # the kernel's count, which spares the adapters reducing the flags
        assert native.n_ended == int((r1[2] | r1[3]).sum()), k
        guarded += int(r1[4]["guard_active"].sum())
    assert ends >= min_ends  # random actions end episodes: autoreset is exercised
    assert (guarded > 0) == ("tension_guard" in kwargs)


def test_serial_kernel_keeps_its_seas_only_until_an_env_restarts():
    """The serial kernel copies the block's seas into its scratch once and keeps them
    (plant_batch.prepare_seas) until an env starts a new episode with new phases: across
    autoresets of the irregular sea (new phases at every restart) it still equals
    SyncVectorEnv bit for bit, and a kept copy stays stale-free."""
    n = 8
    kw = {"scenario": "irregular_c2", "setpoint": "random", "episode_duration": 1.0,
          "max_episode_steps": 50}
    native = UAVBuoyVectorEnv(n, threads=False, **kw)
    assert native._blocks == 0
    sync = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync", **kw)
    o1, _ = native.reset(seed=4)
    o2, _ = sync.reset(seed=4)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(3)
    ends = 0
    for k in range(160):
        a = np.clip(rng.normal([-0.45, 0.0], [0.2, 0.3], (n, 2)), -1, 1).astype(np.float32)
        r1, r2 = native.step(a), sync.step(a)
        _assert_same_step(r1, r2, k)
        ends += int((r1[2] | r1[3]).sum())
    assert ends >= 2 * n


def test_vector_metadata_spaces_and_seeding():
    venv = gym.make_vec(ENV_ID, num_envs=3)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.observation_space.shape == (3, 30) and venv.action_space.shape == (3, 2)
    assert venv.single_observation_space == gym.make(ENV_ID).observation_space
    obs_a, _ = venv.reset(seed=5)
    obs_b, _ = gym.make_vec(ENV_ID, num_envs=3).reset(seed=5)
    assert np.array_equal(obs_a, obs_b)
    assert venv.observation_space.contains(obs_a)
    obs_c, info = venv.reset(seed=6)
    assert not np.array_equal(obs_a, obs_c)
    assert info["sea_phases"].shape == (3,) and info["_sea_phases"].all()


def test_next_step_autoreset_semantics():
    """After an episode ends, the next step resets that env: reward 0, not done, new episode."""
    venv = UAVBuoyVectorEnv(2)
    venv.reset(seed=0)
    a = np.array([[-1.0, 0.0], [-0.45, 0.0]])  # env 0: no thrust, the cable goes slack
    for _ in range(200):
        obs, rew, term, trunc, info = venv.step(a)
        if term[0]:
            break
    assert term[0] and not term[1] and info["termination_reason"][0] == "slack_cable"
    assert info["_is_success"][0] and not info["is_success"][0]
    obs2, rew2, term2, trunc2, info2 = venv.step(a)
    assert rew2[0] == 0.0 and not term2[0] and info2["_sea_phases"][0]
    assert not info2["_sea_phases"][1]
    assert info2["t"][0] == 0.0 and info2["t"][1] > 0.0


def test_vector_bad_input():
    venv = UAVBuoyVectorEnv(2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions\[1\] contains NaN"):
        venv.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    # float32 actions, which the kernel copies itself, are checked the same way
    with pytest.raises(ValueError, match=r"actions\[0\] contains NaN or inf: \[inf, 0.0\]"):
        venv.step(np.array([[np.inf, 0.0], [0.0, 0.0]], dtype=np.float32))
    # no broadcasting: one env's action, or one number, for all is a mistake
    for bad in (np.zeros((3, 2)), np.zeros(2), np.zeros((1, 2)), 0.5, [[0.0, 0.0, 0.0]] * 2,
                [[0.0, 0.0], [0.0]]):
        with pytest.raises(ValueError, match=r"actions must have shape \(2, 2\), got"):
            venv.step(bad)
    # a nested list of that shape is the same action as the array (the refused ones stepped
    # nothing: a twin reset alike gives the same observation)
    twin = UAVBuoyVectorEnv(2)
    twin.reset(seed=0)
    obs, *_ = venv.step([[-0.45, 0.0], [-0.4, 0.1]])
    obs_twin, *_ = twin.step(np.array([[-0.45, 0.0], [-0.4, 0.1]]))
    assert np.array_equal(obs, obs_twin)
    with pytest.raises(ConfigError, match="num_envs"):
        UAVBuoyVectorEnv(0)
    with pytest.raises(ConfigError, match="contol_frequency: unknown option"):
        UAVBuoyVectorEnv(2, contol_frequency=50)


def test_borrowed_arrays_are_the_arrays_themselves():
    """core.borrowed, through which the step kernels take their buffers (so that their views
    count no references): in compiled code the same memory, shape and strides, written
    through in place; in Python the array itself."""
    a = np.arange(24.0).reshape(4, 6)[:, ::2]
    assert core.borrowed(a) is a

    @numba.njit
    def negate_into_second(x):
        y = core.borrowed(x)
        for i in range(y.shape[0]):
            row = y[i]
            row[1] = -row[0]
        return y.shape[0], y.shape[1], y.strides[0], y.strides[1]

    assert negate_into_second(a) == (4, 3, 48, 16)
    assert np.array_equal(a[:, 1], -a[:, 0]) and np.array_equal(a[:, 0], [0.0, 6.0, 12.0, 18.0])


def test_float32_actions_in_every_layout_step_as_float64_ones():
    """Float32 actions (SB3's) in every layout the kernel copies itself (C-contiguous, a
    transposed copy's view, a strided slice, read-only), and nested lists, which go through
    numpy first, step exactly as the float64 array of the same values, through
    autoresets."""
    n = 8
    rng = np.random.default_rng(5)
    actions = np.clip(rng.normal([-0.45, 0.0], [0.3, 0.4], (60, n, 2)), -1, 1).astype(np.float32)
    wide = np.zeros((n, 4), dtype=np.float32)

    def layouts(a):
        ro = a.copy()
        ro.flags.writeable = False
        wide[:, ::2] = a
        return [a, np.ascontiguousarray(a.T).T, wide[:, ::2], ro, a.tolist()]

    ref = UAVBuoyVectorEnv(n, threads=False, episode_duration=0.4, max_episode_steps=20)
    envs = [UAVBuoyVectorEnv(n, threads=False, episode_duration=0.4, max_episode_steps=20)
            for _ in layouts(actions[0])]
    for env in (ref, *envs):
        env.reset(seed=3)
    # which path each layout takes: the kernel's own copy, or numpy's into the buffer
    direct = [env._kernel_actions(a) is a for env, a in zip(envs, layouts(actions[0]),
                                                             strict=True)]
    assert direct == [True, True, True, True, False]
    for k in range(actions.shape[0]):
        want = ref.step(actions[k].astype(np.float64))
        for env, a in zip(envs, layouts(actions[k]), strict=True):
            _assert_same_step(env.step(a), want, k)


@pytest.mark.parametrize("threads", [False, True])
def test_step_arrays_and_the_outputs_table_give_what_step_gives(threads):
    # the adapters' path: step_arrays (rewards in the dtype asked for; float32 from the
    # kernel's report) and the info entries read from the outputs table and the report's
    # costs, against step() of an env seeded the same; both kernels (serial, threads)
    a, b = UAVBuoyVectorEnv(3), UAVBuoyVectorEnv(3, threads=threads)
    a.reset(seed=4)
    b.reset(seed=4)
    act = np.array([[-0.45, 0.0], [-0.4, 0.1], [-0.5, -0.1]])
    for _ in range(3):
        obs, rew, term, trunc, info = a.step(act)
        obs2, rew2, term2, trunc2 = b.step_arrays(act, np.float32)
        assert np.array_equal(obs, obs2) and rew2.dtype == np.float32
        assert np.array_equal(rew.astype(np.float32), rew2)
        assert np.array_equal(term, term2) and np.array_equal(trunc, trunc2)
        for key in ("cost", "tension", "V"):
            assert np.array_equal(b.outputs[:, b.output_column(key)], info[key]), key
        assert b.costs.dtype == np.float32 and np.array_equal(b.costs, info["cost"])
        assert b.costs.flags.c_contiguous
    # no thrust: env 0's cable goes slack (a cost, and the episode ends)
    slack = np.array([[-1.0, 0.0], [-0.4, 0.1], [-0.5, -0.1]])
    for _ in range(30):
        _, rew, term, _, info = a.step(slack)
        _, rew2, term2, _ = b.step_arrays(slack, np.float32)
        assert np.array_equal(rew.astype(np.float32), rew2) and np.array_equal(term, term2)
        assert np.array_equal(b.costs, info["cost"])
        if term.any():
            break
    assert term[0] and b.costs[0] > 0.0
    with pytest.raises(KeyError, match=r"'tensoin' is not an info entry; allowed: .*tension"):
        b.output_column("tensoin")
    # the kernel bound to the env's arrays is bound again when it is unpickled
    c = pickle.loads(pickle.dumps(b))
    for _ in range(2):
        assert all(np.array_equal(x, y) for x, y in
                   zip(b.step_arrays(act), c.step_arrays(act), strict=True))


def test_threaded_kernel_matches_serial():
    a = UAVBuoyVectorEnv(8, threads=True)
    b = UAVBuoyVectorEnv(8, threads=False)
    oa, _ = a.reset(seed=1)
    ob, _ = b.reset(seed=1)
    rng = np.random.default_rng(3)
    for _ in range(50):
        act = np.clip(rng.normal([-0.45, 0.0], [0.1, 0.2], (8, 2)), -1, 1)
        ra, rb = a.step(act), b.step(act)
        for x, y in zip(ra[:4], rb[:4], strict=True):
            assert np.array_equal(x, y)


def test_reference_policies_batched():
    """The FSVC acting on the batched observations equals the FSVC on each single env."""
    from agents.policies import FSVCPolicy

    venv = UAVBuoyVectorEnv(3, random_phases=False)
    pol = FSVCPolicy.for_env(venv)
    obs, _ = venv.reset(seed=0)
    state = pol.initial_state(3)
    singles = [gym.make(ENV_ID, random_phases=False) for _ in range(3)]
    s_pols = [FSVCPolicy.for_env(e) for e in singles]
    s_obs = [e.reset(seed=i)[0] for i, e in enumerate(singles)]
    for p in s_pols:
        p.reset()
    for _ in range(100):
        act, state = pol.predict(obs, state=state)
        obs = venv.step(act)[0]
        for i in range(3):
            a_i, _ = s_pols[i].predict(s_obs[i])
            assert np.array_equal(a_i, act[i])
            s_obs[i] = singles[i].step(a_i)[0]
            assert np.array_equal(s_obs[i], obs[i])


@pytest.mark.parametrize("name", ["FSVCPolicy", "PIDPolicy"])
def test_reference_policy_without_its_own_batch_function(name):
    """A ReferencePolicy subclass that names only its law (``rows = None``) gets the same
    commands and controller states, through the generic batch function, as the shipped class
    with its law compiled into its own."""
    import agents.policies

    shipped = getattr(agents.policies, name)
    generic = type("Generic", (shipped,), {"rows": None})
    venv = UAVBuoyVectorEnv(3)
    obs, _ = venv.reset(seed=0)
    a, b = shipped.for_env(venv), generic.for_env(venv)
    sa, sb = a.initial_state(3), b.initial_state(3)
    for _ in range(20):
        ca, cb = a.commands(obs, sa), b.commands(obs, sb)
        assert np.array_equal(ca, cb) and np.array_equal(sa, sb)
        obs = venv.step(np.tile([-0.45, 0.0], (3, 1)))[0]
    assert np.any(sa != 0.0)


def test_sb3_adapter_same_step_reset_and_ppo_smoke():
    sb3 = pytest.importorskip("stable_baselines3")
    from agents.vec_env import NativeVecEnv, make_sb3_vec_env

    venv = NativeVecEnv(2, seed=0)
    obs = venv.reset()
    assert obs.shape == (2, 30)
    act = np.array([[-1.0, 0.0], [-0.45, 0.0]])
    for _ in range(200):
        obs, rew, done, infos = venv.step(act)
        if done[0]:
            break
    assert done[0] and "terminal_observation" in infos[0]
    assert infos[0]["TimeLimit.truncated"] is False
    assert infos[0]["termination_reason"] == "slack_cable"
    # the returned observation is already the next episode's first one
    assert obs[0][venv.venv.observation_index["tension"]] != \
        infos[0]["terminal_observation"][venv.venv.observation_index["tension"]]
    model = sb3.PPO("MlpPolicy", make_sb3_vec_env("native", 4, seed=0), n_steps=64,
                    batch_size=64, n_epochs=1, seed=0, verbose=0)
    model.learn(256)
    assert model.num_timesteps == 256


@pytest.mark.parametrize("kwargs", [
    {"action_mode": "residual", "tension_guard": {"enabled": True, "tension": 20.0},
     "episode_duration": 2.0, "max_episode_steps": 100},
    {"scenario": "irregular_c2", "action_mode": "residual", "setpoint": "random",
     "observe_cable": True, "residual_thrust_range": 30.0, "residual_pitch_range": 0.7,
     "episode_duration": 2.0, "max_episode_steps": 100},
])
def test_sb3_adapter_equals_dummy_vec_env_across_same_step_resets(kwargs):
    """The adapter against SB3's DummyVecEnv of the single env, seeded the same: observations
    (the next episode's first where one ended), rewards, dones and the final observations,
    bit for bit, through many same-step resets. In the residual mode the reference's
    commands of a step that ends envs are taken once, for every env, when they restart
    (step_arrays' same_step); here they must be what the single envs' own updates give."""
    pytest.importorskip("stable_baselines3")
    from agents.vec_env import make_sb3_vec_env

    n = 8
    native = make_sb3_vec_env("native", n, seed=3, env_kwargs=kwargs)
    dummy = make_sb3_vec_env("dummy", n, seed=3, env_kwargs=kwargs)
    assert np.array_equal(native.reset(), dummy.reset())
    rng = np.random.default_rng(1)
    ends = 0
    for k in range(300):
        a = np.clip(rng.normal(0.0, 0.6, (n, 2)), -1, 1).astype(np.float32)
        o1, r1, d1, i1 = native.step(a)
        o2, r2, d2, i2 = dummy.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2), k
        assert np.array_equal(d1, d2), k
        for i in np.flatnonzero(d1):
            assert np.array_equal(i1[i]["terminal_observation"],
                                  i2[i]["terminal_observation"]), (k, i)
            assert i1[i]["TimeLimit.truncated"] == i2[i]["TimeLimit.truncated"], (k, i)
        ends += int(d1.sum())
    assert ends >= 3 * n  # every env restarted, some several times, some while others went on


def test_sb3_adapter_steps_small_batches_serially():
    """In training, the learner runs between two steps: below TRAINING_PARALLEL_THRESHOLD envs
    the adapter keeps the kernel on the calling thread (the threads' wake-up costs more there),
    from it on it spreads the blocks over numba's threads; threads= overrides it."""
    pytest.importorskip("stable_baselines3")
    import numba

    from agents.vec_env import TRAINING_PARALLEL_THRESHOLD, NativeVecEnv

    threads = numba.get_num_threads()
    n = TRAINING_PARALLEL_THRESHOLD
    assert NativeVecEnv(n - 1).venv._blocks == 0
    assert NativeVecEnv(n - 1, threads=True).venv._blocks == core.parallel_blocks(n - 1, threads)
    assert NativeVecEnv(n).venv._blocks == core.parallel_blocks(n, threads) > 0
    assert NativeVecEnv(n, threads=False).venv._blocks == 0


def test_sb3_adapter_infos_match_the_single_env():
    """The adapter builds its few info entries without the vector env's info dict: cost every
    step, and at an episode's end is_success, termination_reason and TimeLimit.truncated as the
    single env reports them (env 0 ends on a slack cable, env 1 on the 1 s time limit)."""
    pytest.importorskip("stable_baselines3")
    from agents.vec_env import NativeVecEnv

    kw = {"episode_duration": 1.0, "max_episode_steps": 50}
    venv = NativeVecEnv(2, seed=0, **kw)
    venv.reset()
    singles = [gym.make(ENV_ID, **kw) for _ in range(2)]
    for i, env in enumerate(singles):
        env.reset(seed=i)
    act = np.array([[-1.0, 0.0], [-0.45, 0.2]], dtype=np.float32)
    ends: dict[int, list[tuple[int, str | None, bool, bool]]] = {0: [], 1: []}
    for k in range(120):
        _, _, done, infos = venv.step(act)
        for i, env in enumerate(singles):
            _, _, term, trunc, info = env.step(act[i])
            assert infos[i]["cost"] == info["cost"]
            assert done[i] == (term or trunc)
            if term or trunc:
                assert infos[i]["is_success"] == info["is_success"]
                assert infos[i]["termination_reason"] == info["termination_reason"]
                assert infos[i]["TimeLimit.truncated"] == (trunc and not term)
                ends[i].append((k, infos[i]["termination_reason"],
                                infos[i]["TimeLimit.truncated"], infos[i]["is_success"]))
                env.reset()
    # the thrust cut slackens the cable in every episode's first step; the towing env runs
    # into its 50-step limit twice, on track
    assert ends[0] == [(k, "slack_cable", False, False) for k in range(120)]
    assert ends[1] == [(49, None, True, True), (99, None, True, True)]


def test_sb3_adapter_episode_statistics_are_vec_monitors():
    """The adapter's own episode statistics: on the step that ends an episode,
    info["episode"] has VecMonitor's return (the kernel sums in float64, VecMonitor the
    float32 rewards in float32) and its length, across same-step resets; evaluate_policy takes
    the adapter as Monitor-wrapped (no warning) and returns those episodes' returns."""
    pytest.importorskip("stable_baselines3")
    import warnings

    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import VecMonitor

    from agents.vec_env import NativeVecEnv, make_sb3_vec_env

    kw = {"episode_duration": 0.5, "max_episode_steps": 25}
    ours = NativeVecEnv(3, seed=0, **kw)
    theirs = VecMonitor(NativeVecEnv(3, seed=0, episode_statistics=False, **kw))
    ours.reset()
    theirs.reset()
    rng = np.random.default_rng(0)
    seen = 0
    for _ in range(80):
        act = np.clip(rng.normal([-0.45, 0.0], [0.3, 0.3], (3, 2)), -1, 1)
        *_, d1, i1 = ours.step(act)
        *_, d2, i2 = theirs.step(act)
        assert np.array_equal(d1, d2)
        for a, b in zip(i1, i2, strict=True):
            assert ("episode" in a) == ("episode" in b)
            if "episode" in a:
                seen += 1
                assert a["episode"]["l"] == b["episode"]["l"]
                assert a["episode"]["r"] == pytest.approx(b["episode"]["r"], rel=1e-6, abs=1e-5)
                # seconds since each adapter was made, a few ms apart
                assert abs(a["episode"]["t"] - b["episode"]["t"]) < 0.5
    assert seen >= 9  # the 25-step limit alone ends three episodes per env
    plain = NativeVecEnv(2, seed=0, episode_statistics=False, **kw)
    plain.reset()
    assert not any("episode" in i for _ in range(25) for i in plain.step(np.zeros((2, 2)))[3])

    class Towing:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.tile([-0.45, 0.0], (len(obs), 1)), None

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        returns, lengths = evaluate_policy(Towing(), NativeVecEnv(2, seed=0, **kw),
                                           n_eval_episodes=4, return_episode_rewards=True)
    assert lengths == [25, 25, 25, 25]
    direct = NativeVecEnv(2, seed=0, **kw)
    direct.reset()
    total = np.zeros(2)
    for _ in range(25):
        _, rew, _, _ = direct.step(np.tile([-0.45, 0.0], (2, 1)))
        total += rew
    assert sorted(returns[:2]) == pytest.approx(sorted(total), rel=1e-6)
    # what training gets: the adapter itself, no VecMonitor around it
    assert type(make_sb3_vec_env("native", 2)) is NativeVecEnv


RANDOM_FREQUENCY = "random_frequency"  # test_restart_row's irregular sea drawing frequencies


@pytest.mark.parametrize(("kwargs", "shortcut"), [
    ({}, True), ({"setpoint": "random"}, True), ({"scenario": "irregular_c2"}, True),
    ({"scenario": "irregular_c2", "setpoint": "random"}, True), ({"random_phases": False}, False),
    ({"scenario": "irregular_c2", "random_phases": False}, False),
    ({"scenario": RANDOM_FREQUENCY}, False)])
def test_restart_row_writes_what_episode_scenario_and_write_row_write(kwargs, shortcut, tmp_path):
    """The same-step restart's shortcut (a packed sea with the drawn phases, no episode Sea
    built: regular seas and equal-energy irregular ones) draws the same numbers in the same
    order and writes the same row and sea, bit for bit, as the general path; seas it does not
    cover (fixed phases, drawn frequencies) take the general path."""
    drawn_frequencies = kwargs.get("scenario") == RANDOM_FREQUENCY
    if drawn_frequencies:
        text = (scenario_dir() / "irregular_c2.yaml").read_text()
        path = tmp_path / "random_frequency.yaml"
        path.write_text(text.replace("  direction: 1\n",
                                     "  direction: 1\n  discretisation: random_frequency\n"))
        kwargs = {"scenario": str(path)}
    venv = UAVBuoyVectorEnv(1, threads=False, **kwargs)
    model = venv.model
    if drawn_frequencies:
        assert model.scenario.sea.discretisation == RANDOM_FREQUENCY
    assert (model._phased_sea is not None) == shortcut
    ws, waves = venv._ws[0].copy(), venv._waves[0].copy()
    ws_ref, waves_ref = ws.copy(), waves.copy()
    rng, rng_ref = np.random.default_rng(7), np.random.default_rng(7)
    drawn = []
    for _ in range(4):
        model.restart_row(ws, waves, rng)
        model.write_row(ws_ref, waves_ref, model.episode_scenario(rng_ref, {}))
        assert np.array_equal(ws, ws_ref) and np.array_equal(waves, waves_ref)
        assert rng.bit_generator.state == rng_ref.bit_generator.state
        drawn.append(waves[:, WAVE_PHASE].copy())
    if shortcut:  # the phases are drawn ones, new at every restart
        assert not np.array_equal(drawn[0], drawn[1])
        assert not np.array_equal(drawn[0], model._phased_sea[:, WAVE_PHASE])


@pytest.mark.parametrize("name", ["FSVCPolicy", "PIDPolicy"])
@pytest.mark.parametrize("generic", [False, True])
def test_bound_commands_equal_commands(name, generic):
    """``bind_commands``' call (bound compiled code, or ``commands`` and a copy for a policy
    without a batch function of its own) writes what ``commands`` returns, and the same
    controller states, reading the arrays as they are at each call."""
    import agents.policies

    cls = getattr(agents.policies, name)
    if generic:
        cls = type("Generic", (cls,), {"rows": None})
    venv = UAVBuoyVectorEnv(3)
    obs_live, _ = venv.reset(seed=0)
    obs = obs_live.copy()
    a, b = cls.for_env(venv), cls.for_env(venv)
    sa, sb = a.initial_state(3), b.initial_state(3)
    call, cmd = b.bind_commands(obs, sb)
    for _ in range(20):
        call()
        assert np.array_equal(a.commands(obs, sa), cmd) and np.array_equal(sa, sb)
        obs[:] = venv.step(np.tile([-0.45, 0.0], (3, 1)))[0]
    assert np.any(sa != 0.0)


@pytest.mark.parametrize("name", ["FSVCPolicy", "PIDPolicy"])
def test_bound_update_equals_commands_then_show(name):
    """A policy's ``bind_update`` (one compiled call) leaves the workspace, the observations
    and the controller states as the env's two calls do (``bind_commands``, then
    ``show_reference``), reading the arrays as they are at each call; a residual env binds
    it."""
    import agents.policies
    from uavbuoy_gym.envs import reference

    cls = getattr(agents.policies, name)
    two = type("TwoCalls", (cls,), {"update": None})
    venv = UAVBuoyVectorEnv(3, action_mode="residual")
    venv.reset(seed=0)
    entries = (venv.observation_index["ref_action_0"], venv.observation_index["ref_action_1"])
    arrays = [(venv._ws.copy(), venv._obs.copy(), np.zeros((3, cls.state_size)))
              for _ in range(2)]
    rows = np.arange(3)
    calls = [reference.bind_update(policy.for_env(venv), ws, obs, state, rows, venv._cfg_vec,
                                   entries)
             for policy, (ws, obs, state) in zip((cls, two), arrays, strict=True)]
    assert isinstance(calls[0], functools.partial) and not isinstance(calls[1],
                                                                      functools.partial)
    for _ in range(20):
        for call in calls:
            call()
        for x, y in zip(*arrays, strict=True):
            assert np.array_equal(x, y)
        obs = venv.step(np.tile([0.05, -0.02], (3, 1)))[0]
        for _, o, _ in arrays:
            o[:] = obs
    assert np.any(arrays[0][2] != 0.0)
    assert isinstance(venv._ref_update, functools.partial)


@pytest.mark.parametrize("vector", [False, True])
def test_residual_env_unpickled_binds_its_reference_to_its_own_arrays(vector):
    """The residual mode's reference update is code bound to the env's arrays
    (``bind_reference``): an unpickled env binds it again to its own, so that it continues
    as the original does and stepping it leaves the original as it was."""
    def make():
        if vector:
            return UAVBuoyVectorEnv(2, action_mode="residual")
        return gym.make(ENV_ID, action_mode="residual").unwrapped

    env, twin = make(), make()
    env.reset(seed=3)
    twin.reset(seed=3)
    act = np.array([[0.1, -0.05], [0.0, 0.02]]) if vector else np.array([0.1, -0.05])
    for _ in range(5):
        env.step(act)
        twin.step(act)
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(5):
        c = clone.step(act)[0]
    for _ in range(5):
        e, t = env.step(act)[0], twin.step(act)[0]
    assert np.array_equal(e, t) and np.array_equal(c, e)
    ref = env.observation_index["ref_action_0"]
    assert np.all(np.atleast_2d(e)[:, ref] != np.atleast_2d(env.step(act)[0])[:, ref])


def test_step_before_reset_is_a_clear_error():
    """A vector env (and so the SB3 adapter) stepped before its first reset says so, rather
    than stepping a workspace of zeros (whose 0/0 would end every env as a numerical failure)."""
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        UAVBuoyVectorEnv(2).step(np.zeros((2, 2)))
    env = UAVBuoyVectorEnv(2)
    env.reset(seed=0)
    assert np.all(np.isfinite(env.step(np.zeros((2, 2)))[0]))


@pytest.mark.parametrize("kwargs", [{}, {"profile": "icra2021"}, {"cable": "rigid"},
                                    {"scenario": "irregular_c2"}, {"setpoint": "random"},
                                    {"profile": "icra2021", "random_phases": False}])
def test_episode_start_is_what_the_scenario_defines(kwargs):
    """``core.start_row`` writes an episode's start in one compiled call: the state of
    ``initial_state`` at ``Scenario.initial_buoy`` (the elastic cable settled), the (time,
    jump) pairs and offset of ``Scenario.packed_setpoint`` with the unused pairs at t = inf,
    the current and ``Scenario.altitude_ref``, bit for bit. The cases cover both cables, the
    authors' motor start and setpoint filter (icra2021), an irregular sea, a drawn setpoint and
    a fixed height reference; without drawn phases the episode is the scenario itself, whose
    start vector the model keeps."""
    import dataclasses

    from uavbuoy_gym.layout import N_STATE
    from uavbuoy_gym.plant import initial_state, settle_cable

    model = UAVBuoyVectorEnv(1, threads=False, **kwargs).model
    buf = np.zeros(core.packed_size(model.cfg_vec, 1, model.scenario.n_components))
    _, _, _, ws, _, waves = core.packed_views(buf, model.cfg_vec, 1)
    episode = model.episode_scenario(np.random.default_rng(3), {})
    assert (episode is model.scenario) == (kwargs.get("random_phases") is False)
    for sc in (episode, dataclasses.replace(episode, altitude_reference=12.5)):
        model.write_row(ws[0], waves[0], sc)
        packed = sc.packed_sea()
        assert np.array_equal(waves[0], packed)
        buoy = sc.initial_buoy(packed)
        theta0, thrust0 = sc.initial_pitch_and_thrust()
        state = initial_state(sc.plant, *buoy, theta0, sc.initial.omega_u, thrust0)
        settle_cable(state, sc.packed_plant(), packed, sc.sea.current)
        assert np.array_equal(ws[0, core.W_S:core.W_S + N_STATE], state)
        steps, offset, _ = sc.packed_setpoint(packed, buoy)
        pairs = ws[0, core.W_SP:]
        assert np.array_equal(pairs[:steps.size], steps.ravel())
        assert np.all(pairs[steps.size::2] == np.inf) and np.all(pairs[steps.size + 1::2] == 0.0)
        assert ws[0, core.W_SPOFF] == offset
        assert ws[0, core.W_CUR] == sc.sea.current
        assert ws[0, core.W_ZREF] == sc.altitude_ref(buoy)
    assert ws[0, core.W_ZREF] == 12.5


def test_sb3_adapter_attributes_and_methods_are_the_batched_envs():
    """One batched env holds every env: get_attr answers its attribute for each env asked,
    env_method calls its method once (not once per env) and answers the result for each,
    set_attr sets it; both refuse a subset of the envs, which they cannot change alone, and
    any call refuses an index past the last env."""
    pytest.importorskip("stable_baselines3")
    from agents.vec_env import NativeVecEnv

    venv = NativeVecEnv(3, seed=0)
    venv.reset()
    assert venv.get_attr("num_envs") == [3, 3, 3]
    assert venv.get_attr("render_mode", indices=1) == [None]
    assert venv.get_attr("num_envs", indices=np.int64(2)) == [3]
    calls = []
    venv.venv.probe = lambda x, scale=1: calls.append(x) or x * scale
    assert venv.env_method("probe", 2, scale=5) == [10, 10, 10]
    assert venv.env_method("probe", 1, indices=[2, 0, 1]) == [1, 1, 1]
    assert calls == [2, 1]
    venv.set_attr("tag", "x", indices=[0, 1, -1])
    assert venv.venv.tag == "x"
    for call in (lambda: venv.set_attr("tag", "y", indices=[0]),
                 lambda: venv.env_method("probe", 3, indices=[1, 2])):
        with pytest.raises(ValueError, match="one batched env, so this acts on all its 3"):
            call()
    assert venv.venv.tag == "x" and calls == [2, 1]
    with pytest.raises(IndexError, match=r"indices \[3\]: the vec env has 3 envs"):
        venv.get_attr("num_envs", indices=3)


def test_sb3_adapter_takes_sb3s_reset_options():
    """SB3's set_options reaches the batched env's next reset (the sea phases of every env's
    episode, as the single env takes them), once; options that differ between envs, which one
    batched reset cannot take, are refused with a message that says so."""
    pytest.importorskip("stable_baselines3")
    from agents.vec_env import NativeVecEnv

    kw = {"scenario": "icra2021_c2"}
    phases = np.array([0.3, 1.1])
    venv = NativeVecEnv(2, seed=0, **kw)
    venv.set_options({"phases": phases})
    obs = venv.reset()
    single = gym.make(ENV_ID, **kw)
    given, _ = single.reset(seed=1, options={"phases": phases})
    drawn, _ = single.reset(seed=1)
    assert not np.array_equal(given, drawn)
    assert np.array_equal(obs[1], given)
    assert np.array_equal(venv.reset()[1], drawn)  # the options held for one reset
    venv.set_options([{"phases": phases}, {"phases": phases + 1.0}])
    with pytest.raises(ValueError, match="one options dict"):
        venv.reset()


# RescaleAction builds its float32 Box from float64 bounds, which Gymnasium warns about
@pytest.mark.filterwarnings("ignore:.*precision lowered by casting to float32")
def test_gymnasium_vector_wrappers_run_on_the_native_env():
    """Gymnasium's own vector wrappers take the native env as they take SyncVectorEnv: the
    episode statistics of RecordEpisodeStatistics are the episodes the env ends (length and
    return, summed from the wrapped rewards), RescaleAction maps [-2, 2] onto its [-1, 1]
    actions, NormalizeObservation (under ClipAction) keeps the mean of its observations, and
    DictInfoToList turns its dict of arrays into one dict per env."""
    from gymnasium.wrappers import vector as vw

    kw = {"episode_duration": 0.2, "max_episode_steps": 10}
    venv = vw.RescaleAction(vw.RecordEpisodeStatistics(gym.make_vec(ENV_ID, num_envs=3, **kw)),
                            -2.0, 2.0)
    plain = gym.make_vec(ENV_ID, num_envs=3, **kw)
    venv.reset(seed=0)
    plain.reset(seed=0)
    act = np.array([[-0.9, 0.0], [-0.9, 0.4], [2.0, -2.0]])
    returns = np.zeros(3)
    ends = []
    for k in range(25):
        *_, info = venv.step(act)
        _, rew, term, trunc, _ = plain.step(act / 2.0)
        returns += rew
        done = term | trunc
        if done.any():
            assert np.array_equal(info["_episode"], done)
            # RescaleAction computes in the float32 of the action space
            np.testing.assert_allclose(info["episode"]["r"][done], returns[done], rtol=1e-6)
            ends.append((k, done.sum(), term.sum(), info["episode"]["l"][done].tolist()))
            returns[done] = 0.0
    # the 10-step limit ends every env's episode at steps 9 and 20 (step 10: the autoreset)
    assert ends == [(9, 3, 0, [10, 10, 10]), (20, 3, 0, [10, 10, 10])]
    # NormalizeObservation's running mean is the mean of the env's own observations
    normed = vw.ClipAction(vw.NormalizeObservation(gym.make_vec(ENV_ID, num_envs=3, **kw)))
    raw = [plain.reset(seed=1)[0]]
    normed.reset(seed=1)
    for _ in range(5):
        normed.step(act * 3.0)
        raw.append(plain.step(np.clip(act * 3.0, -1.0, 1.0))[0])
    # (to the 1e-4 count RunningMeanStd starts from: 5.6e-6 relative after 18 observations)
    np.testing.assert_allclose(normed.env.obs_rms.mean, np.concatenate(raw).mean(axis=0),
                               rtol=1e-5, atol=1e-9)
    listed = vw.DictInfoToList(gym.make_vec(ENV_ID, num_envs=2, **kw))
    _, infos = listed.reset(seed=0)
    assert len(infos) == 2 and set(infos[0]) == set(infos[1]) and "V" in infos[0]
    _, _, _, _, infos = listed.step(np.zeros((2, 2)))
    assert infos[0]["t"] == infos[1]["t"] == pytest.approx(0.02)  # one 50 Hz control step
