"""The real loop's learned agent (docs/distillation.md, "On the real loop"): the residual map's history of commands sent,
the delay-compensated base told what was sent, the domain-randomized training env of ``train/distill_realistic.yml``,
and the shipped ``distilled-realistic`` model acting through ``make_agent``."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym
from wmr_baselines import make_agent
from wmr_gym.observation import OBS_DIM, Obs
from wmr_gym.sb3 import make_sb3_vec_env
from wmr_train import hyperparams
from wmr_train.action_map import ResidualAction, ResidualMap, VecResidualAction
from wmr_train.agent import shipped_model_available
from wmr_train.cloning import DEFAULT_RECIPE

RECIPE = DEFAULT_RECIPE.with_name("distill_realistic.yml")
BASE = {"base": "stsmc-predicted", "base_gains": {"latency": 2, "actuator_lag": 0.02}, "bound": [0.5, 10.0], "observe_base": True}
BOX = np.array([6.0, 40.0])  # the default env's action box (r * wheel limit, r * wheel limit / b)


def residuals(steps: int, seed: int) -> np.ndarray:
    """Residual actions (steps, 2), some beyond [-1, 1] (the map clips them)."""
    return np.random.default_rng(seed).uniform(-1.5, 1.5, (steps, 2)).astype(np.float32)


@pytest.mark.parametrize("history", [2, 3])
def test_the_history_is_the_envs_pending_commands_and_the_base_predicts_over_what_was_sent(history: int) -> None:
    """At latency 2 (the nominal scenario applies it), the env's pending commands (newest first) are the commands sent in
    the last 2 periods: the policy's history must hold them, then older ones; at the start, the start's last command
    (the applied (v, omega) observed). The predicted base's own record of the commands in flight must be them too, not
    its commands without the residual."""
    env = ResidualAction(gym.make(wmr_gym.ENV_ID, scenario="nominal", latency=2, actuator_lag=0.02), **BASE, history=history)
    policy_input, _ = env.reset(seed=5)
    assert policy_input.shape == (OBS_DIM + 2 * history + 2,)
    start = policy_input[[Obs.APPLIED_SPEED, Obs.APPLIED_TURN_RATE]]
    np.testing.assert_array_equal(policy_input[OBS_DIM:-2], np.tile(start, history))
    sent: list[np.ndarray] = []
    base = env.action_map.base
    for action in residuals(120, 1):
        command = policy_input[-2:].astype(np.float64) + BASE["bound"] * np.clip(action, -1.0, 1.0)  # from what the policy saw
        sent.insert(0, np.clip(command.astype(np.float32), -BOX, BOX))
        policy_input, *_ = env.step(action)
        pending = env.unwrapped._state
        np.testing.assert_array_equal(np.stack((pending.pending_v, pending.pending_omega), axis=1), np.array((sent + [start] * 2)[:2]))
        expected = (sent + [start] * history)[:history]
        np.testing.assert_allclose(policy_input[OBS_DIM:-2].reshape(history, 2), np.array(expected), rtol=1e-6)
        # the base's commands in flight after it acted: its new one first, then the two the env holds pending
        law, depth = base._law_dim, base._depth
        in_flight = np.stack((env._state[0, law + 1 : law + 3], env._state[0, law + depth + 1 : law + depth + 3]), axis=1)
        np.testing.assert_allclose(in_flight, np.array((sent + [start] * 2)[:2]), rtol=1e-6)
    assert np.abs(np.diff(np.array(sent), axis=0)).max() > 1.0  # the residual moved the commands


def test_with_a_zero_residual_the_history_map_is_its_base_exactly() -> None:
    kwargs = dict(wmr_gym.REALISTIC_STRESSORS)
    env = ResidualAction(gym.make(wmr_gym.ENV_ID, **kwargs), **{**BASE, "base_gains": {"latency": 1, "actuator_lag": 0.02}}, history=2)
    env.reset(seed=3)
    alone = gym.make(wmr_gym.ENV_ID, **kwargs)
    observation, _ = alone.reset(seed=3)
    agent, state = make_agent("stsmc-predicted", env=alone), None
    for _ in range(200):
        info = env.step(np.zeros(2, dtype=np.float32))[4]
        action, state = agent.predict(observation, state=state)
        observation, *_, expected = alone.step(action)
        np.testing.assert_array_equal(info["applied_action"], expected["applied_action"])


def test_the_single_and_the_vector_env_agree_across_episode_ends() -> None:
    """Robots reseeded i, with a time limit short enough that every robot restarts: the vector env's policy inputs are the
    single envs' (history reset at each start) at every step."""
    n, steps, limit = 3, 90, 40
    kwargs = {**wmr_gym.REALISTIC_STRESSORS, "max_episode_steps": limit}
    venv = VecResidualAction(make_sb3_vec_env(n, seed=70, **kwargs), **BASE, history=2)
    singles = [ResidualAction(wmr_gym.WMRSlipEnv(**kwargs), **BASE, history=2) for _ in range(n)]
    vector_inputs = venv.reset()
    single_inputs = np.stack([single.reset(seed=70 + i)[0] for i, single in enumerate(singles)])
    actions = residuals(steps * n, 2).reshape(steps, n, 2)
    restarts = 0
    for t in range(steps):
        np.testing.assert_allclose(vector_inputs, single_inputs, rtol=1e-6, atol=1e-9)
        vector_inputs, _, done, _ = venv.step(actions[t])
        rows = []
        for i, single in enumerate(singles):
            row, _, terminated, truncated, _ = single.step(actions[t, i])
            assert bool(terminated or truncated) == bool(done[i])
            rows.append(single.reset()[0] if done[i] else row)
        single_inputs = np.stack(rows)
        restarts += int(done.sum())
    assert restarts >= n


