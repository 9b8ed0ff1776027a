"""wmr train --algo sac|td3|tqc|crossq: each learns on an easy task in seconds, resumes with its optimizers and replay
buffer, stores data only, and bad input fails in one line naming it."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
import yaml

import wmr_gym  # noqa: F401
from wmr_train.agent import LearnedAgent
from wmr_train.cli import OFF_POLICY, main
from wmr_train.model_store import CARD, REPLAY_BUFFER, read_model

NETWORKS = {
    "sac": "dict(net_arch=[64, 64])",
    "td3": "dict(net_arch=[64, 64])",
    "tqc": "dict(net_arch=[64, 64], n_critics=2, n_quantiles=5)",
    "crossq": "dict(net_arch=dict(pi=[64, 64], qf=[64, 64]))",
}
QUIET = ["--eval-freq", "0", "--checkpoint-freq", "0", "--no-progress-bar"]
EASY = {"scenario": "nominal", "max_episode_steps": 200}
"""The easy task: the paper's circle without slip or wind (one episode), 2 s long."""


def easy_conf(algo: str, directory: Path, **changes) -> Path:
    """The shipped ``train/<algo>.yml`` on the easy task, with small networks, a small buffer and an early start."""
    document = yaml.safe_load((Path(__file__).parents[1] / "train" / f"{algo}.yml").read_text())
    entry = document["WMRSlip-v0"]
    entry.update({"n_envs": 4, "learning_starts": 256, "batch_size": 128, "gradient_steps": 2, "buffer_size": 20_000,
                  "learning_rate": 1e-3, "policy_kwargs": NETWORKS[algo], **({"top_quantiles_to_drop_per_net": 1} if algo == "tqc" else {}),
                  **changes})  # fmt: skip
    entry["env_kwargs"].update(EASY)
    entry["env_kwargs"]["reward"]["objective_horizon"] = EASY["max_episode_steps"]
    path = directory / f"{algo}.yml"
    path.write_text(yaml.safe_dump(document))
    return path


def episode_return(model: Path, env_kwargs: dict) -> float:
    env = gym.make("WMRSlip-v0", **env_kwargs)
    agent = LearnedAgent(model, name="learner")
    observation, _ = env.reset(seed=0)
    total, done = 0.0, False
    while not done:
        action, _ = agent.predict(observation)
        observation, reward, terminated, truncated, _ = env.step(action)
        total, done = total + float(reward), terminated or truncated
    return total


@pytest.mark.parametrize("algo", list(OFF_POLICY))
def test_a_short_run_learns_the_easy_task(algo: str, tmp_path: Path) -> None:
    """8000 steps (about 4000 gradient steps, seconds) cut the objective J_lambda (minus the return) of the untrained
    policy, which mostly stands still while the reference drives off at 1 m/s, by more than 1.3 times. Measured on an
    AMD EPYC with AVX-512, this CPU's dispatch / the baseline dispatch (tests/cross_cpu.py): SAC 1.9 / 2.25, TD3 3.8 /
    2.35, TQC 3.2 / 3.4, CrossQ 4.7 / 4.1 times: training rounds differently on another CPU, and learns either way."""
    conf = easy_conf(algo, tmp_path)
    env_kwargs = yaml.safe_load(conf.read_text())["WMRSlip-v0"]["env_kwargs"]
    assert main(["--algo", algo, "--conf-file", str(conf), "--total-steps", "4", "--out", str(tmp_path / "untrained"), *QUIET]) == 0
    assert main(["--algo", algo, "--conf-file", str(conf), "--total-steps", "8000", "--out", str(tmp_path / "trained"), *QUIET]) == 0
    before, after = (episode_return(tmp_path / run / algo, env_kwargs) for run in ("untrained", "trained"))
    assert after > before / 1.3, (before, after)


def _optimizer_steps(model: Path) -> float:
    state = torch.load(model / "optimizer.pt", weights_only=True)
    return float(next(iter(state["actor"]["state"].values()))["step"])


