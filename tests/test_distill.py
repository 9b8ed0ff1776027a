"""train/cloning.py and train/bc_ppo.py: behaviour cloning and DAgger of an expert, the value targets,
starting PPO from a distilled model (--init-from), and `wmr distill` end to end."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.vec_env import VecNormalize

import wmr_gym
from wmr_baselines import make_agent
from wmr_cli.distill import main as distill_main
from wmr_gym.observation import Obs
from wmr_train import hyperparams
from wmr_train.action_map import action_map_of
from wmr_train.bc_ppo import BCPPO
from wmr_train.card import ModelFileError
from wmr_train.cli import main as train_main
from wmr_train.cli import make_env
from wmr_train.cloning import (
    DistillSettings,
    Rollout,
    action_loss,
    collect,
    consecutive_pairs,
    discounted_returns,
    distill,
    mean_action,
    rescale_inverse,
)
from wmr_train.model_store import CARD, CARD_DIGEST, digest_line, read_model

CONF = Path(__file__).resolve().parent.parent / "train" / "distill.yml"
MPC_CONF = CONF.with_name("distill_mpc.yml")
RESIDUAL_CONF = CONF.with_name("distill_residual.yml")
SCALE = np.array([6.0, 40.0])
EXPERT = "fbtc-tuned"
"""A stateless, smooth expert: the test's claim is about the student's fit, not the expert's quality."""
HELD_OUT_MEDIAN = 0.04
"""The stated error: median absolute difference of the student's and the expert's actions on held-out
observations, in the policy's [-1, 1] map (0.24 m/s, 1.6 rad/s) after this small budget (0.028 here)."""


def build(n_envs: int, seed: int = 0) -> BCPPO:
    params = hyperparams.load(CONF)
    env = VecNormalize(make_env("native", n_envs, seed, params), **params.normalize_kwargs)
    return BCPPO(env=env, seed=seed, device="cpu", **params.algorithm_kwargs)


class ConstantExpert:
    """A toy expert commanding (v, omega) = (0.3 m/s, 0 rad/s) whatever it sees, and counting its calls."""

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.seen.append(np.array(observation))
        return np.tile(np.array([0.3, 0.0], dtype=np.float32), (len(observation), 1)), None


@pytest.fixture(scope="module")
def distilled() -> tuple[BCPPO, dict]:
    th.manual_seed(0)
    model = build(16)
    settings = DistillSettings(seed=0, n_envs=16, bc_steps=300, dagger_rounds=1, dagger_steps=100, epochs=20, value_epochs=2)
    record = distill(model, make_agent(EXPERT), rescale_inverse(SCALE), settings)
    return model, record


def test_distilled_policy_reproduces_the_expert_on_held_out_observations(distilled) -> None:
    model, record = distilled
    venv = model.get_vec_normalize_env()
    venv.training = False
    held_out = collect(venv, make_agent(EXPERT), rescale_inverse(SCALE), 200, seed=99_000)  # robots no round was seeded with
    observations = held_out.observations.reshape(-1, 16)
    with th.no_grad():
        student = mean_action(model.policy, th.as_tensor(venv.normalize_obs(observations.astype(np.float64)), dtype=th.float32))
    error = np.abs(np.clip(student.numpy(), -1, 1) - held_out.targets.reshape(-1, 2))
    assert np.median(error) < HELD_OUT_MEDIAN
    untrained = build(8)
    with th.no_grad():
        before = mean_action(untrained.policy, th.as_tensor(venv.normalize_obs(observations.astype(np.float64)), dtype=th.float32))
    assert np.median(np.abs(np.clip(before.numpy(), -1, 1) - held_out.targets.reshape(-1, 2))) > 4 * np.median(error)
    assert record["dataset_pairs"] == 16 * (300 + 100) and [r["driver"] for r in record["rounds"]] == ["expert", "student"]


def test_dagger_relabels_the_states_the_student_visits() -> None:
    """The student drives: the applied speed in the stored observations is the student's command
    (2.4 m/s), never the toy expert's (0.3 m/s), and every stored observation is one the expert was asked about."""
    model = build(4)
    venv = model.get_vec_normalize_env()
    expert = ConstantExpert()
    rollout = collect(venv, expert, rescale_inverse(SCALE), 50, seed=5, actor=lambda obs: np.tile([0.4, 0.0], (len(obs), 1)))
    assert np.allclose(rollout.targets, [0.3 / 6.0, 0.0])
    assert np.allclose(rollout.observations[1:, :, Obs.APPLIED_SPEED], 2.4, atol=1e-4)
    assert np.array_equal(np.stack(expert.seen).astype(np.float32), rollout.observations)
    replay = make_env("native", 4, 5, hyperparams.load(CONF))
    replay.seed(5)
    first = replay.reset()
    assert np.allclose(first, rollout.observations[0], atol=1e-6)
    second, *_ = replay.step(np.tile([0.4, 0.0], (4, 1)).astype(np.float32))
    assert np.allclose(second, rollout.observations[1], atol=1e-6)


