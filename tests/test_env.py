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
from wmr_gym.vector_env import WMRSlipVectorEnv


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


def ground_velocity_from_info(info):
    """(x', y') of eq. 23 from what info shows: pose, applied v, slip velocities and wind."""
    _, _, theta = info["pose"]
    v = info["applied_action"][0]
    d = info["disturbance"]
    along, across = v + d["v_t"], d["v_s"]
    return (along * math.cos(theta) + across * math.sin(theta) + d["p_x"],
            along * math.sin(theta) - across * math.cos(theta) + d["p_y"])  # fmt: skip


@pytest.mark.parametrize("scenario", ["random", "paper"])
def test_every_observation_entry_follows_from_info(scenario):
    """Each of the 16 entries recomputed from info alone: the reference's velocity and acceleration by
    central differences of info["ref"] (dt = 1 ms), the measured velocity by eq. 23 from the pose, the
    applied v and the disturbance info reports; on the paper's circle (eq. 40) also by its closed form."""
    dt = 1e-3
    env = WMRSlipEnv(scenario=scenario, dt=dt)
    obs, info = env.reset(seed=7)
    seen = [(obs, info)]
    for k in range(60):
        obs, _, _, _, info = env.step(np.array([1.2 + 0.3 * math.sin(0.2 * k), -0.4 + 0.1 * k / 60]))
        seen.append((obs, info))
    checked_entries = set()
    for k in (1, 25, 59):
        obs, info = seen[k]
        before, after = seen[k - 1][1]["ref"], seen[k + 1][1]["ref"]
        x, y, theta = info["pose"]
        ref = info["ref"]
        ref_velocity = (after - before) / (2 * dt)
        ref_acceleration = (after - 2 * ref + before) / dt**2
        velocity_x, velocity_y = ground_velocity_from_info(info)
        ref_vx, ref_vy = ref_velocity
        theta_e = math.atan2(ref_vy, ref_vx) - theta
        dx, dy = ref[0] - x, ref[1] - y  # Kanayama's robot-frame error: reference - actual, rotated by -theta
        expected = {
            Obs.ERROR_X: x - ref[0],
            Obs.ERROR_Y: y - ref[1],
            Obs.VELOCITY_ERROR_X: velocity_x - ref_vx,
            Obs.VELOCITY_ERROR_Y: velocity_y - ref_vy,
            Obs.COS_HEADING: math.cos(theta),
            Obs.SIN_HEADING: math.sin(theta),
            Obs.REF_VELOCITY_X: ref_vx,
            Obs.REF_VELOCITY_Y: ref_vy,
            Obs.REF_ACCELERATION_X: ref_acceleration[0],
            Obs.REF_ACCELERATION_Y: ref_acceleration[1],
            Obs.APPLIED_SPEED: info["applied_action"][0],
            Obs.APPLIED_TURN_RATE: info["applied_action"][1],
            Obs.ROBOT_ERROR_X: math.cos(theta) * dx + math.sin(theta) * dy,
            Obs.ROBOT_ERROR_Y: -math.sin(theta) * dx + math.cos(theta) * dy,
            Obs.SIN_HEADING_ERROR: math.sin(theta_e),
            Obs.COS_HEADING_ERROR: math.cos(theta_e),
        }
        for entry, value in expected.items():
            assert obs[entry] == pytest.approx(value, rel=1e-4, abs=1e-4), (k, entry.name)
            checked_entries.add(entry)
        if scenario == "paper":  # x_r = cos t, y_r = sin t
            t = info["t"]
            reference = obs[[Obs.REF_VELOCITY_X, Obs.REF_VELOCITY_Y, Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]]
            np.testing.assert_allclose(reference, [-math.sin(t), math.cos(t), -math.cos(t), -math.sin(t)], atol=1e-6)
    assert checked_entries == set(Obs)
    x_and_y = abs(obs[Obs.REF_ACCELERATION_X] - obs[Obs.REF_ACCELERATION_Y]), abs(obs[Obs.VELOCITY_ERROR_X] - obs[Obs.VELOCITY_ERROR_Y])
    assert min(x_and_y) > 0.01, "x and y entries too alike to tell apart"