def test_the_randomized_training_env_draws_each_level_within_its_range_and_beyond_the_nominal_one() -> None:
    """The recipe's env arguments are above WMRSlipRealistic-v0's (assumption 35); its random scenario draws each episode's
    levels in [0, argument]: over 400 robots every draw lies there, and the draws reach beyond the nominal maxima."""
    params = hyperparams.load(RECIPE)
    levels = {key: params.env_kwargs[key] for key in wmr_gym.REALISTIC_STRESSORS}
    assert all(levels[key] > nominal for key, nominal in wmr_gym.REALISTIC_STRESSORS.items())
    env = wmr_gym.WMRSlipVectorEnv(num_envs=400, **levels)
    env.reset(seed=11)
    drawn = env._stressors
    assert set(drawn.latency.tolist()) == set(range(levels["latency"] + 1))
    for name in ("position_noise", "heading_noise", "velocity_noise"):
        values = getattr(drawn, name)
        assert values.min() >= 0.0 and values.max() <= levels[name] and values.max() > wmr_gym.REALISTIC_STRESSORS[name]
    mismatch = np.concatenate((drawn.r_scale, drawn.b_scale)) - 1.0
    assert np.abs(mismatch).max() <= levels["model_mismatch"] and np.abs(mismatch).max() > wmr_gym.REALISTIC_STRESSORS["model_mismatch"]
    tau = -env.config.dt / np.log(drawn.lag_decay[drawn.lag_decay > 0])  # a = exp(-dt / tau)
    assert tau.max() <= levels["actuator_lag"] + 1e-12 and tau.max() > wmr_gym.REALISTIC_STRESSORS["actuator_lag"]


def test_a_bad_history_is_refused_naming_it() -> None:
    for history in (-1, 1.5, True, 101):
        with pytest.raises(ValueError, match="history"):
            ResidualMap("stsmc", [0.5, 10.0], history=history)


@pytest.mark.skipif(not shipped_model_available("distilled-realistic"), reason="the shipped model is not present")
def test_the_shipped_model_loads_and_acts_through_make_agent_with_sb3s_predict() -> None:
    env = gym.make(wmr_gym.REALISTIC_ENV_ID)
    agent = make_agent("distilled-realistic", env=env)
    assert agent.card["distillation"]["expert"] == "stsmc-predicted-realistic-tuned" and agent.card["seed"] in range(5)
    batch = np.stack([gym.make(wmr_gym.REALISTIC_ENV_ID).reset(seed=100 + i)[0] for i in range(4)])
    actions, state = agent.predict(batch, state=None, episode_start=np.ones(4, dtype=bool), deterministic=True)
    assert actions.shape == (4, 2) and actions.dtype == np.float32 and np.isfinite(actions).all()
    observation, _ = env.reset(seed=9)
    state, errors = None, []
    for step in range(300):
        action, state = agent.predict(observation, state=state, episode_start=np.array([step == 0]))
        assert action.shape == (2,)
        observation, _, terminated, truncated, info = env.step(action)
        errors.append(np.hypot(*info["position_error"]))
        assert not (terminated or truncated)
    assert np.mean(errors[-100:]) < 0.05  # it tracks: centimetres, not the metres of a diverged robot


