"""The environment's reward: dense, bounded, aligned with the benchmark metrics (IAE and P_avg)."""

from __future__ import annotations

from dataclasses import dataclass

from wmr_gym.numerics import Batch, math_for
from wmr_gym.validation import check_number


@dataclass(frozen=True)
class RewardWeights:
    """r = [1 - tanh((|e_1| + |e_2|) / error_scale)] + effort_weight [1 - tanh((v'^2 + omega^2) / effort_scale)].

    The first term falls with the integrand of IAE (eq. 42), linearly for errors small against
    error_scale [m], and saturates beyond; the second falls with the integrand of P_avg (eq. 42,
    second part, u = (v', omega)) against effort_scale [(m/s^2)^2 + (rad/s)^2]. So r lies in
    [0, 1 + effort_weight]: never negative, so that ending an episode early by diverging (which
    forfeits the rest of the episode's rewards) is never worth more than tracking badly.
    """

    error_scale: float = 0.5
    effort_weight: float = 0.05
    effort_scale: float = 10.0

    def __post_init__(self) -> None:
        for name in ("error_scale", "effort_scale"):
            check_number(f"reward {name}", getattr(self, name))
        check_number("reward effort_weight", self.effort_weight, positive=False)

    def __call__(self, error_x: Batch, error_y: Batch, v_rate: Batch, omega: Batch) -> Batch:
        xp = math_for(error_x)
        tracking = xp.tanh((xp.abs(error_x) + xp.abs(error_y)) / self.error_scale)
        effort = xp.tanh((v_rate * v_rate + omega * omega) / self.effort_scale)
        return (1.0 - tracking) + self.effort_weight * (1.0 - effort)
