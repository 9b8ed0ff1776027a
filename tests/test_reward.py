"""wmr_gym.reward: the effort shapes against hand-computed values, their gradients, bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from wmr_gym.reward import RewardWeights
from wmr_train.card import fingerprint


def test_each_effort_shape_against_its_formula() -> None:
    # e = (0.1, -0.2), v' = 3, omega = 4: P = 25
    tracking = 1.0 - math.tanh(0.3 / 0.5)
    cases = {
        "tanh": 1.0 - math.tanh(25.0 / 100.0),
        "linear": 1.0 - 25.0 / 100.0,
        "log": 1.0 - math.log(26.0) / math.log(101.0),
    }
    for shape, effort in cases.items():
        weights = RewardWeights(effort_weight=0.5, effort_scale=100.0, effort_shape=shape)
        assert weights(0.1, -0.2, 3.0, 4.0) == pytest.approx(tracking + 0.5 * effort, rel=1e-12), shape
        batch = weights(np.array([0.1, 0.0]), np.array([-0.2, 0.0]), np.array([3.0, 0.0]), np.array([4.0, 0.0]))
        assert batch[0] == pytest.approx(tracking + 0.5 * effort, rel=1e-12) and batch[1] == pytest.approx(1.5), shape


def test_linear_and_log_shapes_reach_zero_at_the_scale_and_stay_non_negative() -> None:
    for shape in ("linear", "log"):
        weights = RewardWeights(error_scale=0.5, effort_weight=1.0, effort_scale=300.0, effort_shape=shape)
        at_scale = weights(0.0, 0.0, math.sqrt(300.0), 0.0)
        beyond = weights(0.0, 0.0, 1000.0, 40.0)
        assert at_scale == pytest.approx(1.0, abs=1e-12) and beyond == pytest.approx(1.0, abs=1e-12), shape
        assert weights(100.0, 100.0, 1000.0, 40.0) >= 0.0


def test_new_shapes_give_effort_a_gradient_where_agents_live() -> None:
    """Between P = 20 and P = 300 (FSMC to the shipped PPO) the default tanh term is flat, the new ones are not."""
    def effort_drop(shape: str, scale: float) -> float:
        weights = RewardWeights(effort_weight=1.0, effort_scale=scale, effort_shape=shape)
        return weights(0.0, 0.0, 0.0, math.sqrt(20.0)) - weights(0.0, 0.0, 0.0, math.sqrt(300.0))

    assert effort_drop("tanh", 10.0) == pytest.approx(1.0 - math.tanh(2.0), abs=1e-6)  # 0.036: spent below P = 20
    assert effort_drop("linear", 500.0) == pytest.approx(280.0 / 500.0)
    assert effort_drop("log", 1e4) == pytest.approx((math.log(301.0) - math.log(21.0)) / math.log(10001.0))


def test_a_zero_effort_weight_turns_the_effort_term_off_and_a_negative_one_is_refused() -> None:
    assert RewardWeights(effort_weight=0.0)(0.1, 0.2, 50.0, 3.0) == pytest.approx(1.0 - math.tanh(0.6))
    with pytest.raises(ValueError, match="^reward effort_weight must be"):
        RewardWeights(effort_weight=-0.1)
    for name in ("error_scale", "effort_scale"):
        with pytest.raises(ValueError, match=f"^reward {name} must be"):
            RewardWeights(**{name: 0.0})


def test_bad_shape_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="effort_shape"):
        RewardWeights(effort_shape="quadratic")


def test_default_shape_keeps_old_fingerprints_and_others_change_them() -> None:
    default = fingerprint({})
    assert fingerprint({"reward": {"effort_shape": "tanh"}}) == default
    assert fingerprint({"reward": {"effort_shape": "linear"}}) != default
    assert fingerprint({}, {"kind": "residual", "base": "stsmc", "base_gains": {}, "bound": [0.1, 1.0]}) != default


# --- the objective reward: return = -J_lambda ------------------------------------------------------

class _Straight:
    """Drives straight ahead at 2 m/s whatever it sees: leaves any curved reference (diverges)."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.tile([2.0, 0.0], (len(observation), 1)).astype(np.float32), state