def test_a_resumed_run_continues_with_its_optimizers_and_replay_buffer(tmp_path: Path, capsys) -> None:
    conf = easy_conf("sac", tmp_path)
    out = tmp_path / "run"
    common = ["--algo", "sac", "--conf-file", str(conf), "--out", str(out), *QUIET]
    assert main([*common, "--total-steps", "600"]) == 0
    first = read_model(out / "last_model")
    assert sorted(first.card["files"]) == ["normalization.json", "optimizer.pt", "policy.pt", REPLAY_BUFFER]
    assert REPLAY_BUFFER not in read_model(out / "sac").card["files"]  # the selected model is the policy, not the run
    buffer = first.replay_buffer()
    assert int(buffer["position"]) == 600 // 4 and buffer["observations"].shape == (150, 4, 16)
    steps_before = _optimizer_steps(out / "last_model")
    entropy_before = float(torch.load(out / "last_model" / "optimizer.pt", weights_only=True)["log_ent_coef"])
    assert steps_before > 0 and entropy_before != 0.0  # trained: Adam has stepped and the temperature moved from log 1

    assert main([*common, "--total-steps", "1000", "--resume", str(out / "last_model")]) == 0
    second = read_model(out / "last_model")
    assert second.card["total_steps"] == 1000 and [s["to_step"] for s in second.card["segments"]] == [600, 1000]
    resumed = second.replay_buffer()
    assert int(resumed["position"]) == 1000 // 4
    np.testing.assert_array_equal(resumed["observations"][:150], buffer["observations"])  # the old transitions carried over
    assert _optimizer_steps(out / "last_model") == steps_before + (1000 - 600) // 4 * 2  # Adam's count continued

    capsys.readouterr()
    assert main([*common, "--total-steps", "1200", "--resume", str(out / "sac")]) == 2  # the selected model holds no buffer
    message = capsys.readouterr().err.strip()
    assert message.count("\n") == 0 and "no replay buffer" in message


def test_the_stored_policy_acts_as_sb3_predicts(tmp_path: Path) -> None:
    """The benchmark's agent reads the stored model as data and acts as the policy SB3 trained (its deterministic
    action, mapped by the card's normalized-box map to v, omega)."""
    conf = easy_conf("td3", tmp_path)
    assert main(["--algo", "td3", "--conf-file", str(conf), "--total-steps", "800", "--out", str(tmp_path / "run"), *QUIET]) == 0
    agent = LearnedAgent(tmp_path / "run" / "td3", name="td3")
    observations = np.random.default_rng(0).normal(size=(5, 16)).astype(np.float32)
    normalized = agent.normalization.normalize(observations)
    expected, _ = agent.policy.predict(normalized, deterministic=True)
    card = json.loads((tmp_path / "run" / "td3" / CARD).read_text())
    assert card["algorithm"] == "TD3" and card["action_map"] == {"kind": "rescale", "scale": [6.0, 40.0]}
    np.testing.assert_allclose(agent.predict(observations)[0], np.clip(expected, -1, 1) * [6.0, 40.0], rtol=1e-6)


@pytest.mark.parametrize(("argv", "changes", "message"), [
    (["--algo", "dqn"], {}, "--algo: invalid choice: 'dqn'"),
    (["--algo", "sac"], {"clip_range": 0.2}, "a hyperparameter is not one --algo sac takes"),
    (["--algo", "td3"], {"noise_type": "pink"}, "hyperparameter noise_type must be one of normal, ornstein-uhlenbeck"),
    (["--algo", "sac"], {"env_kwargs": {"reward": {"objective_lambda": 0.0}}}, "reward objective_lambda must be a positive finite"),
    (["--algo", "sac"], {"env_kwargs": {"reward": {"objective_lambda": -1e-5}}}, "reward objective_lambda must be a positive finite"),
])  # fmt: skip
def test_bad_algorithms_hyperparameters_and_lambdas_fail_in_one_line(tmp_path: Path, capsys, argv, changes, message) -> None:
    document = {"WMRSlip-v0": {"n_timesteps": 100, "normalize": True, "learning_starts": 10, **changes}}
    conf = tmp_path / "conf.yml"
    conf.write_text(yaml.safe_dump(document))
    try:
        status = main([*argv, "--conf-file", str(conf), "--total-steps", "20", "--out", str(tmp_path / "run"), *QUIET])
    except SystemExit as exit_:  # argparse's own refusal
        status = exit_.code
    error = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and message in error[-1], error
    assert not (tmp_path / "run" / "last_model").exists()


