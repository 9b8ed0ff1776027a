"""train/: the training command end to end, the model card's checks, resume, the action map, the YAML."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import wmr_gym
from wmr_cli.wmr import main as wmr
from wmr_gym.actions import to_physical
from wmr_gym.observation import Obs
from wmr_train import hyperparams
from wmr_train.action_scaling import RescaledAction, action_scale
from wmr_train.agent import LearnedAgent, shipped_model_available
from wmr_train.card import ModelFileError, fingerprint
from wmr_train.cli import main
from wmr_train.model_store import CARD, read_model, sha256

STEPS = 2048
FAST = ["--n-envs", "8", "--eval-freq", "1024", "--eval-episodes", "2", "--checkpoint-freq", "1024", "--no-progress-bar"]
CARD_DIGEST = "card.sha256"
"""The card's digest beside it (sha256sum format), written here as any tool would."""


def digest_line(card: Path) -> str:
    return f"{sha256(card)}  card.json\n"


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One short training run shared by the tests (a few thousand steps)."""
    out = tmp_path_factory.mktemp("run")
    assert main(["--total-steps", str(STEPS), "--out", str(out), *FAST]) == 0
    return out


def copy_model(run: Path, directory: Path) -> Path:
    shutil.copytree(run / "ppo", directory / "ppo")
    return directory / "ppo"


def edit_card(model: Path, **fields) -> None:
    card = json.loads((model / CARD).read_text())
    (model / CARD).write_text(json.dumps({**card, **fields}))
    (model / CARD_DIGEST).write_text(digest_line(model / CARD))


def test_training_writes_model_directories_with_hashed_files(run: Path) -> None:
    for name in ("ppo", "best_model", "last_model"):
        files = sorted(p.name for p in (run / name).iterdir())
        assert files == ["card.json", "card.sha256", "normalization.json", "optimizer.pt", "policy.pt"], name
        card = json.loads((run / name / CARD).read_text())
        assert card["files"] == {f: sha256(run / name / f) for f in files if f not in (CARD, CARD_DIGEST)}
        assert (run / name / CARD_DIGEST).read_text() == f"{sha256(run / name / CARD)}  card.json\n"
    card = json.loads((run / "ppo" / CARD).read_text())
    assert card["command"].startswith("wmr train --total-steps 2048")
    assert card["seed"] == 0 and card["total_steps"] == STEPS and card["wall_time_s"] > 0
    assert card["fingerprint"] == fingerprint(card["env_kwargs"])
    assert card["algorithm"] == "PPO" and card["action_map"] == {"kind": "rescale", "scale": [6.0, 40.0]}
    assert card["policy"]["class"] == "stable_baselines3.common.policies.ActorCriticPolicy"
    assert card["observation_layout"][Obs.ERROR_Y] == "ERROR_Y" and len(card["observation_layout"]) == len(Obs)
    assert {"torch", "stable_baselines3", "gymnasium", "numpy"} <= set(card["libraries"])
    assert card["hyperparameters"] == yaml.safe_load(hyperparams.DEFAULT_FILE.read_text())[wmr_gym.ENV_ID]
    assert "evaluation" in card and card["model_steps"] <= STEPS  # the best held-out evaluation was selected
    progress = next((run / "logs").glob("segment_0/progress.csv")).read_text().splitlines()
    assert "time/total_timesteps" in progress[0] and len(progress) > 2
    assert list((run / "logs" / "segment_0").glob("events.out.tfevents.*"))
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["ppo_1024_steps", "ppo_2048_steps"]
    assert read_model(run / "checkpoints" / "ppo_1024_steps").card["num_timesteps"] == 1024
    assert not list(run.rglob("*.pkl")) and not list(run.rglob("*.zip"))  # nothing pickled is written


def test_loaded_agent_acts_in_env_units_on_raw_observations(run: Path) -> None:
    from stable_baselines3.common.vec_env import VecNormalize

    agent = LearnedAgent(model_path=run / "ppo")
    env = gym.make(wmr_gym.ENV_ID)
    observation, _ = env.reset(seed=3)
    action, state = agent.predict(observation)
    assert action.shape == (2,) and action.dtype == np.float32 and np.isfinite(action).all() and state is None
    assert np.all(np.abs(action) <= np.asarray(agent.card["action_map"]["scale"]) + 1e-6)
    batch = np.stack([observation, -observation, 2 * observation])
    actions, _ = agent.predict(batch)
    assert actions.shape == (3, 2) and np.allclose(actions[0], action, atol=1e-6)
    # The stored statistics normalize as SB3's VecNormalize does with the same numbers.
    from wmr_gym.sb3 import make_sb3_vec_env

    reference = agent.normalization.apply_to(VecNormalize(make_sb3_vec_env(1), training=False))
    normalized = reference.normalize_obs(batch)
    assert np.array_equal(agent.normalization.normalize(batch), normalized)
    raw_policy, _ = agent.policy.predict(normalized, deterministic=True)
    assert np.allclose(actions, to_physical(raw_policy, np.array(agent.card["action_map"]["scale"])), atol=1e-6)
    for _ in range(5):
        observation, _, terminated, truncated, _ = env.step(agent.predict(observation)[0])
        assert np.isfinite(observation).all()
    with pytest.raises(ValueError, match="observation must have shape"):
        agent.predict(np.zeros(15))
    with pytest.raises(ValueError, match="dt must be"):
        LearnedAgent(model_path=run / "ppo", dt=0.02)


def test_mismatched_fingerprint_is_refused_saying_retrain(run: Path, tmp_path: Path) -> None:
    model = copy_model(run, tmp_path)
    edit_card(model, fingerprint=fingerprint({"r": 0.2}))  # a model trained for another robot
    with pytest.raises(ModelFileError, match="Retrain it: wmr train"):
        LearnedAgent(model_path=model)


def test_changed_env_defaults_change_the_fingerprint() -> None:
    assert fingerprint({}) == fingerprint({"scenario": "random"})
    assert fingerprint({}) != fingerprint({"b": 0.2})
    assert fingerprint({}) != fingerprint({"reward": {"error_scale": 0.3}})
    assert fingerprint({}) == fingerprint({"latency": 0, "actuator_lag": 0.0})  # stressors off: the env of before them
    assert fingerprint({}) != fingerprint({"latency": 1}) != fingerprint({"position_noise": 0.01})
    assert fingerprint({}) == fingerprint({"action_scale": "physical"}) != fingerprint({"action_scale": "normalized"})


def test_missing_changed_or_corrupt_files_give_a_clear_error(run: Path, tmp_path: Path) -> None:
    with pytest.raises(ModelFileError, match="is missing"):
        LearnedAgent(model_path=tmp_path / "nothing")
    model = copy_model(run, tmp_path)
    (model / "policy.pt").write_bytes(b"PK\x03\x04 not really a tensor file")
    with pytest.raises(ModelFileError, match="does not match the SHA-256"):
        LearnedAgent(model_path=model)
    edit_card(model, files={**read_card_files(model), "policy.pt": sha256(model / "policy.pt")})
    with pytest.raises(ModelFileError, match="not a plain tensor file"):
        LearnedAgent(model_path=model)
    shutil.rmtree(model)
    model = copy_model(run, tmp_path)
    (model / "normalization.json").unlink()
    with pytest.raises(ModelFileError, match="normalization.json is missing"):
        LearnedAgent(model_path=model)
    (model / CARD).write_text("{not json")
    with pytest.raises(ModelFileError, match="card.json does not match the SHA-256 in .*card.sha256"):
        LearnedAgent(model_path=model)
    (model / CARD_DIGEST).write_text(digest_line(model / CARD))
    with pytest.raises(ModelFileError, match="card .* is unreadable"):
        LearnedAgent(model_path=model)
    (model / CARD).unlink()
    with pytest.raises(ModelFileError, match="not a model directory"):
        LearnedAgent(model_path=model)


def read_card_files(model: Path) -> dict:
    return json.loads((model / CARD).read_text())["files"]


def test_resume_continues_the_step_count_and_the_optimizer(run: Path, tmp_path: Path) -> None:
    import torch

    out = tmp_path / "resumed"
    shutil.copytree(run, out)
    assert main(["--total-steps", str(2 * STEPS), "--out", str(out), "--resume", str(out / "last_model"), *FAST]) == 0
    card = json.loads((out / "last_model" / CARD).read_text())
    assert card["total_steps"] == card["num_timesteps"] == 2 * STEPS
    assert [(s["from_step"], s["to_step"]) for s in card["segments"]] == [(0, STEPS), (STEPS, 2 * STEPS)]
    # Adam's step count carried over: the resumed optimizer has taken the first segment's updates too.
    first = torch.load(run / "last_model" / "optimizer.pt", weights_only=True)["state"][0]["step"]
    second = torch.load(out / "last_model" / "optimizer.pt", weights_only=True)["state"][0]["step"]
    assert second == 2 * first
    # The new segment's log starts where the first ended; the first segment's CSV is kept.
    resumed_log = (out / "logs" / f"segment_{STEPS}" / "progress.csv").read_text().splitlines()
    header = resumed_log[0].split(",")
    first_steps = int(float(resumed_log[1].split(",")[header.index("time/total_timesteps")]))
    assert STEPS < first_steps <= 2 * STEPS
    assert (out / "logs" / "segment_0" / "progress.csv").is_file()
    assert (out / "checkpoints" / f"ppo_{2 * STEPS}_steps").is_dir()
    # Asking for no more steps than the model already has is refused, not silently ignored.
    assert main(["--total-steps", str(STEPS), "--out", str(out), "--resume", str(out / "last_model"), *FAST]) == 2


def test_action_map_and_wrapper() -> None:
    env = RescaledAction(gym.make(wmr_gym.ENV_ID), max_speed=3.0, max_turn_rate=10.0)
    assert env.action_space.low.tolist() == [-1, -1] and env.action_space.high.tolist() == [1, 1]
    assert np.allclose(env.action(np.array([0.5, -1.0])), [1.5, -10.0])
    assert np.allclose(env.action(np.array([2.0, -3.0])), [3.0, -10.0])  # clipped to the box first
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.5, 0.2], dtype=np.float32))
    assert np.allclose(info["applied_action"], [1.5, 2.0], atol=1e-6)  # within the wheel limits: applied as mapped
    assert np.allclose(action_scale(gym.make(wmr_gym.ENV_ID).action_space), [6.0, 40.0])
    with pytest.raises(ValueError, match="max_turn_rate"):
        RescaledAction(gym.make(wmr_gym.ENV_ID), max_turn_rate=50.0)


def test_yaml_follows_rl_zoo3_conventions() -> None:
    params = hyperparams.load()
    assert params.normalize_kwargs["norm_obs"] and params.normalize_kwargs["norm_reward"]
    assert params.normalize_kwargs["gamma"] == params.algorithm_kwargs["gamma"]  # rl-zoo3 passes PPO's gamma on
    assert params.wrappers[0][0] is RescaledAction
    assert isinstance(params.algorithm_kwargs["policy_kwargs"], dict) and "net_arch" in params.algorithm_kwargs["policy_kwargs"]
    wmr_gym.WMRConfig.from_kwargs(**params.env_kwargs)
    schedule = hyperparams.interpret({"n_timesteps": 10, "learning_rate": "lin_0.001"}).algorithm_kwargs["learning_rate"]
    assert schedule(1.0) == pytest.approx(1e-3) and schedule(0.25) == pytest.approx(2.5e-4)
    with pytest.raises(ValueError, match="frame_stack"):
        hyperparams.interpret({"n_timesteps": 10, "frame_stack": 4})
    with pytest.raises(ValueError, match="learning_rate"):
        hyperparams.interpret({"n_timesteps": 10, "learning_rate": "exp_0.1"})


def test_shipped_model_loads_when_present() -> None:
    if not shipped_model_available():
        pytest.skip("no shipped model under train/models/")
    agent = LearnedAgent()
    action, _ = agent.predict(np.zeros((4, len(Obs)), dtype=np.float32))
    assert action.shape == (4, 2) and np.isfinite(action).all()


def test_native_and_dummy_vec_envs_see_the_same_shaped_episodes() -> None:
    """The VecEnv forms of the YAML's wrappers act as the single-env forms (rescaled actions, bonus)."""
    from wmr_gym.sb3 import make_sb3_vec_env
    from wmr_train.cli import make_env

    params = hyperparams.load()
    native, dummy = make_env("native", 3, 11, params), make_env("dummy", 3, 11, params)
    plain = make_sb3_vec_env(3, seed=11, **params.env_kwargs)
    first = native.reset()
    assert np.allclose(first, dummy.reset(), atol=1e-6) and np.allclose(first, plain.reset(), atol=1e-6)
    (rescale, rescale_kwargs), (shaping, shaping_kwargs) = params.wrappers
    assert (rescale, shaping) == (RescaledAction, __import__("wmr_train.shaping").shaping.SurvivalBonus)
    scale = action_scale(plain.action_space, **rescale_kwargs)
    rng = np.random.default_rng(0)
    for _ in range(20):
        action = rng.uniform(-0.3, 0.3, size=(3, 2)).astype(np.float32)
        (obs_n, reward_n, done_n, _), (obs_d, reward_d, done_d, _) = native.step(action), dummy.step(action)
        obs_p, reward_p, _, _ = plain.step(to_physical(action, scale))
        assert np.allclose(obs_n, obs_d, atol=1e-5) and np.allclose(reward_n, reward_d, atol=1e-5)
        assert np.allclose(obs_n, obs_p, atol=1e-6) and np.allclose(reward_n, reward_p + shaping_kwargs["bonus"], atol=1e-6)
        assert not done_n.any() and not done_d.any()


