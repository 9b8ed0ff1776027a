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
"""The easy task: the paper's circle without slip or wind (one episode), 200 periods (4 s at the YAMLs' 0.02 s)."""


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


EASY_STEPS = {"sac": 8000, "td3": 24000, "tqc": 8000, "crossq": 16000}
"""Each algorithm's budget on the easy task (seconds each; test_a_short_run_learns_the_easy_task)."""


@pytest.mark.parametrize("algo", list(OFF_POLICY))
def test_a_short_run_learns_the_easy_task(algo: str, tmp_path: Path) -> None:
    """A short run (EASY_STEPS: 8000 to 24000 steps, 2000 to 6000 gradient steps per critic, seconds) cuts the objective
    J_lambda (minus the return) of the untrained policy, which mostly stands still while the reference drives off at
    1 m/s, by more than 1.3 times, on the shipped representation (0.02 s, the velocity map with the log-scale errors).
    Measured on an AMD EPYC with AVX-512, this CPU's dispatch / the baseline dispatch (tests/cross_cpu.py): SAC 7.6 /
    9.7, TD3 5.4 / 6.1, TQC 3.2 / 4.6, CrossQ 9.9 / 4.7 times: training rounds differently on another CPU, and learns
    either way. At 8000 steps TD3 gave 0.95 and CrossQ 2.55 / 1.31, and at 16,000 TD3 1.39 / 4.41: too near the bar."""
    conf = easy_conf(algo, tmp_path)
    env_kwargs = yaml.safe_load(conf.read_text())["WMRSlip-v0"]["env_kwargs"]
    assert main(["--algo", algo, "--conf-file", str(conf), "--total-steps", "4", "--out", str(tmp_path / "untrained"), *QUIET]) == 0
    trained = ["--total-steps", str(EASY_STEPS[algo]), "--out", str(tmp_path / "trained")]
    assert main(["--algo", algo, "--conf-file", str(conf), *trained, *QUIET]) == 0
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
    assert int(buffer["position"]) == 600 // 4 and buffer["observations"].shape == (150, 4, 16 + 6)  # with the velocity map's features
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
    action on the observation and its log-scale errors, mapped by the card's velocity map to v, omega)."""
    conf = easy_conf("td3", tmp_path)
    assert main(["--algo", "td3", "--conf-file", str(conf), "--total-steps", "800", "--out", str(tmp_path / "run"), *QUIET]) == 0
    agent = LearnedAgent(tmp_path / "run" / "td3", name="td3")
    observations = np.random.default_rng(0).normal(size=(5, 16)).astype(np.float32)
    features = np.arcsinh(observations[:, [0, 1, 12, 13, 2, 3]].astype(np.float64) / ([0.005] * 4 + [0.05] * 2))  # log-scale errors
    normalized = agent.normalization.normalize(np.concatenate((observations, features), axis=1).astype(np.float32))
    expected, _ = agent.policy.predict(normalized, deterministic=True)
    card = json.loads((tmp_path / "run" / "td3" / CARD).read_text())
    assert card["algorithm"] == "TD3"
    assert card["action_map"] == {"kind": "velocity", "max_speed": 6.0, "max_turn_rate": 40.0, "error_scale": 0.005}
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


