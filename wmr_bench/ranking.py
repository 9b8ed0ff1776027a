"""The ranking: per condition, agents sorted by mean IAE, every metric with its 95% CI, the Pareto front.

Input is the list of episode rows of ``results.json`` (one dict per episode, see :func:`episode_row`),
so the ranking can always be recomputed from the rows it was built from.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from wmr_bench.episodes import Episode
from wmr_gym.metrics import METRICS, mean_ci

RANKED = (*METRICS, "compute_time_us")
"""Every per-episode number the ranking summarises by its mean and CI."""

SOLVER_FIELDS = ("fallbacks", "solve_time_median_us", "solve_time_p99_us")
"""An optimizing agent's episode row fields (None for the others): fallbacks to the shifted plan, per-solve times."""

PARETO_AXES = ("iae", "p_avg")
"""The IAE-effort trade-off: tracking error and the paper's effort index, both to be minimised."""


def episode_row(episode: Episode) -> dict[str, Any]:
    """One ``results.json`` episode row: identity, metrics, compute time per step [us]."""
    condition = episode.condition
    return {
        "agent": episode.agent,
        "condition": condition.name,
        "scenario": condition.scenario,
        "difficulty": condition.difficulty,
        "stressor": condition.stressor,
        "stressor_level": condition.level,
        "seed": episode.seed,
        **episode.metrics,
        "compute_time_us": episode.compute_time_us,
        **(episode.solver or dict.fromkeys(SOLVER_FIELDS)),
        "privileged": episode.privileged,
    }


def dominates(q: Sequence[float], p: Sequence[float]) -> bool:
    """Whether point ``q`` is at least as good as ``p`` on both axes (lower is better) and better on one."""
    return q[0] <= p[0] and q[1] <= p[1] and (q[0] < p[0] or q[1] < p[1])


def pareto_front(points: Sequence[tuple[float, float]]) -> list[bool]:
    """For each point, whether no other point :func:`dominates` it."""
    return [not any(dominates(q, p) for q in points) for p in points]


def summarise(rows: Sequence[dict[str, Any]], confidence: float = 0.95) -> dict[str, Any]:
    """One agent's entry from its episode rows: n, divergences, each metric's mean and CI."""
    entry: dict[str, Any] = {"agent": rows[0]["agent"], "n": len(rows), "n_diverged": sum(bool(row["diverged"]) for row in rows)}
    mean, low, high = mean_ci([[row[metric] for metric in RANKED] for row in rows], confidence)  # one bootstrap for all
    for i, metric in enumerate(RANKED):
        entry.update({f"{metric}_mean": float(mean[i]), f"{metric}_ci_low": float(low[i]), f"{metric}_ci_high": float(high[i])})
    entry["privileged"] = bool(rows[0].get("privileged", False))
    solved = [row for row in rows if row.get("fallbacks") is not None]
    if solved:  # an optimizing agent: fallbacks in all, per-solve times as the median over its episodes
        entry["fallbacks"] = int(sum(row["fallbacks"] for row in solved))
        for name in ("solve_time_median_us", "solve_time_p99_us"):
            entry[name] = float(np.median([row[name] for row in solved]))
    return entry


def rank(rows: Iterable[dict[str, Any]], confidence: float = 0.95) -> dict[str, list[dict[str, Any]]]:
    """condition -> agents' entries sorted by mean IAE (ties by name), with ``rank`` and ``pareto``.

    Conditions and agents keep the order of their first row. ``pareto``: on the front of mean IAE
    against mean P_avg (:data:`PARETO_AXES`) among that condition's agents.
    """
    groups: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for row in rows:
        groups.setdefault(row["condition"], {}).setdefault(row["agent"], []).append(row)
    ranking = {}
    for condition, by_agent in groups.items():
        entries = sorted((summarise(agent_rows, confidence) for agent_rows in by_agent.values()),
                         key=lambda entry: (entry["iae_mean"], entry["agent"]))  # fmt: skip
        ranked = [entry for entry in entries if not entry["privileged"]]  # a privileged agent is a bound, never ranked
        front = pareto_front([tuple(entry[f"{axis}_mean"] for axis in PARETO_AXES) for entry in ranked])
        for place, (entry, on_front) in enumerate(zip(ranked, front, strict=True), start=1):
            entry["rank"], entry["pareto"] = place, on_front
        for entry in entries:
            if entry["privileged"]:
                entry["rank"], entry["pareto"] = None, False
        ranking[condition] = ranked + [entry for entry in entries if entry["privileged"]]
    return ranking


def rank_per_seed(rows: Iterable[dict[str, Any]], learned: Sequence[str], confidence: float = 0.95) -> dict[str, dict[str, list]]:
    """condition -> learned agent -> its :func:`summarise` entry per training seed (``training_seed`` added), by seed."""
    groups: dict[str, dict[str, dict[Any, list[dict[str, Any]]]]] = {}
    for row in rows:
        if row["agent"] in learned:
            groups.setdefault(row["condition"], {}).setdefault(row["agent"], {}).setdefault(row["training_seed"], []).append(row)
    return {condition: {agent: [{**summarise(seed_rows, confidence), "training_seed": seed}
                                for seed, seed_rows in sorted(by_seed.items(), key=lambda item: (item[0] is None, item[0]))]
                        for agent, by_seed in by_agent.items()}
            for condition, by_agent in groups.items()}  # fmt: skip
