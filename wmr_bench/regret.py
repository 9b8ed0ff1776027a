"""Regret: how far an agent is from an IAE-effort front (``wmr front``, :mod:`wmr_bench.front`).

An agent's regret against a front is its mean IAE divided by the front's IAE at the agent's mean P_avg: 1 on the
front, 2 for twice the error the front reaches with the same effort. Two fronts give the ranking's regret
columns (:data:`RANKED_FRONTS`): the clairvoyant ``bound`` (:mod:`wmr_bench.bound_front`), below which no agent
can be, and the ``realistic`` MPC's, a controller from the observation, which an agent may beat (regret below 1
there says so). The privileged MPC's (``oracle``) front stays in the file and the figure, but ranks nothing: it
is neither a bound (plain laws lie below it at low effort) nor a controller one could run. The front is the
lower envelope of its points (mean P_avg, mean IAE), one per effort weight lambda, interpolated linearly in log
P_avg and log IAE (both fronts fall roughly as a power law: a straight line on log-log axes). Beyond the front's
largest P_avg its smallest IAE holds (more effort cannot do worse than the optimizer with less); below its
smallest P_avg the front says nothing and the regret is None.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any


def envelope(points: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """The (P_avg, IAE) points no other point beats on both axes, by increasing P_avg (decreasing IAE)."""
    kept: list[tuple[float, float]] = []
    for p, iae in sorted(points):
        if not kept or iae < kept[-1][1]:
            kept.append((p, iae))
    return kept


def front_iae(points: Sequence[tuple[float, float]], p_avg: float) -> float | None:
    """The front's IAE at effort ``p_avg`` (module docstring), None below its smallest P_avg or for an empty front."""
    front = envelope([(p, iae) for p, iae in points if p > 0.0 and iae > 0.0])
    if not front or not p_avg >= front[0][0]:
        return None
    for (p0, i0), (p1, i1) in zip(front, front[1:]):  # noqa: B905 (pairs of neighbours)
        if p_avg <= p1:
            share = (math.log(p_avg) - math.log(p0)) / (math.log(p1) - math.log(p0))
            return math.exp(math.log(i0) + share * (math.log(i1) - math.log(i0)))
    return front[-1][1]


def regret(iae: float, p_avg: float, points: Sequence[tuple[float, float]]) -> float | None:
    """Mean IAE over the front's IAE at the agent's mean P_avg (None where the front says nothing)."""
    reference = front_iae(points, p_avg)
    return None if reference is None else iae / reference


def front_points(entries: Sequence[dict[str, Any]]) -> list[tuple[float, float]]:
    """(mean P_avg, mean IAE) of a front's entries (``wmr front``'s JSON, one per lambda)."""
    return [(entry["p_avg_mean"], entry["iae_mean"]) for entry in entries]


RANKED_FRONTS = ("bound", "realistic")
"""The fronts whose regret a ranking entry gets."""


def add_regrets(entries: Sequence[dict[str, Any]], fronts: dict[str, Sequence[dict[str, Any]]]) -> None:
    """Set ``regret_<front>`` for the :data:`RANKED_FRONTS` a file holds (``regret_realistic``; ``regret_bound`` to the
    clairvoyant bound's supporting-line envelope, :func:`wmr_bench.bound_front.bound_regret`) on each ranking entry,
    in place."""
    for name, front in ((name, front) for name, front in fronts.items() if name in RANKED_FRONTS):
        if name == "bound":
            from wmr_bench.bound_front import bound_regret

            for entry in entries:
                entry["regret_bound"] = bound_regret(entry["iae_mean"], entry["p_avg_mean"], front)
            continue
        points = front_points(front)
        for entry in entries:
            entry[f"regret_{name}"] = regret(entry["iae_mean"], entry["p_avg_mean"], points)