def test_the_learning_curves_read_an_off_policy_runs_checkpoints_or_its_logs(tmp_path: Path) -> None:
    from wmr_bench.curves import checkpoints
    from wmr_bench.curves import main as curves_main

    conf = easy_conf("td3", tmp_path)
    out = tmp_path / "run"
    argv = ["--algo", "td3", "--conf-file", str(conf), "--total-steps", "1000", "--checkpoint-freq", "400", "--eval-freq", "500",
            "--eval-episodes", "2", "--no-progress-bar", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    assert checkpoints(out) == [(400, out / "checkpoints" / "td3_400_steps"), (800, out / "checkpoints" / "td3_800_steps"),
                                (1000, out / "last_model")]  # fmt: skip
    figure = tmp_path / "curves.png"
    assert curves_main([str(out), "--from-logs", "--episodes", "2", "--out", str(figure)]) == 0  # its evaluations, not its checkpoints
    result = json.loads(figure.with_suffix(".json").read_text())
    assert result["runs"] == {} and [p["steps"] for p in result["logged"][str(out)]["points"]] == [500, 1000]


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
    dt = entry["env_kwargs"]["dt"]  # the YAML's 0.02 s, which --eval-env-kwargs gave the evaluation env too
    assert curve["lambda"] == entry["env_kwargs"]["reward"]["objective_lambda"] and curve["dt"] == dt == 0.02
    assert [p["steps"] for p in curve["points"]] == steps.tolist() == [200, 400, 600, 800]
    np.testing.assert_allclose([p["j_mean"] for p in curve["points"]], -returns.mean(axis=1) * 0.1 * dt, rtol=1e-12)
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


def test_a_policy_trained_at_a_coarser_period_is_chosen_and_runs_at_the_benchmarks(tmp_path: Path) -> None:
    """train/sac.yml trains at 0.02 s; with --eval-dt 0.01 its held-out evaluations run at 0.01 s over episodes as long
    (1000 periods, the objective's horizon rescaled alike), and the agent runs at 0.01 s as the policy it stores,
    evaluated every period. A longer period than trained, a period that does not divide it, or a stateful map at
    another period than its own are refused."""
    from wmr_train.agent import deployed_dt
    from wmr_train.cli import evaluation_env
    from wmr_train.hyperparams import load

    params = load(Path(__file__).parents[1] / "train" / "sac.yml")
    assert params.env_kwargs["dt"] == 0.02 and params.env_kwargs["max_episode_steps"] == 500
    at_benchmark = evaluation_env(params.env_kwargs, 0.01)
    assert (at_benchmark["dt"], at_benchmark["max_episode_steps"], at_benchmark["reward"]["objective_horizon"]) == (0.01, 1000, 1000)
    assert at_benchmark["reward"]["objective_lambda"] == params.env_kwargs["reward"]["objective_lambda"]
    assert evaluation_env(params.env_kwargs, None) is params.env_kwargs
    for bad in (0.03, 0.04, 0.0, -0.01, 0.015):
        with pytest.raises(ValueError, match="--eval-dt must divide"):
            evaluation_env(params.env_kwargs, bad)
    conf = tmp_path / "sac.yml"
    document = yaml.safe_load((Path(__file__).parents[1] / "train" / "sac.yml").read_text())
    document["WMRSlip-v0"].update({"learning_starts": 100, "policy_kwargs": NETWORKS["sac"]})
    conf.write_text(yaml.safe_dump(document))
    run = tmp_path / "run"
    argv = ["--algo", "sac", "--conf-file", str(conf), "--total-steps", "400", "--n-envs", "2", "--eval-freq", "200",
            "--eval-episodes", "2", "--eval-dt", "0.01", "--checkpoint-freq", "0", "--no-progress-bar", "--out", str(run)]  # fmt: skip
    assert main(argv) == 0
    card = json.loads((run / "sac" / CARD).read_text())
    assert card["evaluation_dt"] == 0.01 and card["env_kwargs"]["dt"] == 0.02 and card["action_map"]["kind"] == "velocity"
    lengths = np.load(run / "evaluations" / "evaluations.npz")["ep_lengths"]
    assert lengths.max() == 1000 and lengths.min() > 0, lengths  # twice the training's 500 periods (an untrained one may diverge first)
    from wmr_bench.curves import evaluation_env_kwargs

    evaluated = evaluation_env_kwargs(run)  # the curves read its returns as J at the evaluation's period, not the training's
    assert (evaluated["dt"], evaluated["max_episode_steps"], evaluated["reward"]["objective_horizon"]) == (0.01, 1000, 1000)
    agent = LearnedAgent(run / "sac", name="sac", dt=0.01)
    observations = np.random.default_rng(1).normal(size=(4, 16)).astype(np.float32)
    policy_input = agent.normalization.normalize(agent.mapped.prepare(observations.astype(np.float64), None, None)[0].astype(np.float32))
    expected, _ = agent.policy.predict(policy_input, deterministic=True)
    np.testing.assert_allclose(agent.predict(observations)[0], np.clip(expected, -1, 1) * [6.0, 40.0], rtol=1e-6)
    with pytest.raises(ValueError, match=r"trained with \(0.02 s\) or a shorter one"):
        LearnedAgent(run / "sac", dt=0.04)
    stateful = {"env_kwargs": {"dt": 0.02}, "action_map": {"kind": "acceleration"}}
    assert deployed_dt(stateful, 0.02) == 0.02
    with pytest.raises(ValueError, match=r"trained with \(0.02 s\), got 0.01"):
        deployed_dt(stateful, 0.01)
    with pytest.raises(ValueError, match="positive number"):
        deployed_dt(card, float("nan"))


def test_the_representation_probe_writes_its_row_with_the_map_and_the_hyperparameters_it_was_given(tmp_path: Path, monkeypatch) -> None:
    """``benchmarks/off_policy_representation.py`` for a few steps (SB3's SAC): one row per chunk, named by what it changed,
    with J_lambda evaluated at 0.01 s on its 20 robots, and a ``--set`` read as the YAML's entry (a schedule, a mapping)."""
    from benchmarks import off_policy_representation

    argv = ["--backend", "torch", "--steps", "64", "--chunk", "64", "--error-memory", "0.5", "--max-turn-rate", "10",
            "--set", "learning_starts=32", "--set", "batch_size=16", "--set", "learning_rate=lin_1e-3",
            "--set", "policy_kwargs={net_arch: [16, 16]}", "--out", str(tmp_path)]  # fmt: skip
    monkeypatch.setattr("sys.argv", ["off_policy_representation", *argv])
    off_policy_representation.main()
    (written,) = tmp_path.glob("*.jsonl")
    assert written.name.startswith("sac-torch-dt0.02-features0.005-memory0.5-turn10-hold1-learning_starts32")
    (row,) = [json.loads(line) for line in written.read_text().splitlines()]
    assert row["steps"] == 64 and row["set"]["learning_rate"] == "lin_1e-3" and np.isfinite(row["J"]) and row["J"] > 0
    assert 0 <= row["diverged"] <= 20