def test_a_dagger_mixture_drives_each_robot_step_by_the_expert_with_probability_beta() -> None:
    """beta 1: the student's rollout is the expert's own (the same states); beta 0.5: about half of the robot-steps take
    the expert's 0.3 m/s, the others the student's 2.4 m/s (read back from the applied speed)."""
    student = lambda obs: np.tile([0.4, 0.0], (len(obs), 1))  # noqa: E731
    by_expert = collect(build(4).get_vec_normalize_env(), ConstantExpert(), rescale_inverse(SCALE), 30, seed=5)
    mixed_fully = collect(build(4).get_vec_normalize_env(), ConstantExpert(), rescale_inverse(SCALE), 30, seed=5, actor=student, beta=1.0)
    np.testing.assert_array_equal(mixed_fully.observations, by_expert.observations)
    half = collect(build(16).get_vec_normalize_env(), ConstantExpert(), rescale_inverse(SCALE), 60, seed=5, actor=student, beta=0.5)
    applied = half.observations[1:, :, Obs.APPLIED_SPEED]
    expert_steps = np.isclose(applied, 0.3, atol=1e-4)
    assert (expert_steps | np.isclose(applied, 2.4, atol=1e-4)).all()
    assert 0.4 < expert_steps.mean() < 0.6
    with pytest.raises(ValueError, match="dagger_beta"):
        DistillSettings(dagger_beta=1.5)


def test_value_targets_are_discounted_returns_with_incomplete_tails_left_out() -> None:
    rewards = np.ones((400, 2))
    dones = np.zeros((400, 2), dtype=bool)
    truncated = np.zeros((400, 2), dtype=bool)
    dones[99, 0] = truncated[99, 0] = True  # robot 0: a time-limit end at step 99
    dones[199, 1] = True  # robot 1: a termination at step 199
    returns, valid = discounted_returns(Rollout(np.zeros((400, 2, 16)), np.zeros((400, 2, 2)), rewards, dones, truncated), 0.98)
    assert returns[199, 1] == 1.0 and np.isclose(returns[198, 1], 1.98) and np.isclose(returns[0, 1], (1 - 0.98**200) / 0.02)
    # 250 = 5 / (1 - 0.98) steps of tail needed: robot 0's first episode and the last 250 steps have too few
    assert not valid[:100, 0].any() and valid[100:150, 0].all() and not valid[150:, 0].any()
    assert valid[:200, 1].all() and not valid[200:, 1].any()


def test_the_action_loss_prices_the_change_of_action_apart_from_its_offset() -> None:
    expert = th.tensor([[[0.1, 0.2], [0.12, 0.1]]])
    weights = th.tensor([10.0, 1.0])
    offset = expert + th.tensor([0.01, 0.0])  # the same change, every action 0.01 off in v
    assert th.isclose(action_loss(offset, expert, weights, 100.0), th.tensor(10.0 * 0.01**2 / 2))
    jitter = expert + th.tensor([[[0.01, 0.0], [-0.01, 0.0]]])  # the same error size, but the change is 0.02 off
    assert th.isclose(action_loss(jitter, expert, weights, 100.0), th.tensor(10.0 * 0.01**2 / 2 + 100.0 * 0.02**2))
    turning = expert + th.tensor([[[0.0, 0.01], [0.0, -0.01]]])  # a switching turn rate: its change is not priced
    assert th.isclose(action_loss(turning, expert, weights, 100.0), th.tensor(0.01**2 / 2))
    dones = np.zeros((3, 2), dtype=bool)
    dones[0, 1] = True  # robot 1's episode ends at step 0: (0, 1) is no pair of robot 1
    observations = np.arange(3 * 2 * 16, dtype=np.float32).reshape(3, 2, 16)
    pairs, _ = consecutive_pairs(Rollout(observations, np.zeros((3, 2, 2)), np.zeros((3, 2)), dones, dones))
    assert pairs.shape == (3, 2, 16) and not any(np.array_equal(p, observations[:2, 1]) for p in pairs)


