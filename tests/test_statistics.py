"""rliable statistics across training seeds (wmr_bench.statistics) against hand computations, and the results reader."""

import json

import numpy as np
import pytest

from wmr_bench.ranking import rank_per_seed
from wmr_bench.results import read_results
from wmr_bench.statistics import TAU, across_runs, aggregates, improvement_probability, performance_profile, probability_of_improvement
from wmr_gym.metrics import METRICS

SCORES = np.array([[0.9, 0.1, 5.0, 0.3], [0.2, 0.7, 0.4, 20.0]])
"""Two training seeds x four episodes of IAE. Sorted: 0.1 0.2 0.3 0.4 | 0.7 0.9 5 20; the middle half is 0.3 0.4 0.7 0.9."""
HAND_IQM = (0.3 + 0.4 + 0.7 + 0.9) / 4  # 0.575
HAND_MEAN = SCORES.sum() / 8  # 3.45


def rows_of(matrix, agent, seeds, p_avg=10.0):
    return [{"agent": agent, "condition": "random", "training_seed": seed, "seed": 100_000 + episode, "iae": float(value),
             "p_avg": p_avg} for seed, line in zip(seeds, matrix, strict=True) for episode, value in enumerate(line)]  # fmt: skip


def test_rliable_iqm_and_mean_of_a_fixed_score_matrix_match_the_hand_computation():
    found = aggregates(SCORES, reps=300)
    assert found["iqm"]["value"] == pytest.approx(HAND_IQM, abs=1e-12)
    assert found["mean"]["value"] == pytest.approx(HAND_MEAN, abs=1e-12)
    for key in ("iqm", "mean"):
        assert found[key]["ci_low"] <= found[key]["value"] <= found[key]["ci_high"]
    assert found["iqm"]["ci_low"] < found["iqm"]["ci_high"]  # runs and episodes resampled: a real interval
    constant = aggregates(np.full((3, 5), 0.25), reps=100)["iqm"]
    assert constant["ci_low"] == constant["value"] == constant["ci_high"] == 0.25


def test_intervals_are_reproducible_and_leave_numpy_global_state_alone():
    np.random.seed(123)  # noqa: NPY002 (rliable's generator is the legacy global one)
    expected = np.random.random()  # noqa: NPY002
    np.random.seed(123)  # noqa: NPY002
    first = aggregates(SCORES, reps=200, seed=4)
    assert np.random.random() == expected  # noqa: NPY002
    assert aggregates(SCORES, reps=200, seed=4) == first


def test_probability_of_improvement_is_rliables_and_matches_a_hand_count():
    from rliable import metrics

    generator = np.random.default_rng(0)
    for runs_x, runs_y in ((5, 1), (3, 4), (1, 1)):
        x = generator.integers(0, 4, size=(runs_x, 30)).astype(float)  # ties included
        y = generator.integers(0, 4, size=(runs_y, 30)).astype(float)
        assert improvement_probability(x, y) == pytest.approx(metrics.probability_of_improvement(x, y), abs=1e-12)
    lower = np.array([[1.0, 2.0], [3.0, 0.5]])  # IAE of 2 seeds on 2 episodes
    other = np.array([[2.0, 1.0]])
    # episode 1: 1 < 2 yes, 3 < 2 no -> 1/2; episode 2: 2 < 1 no, 0.5 < 1 yes -> 1/2; averaged 0.5
    assert probability_of_improvement(lower, other, reps=100)["value"] == pytest.approx(0.5)
    single = probability_of_improvement(np.array([[1.0, 2.0]]), other)
    assert single == {"value": 0.5, "ci_low": None, "ci_high": None}


def test_performance_profile_is_the_fraction_of_scores_below_tau():
    tau = np.array([0.05, 0.35, 1.0, 30.0])
    profile = performance_profile(SCORES, band=True, tau=tau, reps=100)
    assert profile["fraction"] == pytest.approx([0.0, 3 / 8, 6 / 8, 1.0])
    assert all(low <= f <= high for f, low, high in zip(profile["fraction"], profile["ci_low"], profile["ci_high"], strict=True))
    assert "ci_low" not in performance_profile(SCORES, band=False, tau=tau)


def test_across_runs_compares_each_learned_agent_with_fsmc_and_the_best_classical_agent():
    rows = rows_of(SCORES, "ppo", [0, 1]) + rows_of([[1.0, 1.0, 1.0, 1.0]], "fsmc", [None]) \
        + rows_of([[0.05, 0.05, 0.05, 50.0]], "stsmc", [None], p_avg=5.0)  # fmt: skip (less effort: ppo does not dominate it)
    found = across_runs(rows, "random", learned=["ppo"], reps=200)
    assert found["best_classical"] == "fsmc"  # mean 1.0 against stsmc's 12.5
    ppo = found["agents"]["ppo"]
    assert ppo["training_seeds"] == [0, 1] and ppo["iqm"]["value"] == pytest.approx(HAND_IQM)
    assert [s["iae_mean"] for s in ppo["per_seed"]] == pytest.approx([6.3 / 4, 21.3 / 4])
    assert ppo["probability_of_improvement"]["fsmc"]["value"] == pytest.approx(6 / 8)  # 6 of the 8 scores are below 1
    assert list(ppo["probability_of_improvement"]) == ["fsmc"]
    assert found["agents"]["stsmc"]["iqm"] == {"value": pytest.approx(0.05)} and "ci_low" not in found["agents"]["stsmc"]["iqm"]
    assert len(ppo["performance_profile"]["fraction"]) == len(TAU) == len(found["tau"])
    with pytest.raises(ValueError, match="training seed 1 lacks episode 100003"):
        across_runs(rows[:7] + rows[8:], "random", learned=["ppo"])