def test_survival_bonus_is_checked() -> None:
    from wmr_train.shaping import SurvivalBonus

    env = SurvivalBonus(gym.make(wmr_gym.ENV_ID), bonus=2.0)
    env.reset(seed=0)
    plain = gym.make(wmr_gym.ENV_ID)
    plain.reset(seed=0)
    for _ in range(3):
        assert env.step(np.array([0.5, 0.1]))[1] == pytest.approx(plain.step(np.array([0.5, 0.1]))[1] + 2.0)
    with pytest.raises(ValueError, match="bonus"):
        SurvivalBonus(gym.make(wmr_gym.ENV_ID), bonus=-1.0)


def test_fixed_seeds_make_training_reproducible(run: Path, tmp_path: Path) -> None:
    """The card's command reproduces the model: same seed, same weights; another seed, others."""
    import torch

    weights = {}
    for seed in (0, 1):
        out = tmp_path / f"seed{seed}"
        assert main(["--total-steps", str(STEPS), "--out", str(out), "--seed", str(seed), *FAST]) == 0
        weights[seed] = torch.load(out / "last_model" / "policy.pt", weights_only=True)
    reference = torch.load(run / "last_model" / "policy.pt", weights_only=True)
    assert all(torch.equal(reference[k], weights[0][k]) for k in reference)
    assert not all(torch.equal(reference[k], weights[1][k]) for k in reference)


