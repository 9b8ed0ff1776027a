"""Run many episodes at once: every agent on the same episodes, one native vector env per condition.

A condition is a scenario at a difficulty. All agents' robots share one ``WMRSlipVectorEnv``: robot
a * E + j is agent a on episode j (seed ``seeds[j]``), so every agent meets exactly the same slip,
wind, reference and start. Each agent's ``predict`` is called once per period on its own rows.

Only each robot's first episode is recorded: the env autoresets a robot on the period after its
episode ended (NextStep), and from then on its rows are ignored.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np

from wmr_gym import ENV_ID
from wmr_gym.metrics import EpisodeTrace, episode_metrics


@dataclass(frozen=True)
class Condition:
    """A scenario at a difficulty, and its name in the ranking (``random@d=0.5``; the default
    difficulty 1 keeps the bare scenario name)."""

    scenario: str
    difficulty: float = 1.0

    @property
    def name(self) -> str:
        return self.scenario if self.difficulty == 1.0 else f"{self.scenario}@d={self.difficulty:g}"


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


def run_condition(
    agents: Mapping[str, Any],
    condition: Condition,
    seeds: Sequence[int | None],
    *,
    keep_series: int = 1,
    on_done: Callable[[int], None] | None = None,
) -> list[Episode]:
    """Every agent on the episodes ``seeds`` (None: the scenario is deterministic) of ``condition``.

    :param agents: name -> agent with SB3's ``predict(observation (n, obs_dim), state, episode_start,
        deterministic)``; all built with the env's dt.
    :param keep_series: keep the time series of each agent's first ``keep_series`` episodes.
    :param on_done: called with the number of episodes finished (for a progress bar).
    :return: the episodes, agent-major (agents in the given order, then seeds).
    """
    names, count = list(agents), len(seeds)
    if count == 0:
        raise ValueError("seeds must hold at least one seed (or None for a deterministic scenario)")
    n = len(names) * count
    env = gymnasium.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", scenario=condition.scenario,
                             difficulty=condition.difficulty)  # fmt: skip
    horizon, dt = env.unwrapped.config.max_episode_steps, env.unwrapped.config.dt
    observation, info = env.reset(seed=[seeds[j] for _ in names for j in range(count)])
    record = {key: [info[key]] for key in ("position_error", "applied_action", "wheel_speeds", "pose", "ref", "t")}
    states: list[Any] = [None] * len(names)
    episode_start = np.ones(n, dtype=bool)
    ended = np.zeros(n, dtype=bool)
    length = np.full(n, horizon)
    terminated_first = np.zeros(n, dtype=bool)
    compute = np.zeros(len(names))
    for step in range(1, horizon + 1):
        action = np.zeros((n, 2))
        for a, name in enumerate(names):
            rows = slice(a * count, (a + 1) * count)
            started = time.perf_counter()
            action[rows], states[a] = agents[name].predict(observation[rows], state=states[a], episode_start=episode_start[rows],
                                                           deterministic=True)  # fmt: skip
            compute[a] += time.perf_counter() - started
        bad = ~np.isfinite(action).all(axis=1)
        if (bad & ~ended).any():
            robot = int(np.flatnonzero(bad & ~ended)[0])
            raise RuntimeError(f"agent {names[robot // count]!r} returned a non-finite action at step {step} ({condition.name})")
        action[bad] = 0.0  # robots whose episode already ended: their next episode is ignored
        observation, _, terminated, truncated, info = env.step(action)
        for key, values in record.items():
            values.append(info[key])
        now_ended = (terminated | truncated) & ~ended
        length[now_ended] = step
        terminated_first[now_ended] = terminated[now_ended]
        episode_start = terminated | truncated
        ended |= now_ended
        if ended.all():
            break
    env.close()
    stacked = {key: np.stack(values, axis=1) for key, values in record.items()}  # (n, K+1, ...)
    per_step_us = 1e6 * compute / (step * count)
    episodes = []
    for robot in range(n):
        a, j = divmod(robot, count)
        k = length[robot] + 1
        trace = EpisodeTrace(stacked["position_error"][robot, :k], stacked["applied_action"][robot, :k],
                             stacked["wheel_speeds"][robot, :k], dt, horizon, bool(terminated_first[robot]))  # fmt: skip
        series = None
        if j < keep_series:
            series = Series(stacked["t"][robot, :k], stacked["pose"][robot, :k], stacked["ref"][robot, :k],
                            trace.error, trace.applied)  # fmt: skip
        episodes.append(Episode(names[a], condition, seeds[j], episode_metrics(trace), float(per_step_us[a]), series))
    if on_done is not None:
        on_done(n)
    return episodes

