"""The clairvoyant bound on the real loop (wmr_bench.bound with latency, actuator lag and model mismatch): its model is
the env's own actuation and step, its first L periods the env's pending commands, its effort the env's, its J never
above a warm start's nor above a strong agent it never saw, and bad settings refused in one line."""

from __future__ import annotations

import numpy as np
import pytest

from wmr_bench import bound
from wmr_gym import REALISTIC_ENV_ID

LOOP = {"actuator_lag": 0.03, "model_mismatch": 0.05, "velocity_noise": 0.05, "position_noise": 0.01}
"""Lag and mismatch on (the nominal scenario applies each level itself: delta_r = +5 %, delta_b = -5 %), and noise,
which changes the observation only."""


def env_run(env_kwargs, commands=None, agent="fsmc"):
    """The env's own run of one episode of ``env_kwargs`` (seed 7): ``commands`` (K, 2), or else ``agent``'s, through
    the action box; (commands, poses (K + 1, 3), applied (K + 1, 2), metrics)."""
    from wmr_baselines import make_agent
    from wmr_gym.metrics import EpisodeTrace, episode_metrics

    env, info = bound.env_for([7], env_kwargs)
    box = np.array([env.config.geometry.max_speed, env.config.geometry.max_turn_rate])
    policy, state = make_agent(agent), None
    observation = env.reset(seed=[7])[0]
    record = {key: [info[key][0]] for key in ("pose", "applied_action", "position_error", "wheel_speeds")}
    issued = []
    for k in range(env.config.max_episode_steps):
        if commands is None:
            action, state = policy.predict(observation, state=state, episode_start=np.array([k == 0]), deterministic=True)
            action = np.clip(action, -box, box)
        else:
            action = commands[k][None]
        issued.append(action[0])
        observation, _, terminated, _, info = env.step(action)
        assert not terminated.any()
        for key in record:
            record[key].append(info[key][0])
    series = {key: np.array(values) for key, values in record.items()}
    metrics = episode_metrics(EpisodeTrace(series["position_error"], series["applied_action"], series["wheel_speeds"], env.config.dt,
                                           env.config.max_episode_steps, False))  # fmt: skip
    return np.array(issued), series["pose"], series["applied_action"], metrics


@pytest.mark.parametrize("latency", [0, 1, 3])
def test_the_problems_symbolic_step_replays_the_envs_real_loop_to_its_states(latency):
    kwargs = {"scenario": "nominal", "latency": latency, **LOOP}
    episode = bound.episodes([7], kwargs)[0]
    assert episode.setting.latency == latency and episode.actuators.draws.r_scale == pytest.approx(1.05)
    commands, poses, applied, metrics = env_run(kwargs)
    replay, replay_applied, motors = bound.trajectory(episode, commands)  # the env's own actuation and step, on floats
    assert np.abs(replay - poses).max() < 1e-12 and np.abs(replay_applied - applied).max() < 1e-12
    limit = episode.setting.wheel_speed_limit
    assert np.abs(motors).max() < limit  # the clip never acts here, so the NLP's model (no clip) is exact
    assert np.abs(bound.symbolic_rollout(episode, commands) - poses).max() < 1e-12  # the NLP's own CasADi step
    figures = bound.objective(episode, commands, 1e-5)  # IAE and the effort of the true applied velocity, as the env counts it
    assert figures["iae"] == pytest.approx(metrics["iae"], rel=1e-10) and figures["p_avg"] == pytest.approx(metrics["p_avg"], rel=1e-12)


def test_where_the_env_clips_the_lag_the_bounds_numpy_replay_still_is_the_env():
    kwargs = {"scenario": "paper", "latency": 1, **LOOP}
    episode = bound.episodes([7], kwargs)[0]
    commands, poses, applied, _ = env_run(kwargs, agent="stsmc")  # stsmc commands wheel speeds beyond the limit here
    replay, replay_applied, motors = bound.trajectory(episode, commands)
    assert np.abs(motors).max() == episode.setting.wheel_speed_limit
    assert np.abs(replay - poses).max() < 1e-12 and np.abs(replay_applied - applied).max() < 1e-12