def test_training_runs_with_the_default_progress_bar(tmp_path: Path, capsys) -> None:
    """`wmr train` as the README gives it shows SB3's progress bar, which needs tqdm and rich (dependencies)."""
    argv = ["--total-steps", "256", "--n-envs", "2", "--eval-freq", "0", "--checkpoint-freq", "0", "--out", str(tmp_path)]
    assert main(argv) == 0
    assert (tmp_path / "ppo" / "card.json").is_file()


def test_training_on_the_env_normalized_actions_equals_the_rescaling_wrapper(run: Path, tmp_path: Path) -> None:
    """``env_kwargs: {action_scale: normalized}`` in place of RescaledAction at the env's bounds trains the same
    weights bit for bit (one map, wmr_gym.actions.to_physical), and the card's action map is the same rescale."""
    import torch

    entry = yaml.safe_load(hyperparams.DEFAULT_FILE.read_text())
    entry[wmr_gym.ENV_ID]["env_wrapper"] = [w for w in entry[wmr_gym.ENV_ID]["env_wrapper"] if "RescaledAction" not in next(iter(w))]
    entry[wmr_gym.ENV_ID]["env_kwargs"]["action_scale"] = "normalized"
    conf = tmp_path / "normalized.yml"
    conf.write_text(yaml.safe_dump(entry))
    out = tmp_path / "run"
    assert main(["--conf-file", str(conf), "--total-steps", str(STEPS), "--out", str(out), *FAST]) == 0
    weights = torch.load(out / "last_model" / "policy.pt", weights_only=True)
    reference = torch.load(run / "last_model" / "policy.pt", weights_only=True)
    assert all(torch.equal(reference[k], weights[k]) for k in reference)
    card = read_model(out / "ppo").card
    assert card["action_map"] == {"kind": "rescale", "scale": [6.0, 40.0]}
    assert card["fingerprint"] != fingerprint({}) and card["fingerprint"] == fingerprint(card["env_kwargs"])
    agent = LearnedAgent(model_path=out / "ppo")  # acts in physical units on the benchmark's env
    assert agent.predict(np.zeros(len(Obs), dtype=np.float32))[0].shape == (2,)
    entry[wmr_gym.ENV_ID]["env_wrapper"].insert(0, {"wmr_train.action_scaling.RescaledAction": {}})
    conf.write_text(yaml.safe_dump(entry))
    assert main(["--conf-file", str(conf), "--total-steps", "256", "--out", str(tmp_path / "twice"), *FAST]) == 2  # rescaled twice


