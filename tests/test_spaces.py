"""The action box (physical or normalized) and the finite observation box."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import wmr_gym
from wmr_gym.actions import physical_action_space, to_physical
from wmr_gym.bounds import NOISE_BOUND, ROUND_OFF
from wmr_gym.env import WMRSlipEnv
from wmr_gym.observation import Obs
from wmr_gym.scenarios import WMRConfig
from wmr_gym.vector_env import WMRSlipVectorEnv

BOUNDS = np.array([6.0, 40.0])


def test_normalized_single_env_is_the_physical_env_with_mapped_actions():
    normalized, physical = WMRSlipEnv(action_scale="normalized"), WMRSlipEnv()
    assert normalized.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    assert physical.action_space.high.tolist() == BOUNDS.tolist()
    assert normalized.observation_space == physical.observation_space
    rng = np.random.default_rng(0)
    for env in (normalized, physical):
        env.reset(seed=3)
    for _ in range(300):
        action = rng.uniform(-1.3, 1.3, 2)  # beyond the box now and then: clipped to it first
        a = normalized.step(action)
        b = physical.step(to_physical(action, BOUNDS))
        assert np.array_equal(a[0], b[0]) and a[1:4] == b[1:4]
        assert np.array_equal(a[4]["applied_action"], b[4]["applied_action"])  # info in physical units either way
    with pytest.raises(ValueError, match="action_scale"):
        WMRSlipEnv(action_scale="unit")


def test_normalized_vector_env_and_sb3_adapter():
    from wmr_gym.sb3 import make_sb3_vec_env

    normalized = WMRSlipVectorEnv(num_envs=4, action_scale="normalized")
    physical = WMRSlipVectorEnv(num_envs=4)
    assert normalized.single_action_space.high.tolist() == [1.0, 1.0]
    assert normalized.action_space.shape == (4, 2)
    normalized.reset(seed=5)
    physical.reset(seed=5)
    rng = np.random.default_rng(1)
    for _ in range(200):
        action = rng.uniform(-1.2, 1.2, (4, 2))
        a, b = normalized.step(action), physical.step(to_physical(action, BOUNDS))
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert make_sb3_vec_env(2, seed=0, action_scale="normalized").action_space.high.tolist() == [1.0, 1.0]


def test_rescaling_wrapper_at_the_bounds_is_the_env_option():
    from wmr_train.action_scaling import RescaledAction

    wrapped = RescaledAction(gym.make(wmr_gym.ENV_ID))
    option = gym.make(wmr_gym.ENV_ID, action_scale="normalized")
    wrapped.reset(seed=2)
    option.reset(seed=2)
    rng = np.random.default_rng(2)
    for _ in range(100):
        action = rng.uniform(-1.1, 1.1, 2).astype(np.float32)
        assert np.array_equal(wrapped.step(action)[0], option.step(action)[0])


def test_checkers_give_no_warning_with_normalized_actions():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning fails
        gym_check_env(WMRSlipEnv(action_scale="normalized"), skip_render_check=True)
        sb3_check_env(WMRSlipEnv(action_scale="normalized"))
    assert np.isfinite(WMRSlipEnv().observation_space.high).all()


def _stepped_observations(num_envs: int, steps: int, seed: int, options=None, **kwargs) -> np.ndarray:
    """Every observation of ``num_envs`` robots over ``steps`` random steps (edge-heavy actions, autoreset)."""
    env = WMRSlipVectorEnv(num_envs=num_envs, autoreset_mode=AutoresetMode.SAME_STEP, max_episode_steps=300, **kwargs)
    rng = np.random.default_rng(seed)
    seen = [env.reset(seed=seed, options=options)[0]]
    high = env.single_action_space.high
    for _ in range(steps):
        action = np.clip(rng.normal(0.0, 0.7, (num_envs, 2)), -1.0, 1.0) * high
        observation, _, _, _, info = env.step(action)
        seen.append(observation)
        if "final_obs" in info:
            seen.append(info["final_obs"][info["_final_obs"]])
    return np.concatenate(seen)


@pytest.mark.parametrize(("options", "kwargs"), [
    (None, {}),
    (None, {"difficulty": 3.0, **wmr_gym.REALISTIC_STRESSORS, "position_noise": 0.3, "velocity_noise": 1.0}),
    ({"k_t": 10.0, "k_s": -10.0, "omega_s": 100.0, "difficulty": 10.0}, {"model_mismatch": 0.5, "max_position_error": 0.3}),
    ({"scenario": "paper"}, {"dt": 0.2, "max_position_error": 1e4}),
])  # fmt: skip
def test_observations_stay_inside_the_declared_box(options, kwargs):
    space = WMRSlipEnv(**kwargs).observation_space
    observations = _stepped_observations(32, 600, seed=7, options=options, **kwargs)
    assert np.isfinite(space.low).all() and np.isfinite(space.high).all()
    outside = (observations < space.low) | (observations > space.high)
    assert not outside.any(), f"entries {sorted({Obs(i).name for i in np.flatnonzero(outside.any(axis=0))})} leave the box"


def test_error_clip_changes_no_observation_of_an_episode():
    """Without noise the observed world-frame error is the true one at every step, the terminal one included,
    although episodes diverge (max_position_error 0.5 m, random actions); a start placed farther off is clipped."""
    env = WMRSlipEnv(max_position_error=0.5)
    rng = np.random.default_rng(4)
    ended = 0
    for episode in range(30):
        observation, info = env.reset(seed=episode)
        while True:
            assert observation[[Obs.ERROR_X, Obs.ERROR_Y]].tolist() == info["position_error"].astype(np.float32).tolist()
            observation, _, terminated, truncated, info = env.step(env.action_space.sample() * rng.uniform(0, 1))
            if terminated or truncated:
                ended += terminated
                assert observation[[Obs.ERROR_X, Obs.ERROR_Y]].tolist() == info["position_error"].astype(np.float32).tolist()
                break
    assert ended > 20
    observation, _ = env.reset(options={"initial_pose": (1e5, -1e5, 0.0)})
    limit = env.config.observation_limits.error
    assert observation[Obs.ERROR_X] == np.float32(limit) and observation[Obs.ERROR_Y] == np.float32(-limit)
    assert env.observation_space.contains(observation)


def test_reference_bounds_are_reached_by_the_extreme_shapes():
    """The reference bounds are suprema: a circle at the top speed on the smallest radius, a figure eight of
    the largest size at the top rate, reach them (up to sampling in time)."""
    circle = {"trajectories": ("circle",), "reference_ranges": {"speed": (3.0, 3.0), "circle_radius": (0.5, 0.5)}}
    figure8 = {"trajectories": ("figure8",), "reference_ranges": {"figure8_size": (5.0, 5.0), "figure8_rate": (2.0, 2.0)}}
    for kwargs, entries, index in ((circle, (Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y), "reference_acceleration"),
                                   (figure8, (Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y), "reference_acceleration"),
                                   (figure8, (Obs.REF_VELOCITY_X, Obs.REF_VELOCITY_Y), "reference_velocity")):  # fmt: skip
        config = WMRConfig.from_kwargs(**kwargs)
        observations = _stepped_observations(8, 400, seed=1, **kwargs)
        reached = np.abs(observations[:, list(entries)]).max()
        bound = getattr(config.observation_limits, index)
        assert bound / (1 + ROUND_OFF) * 0.99 < reached <= bound


def test_noise_bound_is_the_largest_box_muller_normal():
    assert NOISE_BOUND == pytest.approx(np.sqrt(-2.0 * np.log(2.0**-53)))
    assert physical_action_space(WMRConfig().geometry).high.tolist() == BOUNDS.tolist()
