"""Regret against an achievable front (wmr_bench.regret): 1 on the front, interpolation on a known front."""

from __future__ import annotations

import math

import pytest

from wmr_bench.regret import add_regrets, envelope, front_iae, regret

POWER_LAW = [(p, 0.5 * p**-0.75) for p in (10.0, 20.0, 40.0, 80.0, 160.0)]
"""IAE = 0.5 P^-0.75: a straight line on log-log axes, which the interpolation reproduces exactly between its points."""


def test_an_agent_on_the_front_has_regret_one():
    for p, iae in POWER_LAW:
        assert regret(iae, p, POWER_LAW) == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("p", [12.0, 33.3, 99.0, 150.0])
def test_between_its_points_a_power_law_front_is_interpolated_exactly(p):
    assert front_iae(POWER_LAW, p) == pytest.approx(0.5 * p**-0.75, rel=1e-12)
    assert regret(2 * 0.5 * p**-0.75, p, POWER_LAW) == pytest.approx(2.0, rel=1e-12)


def test_beyond_the_front_its_smallest_error_holds_and_below_it_the_front_says_nothing():
    assert front_iae(POWER_LAW, 1000.0) == POWER_LAW[-1][1]
    assert front_iae(POWER_LAW, 5.0) is None and regret(0.1, 5.0, POWER_LAW) is None
    assert front_iae([], 10.0) is None


def test_dominated_points_are_not_part_of_the_front():
    points = [(10.0, 1.0), (20.0, 1.5), (30.0, 0.5)]  # the second point does worse with more effort
    assert envelope(points) == [(10.0, 1.0), (30.0, 0.5)]
    assert front_iae(points, 20.0) == pytest.approx(math.exp(math.log(1.0) + math.log(2) / math.log(3) * math.log(0.5)))


def test_regrets_are_added_to_every_entry_per_front():
    entries = [{"iae_mean": 0.5 * 40.0**-0.75 * 1.5, "p_avg_mean": 40.0}, {"iae_mean": 1.0, "p_avg_mean": 1.0}]
    add_regrets(entries, {"realistic": [{"p_avg_mean": p, "iae_mean": iae} for p, iae in POWER_LAW],
                          "oracle": [{"p_avg_mean": p, "iae_mean": iae} for p, iae in POWER_LAW]})  # fmt: skip
    assert entries[0]["regret_realistic"] == pytest.approx(1.5) and entries[1]["regret_realistic"] is None
    assert "regret_oracle" not in entries[0]  # the privileged MPC's front ranks nothing: it is no bound
