"""wmr_train.action_map: the residual over a base agent, the acceleration and the velocity command, in single and
vector envs, their card entries, and their refusal when a model's map is not the one asked for."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import wmr_gym
from wmr_baselines import make_agent
from wmr_gym import SCENARIOS
from wmr_gym.metrics import average_power_terms
from wmr_gym.observation import Obs
from wmr_gym.sb3 import make_sb3_vec_env
from wmr_train.action_map import (
    AccelerationAction,
    AccelerationMap,
    ResidualAction,
    ResidualMap,
    VecAccelerationAction,
    VecResidualAction,
    VecVelocityAction,
    VelocityAction,
    VelocityMap,
    from_description,
)
from wmr_train.agent import LearnedAgent
from wmr_train.card import ModelFileError
from wmr_train.cli import main
from wmr_train.model_store import CARD_DIGEST, digest_line

FAST = ["--n-envs", "4", "--eval-freq", "0", "--checkpoint-freq", "0", "--no-progress-bar"]


def base_rollout(base: str, seed: int, steps: int) -> np.ndarray:
    """Applied actions of ``base`` alone on the random episode ``seed``."""
    env, agent = gym.make(wmr_gym.ENV_ID), make_agent(base)
    observation, _ = env.reset(seed=seed)
    state, applied = None, []
    for _ in range(steps):
        action, state = agent.predict(observation, state=state)
        observation, _, _, _, info = env.step(action)
        applied.append(info["applied_action"])
    return np.array(applied)


def test_zero_residual_is_the_base_agent_exactly() -> None:
    env = ResidualAction(gym.make(wmr_gym.ENV_ID), base="stsmc", bound=[0.3, 2.0])  # stsmc carries a state
    env.reset(seed=7)
    applied = np.array([env.step(np.zeros(2, dtype=np.float32))[4]["applied_action"] for _ in range(300)])
    assert np.array_equal(applied, base_rollout("stsmc", 7, 300))


def test_a_base_limited_to_the_action_box_applies_as_the_base_and_leaves_the_residual_its_reach() -> None:
    """With base_limit the env's box (6 m/s, 40 rad/s), BSMC's command at a standing start (a turn rate of hundreds of
    rad/s) is clipped there first: a zero residual still applies what BSMC alone does (the env clips it the same), the
    base the policy sees lies in the box, and a residual of -1 turns it back by its bound, which unclipped it cannot."""
    env = ResidualAction(gym.make(wmr_gym.ENV_ID), base="bsmc", bound=[0.3, 20.0], observe_base=True, base_limit=[6.0, 40.0])
    policy_input, _ = env.reset(seed=7)
    seen = [policy_input[16:]]
    applied = []
    for _ in range(200):
        policy_input, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
        seen.append(policy_input[16:])
        applied.append(info["applied_action"])
    assert np.array_equal(np.array(applied), base_rollout("bsmc", 7, 200))
    assert (np.abs(np.array(seen)) <= [6.0, 40.0]).all()
    batch = np.stack([gym.make(wmr_gym.ENV_ID).reset(seed=seed)[0] for seed in range(16)]).astype(np.float64)
    raw, _ = make_agent("bsmc").predict(batch)
    beyond = np.abs(raw[:, 1]) > 60.0
    assert beyond.any()  # standing starts where BSMC's turn rate is beyond the box by more than the bound
    limited, unlimited = (ResidualMap("bsmc", [0.3, 20.0], base_limit=limit) for limit in ([6.0, 40.0], None))
    turn_back = -np.sign(raw[:, 1:2]) * [[0.0, 1.0]]
    for residual, reach in ((limited, 20.0), (unlimited, 0.0)):
        _, context, _ = residual.prepare(batch, None, None)
        applied_turn = np.clip(residual.command(batch, context, turn_back)[:, 1], -40.0, 40.0)  # what the env applies
        assert np.allclose(np.abs(applied_turn[beyond]), 40.0 - reach)
    assert limited.describe()["base_limit"] == [6.0, 40.0] and "base_limit" not in unlimited.describe()
    assert from_description(limited.describe(), 0.01).describe() == limited.describe()
    with pytest.raises(ValueError, match="base_limit"):
        ResidualMap("bsmc", [0.3, 20.0], base_limit=[6.0])


def test_vector_residual_restarts_the_base_state_with_each_episode() -> None:
    venv = VecResidualAction(make_sb3_vec_env(3, seed=11, max_episode_steps=50), base="stsmc", bound=[0.3, 2.0])
    observation = venv.reset()
    speeds = []
    for _ in range(50):  # the episodes end at step 50; SB3 resets the robots in that step
        venv.step_async(np.zeros((3, 2)))
        observation, _, done, _ = venv.step_wait()
        speeds.append(observation[:, Obs.APPLIED_SPEED])
    assert done.all()
    env = ResidualAction(gym.make(wmr_gym.ENV_ID, max_episode_steps=50), base="stsmc", bound=[0.3, 2.0])
    env.reset(seed=11)
    single = [env.step(np.zeros(2))[0][Obs.APPLIED_SPEED] for _ in range(49)]
    assert np.array_equal(np.array(speeds)[:49, 0], single)  # robot 0 is the single env seeded 11
    _, fresh = make_agent("stsmc").predict(observation.astype(np.float64))  # the new episodes' base starts afresh
    assert np.array_equal(venv._state, fresh)


def test_residual_is_added_and_bounded() -> None:
    observation, _ = gym.make(wmr_gym.ENV_ID).reset(seed=2)
    batch = observation[None].astype(np.float64)
    residual = ResidualMap("fsmc", [0.2, 1.5])
    base, _ = make_agent("fsmc").predict(batch)
    policy_input, context, _ = residual.prepare(batch, None, None)
    assert np.array_equal(policy_input, batch) and np.allclose(context, base)
    action = residual.command(batch, context, np.array([[0.5, -4.0]]))
    assert np.allclose(action, base + [[0.1, -1.5]], atol=1e-6)  # a_1 = -4 clipped to -1
    seeing = ResidualMap("fsmc", [0.2, 1.5], observe_base=True)
    policy_input, _, _ = seeing.prepare(batch, None, None)
    assert policy_input.shape == (1, 18) and np.allclose(policy_input[:, 16:], base)
    assert seeing.describe()["observe_base"] is True and "observe_base" not in residual.describe()
    assert residual.describe() == {"kind": "residual", "base": "fsmc", "base_gains": {}, "bound": [0.2, 1.5]}
    assert from_description(residual.describe(), 0.01).describe() == residual.describe()
    with pytest.raises(ValueError, match="unknown agent"):
        ResidualMap("pid", [0.1, 1.0])
    with pytest.raises(ValueError, match="residual bound"):
        ResidualMap("fsmc", [0.1])
    with pytest.raises(ValueError, match="kind"):
        from_description({"kind": "teleport"}, 0.01)


def test_the_residual_maps_inverse_gives_the_action_of_a_command_from_the_base_it_observes() -> None:
    """action_of (the targets of a distillation through a residual) inverts command inside the residual's reach, clips
    beyond it, reads the base's command from the policy's input, and needs observe_base to find it there."""
    env, rng = gym.make(wmr_gym.ENV_ID), np.random.default_rng(5)
    batch = np.stack([env.reset(seed=seed)[0] for seed in range(32)]).astype(np.float64)
    seeing = ResidualMap("bsmc", [0.2, 1.5], observe_base=True)
    policy_input, context, _ = seeing.prepare(batch, None, None)
    actions = rng.uniform(-1, 1, size=(32, 2))
    commands = seeing.command(batch, context, actions).astype(np.float64)
    np.testing.assert_allclose(seeing.action_of(policy_input, commands), actions, atol=1e-4)  # float32 commands
    far = seeing.action_of(policy_input, commands + [[1.0, -10.0]])  # beyond the reach of 0.2 m/s, 1.5 rad/s
    assert (far[:, 0] == 1.0).all() and (far[:, 1] == -1.0).all()
    with pytest.raises(ValueError, match="observe_base"):
        ResidualMap("bsmc", [0.2, 1.5]).action_of(batch, commands)


def test_acceleration_command_integrates_v_and_is_the_effort_it_commands() -> None:
    env = AccelerationAction(gym.make(wmr_gym.ENV_ID, scenario="nominal"), max_acceleration=4.0, max_turn_rate=10.0)
    observation, _ = env.reset()
    applied = [[observation[Obs.APPLIED_SPEED], observation[Obs.APPLIED_TURN_RATE]]]
    for _ in range(50):
        observation, _, _, _, info = env.step(np.array([0.5, 0.2]))  # v' = 2 m/s^2, omega = 2 rad/s
        applied.append(info["applied_action"])
    applied = np.array(applied)
    assert np.allclose(np.diff(applied[:, 0]), 2.0 * 0.01, atol=1e-6)  # eq. 12: v_k = v_k-1 + v' dt
    v_rate_squared, omega_squared = average_power_terms(applied, 0.01)
    assert v_rate_squared == pytest.approx(4.0, rel=1e-4) and omega_squared == pytest.approx(4.0, rel=1e-4)
    assert AccelerationMap(4.0, 10.0).describe() == {"kind": "acceleration", "max_acceleration": 4.0, "max_turn_rate": 10.0}


def test_the_acceleration_maps_inverse_gives_the_action_of_a_command() -> None:
    """action_of (the targets of a distillation through this map) inverts command inside the box, clips outside it."""
    mapping, rng = AccelerationMap(4.0, 10.0), np.random.default_rng(3)
    observation = rng.normal(size=(64, 16))
    actions = rng.uniform(-1, 1, size=(64, 2))
    commands = mapping.command(observation, None, actions).astype(np.float64)
    np.testing.assert_allclose(mapping.action_of(observation, commands), actions, atol=1e-4)  # float32 commands
    far = mapping.action_of(observation, commands + [[1.0, 20.0]])  # v' 100 m/s^2 and omega 20 rad/s beyond the box
    assert (far == 1.0).all()


def test_the_acceleration_maps_error_features_are_linear_within_the_scale_and_logarithmic_beyond() -> None:
    mapping, rng = AccelerationMap(4.0, 10.0, error_scale=0.002), np.random.default_rng(4)
    observation = rng.normal(size=(8, 16))
    observation[:, Obs.ERROR_X] = [1e-5, -1e-5, 0.1, 1.0, -1.0, 1e9, 0.0, 2e-3]
    policy_input, context, state = mapping.prepare(observation, "kept", None)
    assert policy_input.shape == (8, 16 + 6) and context is None and state == "kept"
    np.testing.assert_array_equal(policy_input[:, :16], observation)  # the observation itself, then the features
    x = policy_input[:, 16]
    assert x[0] == pytest.approx(1e-5 / 0.002, rel=1e-5) and x[1] == -x[0]  # linear near 0
    assert x[3] - x[2] == pytest.approx(np.log(10.0), rel=1e-3)  # far beyond the scale, a decade more is log(10) more
    low, high = mapping.extra_bounds(None)
    assert x[5] == pytest.approx(high[0]) and (low == -high).all()  # the saturated observation is the box's edge
    np.testing.assert_allclose(policy_input[:, 20], np.arcsinh(observation[:, Obs.VELOCITY_ERROR_X] / 0.02))  # ERROR_RATE 10 /s
    assert mapping.describe()["error_scale"] == 0.002 and "error_scale" not in AccelerationMap(4.0, 10.0).describe()
    assert from_description(mapping.describe(), 0.01).extra_observations == 6
    with pytest.raises(ValueError, match="error_scale"):
        AccelerationMap(4.0, 10.0, error_scale=-1.0)


def test_the_velocity_map_is_the_envs_normalized_box_and_adds_the_same_error_features() -> None:
    """Without features, VelocityAction on the physical env steps exactly as the env built with action_scale='normalized';
    with an error_scale the policy sees the acceleration map's features of the same observation."""
    plain = VelocityAction(gym.make(wmr_gym.ENV_ID))
    normalized = gym.make(wmr_gym.ENV_ID, action_scale="normalized")
    (mapped, _), (reference, _) = plain.reset(seed=11), normalized.reset(seed=11)
    rng = np.random.default_rng(5)
    for _ in range(200):
        action = rng.uniform(-1.2, 1.2, size=2).astype(np.float32)  # beyond the box too: both clip
        (mapped, r1, *_), (reference, r2, *_) = plain.step(action), normalized.step(action)
        np.testing.assert_array_equal(mapped, reference)
        assert r1 == r2
    assert VelocityMap().describe() == {"kind": "velocity", "max_speed": 6.0, "max_turn_rate": 40.0}
    featured, accelerated = VelocityMap(error_scale=0.005), AccelerationMap(error_scale=0.005)
    observation = rng.normal(size=(6, 16))
    np.testing.assert_array_equal(featured.prepare(observation, None, None)[0], accelerated.prepare(observation, None, None)[0])
    assert from_description(featured.describe(), 0.01).extra_observations == 6
    commands = featured.command(observation, None, rng.uniform(-1, 1, size=(6, 2))).astype(np.float64)
    np.testing.assert_allclose(featured.command(observation, None, featured.action_of(observation, commands)), commands, atol=1e-6)
    vector = VecVelocityAction(make_sb3_vec_env(3, seed=2), error_scale=0.005)
    assert vector.reset().shape == (3, 22) and vector.observation_space.shape == (22,)
    with pytest.raises(ValueError, match="max_speed"):
        VelocityMap(max_speed=0.0)


