"""The stressors (measurement noise, latency, actuator lag, model mismatch) against independent computations."""

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

import wmr_gym
from wmr_gym import Obs, stressors
from wmr_gym.numerics import ArrayMath, ScalarMath
from wmr_gym.sampling import UniformDraws
from wmr_gym.stressors import StressorLevels
from wmr_gym.vector_env import WMRSlipVectorEnv

DT = 0.01


def test_standard_normals_are_independent_standard_normals():
    """60 000 draws per channel: N(0, 1) by Kolmogorov-Smirnov, uncorrelated across channels, steps and keys."""
    keys = np.arange(3000, dtype=np.uint64) * np.uint64(7919) + np.uint64(12345)
    draws = np.stack([np.stack(stressors.standard_normals(ArrayMath, keys, np.full(3000, k))) for k in range(20)])  # (20, 5, 3000)
    for channel in range(stressors.NOISE_CHANNELS):
        sample = draws[:, channel].ravel()
        assert stats.kstest(sample, "norm").pvalue > 1e-3
        assert abs(sample.mean()) < 4.0 / math.sqrt(sample.size) and abs(sample.std() - 1.0) < 0.02
    flat = draws.transpose(1, 0, 2).reshape(stressors.NOISE_CHANNELS, -1)
    off_diagonal = np.corrcoef(flat)[~np.eye(stressors.NOISE_CHANNELS, dtype=bool)]
    assert np.abs(off_diagonal).max() < 0.02
    assert abs(np.corrcoef(draws[:-1].ravel(), draws[1:].ravel())[0, 1]) < 0.02  # successive steps
    assert abs(np.corrcoef(draws[..., :-1].ravel(), draws[..., 1:].ravel())[0, 1]) < 0.02  # neighbouring keys


def test_scalar_and_array_normals_agree_exactly():
    keys, steps = np.array([0, 1, 2**52 + 17], dtype=np.uint64), np.array([0, 5, 999])
    batch = stressors.standard_normals(ArrayMath, keys, steps)
    for i in range(3):
        one = stressors.standard_normals(ScalarMath, int(keys[i]), int(steps[i]))
        assert one == tuple(b[i] for b in batch)


def true_ground_velocity(info: dict) -> tuple[np.ndarray, np.ndarray]:
    """x', y' of eq. 23 written out from info (applied v, heading, slip velocities, wind)."""
    theta, v = info["pose"][:, 2], info["applied_action"][:, 0]
    d = info["disturbance"]
    return (np.cos(theta) * (v + d["v_t"]) + d["v_s"] * np.sin(theta) + d["p_x"],
            np.sin(theta) * (v + d["v_t"]) - d["v_s"] * np.cos(theta) + d["p_y"])  # fmt: skip


def test_noise_on_observed_position_heading_and_velocity_has_the_given_deviations():
    """Observation minus the true value from info, 40 000 samples per channel (paper scenario:
    the levels themselves); reward and info keep the true values."""
    sigma = {"position_noise": 0.02, "heading_noise": 0.05, "velocity_noise": 0.3}
    env = WMRSlipVectorEnv(num_envs=200, scenario="paper", **sigma)
    quiet = WMRSlipVectorEnv(num_envs=200, scenario="paper")
    observation, info = env.reset(seed=5)
    quiet.reset(seed=5)
    noise = {name: [] for name in ("x", "y", "theta", "vx", "vy")}
    for _ in range(200):
        error = observation[:, [Obs.ERROR_X, Obs.ERROR_Y]] - info["position_error"]
        heading = np.arctan2(observation[:, Obs.SIN_HEADING], observation[:, Obs.COS_HEADING]) - info["pose"][:, 2]
        vx, vy = true_ground_velocity(info)
        noise["x"].append(error[:, 0])
        noise["y"].append(error[:, 1])
        noise["theta"].append(np.angle(np.exp(1j * heading)))
        noise["vx"].append(observation[:, Obs.VELOCITY_ERROR_X] + observation[:, Obs.REF_VELOCITY_X] - vx)
        noise["vy"].append(observation[:, Obs.VELOCITY_ERROR_Y] + observation[:, Obs.REF_VELOCITY_Y] - vy)
        action = np.tile([1.0, 1.0], (200, 1))
        observation, reward, _, _, info = env.step(action)
        _, quiet_reward, _, _, quiet_info = quiet.step(action)
        np.testing.assert_array_equal(reward, quiet_reward)  # the reward sees the truth
        np.testing.assert_array_equal(info["position_error"], quiet_info["position_error"])
    expected = {"x": 0.02, "y": 0.02, "theta": 0.05, "vx": 0.3, "vy": 0.3}
    for name, values in noise.items():
        sample = np.concatenate(values)
        assert sample.std() == pytest.approx(expected[name], rel=0.02), name
        assert abs(sample.mean()) < 4.0 * expected[name] / math.sqrt(sample.size), name
        assert stats.kstest(sample / expected[name], "norm").pvalue > 1e-3, name


