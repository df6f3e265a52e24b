"""``agents.training`` (``uavbuoy train``): config validation, run folders for PPO/SAC/TD3,
loading the agents back, resuming, refusals, the command line and rl_zoo3 compatibility.

Budgets are tiny (configs/train/smoke_*.yaml: 2 envs, 512 steps, 2 s episodes); each algorithm
trains once per module and the tests share the folders (copying them before changing them).
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import json
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

from agents import training
from agents.artifacts import AgentError, load_agent
from uavbuoy_gym import ENV_ID
from uavbuoy_gym.scenario import ConfigError

ROOT = Path(__file__).resolve().parents[1]
TRAIN = ROOT / "configs" / "train"
SMOKE = {algo: TRAIN / f"smoke_{algo}.yaml" for algo in training.ALGOS}
NORMALIZED = {"ppo": True, "sac": True, "td3": False}
META_KEYS = {"algo", "env_id", "env_kwargs", "observation_space", "action_space", "normalize",
             "seed", "n_timesteps", "wall_clock_s", "steps_per_s", "config_file", "versions",
             "python", "git_commit", "git_dirty", "hardware"}


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """``trained(algo) -> run folder`` of the smoke config, trained once per module."""
    cache: dict[str, Path] = {}

    def get(algo: str) -> Path:
        if algo not in cache:
            out = tmp_path_factory.mktemp(f"run_{algo}") / "run"
            cache[algo] = training.run(SMOKE[algo], out, progress_bar=False)
        return cache[algo]

    return get


def _copy(folder: Path, tmp_path: Path) -> Path:
    dst = tmp_path / folder.name
    shutil.copytree(folder, dst)
    return dst


def _smoke_dict(algo: str = "ppo") -> dict:
    return yaml.safe_load(SMOKE[algo].read_text())


def _steps_column(folder: Path) -> list[int]:
    with (folder / "progress.csv").open(newline="") as fh:
        return [int(float(r["time/total_timesteps"])) for r in csv.DictReader(fh)
                if r["time/total_timesteps"]]


# --- run folders ------------------------------------------------------------------------------


@pytest.mark.parametrize("algo", training.ALGOS)
def test_run_folder(trained, algo):
    folder = trained(algo)
    for name in ("model.zip", "config.yaml", "meta.json", "progress.csv", "evaluations.npz",
                 "best_model.zip", "training_curve.png"):
        assert (folder / name).is_file(), name
    assert (folder / "vecnormalize.pkl").is_file() == NORMALIZED[algo]
    meta = json.loads((folder / "meta.json").read_text())
    assert set(meta) >= META_KEYS
    assert meta["algo"] == algo
    assert meta["env_id"] == "uavbuoy/UAVBuoy-v0"
    assert meta["seed"] == 0
    assert meta["n_timesteps"] == 512
    assert meta["normalize"] is NORMALIZED[algo]
    assert meta["env_kwargs"] == {"episode_duration": 2.0}
    assert meta["observation_space"] == {"shape": [30], "dtype": "float64", "low": -50.0,
                                         "high": 50.0}
    assert meta["action_space"] == {"shape": [2], "dtype": "float32", "low": -1.0, "high": 1.0}
    assert meta["config_file"] == str(SMOKE[algo])
    assert meta["eval"]["seed"] == 12345
    assert meta["versions"]["stable-baselines3"]
    assert meta["wall_clock_s"] > 0 and meta["steps_per_s"] > 0
    # eval every 256 steps (128 calls of 2 envs), checkpoints likewise
    with np.load(folder / "evaluations.npz") as ev:
        assert ev["timesteps"].tolist() == [256, 512]
        assert ev["results"].shape == (2, 1)
        assert np.isfinite(ev["results"]).all()
    ckpts = sorted(p.name for p in (folder / "checkpoints").glob("rl_model_*_steps.zip"))
    assert ckpts == ["rl_model_256_steps.zip", "rl_model_512_steps.zip"]
    assert (folder / "training_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert max(_steps_column(folder)) == 512


@pytest.mark.parametrize("algo", training.ALGOS)
def test_resolved_config_reruns(trained, algo):
    """config.yaml is the resolved config: it loads again with the same values."""
    folder = trained(algo)
    cfg = training.load_config(folder / "config.yaml")
    assert (cfg.algo, cfg.seed, cfg.n_timesteps, cfg.n_envs) == (algo, 0, 512, 2)
    assert (cfg.eval_seed, cfg.eval_freq, cfg.n_eval_episodes) == (12345, 256, 1)
    assert cfg.env_kwargs == {"episode_duration": 2.0}


@pytest.mark.parametrize("algo", training.ALGOS)
def test_agent_loads_and_runs_an_episode(trained, algo):
    folder = trained(algo)
    meta = json.loads((folder / "meta.json").read_text())
    env = gym.make(ENV_ID, **meta["env_kwargs"])
    agent = load_agent(str(folder), env)
    assert (agent.vecnormalize is not None) == NORMALIZED[algo]
    obs, _ = env.reset(seed=7)
    a1, _ = agent.predict(obs)
    a2, _ = agent.predict(obs)
    assert a1.shape == (2,) and np.array_equal(a1, a2)  # deterministic
    rewards = []
    for _ in range(200):
        action, _ = agent.predict(obs)
        obs, reward, terminated, truncated, _ = env.step(action)
        rewards.append(reward)
        if terminated or truncated:
            break
    env.close()
    assert terminated or truncated
    assert len(rewards) <= 100  # 2 s at 50 Hz
    assert np.isfinite(rewards).all()


# --- resume -----------------------------------------------------------------------------------


def test_resume_continues_the_timestep_count(trained, tmp_path):
    from stable_baselines3 import PPO

    folder = _copy(trained("ppo"), tmp_path)
    out = training.run(SMOKE["ppo"], resume=folder / "checkpoints" / "rl_model_256_steps.zip",
                       total_timesteps=768, progress_bar=False)
    assert out == folder  # the checkpoint's run folder
    meta = json.loads((out / "meta.json").read_text())
    assert meta["n_timesteps"] == 768
    assert meta["resumed_at_timesteps"] == 256
    assert PPO.load(out / "model.zip").num_timesteps == 768
    # the history up to the checkpoint is kept, then the resumed run goes on
    with np.load(out / "evaluations.npz") as ev:
        assert ev["timesteps"].tolist() == [256, 512, 768]
    steps = _steps_column(out)
    assert steps[:3] == [128, 256, 256]  # rollout, eval, rollout rows of the first run
    assert steps[-1] == 768 and steps == sorted(steps)
    assert (out / "checkpoints" / "rl_model_768_steps.zip").is_file()
    assert (out / "checkpoints" / "rl_model_vecnormalize_768_steps.pkl").is_file()


def test_resume_off_policy_keeps_the_replay_buffer(trained, tmp_path):
    from stable_baselines3 import SAC

    folder = _copy(trained("sac"), tmp_path)
    ckpts = folder / "checkpoints"
    # only the latest checkpoint keeps its replay buffer
    assert sorted(p.name for p in ckpts.glob("*replay_buffer*")) == [
        "rl_model_replay_buffer_512_steps.pkl"]
    training.run(SMOKE["sac"], resume=ckpts / "rl_model_512_steps.zip", total_timesteps=768,
                 progress_bar=False)
    model = SAC.load(ckpts / "rl_model_768_steps.zip")
    model.load_replay_buffer(ckpts / "rl_model_replay_buffer_768_steps.pkl")
    # 384 steps per env; SB3 saves a checkpoint before storing that step's transition, so each
    # of the two checkpoints is one behind: 384 - 2. An empty buffer at resume would give 127.
    assert model.replay_buffer.pos == 382


def test_interrupted_run_resumes(monkeypatch, tmp_path):
    """Ctrl-C saves a checkpoint; --resume with it finishes the run."""
    from stable_baselines3 import TD3

    original = TD3.learn

    def learn_then_interrupt(self, total_timesteps, **kwargs):
        original(self, 128, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(TD3, "learn", learn_then_interrupt)
    out = tmp_path / "run"
    with pytest.raises(training.TrainingInterrupted) as info:
        training.run(SMOKE["td3"], out, progress_bar=False)
    assert info.value.num_timesteps == 128
    assert info.value.checkpoint == out / "checkpoints" / "rl_model_128_steps.zip"
    assert info.value.checkpoint.is_file()
    assert (out / "checkpoints" / "rl_model_replay_buffer_128_steps.pkl").is_file()
    assert not (out / "model.zip").exists()
    monkeypatch.setattr(TD3, "learn", original)
    training.run(SMOKE["td3"], resume=info.value.checkpoint, progress_bar=False)
    meta = json.loads((out / "meta.json").read_text())
    assert (meta["n_timesteps"], meta["resumed_at_timesteps"]) == (512, 128)


def test_resume_is_reproducible(trained, tmp_path):
    """Two resumes from the same checkpoint train the same weights."""
    import torch
    from stable_baselines3 import TD3

    weights = []
    for name in ("a", "b"):
        folder = _copy(trained("td3"), tmp_path / name)
        training.run(SMOKE["td3"], resume=folder / "checkpoints" / "rl_model_512_steps.zip",
                     total_timesteps=768, progress_bar=False)
        weights.append(TD3.load(folder / "model.zip").policy.state_dict())
    assert weights[0].keys() == weights[1].keys()
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])


def test_resume_refusals(trained, tmp_path):
    folder = _copy(trained("ppo"), tmp_path)
    ckpt = folder / "checkpoints" / "rl_model_512_steps.zip"
    with pytest.raises(ConfigError, match=r"512 steps, n_timesteps is 512.*--timesteps"):
        training.run(SMOKE["ppo"], resume=ckpt, progress_bar=False)
    (folder / "checkpoints" / "rl_model_vecnormalize_512_steps.pkl").unlink()
    with pytest.raises(ConfigError, match="VecNormalize statistics"):
        training.run(SMOKE["ppo"], resume=ckpt, total_timesteps=768, progress_bar=False)
    with pytest.raises(ConfigError, match="not a checkpoint"):
        training.run(SMOKE["ppo"], resume=folder / "nothing.zip", progress_bar=False)
    td3 = trained("td3") / "checkpoints" / "rl_model_512_steps.zip"
    cfg = _smoke_dict()
    _block(cfg)["normalize"] = False
    with pytest.raises(ConfigError, match=r"cannot continue .* as PPO"):
        training.run(cfg, tmp_path / "other", resume=td3, total_timesteps=768,
                     progress_bar=False)


def test_refuses_a_non_empty_folder(trained, tmp_path):
    folder = trained("td3")
    with pytest.raises(ConfigError, match=r"not empty.*--resume .*rl_model_512_steps\.zip"):
        training.run(SMOKE["td3"], folder, progress_bar=False)
    # resuming writes only into the checkpoint's own run folder
    other = _copy(trained("sac"), tmp_path)
    with pytest.raises(ConfigError, match="not empty"):
        training.run(SMOKE["td3"], other, resume=folder / "checkpoints" / "rl_model_256_steps.zip",
                     progress_bar=False)


def test_every_evaluation_replays_the_same_held_out_episodes(tmp_path):
    """A policy that does not change (learning rate 0, no normalisation) scores the same at
    every evaluation: the eval env is re-seeded each time."""
    cfg = _smoke_dict("td3")
    _block(cfg)["learning_rate"] = 0.0
    cfg["eval"]["n_eval_episodes"] = 2
    folder = training.run(cfg, tmp_path / "run", progress_bar=False)
    with np.load(folder / "evaluations.npz") as ev:
        results = ev["results"]
    assert results.shape == (2, 2)
    assert results[0].tolist() == results[1].tolist()
    assert results[0, 0] != results[0, 1]  # two different held-out episodes


# --- load_agent refusals ----------------------------------------------------------------------


@pytest.mark.parametrize("env_kwargs", [{"action_mode": "residual"},
                                        {"preview_horizons": (1.0,)}],
                         ids=["residual-32", "one-preview-28"])
def test_load_agent_refuses_another_observation_space(trained, env_kwargs):
    env = gym.make(ENV_ID, episode_duration=2.0, **env_kwargs)
    with pytest.raises(AgentError, match="observation_space"):
        load_agent(str(trained("ppo")), env)
    env.close()


def test_load_agent_refuses_missing_vecnormalize(trained, tmp_path):
    folder = _copy(trained("ppo"), tmp_path)
    (folder / "vecnormalize.pkl").unlink()
    with pytest.raises(AgentError, match="vecnormalize"):
        load_agent(str(folder))


def test_load_agent_refuses_another_env_version(trained, tmp_path):
    folder = _copy(trained("td3"), tmp_path)
    meta = json.loads((folder / "meta.json").read_text())
    meta["env_id"] = "uavbuoy/UAVBuoy-v1"
    (folder / "meta.json").write_text(json.dumps(meta))
    env = gym.make(ENV_ID, episode_duration=2.0)
    with pytest.raises(AgentError, match="version"):
        load_agent(str(folder), env)
    env.close()


# --- config validation ------------------------------------------------------------------------


def _block(cfg: dict) -> dict:
    return cfg[ENV_ID]


BAD_CONFIGS = {
    # name: (mutation, pattern the message must contain)
    "unknown-top-level-key": (lambda c: c.update(evaluation={}), r"evaluation: unknown"),
    "other-env-version": (lambda c: c.update({"uavbuoy/UAVBuoy-v1": {}}),
                          r"uavbuoy/UAVBuoy-v1: unknown top-level key"),
    "missing-algo": (lambda c: c.pop("algo"), r"algo: missing"),
    "algo-a2c": (lambda c: c.update(algo="a2c"), r"algo: 'a2c' is not supported"),
    "missing-env-block": (lambda c: c.pop(ENV_ID), r"uavbuoy/UAVBuoy-v0: missing"),
    "hyperparameter-n_step": (
        lambda c: _block(c).update(n_step=64),
        r"n_step: unknown hyperparameter of PPO \(did you mean 'n_steps'\?\)"),
    "off-policy-key-on-ppo": (lambda c: _block(c).update(buffer_size=10),
                              r"buffer_size: unknown hyperparameter of PPO"),
    "seed-in-block": (lambda c: _block(c).update(seed=3), r"\.seed: not allowed"),
    "env_kwargs-contol_frequency": (
        lambda c: _block(c)["env_kwargs"].update(contol_frequency=50.0),
        r"env_kwargs\.contol_frequency: unknown option"),
    "env_kwargs-bad-value": (lambda c: _block(c)["env_kwargs"].update(control_frequency=7.0),
                             r"env_kwargs\.control_frequency"),
    "episode-longer-than-the-time-limit": (
        lambda c: _block(c)["env_kwargs"].update(episode_duration=61.0),
        r"env_kwargs: episodes of 3050 steps would be cut at 3000 .*max_episode_steps: 3050"),
    "eval-env_kwargs": (lambda c: c["eval"].update(env_kwargs={"scenaro": "icra2021_c1"}),
                        r"eval\.env_kwargs\.scenaro: unknown option"),
    "eval-changes-spaces": (lambda c: c["eval"].update(env_kwargs={"action_mode": "residual"}),
                            r"eval\.env_kwargs: changes the observation_space"),
    "eval-unknown-key": (lambda c: c["eval"].update(frequency=3), r"eval\.frequency: unknown"),
    "eval-seed-is-a-training-seed": (lambda c: c["eval"].update(seed=1), r"eval\.seed: 1 is"),
    "learning_rate-as-text": (lambda c: _block(c).update(learning_rate="3e-4"),
                              r"learning_rate: '3e-4' is text.*!!float"),
    "gamma-as-text": (lambda c: _block(c).update(gamma="9.9e-1"), r"gamma: '9.9e-1' is text"),
    "n_timesteps-not-whole": (lambda c: _block(c).update(n_timesteps=1.5),
                              r"n_timesteps: must be a whole number"),
    "policy_kwargs-syntax": (lambda c: _block(c).update(policy_kwargs="dict(net_arch=[64"),
                             r"policy_kwargs: cannot evaluate"),
    "normalize-unknown-option": (lambda c: _block(c).update(normalize={"norm_ob": True}),
                                 r"normalize\.norm_ob: unknown VecNormalize option"),
    "unknown-policy": (lambda c: _block(c).update(policy="MlpPolicyy"),
                       r"policy: 'MlpPolicyy' unknown to PPO"),
    "vec_env": (lambda c: c.update(vec_env="ray"), r"vec_env: 'ray'"),
    "noise-on-ppo": (lambda c: _block(c).update(noise_type="normal", noise_std=0.1),
                     r"noise_std: unknown hyperparameter of PPO|noise_type: unknown"),
}


@pytest.mark.parametrize("name", list(BAD_CONFIGS))
def test_bad_config_is_refused_before_any_work(name, monkeypatch, tmp_path):
    mutate, pattern = BAD_CONFIGS[name]
    cfg = _smoke_dict()
    mutate(cfg)

    def no_envs(*args, **kwargs):
        raise AssertionError("built training envs for a bad config")

    monkeypatch.setattr(training, "_vec_env", no_envs)
    out = tmp_path / "out"
    with pytest.raises(ConfigError, match=pattern):
        training.run(cfg, out, progress_bar=False)
    assert not out.exists()


def test_unusable_hyperparameters_are_a_config_error(tmp_path):
    """A value SB3 itself refuses (PPO needs batch_size > 1) is reported, nothing written."""
    cfg = _smoke_dict()
    _block(cfg)["batch_size"] = 1
    with pytest.raises(ConfigError, match=r"PPO hyperparameters are not usable"):
        training.run(cfg, tmp_path / "out", progress_bar=False)
    assert not (tmp_path / "out").exists()


def test_max_episode_steps_lifts_the_time_limit():
    cfg = _smoke_dict()
    _block(cfg)["env_kwargs"].update(episode_duration=61.0, max_episode_steps=-1)
    obs, _ = training.check_env_kwargs(training.load_config(cfg))
    assert obs.shape == (30,)


def test_off_policy_noise_keys():
    cfg = training.load_config(SMOKE["td3"])
    assert cfg.noise == ("normal", 0.1)
    bad = _smoke_dict("td3")
    del _block(bad)["noise_type"]
    with pytest.raises(ConfigError, match="noise_std: given without noise_type"):
        training.load_config(bad)
    bad = _smoke_dict("td3")
    _block(bad)["action_noise"] = "normal"
    with pytest.raises(ConfigError, match=r"action_noise: not allowed .*noise_type"):
        training.load_config(bad)


def test_linear_schedule_and_overrides():
    cfg = training.load_config(SMOKE["ppo"], seed=4, total_timesteps=2048)
    lr = cfg.hyperparams["learning_rate"]
    assert lr(1.0) == pytest.approx(3e-4) and lr(0.5) == pytest.approx(1.5e-4)
    assert lr(0.0) == 0.0
    assert (cfg.seed, cfg.n_timesteps, cfg.eval_seed) == (4, 2048, 12345)
    assert cfg.resolved["seed"] == 4 and cfg.resolved[ENV_ID]["n_timesteps"] == 2048
    assert cfg.normalize_kwargs == {"norm_obs": True, "norm_reward": True}
    assert cfg.hyperparams["policy_kwargs"] == {"net_arch": [16, 16], "log_std_init": -1.0}
    # a default eval seed is held out from the training seeds
    d = _smoke_dict()
    del d["eval"]["seed"]
    assert training.load_config(d, seed=3).eval_seed == 10003


def test_unknown_log_format_and_missing_tensorboard(tmp_path):
    with pytest.raises(ConfigError, match="log: unknown format 'xml'"):
        training.run(SMOKE["td3"], tmp_path / "a", log_formats=("xml",), progress_bar=False)
    if importlib.util.find_spec("tensorboard") is None:
        with pytest.raises(ConfigError, match="tensorboard package"):
            training.run(SMOKE["td3"], tmp_path / "b", log_formats=("csv", "tensorboard"),
                         progress_bar=False)


# --- shipped configs --------------------------------------------------------------------------


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_off_policy_configs_pinned(algo):
    path = TRAIN / f"{algo}_direct.yaml"
    assert "STARTING POINT" in path.read_text()
    data = yaml.safe_load(path.read_text())
    block = data[ENV_ID]
    assert data["algo"] == algo
    assert {k: block[k] for k in ("n_envs", "n_timesteps", "learning_starts", "buffer_size",
                                  "batch_size")} == {
        "n_envs": 1, "n_timesteps": 3e5, "learning_starts": 10000, "buffer_size": 300000,
        "batch_size": 256}
    assert training.load_config(path).hyperparams["policy_kwargs"]["net_arch"] == [64, 64]


@pytest.mark.parametrize("name, n_obs", [("ppo_direct", 30), ("ppo_residual", 34),
                                         ("sac_direct", 30), ("td3_direct", 30),
                                         ("smoke_ppo", 30), ("smoke_sac", 30),
                                         ("smoke_td3", 30)])
def test_shipped_configs_validate(name, n_obs):
    cfg = training.load_config(TRAIN / f"{name}.yaml")
    obs, act = training.check_env_kwargs(cfg)
    assert obs.shape == (n_obs,) and act.shape == (2,)
    assert cfg.torch_threads == 1 and cfg.vec_env in ("dummy", "native")


# --- command line -----------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="uavbuoy train")
    training.add_train_arguments(parser)
    return parser


def test_arguments():
    args = _parser().parse_args(["c.yaml", "--out", "o", "--seed", "3", "--timesteps", "2e6",
                                 "--resume", "r.zip", "--no-progress", "--log", "csv",
                                 "--log", "tensorboard"])
    assert (args.config, args.out, args.seed, args.timesteps, args.resume) == (
        "c.yaml", "o", 3, 2_000_000, "r.zip")
    assert args.no_progress and args.log == ["csv", "tensorboard"]
    defaults = _parser().parse_args(["c.yaml"])
    assert (defaults.out, defaults.seed, defaults.timesteps, defaults.resume, defaults.log,
            defaults.no_progress) == (None, None, None, None, None, False)


@pytest.mark.parametrize("content, key", [
    ("algo: a2c\n", "algo"),
    (f"algo: ppo\n{ENV_ID}:\n  n_timesteps: 64\n  policy: MlpPolicy\n  n_step: 8\n", "n_step"),
    (f"algo: ppo\n{ENV_ID}:\n  n_timesteps: 64\n  policy: MlpPolicy\n"
     "  env_kwargs: {contol_frequency: 50}\n", "contol_frequency"),
    ("algo: [ppo\n", "not valid YAML"),
])
def test_train_from_args_user_mistake(content, key, tmp_path, capsys):
    config = tmp_path / "bad.yaml"
    config.write_text(content)
    rc = training.train_from_args(_parser().parse_args([str(config), "--out",
                                                        str(tmp_path / "o")]))
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.splitlines()) == 1, err
    assert err.startswith("uavbuoy: error: ") and key in err
    assert not (tmp_path / "o").exists()


def test_train_from_args_missing_file(tmp_path, capsys):
    rc = training.train_from_args(_parser().parse_args([str(tmp_path / "none.yaml")]))
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("uavbuoy: error: config: cannot read")


def test_train_from_args_trains(tmp_path, capsys):
    out = tmp_path / "run"
    rc = training.train_from_args(_parser().parse_args(
        [str(SMOKE["td3"]), "--out", str(out), "--seed", "3", "--timesteps", "256",
         "--no-progress"]))
    assert rc == 0
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    meta = json.loads((out / "meta.json").read_text())
    assert (meta["seed"], meta["n_timesteps"]) == (3, 256)


def test_progress_bar_falls_back_without_tqdm_or_rich(monkeypatch, tmp_path):
    monkeypatch.setattr(training, "_progress_bar_available", lambda: False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        training.run(SMOKE["td3"], tmp_path / "run", total_timesteps=128, progress_bar=True)
    assert any("no progress bar" in str(w.message) for w in caught)
    assert (tmp_path / "run" / "model.zip").is_file()


@pytest.mark.slow  # worker start-up: 7 s alone, 23 s inside the full suite
def test_subproc_vec_env(tmp_path):
    cfg = _smoke_dict("td3")
    cfg["vec_env"] = "subproc"
    folder = training.run(cfg, tmp_path / "run", total_timesteps=256, progress_bar=False)
    assert json.loads((folder / "meta.json").read_text())["n_timesteps"] == 256


# --- rl-baselines3-zoo ------------------------------------------------------------------------


def test_rl_zoo3_trains_from_the_same_file(tmp_path):
    if importlib.util.find_spec("rl_zoo3") is None:
        pytest.skip("rl_zoo3 is not installed (pip install rl_zoo3); the zoo-format check "
                    "needs it")
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", ENV_ID,
           "--gym-packages", "uavbuoy_gym", "-n", "256", "-conf", str(SMOKE["ppo"]),
           "-f", str(tmp_path), "--seed", "0", "--num-threads", "1"]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "Overwriting n_timesteps with n=256" in proc.stdout
    assert "Normalization activated: {'norm_obs': True, 'norm_reward': True}" in proc.stdout
    run_dir = tmp_path / "ppo" / "uavbuoy-UAVBuoy-v0_1"
    assert (run_dir / "uavbuoy-UAVBuoy-v0.zip").is_file()
    assert (run_dir / "uavbuoy-UAVBuoy-v0" / "vecnormalize.pkl").is_file()


def test_native_vec_env_trains_with_evaluation(tmp_path):
    """vec_env: native -- the batched env, with the held-out evaluation wrapped alike (the
    evaluation syncs its normalisation with training's, which needs the same wrapper stack)."""
    cfg = _smoke_dict("ppo")
    cfg["vec_env"] = "native"
    path = tmp_path / "native.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = training.run(path, tmp_path / "run", progress_bar=False)
    evals = np.load(out / "evaluations.npz")
    assert list(evals["timesteps"]) == [256, 512]
    assert json.loads((out / "meta.json").read_text())["n_timesteps"] == 512


def test_agent_trained_on_the_cable_observation_evaluates_with_it(tmp_path):
    """observe_cable shapes the observation (32 entries): evaluation builds the agent's env
    with it, instead of refusing the agent for a space it did not choose."""
    from agents.evaluation import EvalSpec, evaluate

    cfg = _smoke_dict("ppo")
    cfg[ENV_ID]["env_kwargs"]["observe_cable"] = True
    path = tmp_path / "cable.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = training.run(path, tmp_path / "run", progress_bar=False)
    assert json.loads((out / "meta.json").read_text())["observation_space"]["shape"] == [32]
    rows, _ = evaluate(EvalSpec(policies=[str(out)], scenarios=["icra2021_c1:fixed"], seeds=[0],
                                env_kwargs={"episode_duration": 1.0}))
    assert rows[0]["duration_s"] == pytest.approx(1.0)