def test_the_error_memory_is_the_errors_exponential_mean_at_any_control_period_and_restarts_with_each_episode() -> None:
    """A constant error e held from t = 0: z(t) = e (1 - exp(-t / tau)), the closed form of tau z' = e - z, after t / dt
    periods at 0.02 s and at 0.01 s alike; an episode's start empties that robot's memory alone."""
    tau, e = 0.5, np.array([[0.004, -0.3]])
    observation = np.zeros((1, 16))
    observation[:, [Obs.ERROR_X, Obs.ERROR_Y]] = e
    for dt in (0.02, 0.01):
        mapping, state = VelocityMap(error_scale=0.005, error_memory=tau, dt=dt), None
        for _ in range(round(0.4 / dt)):
            policy_input, _, state = mapping.prepare(observation, state, None)
        np.testing.assert_allclose(state, e * (1.0 - np.exp(-0.4 / tau)), rtol=1e-12)
        np.testing.assert_allclose(policy_input[:, -2:], np.arcsinh(state / 0.005), rtol=1e-12)  # the errors' log scale
        assert policy_input.shape == (1, 16 + 6 + 2)
    two = np.repeat(observation, 2, axis=0)
    _, _, state = mapping.prepare(two, None, None)
    _, _, state = mapping.prepare(two, state, np.array([True, False]))
    np.testing.assert_allclose(state[0], e[0] * (1.0 - mapping.memory.decay))  # restarted: one period's worth
    np.testing.assert_allclose(state[1], e[0] * (1.0 - mapping.memory.decay**2))
    assert from_description(mapping.describe(), 0.01).describe()["error_memory"] == tau
    vector = VecVelocityAction(make_sb3_vec_env(3, seed=2), error_scale=0.005, error_memory=tau)
    assert vector.reset().shape == (3, 24) and vector.observation_space.shape == (24,)
    assert np.isfinite(vector.observation_space.high).all()
    with pytest.raises(ValueError, match="error_memory"):
        VelocityMap(error_memory=1.0)  # the mean is seen in the errors' log scale
    with pytest.raises(ValueError, match="error_memory"):
        VelocityMap(error_scale=0.005, error_memory=0.0)