def test_init_from_loads_weights_and_statistics_and_refuses_other_layouts(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert distill_main(["--expert", EXPERT, "--out", str(out), "--n-envs", "4", "--bc-steps", "300", "--dagger-rounds", "1",
                         "--dagger-steps", "50", "--epochs", "2", "--total-steps", "0"]) == 0  # fmt: skip
    stored = read_model(out / "distilled")
    assert stored.card["distillation"]["expert"] == EXPERT and stored.card["distillation"]["dataset_pairs"] == 4 * 350
    from wmr_train.cloning import init_from

    model = build(4)
    record = init_from(model, out / "distilled", {"kind": "rescale", "scale": [6.0, 40.0]})
    loaded, saved = model.policy.state_dict(), stored.tensors("policy.pt")
    assert all(th.equal(loaded[k], saved[k]) for k in saved if k != "log_std")
    assert th.all(loaded["log_std"] == -4.5) and record["distillation"]["expert"] == EXPERT
    assert np.array_equal(model.get_vec_normalize_env().obs_rms.mean, stored.normalization().obs_mean)
    with pytest.raises(ModelFileError, match="action map"):
        init_from(build(4), out / "distilled", {"kind": "rescale", "scale": [3.0, 10.0]})
    for field, value, message in (("observation_layout", ["ERROR_X"], "observation layout"),
                                  ("action_map", {"kind": "rescale", "scale": [3.0, 10.0]}, "action map")):  # fmt: skip
        other = tmp_path / field
        shutil.copytree(out / "distilled", other)
        card = json.loads((other / CARD).read_text())
        (other / CARD).write_text(json.dumps({**card, field: value}))
        (other / CARD_DIGEST).write_text(digest_line(other / CARD))  # sealed again: the refusal is the field's, not the digest's
        code = train_main(["--conf-file", str(CONF), "--algo", "bc-ppo", "--init-from", str(other), "--out", str(tmp_path / "x"),
                           "--total-steps", "512", "--eval-freq", "0", "--no-progress-bar"])  # fmt: skip
        assert code == 2
        with pytest.raises(ModelFileError, match=message):
            init_from(build(4), other, {"kind": "rescale", "scale": [6.0, 40.0]})
    assert train_main(["--conf-file", str(CONF), "--algo", "bc-ppo", "--out", str(tmp_path / "y"), "--total-steps", "512",
                       "--eval-freq", "0", "--no-progress-bar"]) == 2  # bc-ppo without a model to anchor to  # fmt: skip


def test_wmr_distill_end_to_end_writes_an_agent_that_acts_finite_on_every_scenario(tmp_path: Path) -> None:
    out = tmp_path / "run"
    fast = ["--expert", EXPERT, "--out", str(out), "--n-envs", "4", "--bc-steps", "300", "--dagger-rounds", "1", "--dagger-steps",
            "50", "--epochs", "2", "--eval-freq", "4096", "--eval-episodes", "2", "--no-progress-bar"]  # fmt: skip
    assert distill_main([*fast, "--total-steps", "4096"]) == 0
    card = read_model(out / "ppo").card
    assert card["algorithm"] == "BCPPO" and card["init_from"]["distillation"]["expert"] == EXPERT and card["seed"] == 0
    start, end = (read_model(out / name).normalization() for name in ("distilled", "last_model"))
    assert np.array_equal(start.obs_mean, end.obs_mean) and start.obs_count == end.obs_count  # fixed while fine-tuning
    assert distill_main([*fast, "--total-steps", "8192"]) == 0  # the same command continues the run
    card = read_model(out / "last_model").card
    assert card["num_timesteps"] == 8192 and [s["from_step"] for s in card["segments"]] == [0, 4096]
    agent = make_agent("ppo", model_path=out / "ppo")
    for scenario in wmr_gym.SCENARIOS:
        env = wmr_gym.WMRSlipEnv(scenario=scenario)
        observation, _ = env.reset(seed=1)
        for _ in range(50):
            action, _ = agent.predict(observation)
            assert np.isfinite(action).all()
            observation, *_ = env.step(action)
    assert distill_main([*fast, "--expert", "fsmc-tuned", "--total-steps", "0"]) == 2  # another expert into the same run


def test_through_the_acceleration_map_the_targets_are_the_v_rate_that_gives_the_experts_command() -> None:
    """The expert (0.3 m/s whatever it sees) drives robots whose policy commands v' (train/distill_mpc.yml, max 100 m/s^2):
    each target is clip((0.3 - applied v) / dt / 100, -1, 1), and driven by its targets every robot reaches 0.3 m/s; the
    expert is handed the 16 observations, not the policy's input with the error features."""
    params = hyperparams.load(MPC_CONF)
    venv = VecNormalize(make_env("native", 4, 7, params), **params.normalize_kwargs)
    mapping = action_map_of(venv)
    expert = ConstantExpert()
    rollout = collect(venv, expert, mapping.action_of, 40, seed=7)
    applied = rollout.observations[..., Obs.APPLIED_SPEED]
    np.testing.assert_allclose(rollout.targets[..., 0], np.clip((0.3 - applied) / 0.01 / 100.0, -1, 1), atol=1e-5)
    assert rollout.observations.shape[-1] == 16 + 6 and {seen.shape[-1] for seen in expert.seen} == {16}
    np.testing.assert_allclose(rollout.targets[..., 1], 0.0, atol=1e-7)
    assert np.abs(applied[-1] - 0.3).max() < 1e-5 and np.abs(applied[0] - 0.3).max() > 0.3  # reached from a start far from it


def test_through_a_residual_the_targets_are_the_experts_command_less_the_bases_over_the_bound() -> None:
    """The expert (0.3 m/s, 0 rad/s whatever it sees) drives robots whose policy adds a residual to tuned STSMC's command
    (train/distill_residual.yml, bound 0.5 m/s, 10 rad/s): each target is clip((expert - STSMC) / bound, -1, 1), STSMC's
    command computed apart on the same observations, its super-twisting state carried along the expert's path; the
    expert is handed the 16 observations."""
    params = hyperparams.load(RESIDUAL_CONF)
    venv = VecNormalize(make_env("native", 4, 7, params), **params.normalize_kwargs)
    mapping = action_map_of(venv)
    expert = ConstantExpert()
    rollout = collect(venv, expert, mapping.action_of, 40, seed=7)
    base_agent, state, starts, base = make_agent("stsmc-tuned"), None, np.ones(4, dtype=bool), []
    for observation, done in zip(rollout.observations.astype(np.float64), rollout.dones, strict=True):
        command, state = base_agent.predict(observation[:, :16], state=state, episode_start=starts)
        base.append(command)
        starts = done
    expected = np.clip(([0.3, 0.0] - np.array(base)) / [0.5, 10.0], -1.0, 1.0)
    np.testing.assert_allclose(rollout.targets, expected, atol=1e-4)  # STSMC recomputed from the stored float32 inputs
    assert {seen.shape[-1] for seen in expert.seen} == {16}
    assert (np.abs(expected) < 1.0).any() and (np.abs(expected) == 1.0).any()  # commands within the residual's reach and beyond


@pytest.mark.parametrize("conf, action_map", [
    (MPC_CONF, {"kind": "acceleration", "max_acceleration": 100.0, "max_turn_rate": 40.0, "error_scale": 0.002}),
    (RESIDUAL_CONF, {"kind": "residual", "base": "stsmc-tuned", "base_gains": {}, "bound": [0.5, 10.0], "observe_base": True}),
], ids=["acceleration", "residual"])  # fmt: skip
def test_wmr_distill_through_another_action_map_targets_the_experts_command(tmp_path: Path, conf: Path, action_map: dict) -> None:
    """train/distill_mpc.yml (the policy commands v', eq. 12) and train/distill_residual.yml (a residual over tuned STSMC), here
    with a fast expert and its gains."""
    out = tmp_path / "run"
    argv = ["--expert", "fbtc", "--expert-gains", '{"m_x": 2.0}', "--conf-file", str(conf), "--out", str(out),
            "--n-envs", "4", "--bc-steps", "300", "--dagger-rounds", "1", "--dagger-steps", "50", "--epochs", "2",
            "--total-steps", "0"]  # fmt: skip
    assert distill_main(argv) == 0
    stored = read_model(out / "ppo")
    assert stored.card["action_map"] == action_map
    assert stored.card["distillation"]["expert_gains"] == {"m_x": 2.0}
    agent = make_agent("ppo", model_path=out / "ppo")
    env = wmr_gym.WMRSlipEnv(scenario="random")
    observation, _ = env.reset(seed=99_000)
    for _ in range(50):
        action, _ = agent.predict(observation)
        assert np.isfinite(action).all()
        observation, *_ = env.step(action)
    assert distill_main([*argv[:2], "--expert-gains", '{"m_x": 3.0}', *argv[4:]]) == 2  # other gains into the same run
    assert distill_main(["--expert", "stsmc", "--expert-gains", '{"no_such_gain": 1}', "--out", str(tmp_path / "x"),
                         "--total-steps", "0"]) == 2  # fmt: skip


def test_wmr_distills_default_recipe_is_the_installed_packages_own_file():
    import wmr_train
    from wmr_cli.distill import parser

    default = parser().get_default("conf_file")
    assert default.is_file() and default.parent == Path(wmr_train.__file__).parent
