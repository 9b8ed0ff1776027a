"""wmr_gym.reward: the effort shapes against hand-computed values, their gradients, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_gym.reward import RewardWeights
from wmr_train.card import fingerprint


def test_each_effort_shape_against_its_formula() -> None:
    # e = (0.1, -0.2), v' = 3, omega = 4: P = 25
    tracking = 1.0 - math.tanh(0.3 / 0.5)
    cases = {
        "tanh": 1.0 - math.tanh(25.0 / 100.0),
        "linear": 1.0 - 25.0 / 100.0,
        "log": 1.0 - math.log(26.0) / math.log(101.0),
    }
    for shape, effort in cases.items():
        weights = RewardWeights(effort_weight=0.5, effort_scale=100.0, effort_shape=shape)
        assert weights(0.1, -0.2, 3.0, 4.0) == pytest.approx(tracking + 0.5 * effort, rel=1e-12), shape
        batch = weights(np.array([0.1, 0.0]), np.array([-0.2, 0.0]), np.array([3.0, 0.0]), np.array([4.0, 0.0]))
        assert batch[0] == pytest.approx(tracking + 0.5 * effort, rel=1e-12) and batch[1] == pytest.approx(1.5), shape


def test_linear_and_log_shapes_reach_zero_at_the_scale_and_stay_non_negative() -> None:
    for shape in ("linear", "log"):
        weights = RewardWeights(error_scale=0.5, effort_weight=1.0, effort_scale=300.0, effort_shape=shape)
        at_scale = weights(0.0, 0.0, math.sqrt(300.0), 0.0)
        beyond = weights(0.0, 0.0, 1000.0, 40.0)
        assert at_scale == pytest.approx(1.0, abs=1e-12) and beyond == pytest.approx(1.0, abs=1e-12), shape
        assert weights(100.0, 100.0, 1000.0, 40.0) >= 0.0


def test_new_shapes_give_effort_a_gradient_where_agents_live() -> None:
    """Between P = 20 and P = 300 (FSMC to the shipped PPO) the default tanh term is flat, the new ones are not."""
    def effort_drop(shape: str, scale: float) -> float:
        weights = RewardWeights(effort_weight=1.0, effort_scale=scale, effort_shape=shape)
        return weights(0.0, 0.0, 0.0, math.sqrt(20.0)) - weights(0.0, 0.0, 0.0, math.sqrt(300.0))

    assert effort_drop("tanh", 10.0) == pytest.approx(1.0 - math.tanh(2.0), abs=1e-6)  # 0.036: spent below P = 20
    assert effort_drop("linear", 500.0) == pytest.approx(280.0 / 500.0)
    assert effort_drop("log", 1e4) == pytest.approx((math.log(301.0) - math.log(21.0)) / math.log(10001.0))


def test_a_zero_effort_weight_turns_the_effort_term_off_and_a_negative_one_is_refused() -> None:
    assert RewardWeights(effort_weight=0.0)(0.1, 0.2, 50.0, 3.0) == pytest.approx(1.0 - math.tanh(0.6))
    with pytest.raises(ValueError, match="^reward effort_weight must be"):
        RewardWeights(effort_weight=-0.1)
    for name in ("error_scale", "effort_scale"):
        with pytest.raises(ValueError, match=f"^reward {name} must be"):
            RewardWeights(**{name: 0.0})


def test_bad_shape_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="effort_shape"):
        RewardWeights(effort_shape="quadratic")


def test_default_shape_keeps_old_fingerprints_and_others_change_them() -> None:
    default = fingerprint({})
    assert fingerprint({"reward": {"effort_shape": "tanh"}}) == default
    assert fingerprint({"reward": {"effort_shape": "linear"}}) != default
    assert fingerprint({}, {"kind": "residual", "base": "stsmc", "base_gains": {}, "bound": [0.1, 1.0]}) != default
