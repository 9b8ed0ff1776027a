"""wmr train --algo sac|td3|tqc|crossq: each learns on an easy task in seconds, resumes with its optimizers and replay
buffer, stores data only, and bad input fails in one line naming it."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
import yaml

import wmr_gym  # noqa: F401
from wmr_train import sbx_backend
from wmr_train.agent import LearnedAgent
from wmr_train.cli import OFF_POLICY, main
from wmr_train.model_store import CARD, REPLAY_BUFFER, SBX_STATE, read_model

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
    assert_learns(algo, tmp_path)


def assert_learns(algo: str, tmp_path: Path, *options: str) -> None:
    """A run of EASY_STEPS[algo] steps on the easy task returns more than 1.3 times closer to 0 than the untrained policy."""
    conf = easy_conf(algo, tmp_path)
    env_kwargs = yaml.safe_load(conf.read_text())["WMRSlip-v0"]["env_kwargs"]
    common = ["--algo", algo, *options, "--conf-file", str(conf), *QUIET]
    assert main([*common, "--total-steps", "4", "--out", str(tmp_path / "untrained")]) == 0
    assert main([*common, "--total-steps", str(EASY_STEPS[algo]), "--out", str(tmp_path / "trained")]) == 0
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


def test_the_learning_curves_read_an_off_policy_runs_checkpoints_or_its_logs_or_both(tmp_path: Path) -> None:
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
    assert curves_main([str(out), "--logs-too", "--episodes", "2", "--out", str(figure)]) == 0  # both: IAE, P_avg and J rows
    both = json.loads(figure.with_suffix(".json").read_text())
    assert [p["steps"] for p in both["runs"][str(out)]["points"]] == [400, 800, 1000]
    assert both["logged"][str(out)] == result["logged"][str(out)]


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


# --- --backend sbx (wmr_train.sbx_backend): SBX's SAC, stored as SB3's torch policy ---------------------------------

SBX_ALGORITHMS = {"sac": {"n_critics": 3}, "td3": {"n_critics": 3}, "tqc": {"n_quantiles": 5}, "crossq": {"n_critics": 3}}
"""The algorithms of --backend sbx, and the critics of their conversion test (SBX's TQC has two, of n_quantiles outputs)."""


@pytest.mark.parametrize("algo", list(SBX_ALGORITHMS))
def test_the_converted_policy_acts_and_values_as_sbxs_own(algo: str) -> None:
    """The SB3 torch policy holding an SBX SAC's, TD3's, TQC's or CrossQ's weights (trained a little, critics of another
    width than the actor) acts as SBX's deterministic prediction and values as SBX's critics and their targets, and a
    TD3's actor target acts as SBX's: the conversion is exact. CrossQ's batch renormalization, past its warm-up, holds
    running statistics away from their initial 0 and 1, which the torch policy normalizes by at evaluation as SBX does."""
    sbx = pytest.importorskip("sbx")
    from wmr_train.sbx_backend import torch_policy

    env = gym.make("WMRSlip-v0", **EASY)
    renorm = {"renorm_warmup_steps": 50} if algo == "crossq" else {}  # the torch policy's own warm-up plays no part at evaluation
    policy_kwargs = {"net_arch": {"pi": [32, 16], "qf": [24, 8]}, **SBX_ALGORITHMS[algo], **renorm}
    algorithm = getattr(sbx, sbx_backend.ALGORITHMS[algo])
    model = algorithm("MlpPolicy", env, learning_starts=100, batch_size=32, seed=0, policy_kwargs=policy_kwargs)
    model.learn(300)
    policy = torch_policy(model)
    rng = np.random.default_rng(0)
    observations = rng.normal(size=(64, 16)).astype(np.float32)
    expected, _ = model.predict(observations, deterministic=True)
    actions, _ = policy.predict(observations, deterministic=True)
    scale = env.action_space.high
    assert np.abs(expected / scale).max() > 0.05  # not all at the initial zero
    np.testing.assert_allclose(actions / scale, expected / scale, rtol=0, atol=1e-5)
    taken = rng.uniform(-1, 1, size=(64, 2)).astype(np.float32)
    if algo == "crossq":  # no targets; the statistics are the policy's, not the initial ones
        stats = model.policy.actor_state.batch_stats["BatchRenorm_1"]
        assert np.abs(np.asarray(stats["mean"])).max() > 0.01 and int(stats["steps"]) > 50
        values = torch.stack(policy.critic(torch.from_numpy(observations), torch.from_numpy(taken))).detach().numpy()
        state = model.policy.qf_state
        expected = np.asarray(state.apply_fn({"params": state.params, "batch_stats": state.batch_stats}, observations, taken, train=False))
        np.testing.assert_allclose(values, expected, rtol=1e-5, atol=1e-5)
        return
    for critic, field in ((policy.critic, "params"), (policy.critic_target, "target_params")):
        values = critic(torch.from_numpy(observations), torch.from_numpy(taken))
        if algo == "tqc":  # (batch, critic, quantile), SBX's critics apart
            states = (model.policy.qf1_state, model.policy.qf2_state)
            values = values.detach().numpy().transpose(1, 0, 2)
            expected = np.stack([np.asarray(model.policy.qf.apply(getattr(state, field), observations, taken)) for state in states])
        else:  # a tuple of (batch, 1), SBX's (critic, batch, 1)
            values = torch.stack(values).detach().numpy()
            expected = np.asarray(model.policy.qf.apply(getattr(model.policy.qf_state, field), observations, taken))
        np.testing.assert_allclose(values, expected, rtol=1e-5, atol=1e-5)
    if algo == "td3":
        target = policy.actor_target(torch.from_numpy(observations)).detach().numpy()
        np.testing.assert_allclose(target, np.asarray(model.policy.actor.apply(model.policy.actor_state.target_params, observations)),
                                   rtol=0, atol=1e-5)  # fmt: skip


@pytest.mark.parametrize("algo", list(SBX_ALGORITHMS))
def test_an_sbx_run_stores_a_model_torch_alone_runs(algo: str, tmp_path: Path) -> None:
    """A short SBX run with its held-out evaluations and checkpoints stores each model in the format of torch's, its card
    saying backend sbx; the benchmark's agent loads the selected one and acts, finite, in a process where JAX cannot
    be imported."""
    import subprocess

    pytest.importorskip("sbx")
    conf = easy_conf(algo, tmp_path)
    run = tmp_path / "run"
    argv = ["--algo", algo, "--backend", "sbx", "--conf-file", str(conf), "--total-steps", "800", "--eval-freq", "400",
            "--eval-episodes", "2", "--checkpoint-freq", "400", "--no-progress-bar", "--out", str(run)]  # fmt: skip
    assert main(argv) == 0
    last, selected = read_model(run / "last_model"), read_model(run / algo)
    assert sorted(last.card["files"]) == ["normalization.json", "policy.pt", REPLAY_BUFFER, SBX_STATE]
    assert sorted(selected.card["files"]) == ["normalization.json", "policy.pt", SBX_STATE]
    assert read_model(run / "checkpoints" / f"{algo}_400_steps").card["num_timesteps"] == 400
    for model in (last, selected, read_model(run / "best_model")):
        name = sbx_backend.ALGORITHMS[algo]
        assert model.card["algorithm"] == name and model.card["backend"] == "sbx" and "jax" in model.card["libraries"]
        assert model.card["policy"]["class"].endswith(f".{algo}.policies.{name}Policy")
    script = ("import sys; sys.modules.update(jax=None, sbx=None, flax=None)\n"
              "import numpy as np\nfrom wmr_train.agent import LearnedAgent\n"
              f"agent = LearnedAgent({str(run / algo)!r}, name={algo!r})\n"
              "action, _ = agent.predict(np.random.default_rng(0).normal(size=(5, 16)).astype(np.float32))\n"
              "assert action.shape == (5, 2) and np.isfinite(action).all(), action\nprint('acted')\n")  # fmt: skip
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0 and "acted" in result.stdout, result.stderr[-2000:]


def _arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as arrays:
        return {name: arrays[name] for name in arrays.files}


def _resumed_unchanged(algo: str, tmp_path: Path, monkeypatch) -> tuple[Path, list[str], dict[str, dict[str, np.ndarray]]]:
    """A 600-step SBX run of ``algo`` resumed without learning stores every array of its training state, its replay buffer
    and its policy unchanged; the run, its command's common arguments and the stored arrays."""
    sbx = pytest.importorskip("sbx")
    conf = easy_conf(algo, tmp_path)
    run = tmp_path / "run"
    common = ["--algo", algo, "--conf-file", str(conf), *QUIET]
    assert main([*common, "--backend", "sbx", "--out", str(run), "--total-steps", "600"]) == 0
    stored = {name: _arrays(run / "last_model" / name) for name in (SBX_STATE, REPLAY_BUFFER)}
    policy = torch.load(run / "last_model" / "policy.pt", weights_only=True)

    with monkeypatch.context() as patch:
        patch.setattr(getattr(sbx, sbx_backend.ALGORITHMS[algo]), "learn", lambda self, *args, **kwargs: self)
        resume = ["--resume", str(run / "last_model"), "--total-steps", "1000"]
        assert main([*common, "--backend", "sbx", "--out", str(tmp_path / "restored"), *resume]) == 0
    for name, arrays in stored.items():
        restored = _arrays(tmp_path / "restored" / "last_model" / name)
        assert sorted(restored) == sorted(arrays)
        for key, array in arrays.items():
            assert restored[key].dtype == array.dtype and np.array_equal(restored[key], array), (name, key)
    for name, tensor in torch.load(tmp_path / "restored" / "last_model" / "policy.pt", weights_only=True).items():
        assert torch.equal(tensor, policy[name]), name
    return run, common, stored


def test_a_resumed_sbx_crossq_restores_its_batch_statistics(tmp_path: Path, monkeypatch) -> None:
    """CrossQ's training state holds its batch renormalizations' running statistics and step counters besides its
    networks and optimizers; resumed, an SBX CrossQ run restores them exactly, as every other array."""
    _, _, stored = _resumed_unchanged("crossq", tmp_path, monkeypatch)
    statistics = [name for name in stored[SBX_STATE] if "/batch_stats/" in name]
    assert {name.rsplit("/", 1)[1] for name in statistics} == {"mean", "var", "r_max", "d_max", "steps"}
    assert any(name.startswith("actor/") for name in statistics) and any(name.startswith("critic/") for name in statistics)
    assert stored[SBX_STATE]["actor/batch_stats/BatchRenorm_0/steps"] > 0


def test_a_resumed_sbx_run_restores_its_whole_state_and_continues(tmp_path: Path, monkeypatch, capsys) -> None:
    """Resuming an SBX run restores every array of its training state (networks, targets, optax states, entropy
    coefficient, PRNG keys), its replay buffer and its policy exactly: resumed without learning, it stores them
    unchanged. Resumed for 400 more steps, it counts 600 + 400 and its optimizers go on counting. A torch model resumed
    with --backend sbx, or an SBX one with --backend torch, is refused in one line naming --backend."""
    run, common, stored = _resumed_unchanged("sac", tmp_path, monkeypatch)
    assert main([*common, "--backend", "sbx", "--out", str(run), "--resume", str(run / "last_model"), "--total-steps", "1000"]) == 0
    resumed = read_model(run / "last_model")
    assert resumed.card["num_timesteps"] == 1000 and [s["to_step"] for s in resumed.card["segments"]] == [600, 1000]
    state, before = resumed.sbx_state(), stored[SBX_STATE]
    updates = (1000 - 600) // 4 * 2
    for counter in ("actor/step", "critic/step", "actor/opt_state/inner_state/0/count", "ent_coef/opt_state/0/count"):
        assert int(state[counter]) == int(before[counter]) + updates, counter
    np.testing.assert_array_equal(resumed.replay_buffer()["observations"][:150], stored[REPLAY_BUFFER]["observations"])

    torch_run = tmp_path / "torch"
    assert main([*common, "--out", str(torch_run), "--total-steps", "4"]) == 0
    capsys.readouterr()
    for backend, model in (("sbx", torch_run / "last_model"), ("torch", run / "last_model")):
        assert main([*common, "--backend", backend, "--out", str(tmp_path / backend), "--resume", str(model), "--total-steps", "2000"]) == 2
        message = capsys.readouterr().err.strip()
        assert message.count("\n") == 0 and f"with --backend {backend}" in message, message


@pytest.mark.parametrize(("algo", "changes", "message"), [
    *((algo, {}, f"--backend sbx trains --algo sac, td3, tqc, crossq, not {algo}") for algo in ("ppo", "caps-ppo", "bc-ppo")),
    ("sac", {"policy_kwargs": "dict(net_arch=[64, 64], layer_norm=True)"}, "n_critics of policy_kwargs exactly, not layer_norm"),
    ("sac", {"policy_kwargs": "dict(net_arch=[64, 64], activation_fn=nn.Tanh)"}, "not activation_fn"),
    ("sac", {"use_sde": True}, "not use_sde"),
    ("sac", {"param_resets": [1000]}, "not param_resets"),
    ("tqc", {"policy_kwargs": "dict(net_arch=[64, 64], n_critics=3)"}, "SBX's TQC has 2 critics, not policy_kwargs n_critics 3"),
])  # fmt: skip
def test_backend_sbx_refuses_what_it_cannot_train_or_store_in_one_line(tmp_path: Path, capsys, algo, changes, message) -> None:
    conf = easy_conf("sac", tmp_path, **changes)
    argv = ["--algo", algo, "--backend", "sbx", "--conf-file", str(conf), "--total-steps", "20", "--out", str(tmp_path / "run"), *QUIET]
    assert main(argv) == 2
    error = capsys.readouterr().err.strip()
    assert error.count("\n") == 0 and message in error, error
    assert not (tmp_path / "run").exists()


def test_backend_sbx_without_sbx_installed_fails_in_one_line(tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "sbx", None)  # import sbx raises ImportError, as where it is not installed
    argv = ["--algo", "sac", "--backend", "sbx", "--conf-file", str(easy_conf("sac", tmp_path)), "--total-steps", "20",
            "--out", str(tmp_path / "run"), *QUIET]  # fmt: skip
    assert main(argv) == 2
    error = capsys.readouterr().err.strip()
    assert error.count("\n") == 0 and "--backend sbx needs SBX, which is not installed (pip install 'wmr-gym[sbx]')" in error, error


@pytest.mark.parametrize(("threads", "before", "after"), [
    (1, None, sbx_backend.ONE_THREAD_FLAGS),
    (1, "--xla_dump_to=/tmp/x", f"--xla_dump_to=/tmp/x {sbx_backend.ONE_THREAD_FLAGS}"),
    (1, "--xla_cpu_multi_thread_eigen=true", "--xla_cpu_multi_thread_eigen=true"),  # the user's own choice stands
    (2, None, None),
])  # fmt: skip
def test_backend_sbx_keeps_xla_on_one_thread_at_threads_1(monkeypatch, threads, before, after) -> None:
    """--threads 1 (the default) puts XLA's CPU work on one thread before SBX is imported, as it does torch's."""
    monkeypatch.setitem(sys.modules, "sbx", None)  # the flags are set before the import, which fails here
    if before is None:
        monkeypatch.delenv("XLA_FLAGS", raising=False)
    else:
        monkeypatch.setenv("XLA_FLAGS", before)
    with pytest.raises(ValueError, match="needs SBX"):
        sbx_backend.algorithm("sac", {}, threads)
    assert os.environ.get("XLA_FLAGS") == after


@pytest.mark.parametrize("algo", ["sac", "crossq"])
def test_a_short_sbx_run_learns_the_easy_task(algo: str, tmp_path: Path) -> None:
    """SBX's SAC and CrossQ cut J_lambda on the easy task as SB3's and sb3-contrib's do (test_a_short_run_learns_the_easy_task,
    the same budget and bar)."""
    pytest.importorskip("sbx")
    assert_learns(algo, tmp_path, "--backend", "sbx")
