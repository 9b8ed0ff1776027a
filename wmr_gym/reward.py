"""The environment's reward: dense, bounded, aligned with the benchmark metrics (IAE and P_avg)."""

from __future__ import annotations

from dataclasses import dataclass

from wmr_gym.numerics import Batch, math_for
from wmr_gym.validation import check_integer, check_number

EFFORT_SHAPES = ("tanh", "linear", "log")
"""How the effort term falls with P = v'^2 + omega^2 (see :class:`RewardWeights`)."""
OBJECTIVE_UNIT = 0.1
OBJECTIVE_LAMBDA_LIMIT = 1e3
"""The largest ``objective_lambda``: beyond it effort dominates any error by far (the fronts' lambdas end at 1e-2)."""
"""The objective reward's unit [m]: an error |e_1| + |e_2| of 10 cm costs 1 per period (``objective_lambda``)."""


@dataclass(frozen=True)
class RewardWeights:
    """r = [1 - tanh((|e_1| + |e_2|) / error_scale)] + effort_weight * f(v'^2 + omega^2).

    The first term falls with the integrand of IAE (eq. 42), linearly for errors small against
    error_scale [m], and saturates beyond; the second falls with the integrand of P_avg (eq. 42,
    second part, u = (v', omega)), P = v'^2 + omega^2 [(m/s^2)^2 + (rad/s)^2], by ``effort_shape``
    with s = effort_scale:

    - ``"tanh"`` (default): f = 1 - tanh(P / s). Its slope -sech^2(P/s) / s is negligible beyond
      P = 2 s (with s = 10: beyond 20, where every agent lives), so it gives effort no gradient there.
    - ``"linear"``: f = max(0, 1 - P / s), the slope -1/s everywhere below s (a reference effort
      P_ref = s), zero beyond.
    - ``"log"``: f = max(0, 1 - ln(1 + P) / ln(1 + s)), slope -1 / ((1 + P) ln(1 + s)): every
      doubling of the effort costs about the same reward, from P = 1 up to s, where f reaches 0.

    f lies in [0, 1], so r lies in [0, 1 + effort_weight]: never negative, so that ending an
    episode early by diverging (which forfeits the rest of the episode's rewards) is never worth
    more than tracking badly.

    **The objective reward** (``objective_lambda`` = lambda > 0; the fields above are then unused): the
    benchmark's ranked objective J_lambda = IAE + lambda t_f P_avg (eq. 42 both parts; the MPC's cost and
    the bound's, :mod:`wmr_bench.bound`), as a reward whose return is minus it:

        r_k = -(|e_1(k)| + |e_2(k)| + lambda (v'(k)^2 + omega(k)^2)) / e_u,    e_u = OBJECTIVE_UNIT = 0.1 m,

    so sum_k r_k = -J_lambda / (e_u dt) (rectangle rule on the samples k = 1..K, where IAE uses the
    trapezoid: they differ by (|e(0)| - |e(K)|) dt / 2, a constant of the episode's start and its end).
    An episode that ends by divergence (``max_position_error``) is charged, at its last period, the rest
    of the horizon H = ``objective_horizon`` at its final error, (H - K) (|e_1(K)| + |e_2(K)|) / e_u, as the
    IAE holds the error to the horizon (:mod:`wmr_gym.metrics`): that error is beyond the bound
    (|e_1| + |e_2| >= |e| > max_position_error), so diverging never pays. H is the reward's own field
    (default 1000, the registered horizon) because ``gymnasium.make``'s TimeLimit, not the env, holds the
    episode's length; give the same N to both when changing it. lambda = 1e-5 prices effort as the fronts
    do where the agents live (P_avg 20 to 300; :mod:`wmr_bench.regret`).

    **The objective reward in log error** (``objective_error_scale`` = s [m], with ``objective_lambda``; default None,
    the objective reward above): each error |e_i| becomes s asinh(|e_i| / s), which is |e_i| to within 2 % below s / 3
    and logarithmic beyond, so that a learner's value estimates span the millimetres of a steady state and the
    decimetres of a start alike (|e| = 0.3 m costs s asinh(60) = 4.8 s, not 60 s; the divergence charge alike). A
    training reward beside the ranked one: its return is no longer minus J_lambda.
    """

    error_scale: float = 0.5
    effort_weight: float = 0.05
    effort_scale: float = 10.0
    effort_shape: str = "tanh"
    objective_lambda: float | None = None
    objective_horizon: int = 1000
    objective_error_scale: float | None = None

    def __post_init__(self) -> None:
        for name in ("error_scale", "effort_scale"):
            check_number(f"reward {name}", getattr(self, name))
        object.__setattr__(self, "objective_horizon", check_integer("reward objective_horizon", self.objective_horizon, 1, 10**7))
        if self.objective_lambda is not None:
            object.__setattr__(self, "objective_lambda", check_number("reward objective_lambda", self.objective_lambda,
                                                                                  maximum=OBJECTIVE_LAMBDA_LIMIT))
        if self.objective_error_scale is not None:
            if self.objective_lambda is None:
                raise ValueError("reward objective_error_scale needs an objective_lambda: it shapes the objective reward's error term")
            object.__setattr__(self, "objective_error_scale", check_number("reward objective_error_scale", self.objective_error_scale))
        check_number("reward effort_weight", self.effort_weight, positive=False)
        if self.effort_shape not in EFFORT_SHAPES:
            raise ValueError(f"reward effort_shape must be one of {', '.join(EFFORT_SHAPES)}, got {self.effort_shape!r}")

    def __call__(self, error_x: Batch, error_y: Batch, v_rate: Batch, omega: Batch) -> Batch:
        xp = math_for(error_x)
        if self.objective_lambda is not None:
            return -(self._objective_error(error_x, error_y) + self.objective_lambda * (v_rate * v_rate + omega * omega)) / OBJECTIVE_UNIT
        tracking = xp.tanh((xp.abs(error_x) + xp.abs(error_y)) / self.error_scale)
        power = v_rate * v_rate + omega * omega
        if self.effort_shape == "tanh":
            effort = 1.0 - xp.tanh(power / self.effort_scale)
        elif self.effort_shape == "linear":
            effort = xp.maximum(0.0, 1.0 - power / self.effort_scale)
        else:
            effort = xp.maximum(0.0, 1.0 - xp.log1p(power) / xp.log1p(self.effort_scale))
        return (1.0 - tracking) + self.effort_weight * effort

    def divergence_charge(self, error_x: Batch, error_y: Batch, steps: Batch) -> Batch:
        """What the objective reward adds to the last reward of an episode diverged after ``steps`` periods: the rest
        of its horizon at the final error (class docstring)."""
        xp = math_for(error_x)
        return -self._objective_error(error_x, error_y) * xp.maximum(self.objective_horizon - steps, 0) / OBJECTIVE_UNIT

    def _objective_error(self, error_x: Batch, error_y: Batch) -> Batch:
        """The objective reward's error term: |e_1| + |e_2|, or in log error with ``objective_error_scale`` (class docstring)."""
        xp = math_for(error_x)
        if self.objective_error_scale is None:
            return xp.abs(error_x) + xp.abs(error_y)
        s = self.objective_error_scale
        return s * (xp.asinh(xp.abs(error_x) / s) + xp.asinh(xp.abs(error_y) / s))