def test_the_noise_free_observation_is_the_observation_of_the_same_robots_without_noise() -> None:
    """The teacher's privileged view (assumption 37): robots without measurement noise draw the same episodes (the
    noise's levels are drawn whatever they are) and, given the same commands, move the same; their observation is the
    noisy env's noise-free one, exactly, across SameStep autoresets; with noise the two differ."""
    quiet = {name: 0.0 for name in ("position_noise", "heading_noise", "velocity_noise")}
    kwargs = {**wmr_gym.REALISTIC_STRESSORS, "max_episode_steps": 30, "autoreset_mode": "SameStep"}
    noisy, clean = wmr_gym.WMRSlipVectorEnv(num_envs=5, **kwargs), wmr_gym.WMRSlipVectorEnv(num_envs=5, **{**kwargs, **quiet})
    observed, _ = noisy.reset(seed=21)
    expected, _ = clean.reset(seed=21)
    commands = np.random.default_rng(4).uniform(-3.0, 3.0, (70, 5, 2))
    for command in commands:
        np.testing.assert_array_equal(noisy.noise_free_observation(), expected)
        assert np.abs(observed - expected).max() > 1e-3
        observed, *_ = noisy.step(command)
        expected, *_ = clean.step(command)


def test_the_teachers_view_tells_it_the_commands_sent() -> None:
    """``expert_view`` of a training env whose residual map records the commands sent: ``sent()`` is what the env holds
    pending (newest first), and ``observation()`` the noise-free observation."""
    from wmr_train.cloning import expert_view

    kwargs = {**wmr_gym.REALISTIC_STRESSORS, "scenario": "nominal"}
    venv = VecResidualAction(make_sb3_vec_env(3, seed=8, **kwargs), **BASE, history=1)
    view = expert_view(venv, "noise-free")
    venv.reset()
    for action in residuals(20, 3).reshape(10, 2, 2)[:, :1].repeat(3, axis=1):
        venv.step(action)
        inner = venv.venv.venv.vector_env
        np.testing.assert_array_equal(view.sent(), np.stack((inner._state.pending_v[0], inner._state.pending_omega[0]), axis=1))
        np.testing.assert_array_equal(view.observation(), inner.noise_free_observation())
    assert expert_view(venv).observation is None and expert_view(venv).sent is not None


def test_what_the_real_loop_section_says_holds_in_the_committed_files() -> None:
    """docs/distillation.md, "On the real loop": on both committed runs the five training seeds (0..4) are one agent, no
    classical law dominates it nor any of its seeds, and of the other agents only its expert does."""
    from wmr_bench import published

    for name, seeds in (("held-out", range(100000, 100100)), ("fresh", range(200000, 200100))):
        run = published.read_results(published.RESULTS / published.REAL_LOOP_LEARNED / name / "results.json")
        assert run["settings"]["seeds"] == list(seeds)
        entries = {entry["agent"]: entry for entry in run["ranking"]["random"]}
        learned = entries[published.REAL_LOOP_LEARNED_AGENT]
        laws = [agent for agent in entries if published.classical_law(agent)]
        assert len(laws) == 39 and len(entries) == 59
        runs = run["per_seed"]["random"][published.REAL_LOOP_LEARNED_AGENT]
        assert [seed["training_seed"] for seed in runs] == [0, 1, 2, 3, 4]
        for entry in (learned, *runs):
            assert not any(published.dominates(entries[law], entry) for law in laws)
            assert entry["iae_mean"] < min(entries[law]["iae_mean"] for law in laws)
        dominating = [agent for agent in entries if published.dominates(entries[agent], learned)]
        assert dominating == ["stsmc-predicted-realistic-tuned"]
