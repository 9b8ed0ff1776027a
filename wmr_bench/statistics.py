"""Statistics across training runs with rliable (R. Agarwal et al., "Deep Reinforcement Learning at the
Edge of the Statistical Precipice", NeurIPS 2021), on one condition's IAE.

An agent's scores form a matrix (runs x episodes): a learned agent has one run per training seed, a
classical agent one run; the episodes (held-out seeds) are rliable's tasks, the same for every agent.
IAE is lower-better, rliable's scores higher-better, so rliable is handed -IAE where the direction
matters (probability of improvement, performance profiles); IQM and mean are computed on IAE itself.

- IQM (interquartile mean: the mean of the middle 50 % of all runs x episodes scores, ``aggregate_iqm``)
  and mean of every agent; a learned agent's with 95 % stratified-bootstrap intervals over runs *and*
  episodes (``task_bootstrap=True``: a new draw of training seeds and of held-out episodes). A
  classical agent's interval over episodes is the ranking's (``wmr_gym.metrics.mean_ci``).
- Probability of improvement P(X < Y) of each learned agent over FSMC, over the best classical
  agent (lowest mean IAE, tuned gains included) and over every classical agent it dominates (``dominates``:
  a higher mean IAE at no less mean P_avg), and of a learned agent of several training seeds over every other such one
  (the leaderboard's algorithms, one against the other): per episode the Mann-Whitney probability that a run
  of X scores a lower IAE than a run of Y (ties count half), averaged over episodes
  (``rliable.metrics.probability_of_improvement``, computed here with numpy over all episodes at once:
  :func:`improvement_probability`, checked equal to it in the tests), with the 95 % stratified
  independent bootstrap over runs (episodes fixed); a single training seed gives no interval.
- Performance profiles: the fraction of runs x episodes with IAE below tau on a grid of tau, every
  agent; the learned agents' with their 95 % stratified-bootstrap band.

Bootstraps use ``REPS`` resamples from numpy's global generator seeded ``seed`` (rliable draws from
it), restored afterwards, so the figures are reproducible.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

REPS = 1000
CONFIDENCE = 0.95
TAU = np.geomspace(0.01, 20.0, 67)
"""IAE thresholds of the performance profiles [m s]."""


@contextlib.contextmanager
def seeded(seed: int) -> Iterator[None]:
    """numpy's global generator (rliable's) seeded ``seed``, restored on exit."""
    state = np.random.get_state()  # noqa: NPY002 (rliable draws from the legacy global generator)
    np.random.seed(seed)  # noqa: NPY002
    try:
        yield
    finally:
        np.random.set_state(state)  # noqa: NPY002


def score_matrix(rows: Sequence[dict[str, Any]], agent: str, condition: str, metric: str = "iae") -> tuple[np.ndarray, list, list]:
    """(runs x episodes) of ``metric`` for ``agent`` on ``condition``, its runs (training seeds, None for
    a classical agent) and episodes (held-out seeds), both sorted; ValueError unless every run has every episode."""
    cells = {(row["training_seed"], row["seed"]): row[metric] for row in rows if row["agent"] == agent and row["condition"] == condition}
    runs = sorted({run for run, _ in cells}, key=lambda run: (run is not None, run))
    episodes = sorted({episode for _, episode in cells}, key=lambda episode: (episode is not None, episode))
    if not cells:
        raise ValueError(f"no episodes of agent {agent!r} on condition {condition!r}")
    missing = [(run, episode) for run in runs for episode in episodes if (run, episode) not in cells]
    if missing:
        raise ValueError(f"agent {agent!r} on {condition!r}: training seed {missing[0][0]} lacks episode {missing[0][1]}")
    return np.array([[cells[run, episode] for episode in episodes] for run in runs]), runs, episodes


def _interval(point: Any, interval: np.ndarray, index: int = 0) -> dict[str, float]:
    return {"value": float(np.atleast_1d(point)[index]), "ci_low": float(interval[0][index]), "ci_high": float(interval[1][index])}


def aggregates(matrix: np.ndarray, reps: int = REPS, seed: int = 0) -> dict[str, dict[str, float]]:
    """IQM and mean of a (runs x episodes) matrix with their stratified-bootstrap intervals over runs and episodes."""
    from rliable import library, metrics

    def both(scores: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(scores), metrics.aggregate_mean(scores)])

    with seeded(seed):
        points, intervals = library.get_interval_estimates({"x": matrix}, both, reps=reps, task_bootstrap=True,
                                                           confidence_interval_size=CONFIDENCE)  # fmt: skip
    return {"iqm": _interval(points["x"], intervals["x"], 0), "mean": _interval(points["x"], intervals["x"], 1)}


def improvement_probability(x: np.ndarray, y: np.ndarray) -> float:
    """rliable's probability of improvement of scores ``x`` (runs_x x tasks) over ``y`` (runs_y x tasks), higher
    better: per task the Mann-Whitney U / (runs_x runs_y) = P(x > y) + P(x = y) / 2 over all pairs of runs, averaged."""
    above = (x[:, None, :] > y[None, :, :]) + 0.5 * (x[:, None, :] == y[None, :, :])
    return float(above.mean(axis=(0, 1)).mean())


def probability_of_improvement(lower: np.ndarray, other: np.ndarray, reps: int = REPS, seed: int = 0) -> dict[str, float | None]:
    """P(a run of ``lower`` has a lower IAE than a run of ``other`` on an episode), averaged over episodes,
    with rliable's stratified independent bootstrap interval over runs (None for a single run of each)."""
    from rliable import library

    def improvement(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.array([improvement_probability(x, y)])

    if len(lower) == 1 and len(other) == 1:
        return {"value": improvement_probability(-lower, -other), "ci_low": None, "ci_high": None}
    with seeded(seed):
        points, intervals = library.get_interval_estimates({"x": [-lower, -other]}, improvement, reps=reps,
                                                           confidence_interval_size=CONFIDENCE)  # fmt: skip
    return _interval(points["x"], intervals["x"])


def performance_profile(matrix: np.ndarray, band: bool, tau: np.ndarray = TAU, reps: int = REPS, seed: int = 0) -> dict[str, list]:
    """Fraction of runs x episodes with IAE < tau for each tau, with the bootstrap band if ``band``."""
    from rliable import library

    if not band:
        return {"fraction": [float(f) for f in library.score_distributions(-matrix, -tau)]}
    with seeded(seed):
        profiles, bands = library.create_performance_profile({"x": -matrix}, -tau, reps=reps, task_bootstrap=True,
                                                             confidence_interval_size=CONFIDENCE)  # fmt: skip
    return {"fraction": [float(f) for f in profiles["x"]], "ci_low": [float(f) for f in bands["x"][0]],
            "ci_high": [float(f) for f in bands["x"][1]]}  # fmt: skip


def across_runs(rows: Sequence[dict[str, Any]], condition: str, learned: Sequence[str], reference: str = "fsmc",
                reps: int = REPS, seed: int = 0) -> dict[str, Any]:  # fmt: skip
    """results.json's ``statistics`` entry of one condition (see the module docstring).

    :param learned: the agents whose runs are training seeds; every other agent of ``condition`` is classical.
    :param reference: the classical agent each learned agent is compared with besides the best one.
    """
    agents = list(dict.fromkeys(row["agent"] for row in rows if row["condition"] == condition))
    matrices = {agent: score_matrix(rows, agent, condition) for agent in agents}
    effort = {agent: float(score_matrix(rows, agent, condition, "p_avg")[0].mean()) for agent in agents}
    classical = [agent for agent in agents if agent not in learned]
    best = min(classical, key=lambda agent: (float(matrices[agent][0].mean()), agent)) if classical else None
    entries: dict[str, Any] = {}
    for agent in agents:
        matrix, runs, episodes = matrices[agent]
        entry: dict[str, Any] = {"learned": agent in learned, "training_seeds": runs if agent in learned else None,
                                 "episodes": len(episodes)}  # fmt: skip
        if agent not in learned:
            entry.update(iqm={"value": _iqm(matrix)}, mean={"value": float(matrix.mean())})
        else:
            entry.update(aggregates(matrix, reps, seed))
            entry["per_seed"] = [{"training_seed": run, "iae_mean": float(matrix[i].mean()), "iae_iqm": float(_iqm(matrix[i]))}
                                 for i, run in enumerate(runs)]  # fmt: skip
            dominated = [other for other in classical if float(matrices[other][0].mean()) > float(matrix.mean())
                         and effort[other] >= effort[agent]]  # fmt: skip
            several = [other for other in learned if other in matrices and len(matrices[other][1]) > 1]  # of several training seeds
            rivals = [other for other in several if other != agent] if len(runs) > 1 else []
            entry["probability_of_improvement"] = {
                other: {"over": other, **probability_of_improvement(matrix, matrices[other][0], reps, seed)}
                for other in dict.fromkeys(name for name in (reference, best, *dominated, *rivals) if name in matrices)
            }
            entry["best_classical"] = best
            entry["dominates"] = dominated
        entry["performance_profile"] = performance_profile(matrix, band=agent in learned, reps=reps, seed=seed)
        entries[agent] = entry
    return {
        "condition": condition,
        "metric": "iae",
        "method": ("rliable: learned agents' IQM and mean with 95% stratified bootstrap over training seeds and episodes "
                   "(task_bootstrap); probability of improvement P(IAE_X < IAE_Y) per episode, averaged, with the stratified independent "
                   f"bootstrap over training seeds; {reps} resamples, numpy seed {seed}"),  # fmt: skip
        "reference": reference,
        "best_classical": best,
        "tau": [float(t) for t in TAU],
        "agents": entries,
    }


def _iqm(values: np.ndarray) -> float:
    from rliable import metrics

    return float(metrics.aggregate_iqm(values))
