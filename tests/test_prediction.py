"""The delay and lag compensation (wmr_baselines.prediction) against the env itself, stepped with the same commands."""

import copy

import gymnasium as gym
import numpy as np
import pytest

from wmr_baselines import PREDICTED, make_agent
from wmr_baselines.base import Agent
from wmr_baselines.prediction import Loop, Predicted
from wmr_gym import Obs
from wmr_gym.vector_env import WMRSlipVectorEnv


class Scripted(Agent):
    """A law that issues given commands and records the observations it is handed."""

    def __init__(self, commands: np.ndarray, dt: float = 0.01) -> None:
        super().__init__(dt)
        self.commands, self.seen, self.name = commands, [], "scripted"

    def act(self, obs, state):
        self.seen.append(obs.copy())
        v, omega = self.commands[len(self.seen) - 1]
        return np.full(len(obs), v), np.full(len(obs), omega), state


def commands(steps: int, seed: int = 0) -> np.ndarray:
    """Commands that vary every period (so a prediction off by one period shows)."""
    rng = np.random.default_rng(seed)
    return np.stack((1.0 + 0.5 * rng.standard_normal(steps), 1.0 + 2.0 * rng.standard_normal(steps)), axis=1)


@pytest.mark.parametrize(("latency", "lag", "identify"), [(3, 0.0, False), (3, 0.05, False), (5, 0.05, True), (1, 0.02, True)])
def test_predicted_observation_is_the_envs_observation_latency_periods_later(latency, lag, identify):
    """Zero disturbance (the nominal scenario): the observation handed to the law at step j is the one the env shows
    at step j + latency, the pose and heading to float32 round-off and the reference extrapolation."""
    env = gym.make("WMRSlip-v0", scenario="nominal", latency=latency, actuator_lag=lag)
    steps = 40
    law = Scripted(commands(steps))
    agent = Predicted(law, Loop(latency, lag), identify=identify)
    obs, _ = env.reset(seed=3)
    observations, state = [obs], None
    for _ in range(steps):
        action, state = agent.predict(obs, state)
        obs, *_ = env.step(action)
        observations.append(obs)
    settled = 8 if identify else 0  # the identification needs the commands to vary first
    for j in range(settled, steps - latency):
        predicted, truth = law.seen[j][0], observations[j + latency]
        for index in (Obs.COS_HEADING, Obs.SIN_HEADING, Obs.APPLIED_SPEED, Obs.APPLIED_TURN_RATE):
            assert predicted[index] == pytest.approx(truth[index], abs=2e-5), (j, Obs(index).name)
        for index in (Obs.ERROR_X, Obs.ERROR_Y, Obs.VELOCITY_ERROR_X, Obs.VELOCITY_ERROR_Y, Obs.ROBOT_ERROR_X, Obs.ROBOT_ERROR_Y):
            assert predicted[index] == pytest.approx(truth[index], abs=2e-4), (j, Obs(index).name)
        if j > latency:  # once the scripted commands are in flight, a prediction one period short would show the previous one
            assert abs(predicted[Obs.APPLIED_SPEED] - observations[j + latency - 1][Obs.APPLIED_SPEED]) > 1e-4


def test_predicted_pose_is_a_copy_of_the_env_stepped_with_the_commands_in_flight():
    """The predicted heading after k periods equals an env copy's true heading, stepped with the commands in flight."""
    latency = 4
    env = gym.make("WMRSlip-v0", scenario="nominal", latency=latency)
    law = Scripted(commands(30, seed=1))
    agent = Predicted(law, Loop(latency), identify=False)
    obs, _ = env.reset(seed=0)
    state = None
    for _ in range(20):
        action, state = agent.predict(obs, state)
        obs, *_ = env.step(action)
    twin = copy.deepcopy(env)
    action, state = agent.predict(obs, state)  # the law now sees the prediction for 4 periods ahead
    for _ in range(latency):
        _, _, _, _, info = twin.step(np.zeros(2))  # commands issued now act only after the 4 in flight
    theta = info["pose"][2]
    seen = law.seen[-1][0]
    assert np.arctan2(seen[Obs.SIN_HEADING], seen[Obs.COS_HEADING]) == pytest.approx(np.arctan2(np.sin(theta), np.cos(theta)), abs=1e-5)


def test_batched_and_single_predictions_agree():
    env = WMRSlipVectorEnv(num_envs=6, latency=5, actuator_lag=0.05)
    agent = make_agent("stsmc-predicted", env=env)
    obs, _ = env.reset(seed=11)
    states, batch_state = [None] * 6, None
    for _ in range(30):
        batch, batch_state = agent.predict(obs, batch_state)
        for i in range(6):
            single, states[i] = agent.predict(obs[i], states[i] if states[i] is None else states[i])
            np.testing.assert_allclose(single, batch[i], rtol=1e-6, atol=1e-6)
        obs, *_ = env.step(batch)