def test_the_heading_error_of_a_reference_at_rest_takes_theta_r_zero():
    """atan2's convention where p_r' = 0: theta_r = 0, so theta_e = -theta (wmr_gym.observation.observation_terms)."""
    from wmr_gym.observation import observation_terms

    theta = 0.7
    terms = observation_terms(0.1, 0.2, 0.0, 0.0, math.cos(theta), math.sin(theta), 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)
    assert (terms[Obs.SIN_HEADING_ERROR], terms[Obs.COS_HEADING_ERROR]) == pytest.approx((math.sin(-theta), math.cos(-theta)))
    batch = observation_terms(*(np.array([value, value]) for value in (0.1, 0.2, 0.0, 0.0, math.cos(theta), math.sin(theta))),
                              np.array([0.0, 3.0]), np.zeros(2), np.zeros(2), np.zeros(2), np.ones(2), np.zeros(2))  # fmt: skip
    np.testing.assert_allclose(batch[Obs.SIN_HEADING_ERROR], [math.sin(-theta), math.sin(-theta)], atol=1e-15)


def test_the_reward_is_its_formula_on_the_errors_and_commands_info_shows():
    """r = 1 - tanh((|e_1| + |e_2|) / 0.5) + 0.05 (1 - tanh((v'^2 + omega^2) / 10)) at the default weights, with
    v' = (v_k - v_{k-1}) / dt the rate of the applied forward speed (dt = 20 ms here) and omega the applied turn rate."""
    dt = 0.02
    env = WMRSlipEnv(scenario="paper", dt=dt)
    _, info = env.reset()
    rates = []
    for k in range(80):
        previous_v = info["applied_action"][0]
        _, reward, _, _, info = env.step(np.array([1.0 + 0.8 * math.sin(0.4 * k), 1.5 * math.cos(0.3 * k)]))
        e_1, e_2 = info["position_error"]
        v, omega = info["applied_action"]
        v_rate = (v - previous_v) / dt
        rates.append(abs(v_rate))
        expected = 1.0 - math.tanh((abs(e_1) + abs(e_2)) / 0.5) + 0.05 * (1.0 - math.tanh((v_rate**2 + omega**2) / 10.0))
        assert reward == pytest.approx(expected, rel=1e-12, abs=1e-14), k
    assert max(rates) > 10.0, "v' too small for its 1 / dt to matter"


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
        # wrong types, refused at construction (they used to fail at the first reset or later)
        ({"disturbance_ranges": None}, "disturbance_ranges"),
        ({"reward": "abc"}, "reward"),
        ({"reference_ranges": {"speed": ("0.5", "1.5")}}, "speed"),
        ({"disturbance_ranges": {"wind_frequency": "12"}}, "wind_frequency"),
        ({"trajectories": None}, "trajectories"),
        ({"trajectories": [1]}, "trajectories"),
        ({"standing_start_probability": "0.5"}, "standing_start_probability"),
        ({"difficulty": True}, "difficulty"),
        ({"max_episode_steps": True}, "max_episode_steps"),
        ({"max_episode_steps": 100.0}, "max_episode_steps"),
        ({"r": np.bool_(True)}, "r"),
        # finite extremes that overflowed
        ({"difficulty": 1e40}, "difficulty"),
        ({"disturbance_ranges": {"max_slip_ratio": 1e40}}, "max_slip_ratio"),
        ({"disturbance_ranges": {"max_wind_speed": 1e40}}, "max_wind_speed"),
        ({"disturbance_ranges": {"max_angular_slip": 1e40}}, "max_angular_slip"),
        ({"initial_position_offset": 1e40}, "initial_position_offset"),
        ({"reference_ranges": {"speed": (1.0, 1e20)}}, "speed"),
        ({"reference_ranges": {"circle_radius": (1e-100, 1.0)}}, "circle_radius"),
        ({"dt": 1.7e308}, "dt"),
        ({"initial_heading_offset": 1.7e308}, "initial_heading_offset"),
        ({"max_episode_steps": 10**8}, "max_episode_steps"),
        ({"wheel_speed_limit": 1e40}, "wheel_speed_limit"),
    ],
)
def test_bad_arguments_name_the_parameter(kwargs, name):
    for make in (WMRSlipEnv, WMRSlipVectorEnv):
        with pytest.raises(ValueError, match=name):
            make(**kwargs)


def test_numpy_numbers_are_accepted_and_stored_as_python_numbers():
    env = WMRSlipEnv(max_episode_steps=np.int64(5), difficulty=np.int32(2), dt=np.float32(0.02), disturbance_ranges={"max_wind_speed": 3})
    assert type(env.config.max_episode_steps) is int and type(env.config.difficulty) is float
    assert type(env.config.dt) is float and type(env.config.disturbance_ranges.max_wind_speed) is float
    env.reset(seed=0)
    ends = [env.step(np.array([1.0, 0.0]))[3] for _ in range(5)]
    assert ends == [False] * 4 + [True] and type(ends[-1]) is bool


