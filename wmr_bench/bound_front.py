"""The bound's front: the clairvoyant bound (:mod:`wmr_bench.bound`) over a sweep of lambda, and the regret to it.

Each lambda's point is the mean IAE and mean P_avg over the episodes of each episode's bound at that lambda, and its
``j_mean`` = mean J_lam = iae_mean + lam t_f p_avg_mean. Every controller's mean J_lam on those episodes is at least
j_mean (per episode, the bound's J_lam is the lowest found), so every agent's (P_avg, IAE) lies on or above each
lambda's supporting line IAE + lam t_f P_avg = j_mean; the bound's front is their upper envelope, the lower convex
envelope of the points,

    B(P) = max_lam (j_mean_lam - lam t_f P),

and an agent's ``regret_bound`` = its mean IAE / B(its mean P_avg): at least 1 for every agent the solves warm-started
from (by construction), and for any other as far as the solves found the optimum. B passes through each lambda's
point; between two neighbouring points it lies below their chord, the more so the sparser the sweep: ``tightness``
gives the largest chord / B - 1 of a sweep. A point with more P_avg and more IAE than another (dominated; none when each
lambda's point is the best of every lambda's, as :func:`wmr_bench.bound.episode_sweep` keeps them) stays in the file but
not on the front.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from wmr_bench.bound import MAX_ITERATIONS, SOLVES_PER_POINT, WARM_START_AGENTS, Point, bound_group, check_lam

BOUND_LAMBDAS = tuple(float(f"{10.0 ** (-k / 2):.3g}") for k in range(4, 19))
"""1e-2 .. 1e-9, half a decade apart: P_avg from about 8 (tracking barely paid for) to where IAE stops falling."""
REGRET_TOLERANCE = 0.02
"""regret_bound below 1 - this is a contradiction to be reported, not explained (the solves' tolerance is 1e-8 on the
problem, the sweep's tightness about 1 % between neighbouring lambdas)."""


def measure_bound(lams: Sequence[float], seeds: Sequence[int], engine: Any = None, agents: Sequence[str] = WARM_START_AGENTS,
                  solves_per_point: int = SOLVES_PER_POINT, max_iterations: int = MAX_ITERATIONS,
                  env_id: str | None = None) -> dict[str, Any]:  # fmt: skip
    """The bound on ``seeds`` of ``env_id`` (default WMRSlip-v0) at every lambda: ``entries`` (one per lambda, sorted by
    lambda) and ``episodes`` (per episode and lambda: seed, lam, j, iae, p_avg, source, failed solves, every warm-start
    agent's J), ``elapsed_s``.
    ``engine`` (:mod:`wmr_bench.engine`; None: this process) runs the seeds in groups (:func:`wmr_bench.engine.seed_groups`);
    an episode's bound depends on its seed alone."""
    from wmr_bench.engine import seed_groups

    lams = sorted(check_lam(lam) for lam in lams)
    groups = seed_groups(list(seeds), 1 if engine is None else engine.describe()["cpus"])
    started = time.perf_counter()
    arguments = (lams, tuple(agents), solves_per_point, None, max_iterations, env_id)
    if engine is None:
        ran = [bound_group(group, *arguments) for group in groups]
    else:
        ran = [future.result() for future in [engine.submit(bound_group, group, *arguments) for group in groups]]
    points = [point for group in ran for point in group]
    return {"entries": summarise_points(points, lams, episode_seconds()), "episodes": [episode_record(p) for p in points],
            "elapsed_s": round(time.perf_counter() - started, 1)}  # fmt: skip


def episode_record(point: Point) -> dict[str, Any]:
    """One episode's bound at one lambda as the front file keeps it."""
    return {"seed": point.seed, "lam": point.lam, "j": point.j, "iae": point.metrics["iae"], "p_avg": point.metrics["p_avg"],
            "diverged": bool(point.metrics["diverged"]), "source": point.source, "failed_solves": point.failed_solves,
            "solve_s": round(sum(s["seconds"] for s in point.solves), 3), "agents_j": point.agents_j}  # fmt: skip


def episode_seconds() -> float:
    """t_f = K dt [s] of the random scenario's episodes (the env's defaults)."""
    from wmr_gym.scenarios import WMRConfig

    config = WMRConfig()
    return config.max_episode_steps * config.dt


def summarise_points(points: Sequence[Point], lams: Sequence[float], t_f: float) -> list[dict[str, Any]]:
    """Per lambda: mean and 95 % BCa interval of IAE and P_avg over the episodes (:func:`wmr_gym.metrics.mean_ci`),
    j_mean, t_f, solves, failed solves, points kept from a warm start, solve times; and ``dominated``."""
    from wmr_gym.metrics import mean_ci

    entries = []
    for lam in lams:
        mine = [p for p in points if p.lam == lam]
        values = np.array([[p.metrics["iae"], p.metrics["p_avg"], p.j] for p in mine])
        mean, low, high = mean_ci(values)
        seconds = [s["seconds"] for p in mine for s in p.solves]
        entries.append({"lam": lam, "agent": "bound", "n": len(mine), "n_diverged": sum(bool(p.metrics["diverged"]) for p in mine),
                        "iae_mean": float(mean[0]), "iae_ci_low": float(low[0]), "iae_ci_high": float(high[0]),
                        "p_avg_mean": float(mean[1]), "p_avg_ci_low": float(low[1]), "p_avg_ci_high": float(high[1]),
                        "j_mean": float(mean[2]), "t_f": t_f, "privileged": True,
                        "solves": len(seconds), "failed_solves": sum(p.failed_solves for p in mine),
                        "kept_warm_starts": sum(not p.source.startswith("bound") for p in mine),
                        "solve_time_median_s": float(np.median(seconds)) if seconds else None,
                        "solve_time_p99_s": float(np.percentile(seconds, 99)) if seconds else None})  # fmt: skip
    mark_dominated(entries)
    return entries


def mark_dominated(entries: Sequence[dict[str, Any]]) -> None:
    """Set ``dominated`` on each entry, in place: another has no more P_avg and less IAE (none, when each lambda's point is
    the best of every lambda's, :func:`wmr_bench.bound.episode_sweep`)."""
    for entry in entries:
        entry["dominated"] = any(other["p_avg_mean"] <= entry["p_avg_mean"] and other["iae_mean"] < entry["iae_mean"] for other in entries)


def supporting_iae(entries: Sequence[Mapping[str, Any]], p_avg: float) -> float:
    """B(p_avg) = max over the entries of j_mean - lam t_f p_avg (module docstring): no controller's mean IAE at that mean
    P_avg is below it."""
    return max(e["j_mean"] - e["lam"] * e["t_f"] * p_avg for e in entries)


def bound_regret(iae: float, p_avg: float, entries: Sequence[Mapping[str, Any]]) -> float | None:
    """An agent's mean IAE / B(its mean P_avg); None for no entries or where B is not positive."""
    if not entries or not (math.isfinite(p_avg) and p_avg >= 0.0):
        return None
    floor = supporting_iae(entries, p_avg)
    return iae / floor if floor > 0.0 else None


def front_points(entries: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """The entries on the front (not dominated), by increasing P_avg: what a figure draws as the bound."""
    return sorted((e for e in entries if not e.get("dominated", False)), key=lambda e: e["p_avg_mean"])


def tightness(entries: Sequence[Mapping[str, Any]], samples: int = 64) -> float:
    """The largest chord / B - 1 between neighbouring front points (0: the sweep is dense enough that B is the chord)."""
    front = front_points(entries)
    worst = 0.0
    for a, b in zip(front, front[1:]):  # noqa: B905 (pairs of neighbours)
        for share in np.linspace(0.0, 1.0, samples)[1:-1]:
            p = a["p_avg_mean"] + share * (b["p_avg_mean"] - a["p_avg_mean"])
            chord = a["iae_mean"] + share * (b["iae_mean"] - a["iae_mean"])
            worst = max(worst, chord / supporting_iae(entries, p) - 1.0)
    return worst