def test_the_reference_motion_is_the_unicycle_motion_of_eq_10_11_in_closed_form() -> None:
    """On a circle of radius R at rate W, p_r' = R W (-sin, cos)(W t), p_r'' = -R W^2 (cos, sin)(W t): v_r = R W,
    w_r = W, v_r' = 0 (eq. 10-11); on a line speeding up at a, v_r = |p_r'|, w_r = 0, v_r' = a. A turn rate beyond the
    wheels' reach is clipped to the box the policy's input space gives, and the map keeps its other features."""
    radius, rate, t = 0.8, np.array([-1.5, 0.7, 2.0]), np.array([0.0, 1.3, 4.1])
    observation = np.zeros((3, 16))
    observation[:, Obs.REF_VELOCITY_X] = -radius * rate * np.sin(rate * t)
    observation[:, Obs.REF_VELOCITY_Y] = radius * rate * np.cos(rate * t)
    observation[:, Obs.REF_ACCELERATION_X] = -radius * rate**2 * np.cos(rate * t)
    observation[:, Obs.REF_ACCELERATION_Y] = -radius * rate**2 * np.sin(rate * t)
    mapping = VelocityMap(error_scale=0.005, reference_motion=True, dt=0.02)
    policy_input, _, _ = mapping.prepare(observation, None, None)
    assert policy_input.shape == (3, 16 + 6 + 3)
    np.testing.assert_allclose(policy_input[:, -3:], np.stack((radius * np.abs(rate), rate, np.zeros(3)), axis=1), atol=1e-12)
    line = np.zeros((2, 16))
    reference = [Obs.REF_VELOCITY_X, Obs.REF_VELOCITY_Y, Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]
    line[:, reference] = [[0.6, 0.8, 1.2, 1.6], [0.003, 0.004, 0.3, -0.5]]
    motion = VelocityMap(reference_motion=True).prepare(line, None, None)[0][:, -3:]
    np.testing.assert_allclose(motion[0], [1.0, 0.0, 2.0], atol=1e-12)
    assert motion[1, 1] == -40.0  # (0.003 (-0.5) - 0.004 0.3) / 0.005^2 = -108 rad/s: clipped to the wheels' reach
    low, high = mapping.extra_bounds(None)
    assert (low[-3:] <= policy_input[:, -3:]).all() and (policy_input[:, -3:] <= high[-3:]).all()
    assert from_description(mapping.describe(), 0.01).describe()["reference_motion"] is True
    vector = VecVelocityAction(make_sb3_vec_env(3, seed=2), error_scale=0.005, reference_motion=True)
    assert vector.reset().shape == (3, 25) and vector.observation_space.shape == (25,)
    accelerating = VecAccelerationAction(make_sb3_vec_env(3, seed=2), error_scale=0.005, error_memory=1.0, reference_motion=True)
    assert accelerating.reset().shape == (3, 16 + 6 + 2 + 3)  # the acceleration map's wrappers take both features too
    assert AccelerationAction(gym.make("WMRSlip-v0"), error_scale=0.005, reference_motion=True).action_map.describe() == {
        "kind": "acceleration", "max_acceleration": 10.0, "max_turn_rate": 40.0, "error_scale": 0.005, "reference_motion": True}
    with pytest.raises(ValueError, match="reference_motion"):
        VelocityMap(reference_motion="yes")