def test_each_learned_agent_is_also_compared_with_every_classical_agent_it_dominates():
    """A higher mean IAE at no less mean P_avg: kanayama (IAE 30, P_avg 50) is dominated by ppo (mean 3.45, P_avg 10);
    bsmc (IAE 30 at P_avg 5) spends less, so it is not."""
    rows = rows_of(SCORES, "ppo", [0, 1]) + rows_of([[1.0] * 4], "fsmc", [None]) + rows_of([[30.0] * 4], "kanayama", [None], 50.0) \
        + rows_of([[30.0] * 4], "bsmc", [None], 5.0)  # fmt: skip
    ppo = across_runs(rows, "random", learned=["ppo"], reps=200)["agents"]["ppo"]
    assert ppo["dominates"] == ["kanayama"] and list(ppo["probability_of_improvement"]) == ["fsmc", "kanayama"]
    assert ppo["probability_of_improvement"]["kanayama"]["value"] == pytest.approx(1.0)  # every score of ppo is below 30


def test_learned_agents_of_several_seeds_are_compared_with_one_another():
    """The leaderboard's algorithms, one against the other, both ways (P(X < Y) + P(Y < X) = 1 without ties); a learned
    agent of one training seed is compared with no learned agent."""
    rows = rows_of(SCORES, "sac", [0, 1]) + rows_of(SCORES[::-1] * 2, "ppo", [0, 1]) + rows_of([[1.0] * 4], "fsmc", [None]) \
        + rows_of([[0.5] * 4], "shipped", [None])  # fmt: skip
    found = across_runs(rows, "random", learned=["sac", "ppo", "shipped"], reps=200)["agents"]
    sac, ppo = found["sac"]["probability_of_improvement"], found["ppo"]["probability_of_improvement"]
    assert list(sac) == ["fsmc", "ppo"] and list(ppo) == ["fsmc", "sac"]
    assert list(found["shipped"]["probability_of_improvement"]) == ["fsmc"]
    # by hand: per episode, of the 4 pairs of a sac and a ppo score, how many have sac's lower
    hand = np.mean([np.mean([[a < b for b in 2 * SCORES[:, k]] for a in SCORES[:, k]]) for k in range(4)])
    assert sac["ppo"]["value"] == pytest.approx(hand) and sac["ppo"]["value"] + ppo["sac"]["value"] == pytest.approx(1.0)
    assert sac["ppo"]["ci_low"] <= sac["ppo"]["value"] <= sac["ppo"]["ci_high"]


def test_rank_per_seed_summarises_each_training_seed_apart():
    rows = [{**row, "diverged": False, "compute_time_us": 1.0, **{m: row["iae"] for m in ("iae_x", "iae_y", "p_avg", "wheel_effort",
            "chattering", "max_error", "rms_error_last_half")}} for row in rows_of(SCORES, "ppo", [3, 7])]  # fmt: skip
    per_seed = rank_per_seed(rows, learned=["ppo"])["random"]["ppo"]
    assert [(entry["training_seed"], entry["n"]) for entry in per_seed] == [(3, 4), (7, 4)]
    assert per_seed[1]["iae_mean"] == pytest.approx(21.3 / 4)


def test_the_reader_upgrades_schemas_1_to_3_and_refuses_an_unknown_schema(tmp_path):
    row = {"agent": "fsmc", "condition": "paper", "seed": None, **dict.fromkeys(METRICS, 0.4), "steps": 1000, "diverged": False}
    old = {"schema": 1, "settings": {"agents": ["fsmc"]}, "episodes": [row], "ranking": {}}
    (tmp_path / "old.json").write_text(json.dumps(old))
    upgraded = read_results(tmp_path / "old.json")
    assert upgraded["schema"] == 4 and upgraded["upgraded_from_schema"] == 1 and upgraded["protocol"] is None and upgraded["front"] is None
    assert upgraded["episodes"][0]["training_seed"] is None and upgraded["statistics"] is None and "schema 1" in upgraded["statistics_note"]
    (tmp_path / "two.json").write_text(json.dumps({**old, "schema": 2, "per_seed": {}}))
    two = read_results(tmp_path / "two.json")
    assert two["schema"] == 4 and two["upgraded_from_schema"] == 2 and two["protocol"] is None and two["settings"]["user_agents"] == {}
    protocol = {"seeds": [1], "conditions": ["paper"]}
    (tmp_path / "three.json").write_text(json.dumps({**old, "schema": 3, "per_seed": {}, "protocol": protocol}))
    three = read_results(tmp_path / "three.json")
    assert three["schema"] == 4 and three["upgraded_from_schema"] == 3 and three["protocol"]["seeds"] == [1] and three["front"] is None
    (tmp_path / "new.json").write_text(json.dumps({**old, "schema": 5}))
    with pytest.raises(ValueError, match="schema 5 is not one this code reads"):
        read_results(tmp_path / "new.json")
    (tmp_path / "other.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match="no 'schema' field"):
        read_results(tmp_path / "other.json")
