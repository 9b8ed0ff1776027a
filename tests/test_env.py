"""WMRSlip-v0 as a Gymnasium environment: interface, scenarios, seeding and bad input."""

import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import wmr_gym
from wmr_gym import Obs
from wmr_gym.env import WMRSlipEnv


def rollout(env, seed, steps, options=None):
    obs, info = env.reset(seed=seed, options=options)
    trace = [obs]
    for k in range(steps):
        obs, reward, terminated, truncated, info = env.step(np.array([1.0 + 0.5 * math.sin(0.1 * k), 0.8]))
        trace.append(np.append(obs, reward))
        if terminated or truncated:
            break
    return trace


def test_checkers_pass():
    gym_check_env(WMRSlipEnv(), skip_render_check=True)
    sb3_check_env(WMRSlipEnv())


def test_registered_with_time_limit_and_importable_by_module_prefix():
    env = gym.make("WMRSlip-v0")
    assert env.spec.max_episode_steps == wmr_gym.MAX_EPISODE_STEPS == 1000
    code = "import gymnasium; e = gymnasium.make('wmr_gym:WMRSlip-v0'); e.reset(seed=0); print(type(e.unwrapped).__name__)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "WMRSlipEnv"


def test_episode_truncates_after_10_s():
    env = gym.make("WMRSlip-v0", scenario="nominal")
    env.reset(seed=0)
    for k in range(1, 1001):
        _, _, terminated, truncated, info = env.step(np.array([1.0, 1.0], dtype=np.float32))
        assert not terminated
        assert truncated == (k == 1000)
    assert info["t"] == pytest.approx(10.0)


def test_same_seed_same_episode_bit_for_bit_and_different_seeds_differ():
    a = rollout(WMRSlipEnv(), 123, 300)
    b = rollout(WMRSlipEnv(), 123, 300)
    c = rollout(WMRSlipEnv(), 124, 300)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])


def test_paper_scenario_is_deterministic_and_is_section_iv():
    env = WMRSlipEnv(scenario="paper")
    traces = [rollout(env, seed, 50) for seed in (0, 1, None)]
    assert all(np.array_equal(x, y) for x, y in zip(traces[0], traces[1], strict=True))
    assert all(np.array_equal(x, y) for x, y in zip(traces[0], traces[2], strict=True))
    obs, info = env.reset(seed=5)
    np.testing.assert_allclose(info["pose"], [1.0, 0.0, math.pi / 2], atol=1e-15)
    np.testing.assert_allclose(info["applied_action"], [1.0, 1.0])
    assert info["disturbance"] == pytest.approx({"v_t": 0.3, "v_s": 0.3, "omega_s": 2.0, "p_x": 3.0, "p_y": 3.0})  # eq. 24, 39
    assert obs[Obs.ERROR_X] == obs[Obs.ERROR_Y] == 0.0
    # measured velocity at t = 0, eq. 23 at theta = pi/2, v = 1: x' = 0.3 + 3, y' = 1.3 + 3; reference velocity (0, 1)
    assert obs[Obs.VELOCITY_ERROR_X] == pytest.approx(3.3, abs=1e-6)
    assert obs[Obs.VELOCITY_ERROR_Y] == pytest.approx(3.3, abs=1e-6)
    for k in range(1, 4):
        _, _, _, _, info = env.step(np.array([1.0, 1.0]))
        t = 0.01 * k
        assert info["ref"] == pytest.approx([math.cos(t), math.sin(t)])  # eq. 40
        assert info["disturbance"]["p_x"] == pytest.approx(3.0 * math.cos(2.0 * t))  # eq. 39


def test_nominal_has_no_disturbance_and_difficulty_zero_neither():
    for kwargs in ({"scenario": "nominal"}, {"difficulty": 0.0}):
        env = WMRSlipEnv(**kwargs)
        env.reset(seed=3)
        _, _, _, _, info = env.step(np.array([0.7, 0.3]))
        assert all(value == 0.0 for value in info["disturbance"].values())


