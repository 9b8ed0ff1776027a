"""Run many episodes: every agent on the same episodes, streamed through native vector envs in chunks.

A condition is a scenario at a difficulty. Its seeds run in chunks of at most
:data:`ROBOTS_PER_CHUNK` robots: in a chunk of E seeds, robot a * E + j of one ``WMRSlipVectorEnv``
is agent a on the chunk's episode j, so every agent meets exactly the same slip, wind, reference
and start. Each agent's ``predict`` is called once per period on its own rows.

Memory is flat in the number of episodes: a chunk records only what the metrics need (position
error, applied commands, wheel speeds) in buffers of its own size, reduces each episode to its
metrics (``wmr_gym.metrics.episode_metrics``) as it ends, and drops the buffers with the chunk.
Whole time series (pose, reference, time) are kept only for the episodes the plots draw: each
agent's first :data:`SERIES_KEPT` episodes of each condition.

Only each robot's first episode is recorded: the env autoresets a robot on the period after its
episode ended (NextStep), and from then on its rows are ignored.

Every ``predict`` call is checked and bounded (:func:`wmr_bench.guard.guarded_predict`). An agent whose call fails
raises :class:`~wmr_bench.guard.AgentFailed` naming it, the condition and the step; or, with ``tolerate_failures``
(``wmr bench``), its robots stop being driven (zero commands, their episodes not recorded), every other agent's
episodes go on, and the chunk returns one episode of that agent whose ``failure`` says where and why.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np

from wmr_baselines import check_agent_period
from wmr_bench.guard import DEFAULT_TIMEOUT_S, AgentFailed, Failure, guarded_predict
from wmr_gym import ENV_ID
from wmr_gym.metrics import EpisodeTrace, episode_metrics

ROBOTS_PER_CHUNK = 1024
"""Robots one vector env runs at once (all agents together; at least one seed per chunk): large enough
that numpy's per-call cost is amortised, small enough that a chunk's buffers take about 50 MB."""

SERIES_KEPT = 1
"""Episodes per agent and condition whose whole time series is kept: the first seed's, which the plots draw."""

METRIC_INPUTS = ("position_error", "applied_action", "wheel_speeds")
"""The info entries an episode's metrics are computed from (``EpisodeTrace``)."""

SERIES_INPUTS = ("t", "pose", "ref")
"""The further info entries a kept time series holds."""

PROGRESS_PERIODS = 50
"""A chunk reports its progress (``on_done``) every this many control periods, so a progress bar moves
while a chunk runs (a default condition of 100 seeds is one chunk)."""


@dataclass(frozen=True)
class Condition:
    """A scenario at a difficulty, optionally with one stressor (``wmr_gym.stressors``) at a level,
    of a registered env id, and its name in the ranking (``random@d=0.5``, ``random+latency=2``;
    the default difficulty 1 keeps the bare scenario name)."""

    scenario: str
    difficulty: float = 1.0
    stressor: str | None = None
    level: float = 0.0
    env_id: str = ENV_ID

    @property
    def name(self) -> str:
        name = self.scenario if self.difficulty == 1.0 else f"{self.scenario}@d={self.difficulty:g}"
        return name if self.stressor is None else f"{name}+{self.stressor}={self.level:g}"

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """The environment's arguments for this condition."""
        stressor = {} if self.stressor is None else {self.stressor: self.level}
        return {"scenario": self.scenario, "difficulty": self.difficulty, **stressor}


@dataclass
class Series:
    """One episode's samples over time for the plots, k = 0..K: t (K+1,) [s], pose (K+1, 3)
    (x, y, theta), reference (K+1, 2), error (K+1, 2), applied (K+1, 2) (v, omega)."""

    t: np.ndarray
    pose: np.ndarray
    reference: np.ndarray
    error: np.ndarray
    applied: np.ndarray


@dataclass
class Episode:
    """One agent's episode: its identity, metrics (``wmr_gym.metrics.episode_metrics``), the
    agent's compute time per step, and the time series when kept (the first seed's)."""

    agent: str
    condition: Condition
    seed: int | None
    metrics: dict[str, Any]
    compute_time_us: float
    series: Series | None
    solver: dict[str, Any] | None = None
    privileged: bool = False
    """Whether the agent was given privileged information (``mpc-oracle``): a bound, never ranked first."""
    """An optimizing agent's (one with ``last_fallbacks``, :mod:`wmr_baselines.mpc`): its fallbacks and per-solve times."""
    failure: Failure | None = None
    """Set on the one episode a failed agent's chunk returns (its metrics empty): where and why it failed."""