def test_a_run_resumed_from_a_killed_segments_checkpoint_keeps_that_segment(run: Path, tmp_path: Path) -> None:
    out = tmp_path / "resumed"
    shutil.copytree(run, out)
    checkpoint = out / "checkpoints" / "ppo_1024_steps"
    at_checkpoint = read_model(checkpoint).card
    assert at_checkpoint["segments"][-1]["to_step"] is None  # in progress when the checkpoint was written
    assert at_checkpoint["wall_time_s"] == at_checkpoint["segments"][-1]["wall_time_s"] > 0  # its time up to the checkpoint
    assert main(["--total-steps", str(STEPS), "--out", str(out), "--resume", str(checkpoint), *FAST]) == 0
    card = json.loads((out / "last_model" / CARD).read_text())
    segments = card["segments"]
    assert [(s["from_step"], s["to_step"], s.get("interrupted", False)) for s in segments] == [(0, 1024, True), (1024, STEPS, False)]
    assert segments[0]["command"].startswith("wmr train --total-steps 2048") and "--resume" in segments[1]["command"]
    assert segments[0]["wall_time_s"] == at_checkpoint["wall_time_s"]  # the killed segment's time counts, up to its checkpoint
    assert card["wall_time_s"] == pytest.approx(segments[0]["wall_time_s"] + segments[1]["wall_time_s"], abs=0.11)
    with np.load(run / "evaluations" / "evaluations.npz") as before, np.load(out / "evaluations" / "evaluations.npz") as after:
        assert before["timesteps"].tolist() == after["timesteps"].tolist() == [1024, STEPS]  # the record goes on
        np.testing.assert_array_equal(after["results"][0], before["results"][0])  # the killed segment's, up to its checkpoint