def _episode(env_kwargs: dict, agent_name: str, seed: int) -> tuple[float, dict, np.ndarray]:
    """One episode of ``agent_name`` (or the straight driver, ``"straight"``) in WMRSlip-v0: its summed reward, its
    benchmark metrics (eq. 42, from the info the env reports) and the error rows e(0..K)."""
    import gymnasium as gym

    import wmr_gym  # noqa: F401
    from wmr_baselines import make_agent
    from wmr_gym.metrics import EpisodeTrace, episode_metrics

    env = gym.make("WMRSlip-v0", **env_kwargs)
    agent = _Straight() if agent_name == "straight" else make_agent(agent_name, env=env)
    observation, info = env.reset(seed=seed)
    rows, state, total, start, done = [info], None, 0.0, np.array([True]), False
    while not done:
        action, state = agent.predict(observation[None], state=state, episode_start=start)
        observation, reward, terminated, truncated, info = env.step(action[0])
        total, start, done = total + float(reward), np.array([False]), terminated or truncated
        rows.append(info)
    error = np.array([row["position_error"] for row in rows])
    trace = EpisodeTrace(error, np.array([row["applied_action"] for row in rows]), np.array([row["wheel_speeds"] for row in rows]),
                         env.unwrapped.config.dt, env.spec.max_episode_steps, bool(terminated))  # fmt: skip
    return total, episode_metrics(trace), error


@pytest.mark.parametrize("lam", [1e-5, 1e-2])
def test_the_objective_returns_minus_the_ranked_objective(lam: float) -> None:
    """Sum of rewards x e_u dt = IAE + lambda t_f P_avg, the ranking's J_lambda (wmr_bench.bound.objective), up to the
    trapezoid's end correction (|e(0)| - |e(K)|) dt / 2, on a random-scenario episode of FSMC."""
    from wmr_gym.reward import OBJECTIVE_UNIT

    total, metrics, error = _episode({"reward": {"objective_lambda": lam}}, "fsmc", seed=3)
    dt, steps = 0.01, metrics["steps"]
    j = metrics["iae"] + lam * steps * dt * metrics["p_avg"]
    ends = (np.abs(error[0]).sum() - np.abs(error[-1]).sum()) * dt / 2
    assert not metrics["diverged"] and steps == 1000
    assert -total * OBJECTIVE_UNIT * dt == pytest.approx(j - ends, rel=1e-9)


def test_a_diverged_episode_is_charged_its_horizon_at_the_final_error() -> None:
    """An agent that drives away terminates early; its return is still -J_lambda (IAE
    held to the horizon), so diverging costs at least the bound for every period it skips."""
    from wmr_gym.reward import OBJECTIVE_UNIT

    kwargs = {"reward": {"objective_lambda": 1e-5}, "max_position_error": 1.0}
    total, metrics, error = _episode(kwargs, "straight", seed=5)
    dt, steps = 0.01, metrics["steps"]
    assert metrics["diverged"] and steps < 500
    j = metrics["iae"] + 1e-5 * steps * dt * metrics["p_avg"]
    ends = (np.abs(error[0]).sum() - np.abs(error[-1]).sum()) * dt / 2
    assert -total * OBJECTIVE_UNIT * dt == pytest.approx(j - ends, rel=1e-9)
    assert -total * OBJECTIVE_UNIT > (1000 - steps) * 1.0  # each skipped period costs more than the error bound


def test_the_objective_reward_is_the_same_in_the_vector_env_and_keeps_fingerprints_apart() -> None:
    from wmr_gym.vector_env import WMRSlipVectorEnv

    kwargs = {"reward": {"objective_lambda": 1e-5}, "max_position_error": 1.0}
    single = [_episode(kwargs, agent, seed=seed)[0] for agent, seed in (("straight", 5), ("fsmc", 6))]
    venv = WMRSlipVectorEnv(2, **kwargs)
    from wmr_baselines import make_agent

    fsmc = make_agent("fsmc", env=venv)

    class Both:  # robot 0 drives away, robot 1 tracks
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            tracked, state = fsmc.predict(observation, state=state, episode_start=episode_start)
            return np.vstack([[2.0, 0.0], tracked[1:]]).astype(np.float32), state

    agent = Both()
    observation, _ = venv.reset(seed=[5, 6])
    totals, done, state, start = np.zeros(2), np.zeros(2, dtype=bool), None, np.ones(2, dtype=bool)
    while not done.all():
        action, state = agent.predict(observation, state=state, episode_start=start)
        observation, reward, terminated, truncated, _ = venv.step(action)
        totals += np.where(done, 0.0, reward)
        done, start = done | terminated | truncated, terminated | truncated
    np.testing.assert_allclose(totals, single, rtol=1e-9)  # the scalar and the array math round differently
    assert fingerprint({"reward": {"objective_lambda": 1e-5}}) != fingerprint({})
    assert fingerprint({"reward": {"objective_lambda": 1e-5}}) != fingerprint({"reward": {"objective_lambda": 1e-4}})
    assert fingerprint({"reward": {"objective_lambda": None}}) == fingerprint({})