@pytest.mark.parametrize("steps", [7, 1500])
def test_gym_make_max_episode_steps_is_the_horizon_of_single_and_vector_env(steps):
    env = gym.make("WMRSlip-v0", max_episode_steps=steps, scenario="nominal")
    vector = gym.make_vec("WMRSlip-v0", num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=steps, scenario="nominal")
    env.reset(seed=0)
    vector.reset(seed=0)
    for k in range(1, steps + 1):
        truncated = env.step(np.array([1.0, 1.0], dtype=np.float32))[3]
        vector_truncated = vector.step(np.ones((2, 2)))[3]
        assert truncated == (k == steps) and (vector_truncated == (k == steps)).all(), k
    assert env.spec.max_episode_steps == steps == vector.config.max_episode_steps


def test_gym_make_without_a_time_limit_never_truncates():
    env = gym.make("WMRSlip-v0", max_episode_steps=-1, scenario="nominal")
    env.reset(seed=0)
    assert not any(env.step(np.array([1.0, 1.0], dtype=np.float32))[3] for _ in range(1200))


@pytest.mark.parametrize(
    "options, name",
    [
        ({"k_t": float("nan")}, "k_t"),
        ({"k_s": float("inf")}, "k_s"),
        ({"omega_s": "2"}, "omega_s"),
        ({"omega_s": 1e40}, "omega_s"),
        ({"k_t": True}, "k_t"),
        ({"k_t": None}, "k_t"),
        ({"difficulty": float("inf")}, "difficulty"),
        ({"trajectory": "spiral"}, "trajectory"),
        ({"initial_pose": (0.0, 0.0, 1e300)}, "initial_pose"),
        ({"initial_pose": ("0", "0", "0")}, "initial_pose"),
        ({"initial_action": (100.0, 0.0)}, "initial_action"),
        ({"wind": 3}, "'wind'"),
        ({1: 3}, "1"),
        ("k_t=0.1", "options"),
        ([("k_t", 0.1)], "options"),
    ],
)
def test_a_rejected_reset_names_the_option_and_changes_nothing(options, name):
    env = WMRSlipEnv()
    env.reset(seed=0)
    env.step(np.array([1.0, 0.5]))
    generator, state = env.np_random.bit_generator.state, env._state
    with pytest.raises(ValueError, match=name):
        env.reset(seed=5, options=options)
    assert env.np_random.bit_generator.state == generator and env._state is state
    reference = WMRSlipEnv()
    reference.reset(seed=0)
    reference.step(np.array([1.0, 0.5]))
    np.testing.assert_array_equal(env.reset()[0], reference.reset()[0])  # the next episode is the one it would have been


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True])
def test_bad_seeds_are_refused_by_name(seed):
    with pytest.raises(ValueError, match="seed"):
        WMRSlipEnv().reset(seed=seed)
    np.testing.assert_array_equal(WMRSlipEnv().reset(seed=np.int64(3))[0], WMRSlipEnv().reset(seed=3)[0])


def test_reset_options_override_the_draw():
    env = WMRSlipEnv()
    _, info = env.reset(seed=1, options={"trajectory": "circle", "k_t": 0.1, "k_s": -0.1, "omega_s": 0.5, "initial_action": (0.0, 0.0)})
    assert (env._disturbance.k_t, env._disturbance.k_s, env._disturbance.omega_s) == (0.1, -0.1, 0.5)
    assert env._reference.drift_x == 0.0 and len(env._reference.amplitude_x) == 1
    assert info["applied_action"] == pytest.approx([0.0, 0.0])
    _, info = env.reset(options={"scenario": "paper", "initial_pose": (0.5, 0.5, 0.0)})
    assert info["pose"] == pytest.approx([0.5, 0.5, 0.0])
    assert info["disturbance"]["omega_s"] == 2.0
    with pytest.raises(ValueError, match="unknown reset option.*'wind'"):
        env.reset(options={"wind": 3})
    with pytest.raises(ValueError, match="initial_pose"):
        env.reset(options={"initial_pose": (0.0, np.nan, 0.0)})
    with pytest.raises(ValueError, match="scenario"):
        env.reset(options={"scenario": "moon"})