@pytest.mark.parametrize(("argv", "message", "status"), [
    (["--device", "bogus"], "--device 'bogus' is not a device torch can use here", 2),
    (["--threads", "100000"], "--threads must be at most 256", 2),
    (["--seeds", "0-100000000"], "--seeds names more than 1000 seeds", 2),
    (["--n-envs", "100000"], "--n-envs at most 1024", 2),
    (["--out", "x" * 300], "a name of 300 bytes", 2),
])  # fmt: skip
def test_bad_training_options_fail_in_one_line(tmp_path: Path, capsys, argv: list[str], message: str, status: int) -> None:
    argv = ["--total-steps", "256", "--out", str(tmp_path / "run"), *argv]
    if "x" * 300 in argv:
        argv[argv.index("x" * 300)] = str(tmp_path / ("x" * 300))
    assert wmr(["train", *argv]) == status
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and message in error, error


def test_several_seeds_need_the_wmr_command_that_runs_them(tmp_path: Path, capsys) -> None:
    """wmr_train.cli alone (``python -m wmr_train``) trains one seed: --seeds runs on wmr_bench's engine, a floor above."""
    assert main(["--seeds", "0-1", "--out", str(tmp_path / "run")]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "wmr train --seeds" in error and not (tmp_path / "run").exists(), error


def test_an_out_that_is_a_file_is_refused_and_kept(tmp_path: Path, capsys) -> None:
    passwd = tmp_path / "passwd"
    passwd.write_text("root:x:0:0")
    assert main(["--total-steps", "256", "--out", str(passwd)]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err and passwd.read_text() == "root:x:0:0"
