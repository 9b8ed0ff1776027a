"""The MPC on a real loop (wmr_baselines.real_loop): its parts against the plain agents they extend and the env itself."""

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("casadi")

import wmr_gym  # noqa: F401  (registers the env ids)
from wmr_baselines import OPT_IN, REAL_LOOP, make_agent
from wmr_baselines.real_loop import RealLoopMPC, lagged_problem
from wmr_gym import Obs
from wmr_gym.vector_env import WMRSlipVectorEnv


def rollout(agent, env, steps: int, seed: int) -> tuple[np.ndarray, float]:
    """(the actions (steps, n, 2), the mean IAE over the robots) of ``agent`` driving ``env`` from ``seed``."""
    obs, _ = env.reset(seed=seed)
    state, actions, iae = None, [], 0.0
    for _ in range(steps):
        action, state = agent.predict(obs, state)
        actions.append(action)
        obs, _, _, _, info = env.step(action)
        iae = iae + np.abs(info["position_error"]).sum(axis=1) * env.config.dt
    return np.array(actions), float(np.mean(iae))


def test_all_parts_off_is_the_plain_mpc_and_delay_alone_is_mpc_predicted():
    """With every switch off the agent is ``mpc``, and with delay compensation alone ``mpc-predicted``: the same
    commands bit for bit on the realistic env (the composition adds no copy of either)."""
    env = WMRSlipVectorEnv(num_envs=2, scenario="random", latency=1, actuator_lag=0.02, position_noise=0.01)
    none = make_agent("mpc-real-loop", env=env, delay=False, lag=False, estimator=False)
    delay = make_agent("mpc-real-loop", env=env, lag=False, estimator=False)
    for agent, plain in ((none, make_agent("mpc", env=env)), (delay, make_agent("mpc-predicted", env=env))):
        ours, _ = rollout(agent, env, 30, 11)
        theirs, _ = rollout(plain, env, 30, 11)
        np.testing.assert_array_equal(ours, theirs)


def test_motor_state_is_recovered_from_the_odometry():
    """The paper scenario applies the lag argument itself: the motors' (v, omega) the law recovers from the odometry
    and its last command are the env's lagged motor speeds (eq. 2-3 of its motor_right/left), to float32 round-off."""
    env = WMRSlipVectorEnv(num_envs=2, scenario="paper", actuator_lag=0.05)
    agent = make_agent("mpc-real-loop", env=env, delay=False, estimator=False, compiled=False)  # no compiling: a test of seconds
    obs, _ = env.reset(seed=3)
    state = None
    for _ in range(25):
        action, state = agent.predict(obs, state)
        law_state = state.copy()
        obs, *_ = env.step(action)
    motor_v, motor_omega = agent.law.motors(obs.astype(float), law_state)
    right, left = env._state.motor_right, env._state.motor_left
    r, b = env.config.geometry.r, env.config.geometry.b
    np.testing.assert_allclose(motor_v, r * (right + left) / 2, atol=2e-5)
    np.testing.assert_allclose(motor_omega, r * (right - left) / (2 * b), atol=2e-4)
    assert np.abs(motor_v - obs[:, Obs.APPLIED_SPEED]).max() > 1e-3  # the motors are not the period's mean


def test_lag_model_tracks_better_under_a_slow_motor():
    """Actuator lag up to 0.05 s (the random scenario, no other stressor), seeds 1000-1001: planning through the lag tracks
    better than the plain MPC, which plans as if the wheels followed at once."""
    env = WMRSlipVectorEnv(num_envs=2, scenario="random", actuator_lag=0.05)
    _, plain = rollout(make_agent("mpc", env=env, compiled=False), env, 200, 1000)
    _, lagged = rollout(make_agent("mpc-real-loop", env=env, delay=False, estimator=False, compiled=False), env, 200, 1000)
    assert lagged < 0.7 * plain


def test_lagged_problem_has_one_wheel_pair_per_interval():
    problem = lagged_problem(4)
    assert problem["x"].numel() == 8 and problem["g"].numel() == 8


def test_nominal_loop_and_noise_come_from_the_env():
    """make_agent(env=) reads the nominal latency, lag and noise levels (the env's arguments, never its draws), refuses
    a different one, and ``for_env`` rebuilds the agent for another env with its switches kept."""
    env = gym.make("WMRSlipRealistic-v0")
    agent = make_agent("mpc-real-loop", env=env, estimator=False)
    assert (agent.loop.latency, agent.loop.actuator_lag) == (1, 0.02)
    assert (agent.noise.position, agent.noise.heading, agent.noise.velocity) == (0.01, 0.01, 0.05)
    assert agent.law.tau == 0.02 and agent.filter is None
    other = agent.for_env(gym.make("WMRSlip-v0", latency=5))
    assert other.loop.latency == 5 and other.law.tau == 0.0 and other.estimator is False and other.noise.position == 0.0
    with pytest.raises(ValueError, match="latency"):
        make_agent("mpc-real-loop", env=env, latency=3)
    assert "mpc-real-loop" in OPT_IN and REAL_LOOP == ("mpc-real-loop",)


@pytest.mark.parametrize(("gains", "message"), [
    ({"delay": "yes"}, "delay"), ({"lag_share": -1.0}, "lag_share"), ({"lag_share": 9.0}, "lag_share"), ({"lam": -1.0}, "lam"),
    ({"drift_walk": 0.0}, "drift_walk"),
])  # fmt: skip
def test_bad_options_are_one_line_errors(gains, message):
    with pytest.raises(ValueError, match=message):
        make_agent("mpc-real-loop", **gains)


def test_repr_and_defaults():
    agent = RealLoopMPC()
    assert agent.loop.latency == 0 and agent.law.builder.__name__ == "problem"  # no lag to model: the plain problem
    assert "RealLoopMPC" in repr(agent)