def test_noise_is_fixed_by_the_seed():
    kwargs = {"position_noise": 0.01, "velocity_noise": 0.1}
    a, b = gym.make("WMRSlip-v0", **kwargs), gym.make("WMRSlip-v0", **kwargs)
    np.testing.assert_array_equal(a.reset(seed=3)[0], b.reset(seed=3)[0])
    np.testing.assert_array_equal(a.step([1.0, 0.0])[0], b.step([1.0, 0.0])[0])
    assert not np.array_equal(a.reset(seed=4)[0], b.reset(seed=3)[0])


@pytest.mark.parametrize("tau", [0.02, 0.3])
def test_actuator_lag_step_response_is_the_first_order_closed_form(tau):
    """From rest, a step of v (omega = 0) or of omega (v = 0): the wheels follow 1 - exp(-t / tau),
    so x(t) = v (t - tau (1 - exp(-t / tau))) on the straight line and theta(t) likewise; the applied
    speed of period k is the period's mean, and the lag's state the closed form at t_k."""
    env = gym.make("WMRSlip-v0", scenario="nominal", actuator_lag=tau)
    options = {"initial_pose": (0.0, 0.0, 0.0), "initial_action": (0.0, 0.0)}
    t = DT * np.arange(1, 101)
    rise = lambda t: t - tau * (1.0 - np.exp(-t / tau))  # noqa: E731, integral of 1 - exp(-t / tau)
    for action, column in (([1.5, 0.0], 0), ([0.0, 2.0], 2)):
        env.reset(options=options)
        poses, applied, motors = [], [], []
        for _ in t:
            _, _, _, _, info = env.step(action)
            poses.append(info["pose"])
            applied.append(info["applied_action"])
            motors.append(env.unwrapped._state.motor_right)
        level = action[0] if column == 0 else action[1]
        np.testing.assert_allclose(np.array(poses)[:, column], level * rise(t), rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(np.array(applied)[:, 0 if column == 0 else 1], level * (rise(t) - rise(t - DT)) / DT, rtol=1e-10)
        wheel = (level if column == 0 else 0.15 * level) / 0.1  # eq. 2-3 inverted, right wheel
        np.testing.assert_allclose(motors, wheel * (1.0 - np.exp(-t / tau)), rtol=1e-10)


def test_actuator_lag_stops_at_the_wheel_limit():
    env = gym.make("WMRSlip-v0", scenario="nominal", actuator_lag=0.05, wheel_speed_limit=20.0)
    env.reset(options={"initial_action": (0.0, 0.0)})
    for _ in range(200):
        _, _, _, _, info = env.step([2.0, 13.0])  # asks for 39.5 rad/s on the right wheel, 0.5 on the left
    assert info["wheel_speeds"][0] == 20.0 and env.unwrapped._state.motor_right == 20.0
    assert info["wheel_speeds"][1] == pytest.approx(0.5)


def applied_sequence(env, actions, seed=None):
    env.reset(seed=seed)
    return np.array([env.step(action)[4]["pose"] for action in actions]), env


@pytest.mark.parametrize("latency", [1, 2, 5])
def test_latency_is_an_exact_shift_of_the_applied_commands(latency):
    """Paper scenario (latency applied as given): the delayed run equals an undelayed run whose
    commands are the start's last command k times, then the same commands."""
    k = np.arange(300)
    actions = np.stack((1.0 + 0.8 * np.sin(0.05 * k), 2.0 * np.cos(0.03 * k)), axis=1)
    delayed, env = applied_sequence(gym.make("WMRSlip-v0", scenario="paper", latency=latency), actions)
    shifted = np.concatenate((np.tile([1.0, 1.0], (latency, 1)), actions[:-latency]))  # the paper's start: (v, omega) = (1, 1)
    reference, _ = applied_sequence(gym.make("WMRSlip-v0", scenario="paper"), shifted)
    np.testing.assert_allclose(delayed, reference, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(env.unwrapped._state.pending_v, actions[::-1][:latency, 0])  # pending, newest first


def test_latency_drawn_per_robot_in_the_random_scenario_shifts_each_robot():
    n, steps = 12, 150
    k = np.arange(steps)
    actions = np.stack((1.0 + 0.8 * np.sin(0.05 * k), 2.0 * np.cos(0.03 * k)), axis=1)
    env = WMRSlipVectorEnv(num_envs=n, latency=3)
    _, info = env.reset(seed=40)
    start = info["applied_action"]
    delays = env._stressors.latency
    assert set(delays.tolist()) == {0, 1, 2, 3}
    applied = np.array([env.step(np.tile(a, (n, 1)))[4]["applied_action"] for a in actions])  # (steps, n, 2)
    for i, d in enumerate(delays):
        expected = np.concatenate((np.tile(start[i], (d, 1)), actions[: steps - d]))
        plain = WMRSlipVectorEnv(num_envs=1)
        plain.reset(seed=[40 + i])
        # same commands through the wheel limits alone: the delayed run's applied commands are shifted
        np.testing.assert_allclose(applied[:, i], [plain.step(a[None])[4]["applied_action"][0] for a in expected], atol=1e-12)


@pytest.mark.parametrize("mismatch", [0.05, 0.2])
def test_model_mismatch_equals_the_true_robot_given_compensated_commands(mismatch):
    """Paper scenario: the true robot has r (1 + m), b (1 - m). Commands u through the nominal map
    on it move it as commands M u on an env built with the true r, b (no mismatch), with
    M = diag(r' / r, (r' / r)(b / b')); the observed applied speed is the nominal odometry."""
    r_true, b_true = 0.1 * (1 + mismatch), 0.15 * (1 - mismatch)
    gain = np.array([r_true / 0.1, r_true / 0.1 * 0.15 / b_true])
    k = np.arange(400)
    commands = np.stack((1.0 + 0.8 * np.sin(0.05 * k), 2.0 * np.cos(0.03 * k)), axis=1)
    mismatched = gym.make("WMRSlip-v0", scenario="paper", model_mismatch=mismatch)
    true_robot = gym.make("WMRSlip-v0", scenario="paper", r=r_true, b=b_true)
    mismatched.reset(options={"initial_action": (0.0, 0.0)})
    true_robot.reset(options={"initial_action": (0.0, 0.0)})
    for command in commands:
        observation, _, _, _, info = mismatched.step(command)
        _, _, _, _, truth = true_robot.step(command * gain)
        np.testing.assert_allclose(info["pose"], truth["pose"], rtol=0, atol=1e-11)
        np.testing.assert_allclose(info["applied_action"], truth["applied_action"], rtol=1e-12)
        np.testing.assert_allclose(observation[[Obs.APPLIED_SPEED, Obs.APPLIED_TURN_RATE]], command, rtol=1e-6)


def test_random_scenario_draws_each_stressor_within_its_level():
    levels = StressorLevels(position_noise=0.1, heading_noise=0.2, velocity_noise=0.3, latency=2, actuator_lag=0.05, model_mismatch=0.1)
    n = 20000
    block = np.random.default_rng(0).random((n, stressors.SAMPLE_DRAWS))
    drawn = stressors.sample(UniformDraws(block), n, levels, DT, randomized=True)
    for name, high in (("position_noise", 0.1), ("heading_noise", 0.2), ("velocity_noise", 0.3)):
        assert stats.kstest(getattr(drawn, name) / high, "uniform").pvalue > 1e-3
    assert np.bincount(drawn.latency).tolist() == pytest.approx([n / 3] * 3, rel=0.05)
    for scale in (drawn.r_scale, drawn.b_scale):
        assert stats.kstest((scale - 0.9) / 0.2, "uniform").pvalue > 1e-3
    tau = 0.05 * block[:, 4]  # the lag's column of the draws
    np.testing.assert_allclose(drawn.lag_decay, np.exp(-DT / tau), rtol=1e-12, atol=0)
    np.testing.assert_allclose(drawn.lag_mean_weight, tau / DT * (1 - np.exp(-DT / tau)), rtol=1e-12, atol=0)
    fixed = stressors.sample(UniformDraws(np.zeros((3, stressors.SAMPLE_DRAWS))), 3, levels, DT, randomized=False)
    assert fixed.latency.tolist() == [2, 2, 2] and fixed.r_scale.tolist() == [1.1] * 3 and fixed.b_scale.tolist() == [0.9] * 3


@pytest.mark.parametrize(
    "kwargs, name",
    [({"position_noise": -0.1}, "position_noise"), ({"heading_noise": float("nan")}, "heading_noise"),
     ({"velocity_noise": float("inf")}, "velocity_noise"), ({"latency": -1}, "latency"), ({"latency": 1.5}, "latency"),
     ({"latency": True}, "latency"), ({"actuator_lag": -0.01}, "actuator_lag"), ({"model_mismatch": 1.0}, "model_mismatch"),
     ({"position_noise": 1e308}, "position_noise"), ({"latency": 10**9}, "latency"), ({"actuator_lag": 1e9}, "actuator_lag")],
)  # fmt: skip
def test_bad_stressor_arguments_raise_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make("WMRSlip-v0", **kwargs)
    with pytest.raises(ValueError, match=name):
        WMRSlipVectorEnv(**kwargs)


def test_the_largest_stressor_levels_keep_the_observation_finite():
    from wmr_gym.stressors import LARGEST_LEVELS

    env = WMRSlipVectorEnv(num_envs=2, **LARGEST_LEVELS)
    observation, _ = env.reset(seed=0)
    for _ in range(20):
        observation, *_ = env.step(np.zeros((2, 2), dtype=np.float32))
    assert np.isfinite(observation).all()


def test_the_realistic_variant_has_every_stressor_on_in_both_envs():
    env = gym.make(wmr_gym.REALISTIC_ENV_ID)
    levels = env.unwrapped.config.stressors
    assert all(getattr(levels, name) > 0 for name in stressors.STRESSOR_ARGUMENTS)
    assert levels == StressorLevels(**wmr_gym.REALISTIC_STRESSORS)
    vector = gym.make_vec(wmr_gym.REALISTIC_ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    assert vector.unwrapped.config.stressors == levels
    first, _ = vector.reset(seed=[8, 9, 10])
    np.testing.assert_allclose(first[1], env.reset(seed=9)[0], rtol=1e-6)


def test_stressors_are_arguments_one_by_one_or_as_a_dict_not_both():
    one_by_one = gym.make("WMRSlip-v0", latency=2, actuator_lag=0.05).unwrapped.config
    as_dict = gym.make("WMRSlip-v0", stressors={"latency": 2, "actuator_lag": 0.05}).unwrapped.config
    assert one_by_one == as_dict and one_by_one.stressors == StressorLevels(latency=2, actuator_lag=0.05)
    with pytest.raises(ValueError, match="stressors"):
        gym.make("WMRSlip-v0", latency=2, stressors={"actuator_lag": 0.05})
    with pytest.raises(ValueError, match="nosuch"):
        gym.make("WMRSlip-v0", stressors={"nosuch": 1})


@pytest.mark.parametrize(
    "kwargs", [{"latency": 2}, {"actuator_lag": 0.05}, {"model_mismatch": 0.1}, {"position_noise": 0.02, "velocity_noise": 0.1}]
)
def test_a_stressor_group_that_is_off_skips_its_arithmetic_and_changes_nothing(kwargs):
    """Without noise, measure draws no normals; without latency, lag and mismatch, actuate is the wheel
    limits alone. Forcing the full paths (zero noise, a lag-free identity actuator) gives the same episodes."""
    fast, full = (WMRSlipVectorEnv(num_envs=4, **kwargs) for _ in range(2))
    object.__setattr__(full.config.stressors, "noisy", True)  # the cached properties, overridden
    object.__setattr__(full.config.stressors, "actuated", True)
    assert fast.config.stressors.active and not (fast.config.stressors.noisy and fast.config.stressors.actuated)
    (obs_fast, _), (obs_full, _) = fast.reset(seed=11), full.reset(seed=11)
    rng = np.random.default_rng(0)
    for _ in range(300):
        assert np.array_equal(obs_fast, obs_full)
        actions = 0.3 * rng.uniform(fast.action_space.low, fast.action_space.high)
        (obs_fast, reward_fast, *_, info_fast), (obs_full, reward_full, *_, info_full) = fast.step(actions), full.step(actions)
        assert np.array_equal(reward_fast, reward_full) and np.array_equal(info_fast["pose"], info_full["pose"])