def run_condition(
    agents: Mapping[str, Any],
    condition: Condition,
    seeds: Sequence[int | None],
    *,
    keep_series: int = SERIES_KEPT,
    robots_per_chunk: int | None = None,
    on_done: Callable[[int], None] | None = None,
    timeout_s: float | None = DEFAULT_TIMEOUT_S,
    tolerate_failures: bool = False,
) -> list[Episode]:
    """Every agent on the episodes ``seeds`` (None: the scenario is deterministic) of ``condition``.

    :param agents: name -> agent with SB3's ``predict(observation (n, obs_dim), state, episode_start,
        deterministic)``; all built with the env's dt.
    :param keep_series: keep the time series of each agent's first ``keep_series`` episodes.
    :param robots_per_chunk: robots per vector env (all agents together; default :data:`ROBOTS_PER_CHUNK`),
        at least one seed per chunk.
    :param on_done: for a progress bar: called with a number of episodes' worth of work done, integers that sum
        to the episodes run (agents x seeds): during a chunk every :data:`PROGRESS_PERIODS` periods in
        proportion to the periods stepped, the rest when the chunk ends.
    :param timeout_s: longest ``predict`` call (None: no limit; :mod:`wmr_bench.guard`).
    :param tolerate_failures: a failed agent's chunk gives one episode with ``failure`` set instead of raising
        :class:`~wmr_bench.guard.AgentFailed` (module docstring).
    :return: the episodes, agent-major (agents in the given order, then seeds).
    """
    names = list(agents)
    if len(seeds) == 0:
        raise ValueError("seeds must hold at least one seed (or None for a deterministic scenario)")
    robots_per_chunk = ROBOTS_PER_CHUNK if robots_per_chunk is None else robots_per_chunk
    if not isinstance(robots_per_chunk, int) or robots_per_chunk < 1:
        raise ValueError(f"robots_per_chunk must be a positive integer, got {robots_per_chunk!r}")
    per_chunk = max(1, robots_per_chunk // len(names))
    by_agent: list[list[Episode]] = [[] for _ in names]
    for first in range(0, len(seeds), per_chunk):
        chunk = seeds[first : first + per_chunk]
        kept = max(0, min(keep_series - first, len(chunk)))
        ran = _run_chunk(agents, condition, chunk, kept, on_done, timeout_s, tolerate_failures)
        for episodes, finished in zip(by_agent, ran, strict=True):
            episodes += finished
    return [episode for episodes in by_agent for episode in episodes]


def per_agent(episodes: Sequence[Episode]) -> dict[str, list[Episode]]:
    """``episodes`` grouped by agent, in the order the agents first appear (:func:`run_condition`'s)."""
    grouped: dict[str, list[Episode]] = {}
    for episode in episodes:
        grouped.setdefault(episode.agent, []).append(episode)
    return grouped


def _run_chunk(agents: Mapping[str, Any], condition: Condition, seeds: Sequence[int | None], kept: int,
               on_done: Callable[[int], None] | None = None, timeout_s: float | None = DEFAULT_TIMEOUT_S,
               tolerate_failures: bool = False) -> list[list[Episode]]:  # fmt: skip
    """Every agent on ``seeds`` in one vector env, keeping the series of the first ``kept`` seeds; per agent, its
    episodes. ``on_done``, ``timeout_s``, ``tolerate_failures``: see :func:`run_condition`."""
    names, count = list(agents), len(seeds)
    n = len(names) * count
    reported = 0
    env = gymnasium.make_vec(condition.env_id, num_envs=n, vectorization_mode="vector_entry_point", **condition.env_kwargs)
    horizon, dt = env.unwrapped.config.max_episode_steps, env.unwrapped.config.dt
    agents = {name: for_loop(agent, env) for name, agent in agents.items()}
    for name, agent in agents.items():
        check_agent_period(name, agent, dt)
    observation, info = env.reset(seed=[seeds[j] for _ in names for j in range(count)])
    series_rows = np.array([a * count + j for a in range(len(names)) for j in range(kept)], dtype=int)
    record = {key: np.empty((n, horizon + 1, *info[key].shape[1:])) for key in METRIC_INPUTS}
    record.update({key: np.empty((len(series_rows), horizon + 1, *info[key].shape[1:])) for key in SERIES_INPUTS})
    _store(record, info, 0, series_rows)
    metrics: list[dict[str, Any] | None] = [None] * n
    states: list[Any] = [None] * len(names)
    episode_start = np.ones(n, dtype=bool)
    ended = np.zeros(n, dtype=bool)
    compute = np.zeros(len(names))
    solving = {a for a, name in enumerate(names) if hasattr(agents[name], "last_fallbacks")}
    fallbacks, solve_times = np.zeros(n, dtype=int), [[] for _ in range(n)]
    failures: dict[int, Failure] = {}
    for step in range(1, horizon + 1):
        action = np.zeros((n, 2))
        for a, name in enumerate(names):
            if a in failures:
                continue  # its robots stand still, unrecorded
            rows = slice(a * count, (a + 1) * count)
            privileged = _privileged(agents[name], env, rows)
            started = time.perf_counter()
            try:
                action[rows], states[a] = guarded_predict(agents[name], observation[rows], states[a], episode_start[rows], ~ended[rows],
                                                          timeout_s, **privileged)  # fmt: skip
            except AgentFailed as failed:
                if not tolerate_failures:
                    raise AgentFailed(f"agent {name!r} failed at step {step} of {condition.name}: {failed}") from None
                failures[a] = Failure(name, condition.name, step, tuple(seeds), str(failed))
                action[rows], ended[rows] = 0.0, True
                continue
            compute[a] += time.perf_counter() - started
            if a in solving:
                fallbacks[rows] += agents[name].last_fallbacks & ~ended[rows]
                for robot, seconds in zip(range(a * count, (a + 1) * count), agents[name].last_solve_times, strict=True):
                    solve_times[robot].append(seconds)
        action[~np.isfinite(action).all(axis=1)] = 0.0  # robots whose episode already ended (guarded_predict checks the others)
        observation, _, terminated, truncated, info = env.step(action)
        _store(record, info, step, series_rows)
        now_ended = (terminated | truncated) & ~ended
        for robot in np.flatnonzero(now_ended):  # reduced to its metrics at once
            trace = EpisodeTrace(*(record[key][robot, : step + 1] for key in METRIC_INPUTS), dt, horizon, bool(terminated[robot]))
            metrics[robot] = episode_metrics(trace)
        episode_start = terminated | truncated
        ended |= now_ended
        if ended.all():
            break
        if on_done is not None and step % PROGRESS_PERIODS == 0:
            worth = n * step // horizon
            on_done(worth - reported)
            reported = worth
    env.close()
    if on_done is not None:
        on_done(n - reported)
    per_step_us = 1e6 * compute / (step * count)
    episodes: list[list[Episode]] = [[] for _ in names]
    for a, failure in failures.items():
        episodes[a].append(Episode(names[a], condition, seeds[0], {}, 0.0, None, failure=failure))
    for robot in range(n):
        a, j = divmod(robot, count)
        if a in failures:
            continue
        series = None
        if j < kept:
            row, k = a * kept + j, metrics[robot]["steps"] + 1
            t, pose, ref = (record[key][row, :k].copy() for key in SERIES_INPUTS)
            series = Series(t, pose, ref, record["position_error"][robot, :k].copy(), record["applied_action"][robot, :k].copy())
        solver = None
        if a in solving:
            used = 1e6 * np.asarray(solve_times[robot][: metrics[robot]["steps"]])
            solver = {"fallbacks": int(fallbacks[robot]), "solve_time_median_us": float(np.median(used)),
                      "solve_time_p99_us": float(np.percentile(used, 99))}  # fmt: skip
        episodes[a].append(Episode(names[a], condition, seeds[j], metrics[robot], float(per_step_us[a]), series, solver,
                                   bool(getattr(agents[names[a]], "privileged", False))))
    return episodes


def for_loop(agent: Any, env: Any) -> Any:
    """The agent for the loop of this condition's ``env``: one with a ``for_env`` method (the ``-predicted`` laws,
    :mod:`wmr_baselines.prediction`) is rebuilt for the env's nominal latency and actuator lag, as
    ``make_agent(name, env=env)`` builds it; any other agent is itself."""
    adapt = getattr(agent, "for_env", None)
    return adapt(env) if callable(adapt) else agent


def _privileged(agent: Any, env: Any, rows: slice) -> dict[str, Any]:
    """``preview=`` for a privileged agent (``agent.privileged``, e.g. ``mpc-oracle``): the env's
    :meth:`~wmr_gym.vector_env.WMRSlipVectorEnv.privileged_preview` of its rows; nothing for any other agent."""
    if not getattr(agent, "privileged", False):
        return {}
    return {"preview": env.unwrapped.privileged_preview(agent.preview_times, rows)}


def _store(record: dict[str, np.ndarray], info: dict[str, Any], step: int, series_rows: np.ndarray) -> None:
    """Write step ``step``'s info into the chunk's buffers (series entries for ``series_rows`` only)."""
    for key in METRIC_INPUTS:
        record[key][:, step] = info[key]
    for key in SERIES_INPUTS:
        record[key][:, step] = info[key][series_rows]