def test_the_first_latency_periods_apply_the_envs_pending_commands():
    kwargs = {"scenario": "nominal", "latency": 3, **LOOP}
    episode = bound.episodes([7], kwargs)[0]
    env, info = bound.env_for([7], kwargs)
    pending = env.privileged_actuators()
    assert pending["pending_v"].shape == (1, 3) and np.ptp(pending["pending_v"]) == 0.0  # the start's command, held
    acting = bound.acting_commands(episode, np.full((episode.setting.periods, 2), 9.0))
    assert np.array(acting[:3]).tolist() == np.stack((pending["pending_v"][0], pending["pending_omega"][0]), axis=1)[::-1].tolist()
    assert np.array(acting[3:]).tolist() == [[9.0, 9.0]] * (episode.setting.periods - 3)  # then the commands, 3 periods late
    commands = env_run(kwargs)[0]
    other = commands.copy()
    other[0] += [0.5, -1.0]  # the first command acts over period 4: poses 0..3 are the pending ones', in the env and the model
    model = [bound.symbolic_rollout(episode, c) for c in (commands, other)]
    real = [env_run(kwargs, c)[1] for c in (commands, other)]
    for poses in (model, real):
        assert np.array_equal(poses[0][:4], poses[1][:4]) and np.abs(poses[0][4] - poses[1][4]).max() > 1e-4
    other[-3:] = [[2.0, 5.0]] * 3  # the last 3 never act
    assert np.array_equal(env_run(kwargs, other)[1], real[1])


def test_on_realistic_episodes_nobody_chose_the_bound_is_below_every_warm_start_and_a_strong_agent_it_never_saw():
    """Warm starts ``stsmc-predicted`` and ``fsmc-realistic-tuned``; ``bsmc-predicted-realistic-tuned``, the realistic
    env's best law on its held-out episodes (docs/results/realistic-tuned), is not among them."""
    from wmr_baselines import make_agent
    from wmr_bench.episodes import Condition, run_condition

    seeds = [int(s) for s in np.random.default_rng(3838).integers(0, 2**31 - 2, size=2)]  # fixed RNG: not picked by looking
    lams = [1e-3, 1e-6]
    points = bound.bound_group(seeds, lams, ("stsmc-predicted", "fsmc-realistic-tuned"), solves_per_point=1, env_id=REALISTIC_ENV_ID)
    strong = run_condition({"best": make_agent("bsmc-predicted-realistic-tuned")}, Condition("random", env_id=REALISTIC_ENV_ID), seeds,
                           keep_series=0)  # fmt: skip
    unseen = {e.seed: e.metrics for e in strong}
    setting = bound.episodes(seeds[:1], env_id=REALISTIC_ENV_ID)[0].setting
    assert setting.actuated
    for point in points:
        assert point.source.startswith("bound") and point.failed_solves == 0, (point.seed, point.lam, point.solves)
        assert point.j <= min(point.agents_j.values()) + 1e-12, (point.seed, point.lam, point.j, point.agents_j)
        assert point.j == pytest.approx(point.metrics["iae"] + point.lam * 10.0 * point.metrics["p_avg"])
        assert point.j < bound.j_of(unseen[point.seed], point.lam, setting), (point.seed, point.lam)


def test_a_setting_the_real_loops_bound_cannot_take_is_refused_in_one_line():
    for call, match in ((lambda: bound.episodes([1], env_id="NoSuchEnv-v0"), "env_id"),
                        (lambda: bound.episodes([1], {"action_scale": "normalized"}, env_id=REALISTIC_ENV_ID), "action_scale"),
                        (lambda: bound.agent_rollouts([1], ("stsmc",), {"latency": 2}), "env_id")):  # fmt: skip
        with pytest.raises(bound.BoundError, match=match) as error:
            call()
        assert "\n" not in str(error.value)
