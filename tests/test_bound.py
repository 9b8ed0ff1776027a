"""The clairvoyant bound (wmr_bench.bound): its model is the env's step, its figures the benchmark's own, its J never above
a warm-start agent's, a known answer, and bad input refused in one line."""

from __future__ import annotations

import numpy as np
import pytest

from wmr_bench import bound

SEED = 100000


@pytest.fixture(scope="module")
def held_out():
    """One held-out episode and the warm-start agents' rollouts of it (their commands and the env's metrics)."""
    episode = bound.episodes([SEED])[0]
    return episode, bound.agent_rollouts([SEED], ("fsmc", "stsmc-tuned"))[SEED]


def test_the_problems_symbolic_step_replays_an_agents_commands_to_the_envs_states(held_out):
    from wmr_baselines import make_agent
    from wmr_bench.episodes import Condition, run_condition

    episode, _ = held_out
    ran = run_condition({"stsmc": make_agent("stsmc")}, Condition("random"), [SEED], keep_series=1)[0]
    commands, poses = ran.series.applied[1:], ran.series.pose
    assert len(commands) == episode.setting.periods
    assert np.abs(bound.symbolic_rollout(episode, commands) - poses).max() < 1e-9  # the NLP's own step (CasADi), from the start
    assert np.abs(bound.rollout(episode, commands) - poses).max() < 1e-9  # the same function on floats
    assert np.abs(episode.reference - (poses[:, :2] - ran.series.error)).max() < 1e-9  # the reference the env scored against
    figures = bound.objective(episode, commands, 1e-5)  # the benchmark's IAE and P_avg (eq. 42), from the replay
    assert figures["iae"] == pytest.approx(ran.metrics["iae"], rel=1e-9)
    assert figures["p_avg"] == pytest.approx(ran.metrics["p_avg"], rel=1e-12)


def test_a_solve_beats_its_warm_start_and_the_env_scores_its_commands_as_the_problem_does(held_out):
    episode, rollouts = held_out
    lam = 1e-5
    start = min(rollouts, key=lambda c: bound.j_of(c.metrics, lam, episode.setting))
    result = bound.solve(episode, lam, start.commands)
    assert result.success, result.status
    predicted = bound.objective(episode, result.commands, lam)
    measured = bound.env_metrics([SEED], [result.commands])[0]
    assert not measured["diverged"] and measured["iae"] == pytest.approx(predicted["iae"], rel=1e-9)
    assert bound.j_of(measured, lam, episode.setting) < 0.9 * bound.j_of(start.metrics, lam, episode.setting)


def test_on_the_reference_without_disturbance_the_bound_tracks_exactly_at_the_references_own_effort():
    """The nominal scenario: the circle x_r = cos t, y_r = sin t from (1, 0, pi/2) with (v, omega) = (1, 1) applied, no
    slip, no wind. The exact step integrates a held (v, omega) along an exact arc, so (1, 1) held tracks with IAE 0 at
    P_avg = v'^2 + omega^2 = 1 in the discrete model itself: the discretization adds nothing, and the tolerances are the
    solver's (tol 1e-8 on the scaled problem: IAE within 1e-6 m s, P_avg within 1e-4 of 1)."""
    episode = bound.episodes([0], {"scenario": "nominal"})[0]
    assert np.allclose(episode.start, [1.0, 0.0, np.pi / 2, 1.0, 1.0]) and not episode.slip.any() and not episode.drift.any()
    reference_own = np.tile([1.0, 1.0], (episode.setting.periods, 1))
    assert bound.objective(episode, reference_own, 1e-6)["iae"] < 1e-10  # round-off alone: 1000 arcs of about 1e-16 each
    detuned = reference_own * [0.8, 1.2]  # start the solver away from the answer
    result = bound.solve(episode, 1e-6, detuned)
    figures = bound.objective(episode, result.commands, 1e-6)
    assert result.success and figures["iae"] < 1e-6 and figures["p_avg"] == pytest.approx(1.0, abs=1e-4)


def test_per_episode_and_lambda_the_bound_is_never_above_a_warm_start_agent_on_seeds_nobody_chose():
    seeds = [int(s) for s in np.random.default_rng(35).integers(0, 2**31 - 2, size=2)]  # fixed RNG: not picked by looking
    agents = ("fsmc", "stsmc", "bsmc-tuned")
    points = bound.bound_group(seeds, [1e-3, 1e-6], agents, solves_per_point=1)
    assert len(points) == 4 and {p.seed for p in points} == set(seeds)
    for point in points:
        assert set(point.agents_j) == set(agents)
        assert point.j <= min(point.agents_j.values()) + 1e-12, (point.seed, point.lam, point.j, point.agents_j)
        assert point.j == pytest.approx(point.metrics["iae"] + point.lam * 10.0 * point.metrics["p_avg"])
        assert point.failed_solves == sum(not s["success"] for s in point.solves)
        for other in points:  # no lambda's point below another's supporting line
            if other.seed == point.seed:
                assert point.j <= bound.j_of(other.metrics, point.lam, bound.Setting(1000, 0.01, 0.1, 0.15, 60.0, 10.0)) + 1e-12


@pytest.mark.parametrize("lam", [0.0, -1e-5, float("nan"), float("inf"), "x", None])
def test_a_lambda_that_is_not_positive_is_refused_in_one_line_naming_lam(held_out, lam):
    episode, rollouts = held_out
    with pytest.raises(ValueError, match=r"^lam must be a finite number > 0") as error:
        bound.solve(episode, lam, rollouts[0].commands)
    assert "\n" not in str(error.value)
    with pytest.raises(ValueError, match="^lam must"):
        bound.episode_sweep(episode, [1e-5, lam], rollouts)


def test_an_env_whose_actions_the_bound_does_not_command_is_refused_in_one_line():
    with pytest.raises(bound.BoundError, match="action_scale") as error:  # latency, lag and mismatch: tests/test_bound_loop.py
        bound.episodes([SEED], {"action_scale": "normalized"})
    assert "\n" not in str(error.value)


def test_an_episode_with_no_finite_trajectory_is_an_error_not_a_dropped_point(held_out):
    episode, _ = held_out
    broken = bound.Candidate("broken", np.full((episode.setting.periods, 2), np.nan))
    with pytest.raises(bound.BoundError, match=f"episode {SEED}: no finite trajectory"):
        bound.episode_sweep(episode, [1e-5], [broken])