def test_the_learning_curves_read_an_off_policy_runs_checkpoints(tmp_path: Path) -> None:
    from wmr_bench.curves import checkpoints

    conf = easy_conf("td3", tmp_path)
    out = tmp_path / "run"
    argv = ["--algo", "td3", "--conf-file", str(conf), "--total-steps", "1000", "--checkpoint-freq", "400", "--eval-freq", "0",
            "--no-progress-bar", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    assert checkpoints(out) == [(400, out / "checkpoints" / "td3_400_steps"), (800, out / "checkpoints" / "td3_800_steps"),
                                (1000, out / "last_model")]  # fmt: skip


def test_the_learning_curves_read_an_rl_zoo3_runs_logs_as_the_objective(tmp_path: Path, capsys) -> None:
    """A real rl-zoo3 run of our YAML (td3 on the easy task, 2 robots, 800 steps, an evaluation every 200): the reader's J per
    evaluation is minus its recorded returns times e_u dt, its wall clock the Monitor files'; the same run as rl-zoo3 records
    it without --eval-env-kwargs (rl-zoo3 2.9 then evaluates on the default reward) is refused, naming the reward."""
    import shutil
    import subprocess
    import sys

    pytest.importorskip("rl_zoo3")
    from wmr_bench.curves import logged_curve
    from wmr_bench.curves import main as curves_main
    from wmr_train.importing import ZooConfigLoader

    conf = easy_conf("td3", tmp_path, n_envs=2, learning_starts=100)
    entry = yaml.safe_load(conf.read_text())["WMRSlip-v0"]
    zoo_kwargs = [f"{key}:{value!r}" for key, value in entry["env_kwargs"].items()]
    command = [sys.executable, "-m", "rl_zoo3.train", "--algo", "td3", "--env", "WMRSlip-v0", "--gym-packages", "wmr_gym",
               "--conf-file", str(conf), "-n", "800", "--eval-freq", "200", "--eval-episodes", "2", "--n-eval-envs", "1",
               "-f", str(tmp_path / "zoo"), "--seed", "3", "--eval-env-kwargs", *zoo_kwargs]  # fmt: skip
    subprocess.run(command, check=True, capture_output=True, timeout=300)
    run = next((tmp_path / "zoo" / "td3").iterdir())
    curve = logged_curve(run)
    with np.load(run / "evaluations.npz") as record:
        returns, steps = record["results"], record["timesteps"]
    assert curve["lambda"] == entry["env_kwargs"]["reward"]["objective_lambda"] and curve["dt"] == 0.01
    assert [p["steps"] for p in curve["points"]] == steps.tolist() == [200, 400, 600, 800]
    np.testing.assert_allclose([p["j_mean"] for p in curve["points"]], -returns.mean(axis=1) * 0.1 * 0.01, rtol=1e-12)
    assert all(p["j_ci_low"] <= p["j_mean"] <= p["j_ci_high"] for p in curve["points"])
    walls = [p["wall_s"] for p in curve["points"]]
    assert 0.0 < walls[0] < walls[-1] and walls == sorted(walls)
    assert curves_main([str(run), "--episodes", "2", "--out", str(tmp_path / "curves.png")]) == 0
    assert "from its logs, J_lam" in capsys.readouterr().out and (tmp_path / "curves.png").is_file()
    default = tmp_path / "default"
    shutil.copytree(run, default)
    arguments = default / "WMRSlip-v0" / "args.yml"
    recorded = yaml.load(arguments.read_text(), Loader=ZooConfigLoader)  # noqa: S506 - safe loader plus one data tag
    arguments.write_text(yaml.safe_dump({**recorded, "eval_env_kwargs": None}))
    with pytest.raises(ValueError, match="objective_lambda"):
        logged_curve(default)