def test_random_scenario_draws_all_shapes_and_standing_starts():
    env = WMRSlipEnv()
    speeds, slips = [], []
    for seed in range(60):
        _, info = env.reset(seed=seed)
        speeds.append(info["applied_action"][0])
        slips.append(env._disturbance.k_t)
    assert 5 <= sum(v == 0.0 for v in speeds) <= 30  # standing starts, probability 0.25
    assert max(np.abs(slips)) <= 0.3 and np.std(slips) > 0.1
    shapes = set()
    for seed in range(30):
        env.reset(seed=seed)
        ref = env._reference
        if ref.drift_x != 0.0:
            shapes.add("random_smooth")
        else:
            shapes.add("figure8" if ref.frequency_y[0] == pytest.approx(2 * ref.frequency_x[0]) else "circle")
    assert shapes == {"circle", "figure8", "random_smooth"}


def test_observation_layout_matches_info():
    env = WMRSlipEnv()
    env.reset(seed=7)
    for _ in range(20):
        obs, _, _, _, info = env.step(np.array([1.2, -0.4]))
    x, y, theta = info["pose"]
    np.testing.assert_allclose(obs[[Obs.ERROR_X, Obs.ERROR_Y]], info["pose"][:2] - info["ref"], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(obs[[Obs.COS_HEADING, Obs.SIN_HEADING]], [math.cos(theta), math.sin(theta)], atol=1e-6)
    np.testing.assert_allclose(obs[[Obs.APPLIED_SPEED, Obs.APPLIED_TURN_RATE]], info["applied_action"], rtol=1e-6)
    ref_vx, ref_vy = obs[Obs.REF_VELOCITY_X], obs[Obs.REF_VELOCITY_Y]
    theta_e = math.atan2(ref_vy, ref_vx) - theta
    assert obs[Obs.SIN_HEADING_ERROR] == pytest.approx(math.sin(theta_e), abs=1e-5)
    assert obs[Obs.COS_HEADING_ERROR] == pytest.approx(math.cos(theta_e), abs=1e-5)
    dx, dy = info["ref"][0] - x, info["ref"][1] - y  # Kanayama's robot-frame error
    assert obs[Obs.ROBOT_ERROR_X] == pytest.approx(math.cos(theta) * dx + math.sin(theta) * dy, abs=1e-5)
    assert obs[Obs.ROBOT_ERROR_Y] == pytest.approx(-math.sin(theta) * dx + math.cos(theta) * dy, abs=1e-5)


def test_reward_is_bounded_and_tracks_the_error():
    env = WMRSlipEnv(scenario="paper")
    env.reset()
    rewards = [env.step(np.array([-3.0, 5.0]))[1] for _ in range(200)]
    weight = env.config.reward.effort_weight
    assert all(0.0 <= r <= 1.0 + weight for r in rewards)
    assert rewards[-1] < rewards[0] - 0.5  # driving away is punished
    assert rewards[-1] < 0.2  # far off, little reward is left: surviving is never worse than diverging
    env.reset()
    on_reference = env.step(np.array([1.0, 1.0]))[1]
    assert on_reference > rewards[-1] + 0.5


def test_terminates_when_the_error_exceeds_the_bound():
    env = WMRSlipEnv(scenario="nominal", max_position_error=1.0)
    env.reset(options={"initial_pose": (1.0, 0.0, -math.pi / 2)})
    steps = 0
    terminated = truncated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(np.array([6.0, 0.0]))
        steps += 1
    assert terminated and not truncated
    assert np.hypot(*info["position_error"]) > 1.0
    assert steps < 100


@pytest.mark.parametrize("action", [[np.nan, 0.0], [0.0, np.inf], [1.0], [1.0, 2.0, 3.0], [[1.0, 2.0]], "ab"])
def test_bad_action_raises_and_leaves_state_unchanged(action):
    env = WMRSlipEnv()
    env.reset(seed=0)
    env.step(np.array([1.0, 0.5]))
    before = env._state
    with pytest.raises(ValueError, match="action"):
        env.step(np.array(action) if not isinstance(action, str) else action)
    assert env._state is before
    reference = WMRSlipEnv()
    reference.reset(seed=0)
    reference.step(np.array([1.0, 0.5]))
    np.testing.assert_array_equal(env.step(np.array([0.3, 0.2]))[0], reference.step(np.array([0.3, 0.2]))[0])


def test_actions_outside_the_box_are_clipped_then_wheel_limited():
    env = WMRSlipEnv(scenario="nominal")
    env.reset()
    _, _, _, _, info = env.step(np.array([100.0, 0.0]))
    assert info["applied_action"] == pytest.approx([6.0, 0.0])
    assert info["wheel_speeds"] == pytest.approx([60.0, 60.0])
    _, _, _, _, info = env.step(np.array([6.0, 40.0]))  # in the box, but the right wheel would spin at 120 rad/s
    assert np.abs(info["wheel_speeds"]).max() == pytest.approx(60.0)
    assert info["applied_action"] == pytest.approx([3.0, 20.0])


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"scenario": "mars"}, "scenario"),
        ({"trajectories": ("spiral",)}, "trajectories"),
        ({"trajectories": "circle"}, "trajectories"),
        ({"dt": 0.0}, "dt"),
        ({"dt": float("nan")}, "dt"),
        ({"r": -0.1}, "r"),
        ({"b": 0.0}, "b"),
        ({"wheel_speed_limit": 0.0}, "wheel_speed_limit"),
        ({"difficulty": -1.0}, "difficulty"),
        ({"max_episode_steps": 0}, "max_episode_steps"),
        ({"standing_start_probability": 1.5}, "standing_start_probability"),
        ({"disturbance_ranges": {"max_wind_speed": -1.0}}, "max_wind_speed"),
        ({"disturbance_ranges": {"wind_frequency": (2.0, 1.0)}}, "wind_frequency"),
        ({"reference_ranges": {"speed": (-1.0, 1.0)}}, "speed"),
        ({"reference_ranges": {"bogus": 1}}, "reference_ranges"),
        ({"reward": {"error_scale": 0.0}}, "error_scale"),
        ({"colour": "red"}, "colour"),
    ],
)
def test_bad_arguments_name_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        WMRSlipEnv(**kwargs)


