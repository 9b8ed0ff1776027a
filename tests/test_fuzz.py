"""Hostile-user fuzzing (hypothesis) of everything a user hands the environment and the agents:
constructor keyword arguments, reset options, actions and observations.

Each example draws valid inputs from the documented domains and, at random, one bad input (a wrong
type, a bool, NaN, inf, a value beyond its limit, an unknown key) with the parameter it belongs to.
A bad input must raise a ValueError or TypeError whose message names that parameter (a *clear*
error), before anything changes; an exception of another kind, or a message not naming the
parameter, is *unclear*; a bad input that raises nothing is *silently accepted*. Valid inputs must
be accepted and give finite observations, rewards and infos inside the spaces, single and vector
env alike, and finite actions from every classical agent.

CI runs a bounded number of examples; the long run of the closing note is

    WMR_FUZZ_EXAMPLES=1500 WMR_FUZZ_STEPS=100 WMR_FUZZ_ROBOTS=16 .venv/bin/python -m pytest tests/test_fuzz.py -s -q

which prints the counts (bad inputs tried, clear, unclear, silently accepted; robot-steps run).
"""

from __future__ import annotations

import math
import os
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wmr_baselines import CLASSICAL, OPT_IN, make_agent
from wmr_gym import OBS_DIM, SCENARIOS
from wmr_gym.env import WMRSlipEnv
from wmr_gym.trajectories import TRAJECTORIES
from wmr_gym.vector_env import WMRSlipVectorEnv