@pytest.mark.parametrize("lam", [0.0, -1e-5, float("nan"), 1e4])
def test_a_bad_objective_lambda_is_refused_by_name(lam: float) -> None:
    with pytest.raises(ValueError, match="^reward objective_lambda must be a positive finite number"):
        RewardWeights(objective_lambda=lam)


def test_the_objective_in_log_error_is_s_asinh_of_each_error_and_its_evaluation_is_the_ranked_objective() -> None:
    """objective_error_scale s: each |e_i| of the objective reward becomes s asinh(|e_i| / s), the divergence charge
    alike, on the env's rewards of an FSMC episode (from its reported errors and applied commands); wmr train evaluates
    such a run on the plain objective reward, whose return is minus J_lambda."""
    from wmr_gym.reward import OBJECTIVE_UNIT
    from wmr_train.cli import evaluation_env

    s, lam = 0.005, 1e-5
    weights = RewardWeights(objective_lambda=lam, objective_error_scale=s)
    assert weights(0.3, -0.002, 0.0, 0.0) == pytest.approx(-s * (math.asinh(60.0) + math.asinh(0.4)) / OBJECTIVE_UNIT, rel=1e-12)
    assert weights(1e-4, 0.0, 2.0, 3.0) == pytest.approx(-(1e-4 * (1 - 0.02**2 / 6) + lam * 13.0) / OBJECTIVE_UNIT, rel=1e-8)  # series
    assert weights.divergence_charge(12.0, 0.0, 400) == pytest.approx(-s * math.asinh(2400.0) * 600 / OBJECTIVE_UNIT, rel=1e-12)
    shaped, metrics, error = _episode({"reward": {"objective_lambda": lam, "objective_error_scale": s}}, "fsmc", seed=3)
    plain, _, _ = _episode({"reward": {"objective_lambda": lam}}, "fsmc", seed=3)
    logged = -(s * np.arcsinh(np.abs(error[1:]) / s).sum() + lam * metrics["steps"] * metrics["p_avg"]) / OBJECTIVE_UNIT
    assert shaped == pytest.approx(logged, rel=1e-6) and shaped > plain  # below |e| everywhere: a smaller cost
    reward = {"objective_lambda": lam, "objective_horizon": 500, "objective_error_scale": s}
    training = {"dt": 0.02, "max_episode_steps": 500, "reward": reward}
    assert evaluation_env(training, 0.01)["reward"] == {"objective_lambda": lam, "objective_horizon": 1000}
    assert evaluation_env(training, None)["reward"] == {"objective_lambda": lam, "objective_horizon": 500}
    assert fingerprint(training) != fingerprint({**training, "reward": evaluation_env(training, None)["reward"]})
    with pytest.raises(ValueError, match="objective_error_scale needs an objective_lambda"):
        RewardWeights(objective_error_scale=s)
    with pytest.raises(ValueError, match="^reward objective_error_scale must be a positive finite number"):
        RewardWeights(objective_lambda=lam, objective_error_scale=0.0)


def test_the_log_error_field_at_its_default_keeps_every_fingerprint() -> None:
    """objective_error_scale was added after models were shipped: at None it is not hashed, so their cards still load."""
    for kwargs in ({}, {"reward": {"objective_lambda": 1e-5, "objective_horizon": 500}, "dt": 0.02, "max_episode_steps": 500}):
        reward = {**kwargs.get("reward", {}), "objective_error_scale": None}
        assert fingerprint({**kwargs, "reward": reward}) == fingerprint(kwargs)
    card = json.loads(Path("train/models/tqc/card.json").read_text())
    assert fingerprint(card["env_kwargs"]) == card["fingerprint"]