def conf(tmp_path: Path, wrapper: dict, extra: dict | None = None, algo: str = "ppo") -> Path:
    document = yaml.safe_load(Path("train/sac.yml" if algo == "sac" else "train/ppo.yml").read_text())
    entry = document[wmr_gym.ENV_ID]
    entry["env_wrapper"] = [wrapper]
    entry["env_kwargs"] = {"reward": {"effort_weight": 0.5, "effort_scale": 300.0, "effort_shape": "linear"}}
    entry.update(extra or {})
    path = tmp_path / "conf.yml"
    path.write_text(yaml.safe_dump(document))
    return path


LEARNERS = {
    "residual": ({"wmr_train.action_map.ResidualAction": {"base": "stsmc", "bound": [0.2, 2.0], "observe_base": True}}, "ppo", None),
    "acceleration": ({"wmr_train.action_map.AccelerationAction": {"max_acceleration": 10.0, "max_turn_rate": 10.0}}, "ppo", None),
    "acceleration-features": ({"wmr_train.action_map.AccelerationAction": {"max_acceleration": 10.0, "max_turn_rate": 10.0,
                                                                           "error_scale": 0.002}}, "ppo", None),  # fmt: skip
    "velocity-features": ({"wmr_train.action_map.VelocityAction": {"error_scale": 0.005}}, "sac", None),
    "velocity-memory": ({"wmr_train.action_map.VelocityAction": {"error_scale": 0.005, "error_memory": 1.0}}, "sac", None),
    "caps": ({"wmr_train.action_scaling.RescaledAction": {}}, "caps-ppo", {"caps_temporal": 0.1, "caps_spatial": 0.1, "caps_sigma": 0.05}),
}