EXAMPLES = int(os.environ.get("WMR_FUZZ_EXAMPLES", "40"))
STEPS = int(os.environ.get("WMR_FUZZ_STEPS", "60"))
ROBOTS = int(os.environ.get("WMR_FUZZ_ROBOTS", "4"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, database=None, suppress_health_check=list(HealthCheck))
COUNTS: Counter = Counter()


def real(low: float, high: float, *, exclude_min: bool = False, exclude_max: bool = False) -> st.SearchStrategy:
    """Valid numbers in [low, high] as Python floats, ints where integral, or numpy scalars."""
    floats = st.floats(low, high, exclude_min=exclude_min, exclude_max=exclude_max, allow_nan=False)
    return st.one_of(floats, floats.map(np.float64), floats.map(np.float32).filter(lambda x: low <= float(x) <= high
                     and not (exclude_min and float(x) == low) and not (exclude_max and float(x) == high)))  # fmt: skip


def pair(low: float, high: float) -> st.SearchStrategy:
    return st.tuples(real(low, high), real(low, high)).map(lambda p: (min(p), max(p))).filter(lambda p: p[0] > 0)


NOT_A_NUMBER = [None, "1", "abc", True, np.bool_(False), [1.0], complex(1, 1), np.array(1.0), {"a": 1}]
NON_FINITE = [math.nan, math.inf, -math.inf, np.float32("nan")]


def bad_number(low: float, high: float, *, exclude_min: bool = False) -> st.SearchStrategy:
    """Values a number parameter in [low, high] must refuse."""
    beyond = [high * 10.0 + 1.0, 1e40, 1.7e308, -1.0 if low >= 0 else low * 10.0 - 1.0]
    if low > 0:
        beyond += [low / 10.0, 1e-100]
    if exclude_min:
        beyond.append(low)
    return st.sampled_from(NOT_A_NUMBER + NON_FINITE + beyond)


NUMBERS = {  # name: (low, high, exclude_min)
    "difficulty": (0.0, 10.0, False),
    "dt": (1e-4, 1.0, False),
    "r": (0.005, 2.0, False),
    "b": (0.005, 5.0, False),
    "wheel_speed_limit": (0.0, 1000.0, True),
    "max_position_error": (0.0, 1e4, True),
    "initial_position_offset": (0.0, 100.0, False),
    "initial_heading_offset": (0.0, math.pi, False),
    "standing_start_probability": (0.0, 1.0, False),
}
DISTURBANCE = {"max_slip_ratio": (0.0, 1.0), "max_angular_slip": (0.0, 10.0), "max_wind_speed": (0.0, 50.0)}
REFERENCE_PAIRS = {"speed": (0.0, 100.0), "circle_radius": (0.01, 1e3), "figure8_size": (0.01, 1e3), "figure8_rate": (1e-3, 100.0),
                   "wiggle_frequency": (1e-3, 100.0)}  # fmt: skip


@st.composite
def valid_kwargs(draw) -> dict:
    kwargs = {}
    for name, (low, high, exclude_min) in NUMBERS.items():
        if draw(st.booleans()):
            kwargs[name] = draw(real(low, high, exclude_min=exclude_min))
    if draw(st.booleans()):
        kwargs["scenario"] = draw(st.sampled_from(SCENARIOS))
    if draw(st.booleans()):
        kwargs["trajectories"] = tuple(draw(st.lists(st.sampled_from(TRAJECTORIES), min_size=1, max_size=3)))
    if draw(st.booleans()):
        kwargs["max_episode_steps"] = draw(st.one_of(st.integers(1, 10**7), st.integers(1, 10**7).map(np.int64), st.none()))
    if draw(st.booleans()):
        ranges = {name: draw(real(low, high)) for name, (low, high) in DISTURBANCE.items() if draw(st.booleans())}
        if draw(st.booleans()):
            ranges["wind_frequency"] = draw(pair(1e-3, 100.0).filter(lambda p: p[0] >= 1e-3))
        kwargs["disturbance_ranges"] = ranges
    if draw(st.booleans()):
        ranges = {name: draw(pair(low, high).filter(lambda p, low=low: p[0] >= low)) for name, (low, high) in REFERENCE_PAIRS.items()
                  if draw(st.booleans())}  # fmt: skip
        if draw(st.booleans()):
            ranges["wiggle_share"] = draw(real(0.0, 0.7071))
        kwargs["reference_ranges"] = ranges
    return kwargs


@st.composite
def bad_kwarg(draw) -> tuple[str, dict, str]:
    """(the key to set, {key: bad value}, the word the error must name)."""
    kind = draw(st.sampled_from(["number", "choice", "steps", "nested", "unknown"]))
    if kind == "number":
        name = draw(st.sampled_from(sorted(NUMBERS)))
        low, high, exclude_min = NUMBERS[name]
        return name, {name: draw(bad_number(low, high, exclude_min=exclude_min))}, name
    if kind == "choice":
        name = draw(st.sampled_from(["scenario", "trajectories"]))
        bad = {"scenario": ["mars", None, 1, ["paper"]], "trajectories": [None, "circle", (), ("spiral",), (1,), 5]}[name]
        return name, {name: draw(st.sampled_from(bad))}, name
    if kind == "steps":
        return "max_episode_steps", {"max_episode_steps": draw(st.sampled_from([0, -5, 10**8, 3.0, True, "10", math.nan]))}, \
            "max_episode_steps"  # fmt: skip
    if kind == "nested":
        name = draw(st.sampled_from(["disturbance_ranges", "reference_ranges", "reward"]))
        field = {"disturbance_ranges": sorted(DISTURBANCE) + ["wind_frequency"], "reference_ranges": sorted(REFERENCE_PAIRS),
                 "reward": ["error_scale", "effort_scale", "effort_weight"]}[name]  # fmt: skip
        choice = draw(st.sampled_from(["whole", "field", "unknown"]))
        if choice == "whole":
            return name, {name: draw(st.sampled_from([None, "abc", 3, [1, 2]]))}, name
        if choice == "unknown":
            return name, {name: {"bogus": 1.0}}, name
        key = draw(st.sampled_from(field))
        if key in REFERENCE_PAIRS or key == "wind_frequency":
            low, high = REFERENCE_PAIRS.get(key, (1e-3, 100.0))
            value = draw(st.sampled_from([("1", "2"), "12", (2.0, 1.0), (low / 10.0, high) if low else (-1.0, 1.0), (1.0, math.inf),
                                          (1.0, high * 10.0), (math.nan, 1.0), None, (1.0,), (True, 2.0)]))  # fmt: skip
        elif key in DISTURBANCE:
            value = draw(bad_number(*DISTURBANCE[key]))
        else:
            value = draw(st.sampled_from(NOT_A_NUMBER + NON_FINITE + [-1.0]))
        return name, {name: {key: value}}, key
    key = draw(st.sampled_from(["colour", "max_steps", "seed"]))
    return key, {key: 1}, key


@st.composite
def valid_options(draw, config) -> dict:
    options = {}
    if draw(st.booleans()):
        options["scenario"] = draw(st.sampled_from(SCENARIOS))
    if draw(st.booleans()):
        options["difficulty"] = draw(real(0.0, 10.0))
    if draw(st.booleans()):
        options["trajectory"] = draw(st.sampled_from(TRAJECTORIES))
    for name, limit in (("k_t", 10.0), ("k_s", 10.0), ("omega_s", 100.0)):
        if draw(st.booleans()):
            options[name] = draw(real(-limit, limit))
    if draw(st.booleans()):
        options["initial_pose"] = (draw(real(-1e6, 1e6)), draw(real(-1e6, 1e6)), draw(real(-2 * math.pi, 2 * math.pi)))
    if draw(st.booleans()):
        g = config.geometry
        options["initial_action"] = np.array([draw(st.floats(-1, 1)) * g.max_speed, draw(st.floats(-1, 1)) * g.max_turn_rate])
    return options


@st.composite
def bad_options(draw) -> tuple[object, str]:
    """(options, the word the error must name)."""
    kind = draw(st.sampled_from(["type", "unknown", "number", "choice", "pose", "action"]))
    if kind == "type":
        return draw(st.sampled_from(["abc", [("k_t", 0.1)], 5, (1, 2)])), "options"
    if kind == "unknown":
        key = draw(st.sampled_from(["wind", "K_T", 3, None]))
        return {key: 1.0}, repr(key)
    if kind == "number":
        name, limit = draw(st.sampled_from([("k_t", 10.0), ("k_s", 10.0), ("omega_s", 100.0), ("difficulty", 10.0)]))
        value = draw(st.sampled_from(NOT_A_NUMBER + NON_FINITE + [limit * 1.5, 1e40, -1e40]))
        return {name: value}, name
    if kind == "choice":
        name = draw(st.sampled_from(["scenario", "trajectory"]))
        return {name: draw(st.sampled_from(["moon", 1, ["paper"]]))}, name
    name = "initial_pose" if kind == "pose" else "initial_action"
    size = 3 if kind == "pose" else 2
    value = draw(st.sampled_from([[0.0] * (size - 1), [0.0] * (size + 1), ["a"] * size, [math.nan] + [0.0] * (size - 1),
                                  [1e300] * size, "abc", None, [True] * size, [complex(1, 1)] * size]))  # fmt: skip
    return {name: value}, name


BAD_ACTIONS = [[math.nan, 0.0], [0.0, math.inf], [1.0], [1.0, 2.0, 3.0], "ab", ["1", "2"], [True, False], [complex(1, 1), 0.0], None]


def clear(error: BaseException, word: str) -> bool:
    return isinstance(error, (ValueError, TypeError)) and word in str(error)


def judge(call, word: str) -> None:
    """Count one bad input's outcome; fail unless it raised a clear error."""
    COUNTS["bad inputs tried"] += 1
    try:
        call()
    except Exception as error:  # noqa: BLE001 - the point is to classify whatever is raised
        if clear(error, word):
            COUNTS["clear"] += 1
            return
        COUNTS["unclear"] += 1
        pytest.fail(f"unclear error for a bad {word}: {type(error).__name__}: {error}")
    COUNTS["silently accepted"] += 1
    pytest.fail(f"bad {word} silently accepted")


def assert_finite_step(env, obs, reward, info) -> None:
    assert np.isfinite(obs).all() and env.observation_space.contains(obs), obs
    assert np.isfinite(reward).all(), reward
    for key in ("pose", "ref", "position_error", "applied_action", "wheel_speeds"):
        assert np.isfinite(info[key]).all(), key
    assert all(np.isfinite(value).all() for value in info["disturbance"].values())


@FUZZ
@given(st.data())
def test_constructor_reset_and_actions(data):
    kwargs = data.draw(valid_kwargs())
    if data.draw(st.integers(0, 3)) == 0:
        key, bad, word = data.draw(bad_kwarg())
        bad_kwargs = {k: v for k, v in kwargs.items() if k != key} | bad
        judge(lambda: WMRSlipEnv(**bad_kwargs), word)
        judge(lambda: WMRSlipVectorEnv(num_envs=2, **bad_kwargs), word)
    env, vector = WMRSlipEnv(**kwargs), WMRSlipVectorEnv(num_envs=ROBOTS, **kwargs)
    seed = data.draw(st.integers(0, 2**32))
    options = data.draw(valid_options(env.config))
    obs, info = env.reset(seed=seed, options=options)
    vector_obs, vector_info = vector.reset(seed=seed, options=options)
    assert_finite_step(env, obs, 0.0, info)
    assert_finite_step(vector, vector_obs, np.zeros(ROBOTS), vector_info)
    np.testing.assert_array_equal(vector_obs[0], obs)  # robot 0 is the single env with the same seed
    if data.draw(st.booleans()):
        bad, word = data.draw(bad_options())
        rng, state = env.np_random.bit_generator.state, env._state
        vector_rngs = [g.bit_generator.state for g in vector._episodes.generators]
        judge(lambda: env.reset(seed=seed + 1, options=bad), word)
        judge(lambda: vector.reset(seed=seed + 1, options=bad), word)
        assert env.np_random.bit_generator.state == rng and env._state is state  # a rejected reset changes nothing
        assert [g.bit_generator.state for g in vector._episodes.generators] == vector_rngs
    bad_step = data.draw(st.integers(0, 2 * STEPS))
    scale = np.array([env.action_space.high[0], env.action_space.high[1]], dtype=np.float64)
    actions = np.random.default_rng(data.draw(st.integers(0, 2**32)))  # valid actions: many, cheap to draw
    for k in range(STEPS):
        if k == bad_step:
            action = data.draw(st.sampled_from(BAD_ACTIONS))
            judge(lambda action=action: env.step(action), "action")
            judge(lambda action=action: vector.step([action] * ROBOTS), "action")
        action = actions.uniform(-1.5, 1.5, 2) * scale
        if k % 17 == 0:
            action = action * actions.choice([1.0, 1e10, 1e300])  # beyond the box: clipped
        obs, reward, terminated, truncated, info = env.step(action)
        assert_finite_step(env, obs, reward, info)
        vector_obs, vector_reward, _, _, vector_info = vector.step(np.tile(action, (ROBOTS, 1)))
        assert_finite_step(vector, vector_obs, vector_reward, vector_info)
        COUNTS["robot-steps"] += 1 + ROBOTS
        if terminated or truncated:
            env.reset()


LAWS = [name for name in CLASSICAL if name not in OPT_IN]  # the MPCs' extreme observations: tests/test_mpc.py


@FUZZ
@given(name=st.sampled_from(LAWS), exponent=st.floats(-300, 300), batch=st.integers(1, 5), data=st.data())
def test_agents_give_finite_actions_for_finite_observations_and_refuse_the_rest(name, exponent, batch, data):
    agent = make_agent(name)
    entries = st.floats(-1.0, 1.0).map(lambda u: u * 10.0**exponent)
    observation = np.array([[data.draw(entries) for _ in range(OBS_DIM)] for _ in range(batch)])
    observation[:, [4, 5, 14, 15]] = np.clip(observation[:, [4, 5, 14, 15]], -1.0, 1.0)
    scale = data.draw(st.sampled_from([0.0, 1.0, 1e300]))
    with np.errstate(over="ignore", invalid="ignore"):  # the test's own products may overflow: they are clipped, or meant to
        state = None if agent.state_dim == 0 else np.clip(observation[:, : agent.state_dim] * scale, -1e300, 1e300)
        broken = {"nan": np.where(observation == observation[0, 0], math.nan, observation), "inf": observation * math.inf,
                  "shape": observation[:, :-1], "string": observation.astype(str), "complex": observation + 1j,
                  "bool": observation > 0}  # fmt: skip
    action, _ = agent.predict(observation, state=state)
    assert action.shape == (batch, 2) and np.isfinite(action).all()
    COUNTS["agent observations"] += batch
    bad = data.draw(st.sampled_from(["nan", "inf", "shape", "string", "complex", "bool", "state"]))
    if bad == "state" and agent.state_dim:
        judge(lambda: agent.predict(observation, state=np.full((batch, agent.state_dim), math.nan)), "state")
        return
    if bad == "state":  # a stateless agent: a misshapen observation instead
        bad = "shape"
    broken = broken[bad] if bad != "inf" or (observation != 0).any() else np.full_like(observation, math.inf)
    judge(lambda: agent.predict(broken), "observation")


@pytest.fixture(scope="module", autouse=True)
def report_counts():
    yield
    if COUNTS:
        print("\nfuzz counts:", dict(COUNTS))