def test_reset_options_override_the_draw():
    env = WMRSlipEnv()
    _, info = env.reset(seed=1, options={"trajectory": "circle", "k_t": 0.1, "k_s": -0.1, "omega_s": 0.5, "initial_action": (0.0, 0.0)})
    assert (env._disturbance.k_t, env._disturbance.k_s, env._disturbance.omega_s) == (0.1, -0.1, 0.5)
    assert env._reference.drift_x == 0.0 and len(env._reference.amplitude_x) == 1
    assert info["applied_action"] == pytest.approx([0.0, 0.0])
    _, info = env.reset(options={"scenario": "paper", "initial_pose": (0.5, 0.5, 0.0)})
    assert info["pose"] == pytest.approx([0.5, 0.5, 0.0])
    assert info["disturbance"]["omega_s"] == 2.0
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"wind": 3})
    with pytest.raises(ValueError, match="initial_pose"):
        env.reset(options={"initial_pose": (0.0, np.nan, 0.0)})
    with pytest.raises(ValueError, match="scenario"):
        env.reset(options={"scenario": "moon"})


def test_rgb_array_render():
    env = WMRSlipEnv(render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([1.0, 0.0]))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0
    for _ in range(100):
        env.step(np.array([1.0, 0.0]))
    assert len(env._trail) == 102  # the path is kept every step, not only when a frame is drawn
    later = env.render()
    assert not np.array_equal(later, frame)
    env.close()
    with pytest.raises(ValueError, match="render_mode"):
        WMRSlipEnv(render_mode="ascii")