@pytest.mark.parametrize("learner", sorted(LEARNERS))
def test_each_new_learner_trains_and_its_model_acts_finite_everywhere(learner: str, tmp_path: Path) -> None:
    wrapper, algo, extra = LEARNERS[learner]
    out = tmp_path / "run"
    argv = ["--conf-file", str(conf(tmp_path, wrapper, extra, algo)), "--algo", algo, "--total-steps", "1024", "--out", str(out), *FAST]
    assert main(argv) == 0
    selected = out / ("sac" if algo == "sac" else "ppo")
    card = json.loads((selected / "card.json").read_text())
    assert card["algorithm"] == {"ppo": "PPO", "caps-ppo": "CAPSPPO", "sac": "SAC"}[algo]
    assert card["env_kwargs"]["reward"]["effort_shape"] == "linear"
    expected_kind = {"caps": "rescale", "acceleration-features": "acceleration", "velocity-features": "velocity",
                     "velocity-memory": "velocity"}  # fmt: skip
    assert card["action_map"]["kind"] == expected_kind.get(learner, learner)
    agent = make_agent("ppo", model_path=selected)
    for scenario in SCENARIOS:
        env = gym.make_vec(wmr_gym.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", scenario=scenario)
        observation, _ = env.reset(seed=5)
        state, start = None, np.ones(3, dtype=bool)
        for _ in range(100):
            action, state = agent.predict(observation, state=state, episode_start=start)
            assert np.isfinite(action).all(), scenario
            observation, _, terminated, truncated, _ = env.step(action)
            start = terminated | truncated


def test_a_card_with_another_base_bound_or_mode_is_refused(tmp_path: Path) -> None:
    wrapper = {"wmr_train.action_map.ResidualAction": {"base": "stsmc", "bound": [0.2, 2.0]}}
    out = tmp_path / "run"
    assert main(["--conf-file", str(conf(tmp_path, wrapper)), "--total-steps", "512", "--out", str(out), *FAST]) == 0
    model = out / "ppo"
    with pytest.raises(ModelFileError, match="not the expected .*another action mode or base agent"):
        make_agent("residual-stsmc", model_path=Path("train/models/ppo"))  # the shipped PPO acts through a rescaling
    with pytest.raises(ModelFileError, match="not the expected .*another action mode or base agent"):
        LearnedAgent(model, expected_action_map={"kind": "residual", "base": "fsmc"})
    with pytest.raises(ModelFileError, match="not the expected"):
        LearnedAgent(model, expected_action_map={"kind": "acceleration"})
    assert make_agent("residual-stsmc", model_path=model).mapped.base_name == "stsmc"
    card = json.loads((model / "card.json").read_text())
    card["action_map"]["bound"] = [0.5, 2.0]  # a bound the policy was not trained with
    (model / "card.json").write_text(json.dumps(card))
    (model / CARD_DIGEST).write_text(digest_line(model / "card.json"))  # sealed again: the fingerprint, not the digest, refuses it
    with pytest.raises(ModelFileError, match="fingerprint"):
        LearnedAgent(model)
    # resuming into an env with another base is refused
    other = conf(tmp_path, {"wmr_train.action_map.ResidualAction": {"base": "fsmc", "bound": [0.2, 2.0]}})
    resume = ["--resume", str(out / "last_model")]
    assert main(["--conf-file", str(other), "--total-steps", "1024", "--out", str(out), *resume, *FAST]) == 2


def test_every_wrapper_refuses_an_env_that_already_takes_normalized_actions() -> None:
    """The wrappers output physical (v, omega): on action_scale='normalized' the env would scale them again."""
    from wmr_train.action_scaling import RescaledAction, VecRescaledAction

    single = [lambda env: RescaledAction(env), lambda env: ResidualAction(env, base="stsmc", bound=[0.5, 1.0]), AccelerationAction,
              VelocityAction]  # fmt: skip
    vector = [lambda venv: VecRescaledAction(venv), lambda venv: VecResidualAction(venv, base="stsmc", bound=[0.5, 1.0]),
              VecAccelerationAction, VecVelocityAction]  # fmt: skip
    for wrap in single:
        wrap(gym.make(wmr_gym.ENV_ID))  # physical: accepted
        with pytest.raises(ValueError, match="action_scale"):
            wrap(gym.make(wmr_gym.ENV_ID, action_scale="normalized"))
    for wrap in vector:
        wrap(make_sb3_vec_env(2))
        with pytest.raises(ValueError, match="action_scale"):
            wrap(make_sb3_vec_env(2, action_scale="normalized"))