@pytest.mark.parametrize("law", ["fsmc", "stsmc", "kanayama", "bsmc"])
def test_without_latency_the_wrapper_is_exactly_the_law(law):
    env = WMRSlipVectorEnv(num_envs=4, scenario="random")
    wrapped, plain = make_agent(f"{law}-predicted", env=env), make_agent(law, env=env)
    obs, _ = env.reset(seed=2)
    s_wrapped = s_plain = None
    start = np.ones(4, dtype=bool)
    for _ in range(50):
        a_wrapped, s_wrapped = wrapped.predict(obs, s_wrapped, start)
        a_plain, s_plain = plain.predict(obs, s_plain, start)
        np.testing.assert_array_equal(a_wrapped, a_plain)
        obs, _, terminated, truncated, _ = env.step(a_plain)
        start = terminated | truncated


def test_the_loop_comes_from_the_envs_arguments_not_its_draws():
    env = gym.make("WMRSlipRealistic-v0")
    agent = make_agent("fsmc-predicted", env=env)
    assert (agent.loop.latency, agent.loop.actuator_lag, agent.loop.dt) == (1, 0.02, 0.01)
    assert agent.for_env(WMRSlipVectorEnv(num_envs=2, latency=5)).loop.latency == 5
    with pytest.raises(ValueError, match="latency 3 differs"):
        make_agent("fsmc-predicted", env=WMRSlipVectorEnv(num_envs=2, latency=5), latency=3)
    assert set(PREDICTED) >= {"fsmc-predicted", "stsmc-predicted", "bsmc-predicted", "fsmc-sign-predicted"}


@pytest.mark.parametrize(("build", "name"), [
    (lambda: make_agent("fsmc-predicted", latency=-1), "latency"),
    (lambda: make_agent("fsmc-predicted", actuator_lag=-0.1), "actuator_lag"),
    (lambda: make_agent("fsmc-predicted", env=object()), "env"),
    (lambda: make_agent("fsmc-predicted", env=gym.make("CartPole-v1")), "env"),
    (lambda: Predicted("fsmc"), "law"),
    (lambda: make_agent("fsmc-predicted", identify="yes"), "identify"),
])  # fmt: skip
def test_bad_input_is_a_one_line_value_error_naming_it(build, name):
    with pytest.raises(ValueError) as error:
        build()
    message = str(error.value)
    assert "\n" not in message and message.startswith(name)


def mean_iae(name: str, seeds: list[int], latency: int) -> float:
    """Mean IAE (eq. 42: the integral of |e_x| + |e_y|) of agent ``name`` on held-out random episodes at ``latency``."""
    env = WMRSlipVectorEnv(num_envs=len(seeds), scenario="random", latency=latency)
    agent = make_agent(name, env=env)
    obs, info = env.reset(seed=seeds)
    iae, alive, state = np.zeros(len(seeds)), np.ones(len(seeds), dtype=bool), None
    for _ in range(1000):
        action, state = agent.predict(obs, state)
        obs, _, terminated, truncated, info = env.step(action)
        iae += alive * np.abs(info["position_error"]).sum(axis=1) * env.config.dt
        alive &= ~(terminated | truncated)
        if not alive.any():
            break
    return float(iae.mean())


def test_compensation_cuts_the_iae_at_latency_5():
    """Held-out seeds (wmr bench's first ones): the predicted FSMC's IAE is a small fraction of FSMC's."""
    seeds = list(range(100_000, 100_008))
    ratio = mean_iae("fsmc-predicted", seeds, 5) / mean_iae("fsmc", seeds, 5)
    assert ratio < 0.2


def test_the_benchmark_rebuilds_a_predicted_agent_for_each_conditions_loop():
    from wmr_bench.episodes import Condition, for_loop, run_condition

    built = make_agent("stsmc-predicted")  # as wmr bench builds it: dt only
    assert for_loop(built, WMRSlipVectorEnv(num_envs=1, latency=3, actuator_lag=0.02)).loop == Loop(3, 0.02)
    plain = make_agent("stsmc")
    assert for_loop(plain, WMRSlipVectorEnv(num_envs=1, latency=3)) is plain
    condition = Condition("random", 1.0, "latency", 5)
    iae = {name: np.mean([e.metrics["iae"] for e in run_condition({name: make_agent(name)}, condition, list(range(100_000, 100_004)))])
           for name in ("stsmc", "stsmc-predicted")}  # fmt: skip
    assert iae["stsmc-predicted"] < 0.2 * iae["stsmc"]
