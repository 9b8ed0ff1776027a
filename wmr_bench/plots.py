"""The benchmark's figures (matplotlib, no display needed), each saved atomically as PNG.

- ``xy_paths``: robot paths against the reference (the paper's Fig. 2).
- ``control_signals``: applied v and omega over time (the paper's Fig. 3; chattering shows).
- ``error_over_time``: |e(t)| per agent.
- ``metric_bars``: a metric's mean per agent with its 95% CI, one panel per condition.
- ``performance_profiles``: fraction of episodes with IAE below tau, every agent (rliable's profiles).
- ``metric_against_level``: an agent's mean metric with its CI against a sweep's levels;
  ``iae_vs_difficulty``: IAE against the env's ``difficulty`` knob (the stressor sweeps use the
  former for IAE and P_avg against each stressor's level).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from wmr_bench.episodes import Series
from wmr_gym.atomic import save_figure

DPI = 110
PATH_MARGIN = 1.5
"""How far [m] beyond the reference's extent the XY axes reach, so a diverging path does not hide the others."""


def colours(agents: Sequence[str]) -> dict[str, Any]:
    """One colour per agent, the same in every figure of a run; a tuned variant (``fsmc-tuned``) takes its agent's."""
    from wmr_baselines.tuned import SUFFIX

    palette = [f"C{i}" for i in range(10)]
    bases = [agent for agent in agents if SUFFIX not in agent or agent.split(SUFFIX)[0] not in agents]
    found = {agent: palette[i % len(palette)] for i, agent in enumerate(bases)}
    return {agent: found.get(agent, found.get(agent.split(SUFFIX)[0])) for agent in agents}


def xy_paths(series: Mapping[str, Series], title: str, path: Path, colour: Mapping[str, Any]) -> Path:
    figure = Figure(figsize=(7.2, 6.0), dpi=DPI, layout="constrained")
    axes = figure.subplots()
    reference = next(iter(series.values())).reference
    axes.plot(reference[:, 0], reference[:, 1], "k--", linewidth=1.2, label="reference", zorder=5)  # on top of good trackers
    for agent, s in series.items():
        axes.plot(s.pose[:, 0], s.pose[:, 1], color=colour[agent], linewidth=1.2, label=agent)
        axes.plot(s.pose[0, 0], s.pose[0, 1], "o", color=colour[agent], markersize=4)
    low, high = reference.min(axis=0) - PATH_MARGIN, reference.max(axis=0) + PATH_MARGIN
    axes.set_xlim(low[0], high[0])
    axes.set_ylim(low[1], high[1])
    axes.set_aspect("equal")
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    axes.set_title(title)
    axes.grid(alpha=0.3)
    axes.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    return save_figure(figure, path, bbox_inches="tight")


def control_signals(series: Mapping[str, Series], title: str, path: Path, colour: Mapping[str, Any]) -> Path:
    """One row per agent, applied v (left) and omega (right) over time, so each agent's chattering shows."""
    figure = Figure(figsize=(10.0, 1.0 + 1.6 * len(series)), dpi=DPI, layout="constrained")
    grid = np.atleast_2d(figure.subplots(len(series), 2, sharex=True, squeeze=False))
    for (speed, turn), (agent, s) in zip(grid, series.items(), strict=True):
        speed.plot(s.t, s.applied[:, 0], color=colour[agent], linewidth=0.7)
        turn.plot(s.t, s.applied[:, 1], color=colour[agent], linewidth=0.7)
        speed.set_ylabel(f"{agent}\nv [m/s]")
        turn.set_ylabel("ω [rad/s]")
        for axes in (speed, turn):
            axes.grid(alpha=0.3)
    grid[-1, 0].set_xlabel("t [s]")
    grid[-1, 1].set_xlabel("t [s]")
    figure.suptitle(title)
    return save_figure(figure, path, bbox_inches="tight")


def error_over_time(series: Mapping[str, Series], title: str, path: Path, colour: Mapping[str, Any]) -> Path:
    figure = Figure(figsize=(8.0, 4.0), dpi=DPI, layout="constrained")
    axes = figure.subplots()
    for agent, s in series.items():
        axes.semilogy(s.t, np.maximum(np.hypot(s.error[:, 0], s.error[:, 1]), 1e-6), color=colour[agent], linewidth=1.0, label=agent)
    axes.set_xlabel("t [s]")
    axes.set_ylabel("|e| = |p - p_r| [m]")
    axes.set_title(title)
    axes.grid(alpha=0.3, which="both")
    axes.legend(loc="lower right", fontsize=8, ncol=2)
    return save_figure(figure, path, bbox_inches="tight")


def metric_bars(ranking: Mapping[str, Sequence[dict[str, Any]]], conditions: Sequence[str], metric: str, label: str, path: Path,
                colour: Mapping[str, Any]) -> Path:  # fmt: skip
    """Bars of the mean with the 95% CI as error bars, log scale (the agents differ by decades)."""
    figure = Figure(figsize=(4.0 * len(conditions), 4.0), dpi=DPI, layout="constrained")
    panels = np.atleast_1d(figure.subplots(1, len(conditions)))
    for axes, condition in zip(panels, conditions, strict=True):
        entries = ranking[condition]
        mean = np.array([entry[f"{metric}_mean"] for entry in entries])
        below = mean - np.array([entry[f"{metric}_ci_low"] for entry in entries])
        above = np.array([entry[f"{metric}_ci_high"] for entry in entries]) - mean
        names = [entry["agent"] for entry in entries]
        deterministic = all(entry["n"] == 1 for entry in entries)  # one episode each: no interval to draw
        axes.bar(names, mean, yerr=None if deterministic else np.stack((below, above)), capsize=3, color=[colour[name] for name in names])
        axes.set_yscale("log")
        axes.set_title(condition)
        axes.tick_params(axis="x", rotation=45)
        axes.grid(alpha=0.3, axis="y")
    panels[0].set_ylabel(f"{label} (mean, 95% CI)")
    return save_figure(figure, path, bbox_inches="tight")


def metric_against_level(ranking: Mapping[str, Sequence[dict[str, Any]]], sweep: Mapping[float, str], metric: str, label: str,
                         level_label: str, title: str, path: Path, colour: Mapping[str, Any]) -> Path:  # fmt: skip
    """Each agent's mean ``metric`` with its 95% CI (shaded) against a sweep's levels (level -> condition), log scale."""
    figure = Figure(figsize=(7.0, 4.5), dpi=DPI, layout="constrained")
    axes = figure.subplots()
    levels = np.array(list(sweep))
    for agent in colour:
        entries = [next((e for e in ranking[condition] if e["agent"] == agent), None) for condition in sweep.values()]
        if any(entry is None for entry in entries):
            continue
        mean = np.array([e[f"{metric}_mean"] for e in entries])
        axes.plot(levels, mean, "o-", color=colour[agent], label=agent)
        axes.fill_between(levels, [e[f"{metric}_ci_low"] for e in entries], [e[f"{metric}_ci_high"] for e in entries],
                          color=colour[agent], alpha=0.15)  # fmt: skip
    axes.set_yscale("log")
    axes.set_xlabel(level_label)
    axes.set_ylabel(f"{label} (mean, 95% CI)")
    axes.set_title(title)
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8, ncol=2)
    return save_figure(figure, path, bbox_inches="tight")


def performance_profiles(statistics: Mapping[str, Any], title: str, path: Path, colour: Mapping[str, Any]) -> Path:
    """rliable's score distributions (:mod:`wmr_bench.statistics`): fraction of runs x episodes with IAE < tau
    against tau (log), a line per agent, the learned agents' 95% bootstrap band shaded and their lines thicker."""
    from wmr_baselines.tuned import SUFFIX

    figure = Figure(figsize=(7.5, 4.8), dpi=DPI, layout="constrained")
    axes = figure.subplots()
    tau = np.array(statistics["tau"])
    for agent, entry in statistics["agents"].items():
        profile = entry["performance_profile"]
        learned = entry["learned"]
        axes.plot(tau, profile["fraction"], color=colour.get(agent, "k"), linewidth=2.0 if learned else 1.1,
                  linestyle="--" if SUFFIX in agent else "-", label=agent)  # fmt: skip
        if "ci_low" in profile:
            axes.fill_between(tau, profile["ci_low"], profile["ci_high"], color=colour.get(agent, "k"), alpha=0.2)
    axes.set_xscale("log")
    axes.set_ylim(-0.02, 1.02)
    axes.set_xlabel("tau: IAE threshold [m s]")
    axes.set_ylabel("fraction of episodes with IAE < tau")
    axes.set_title(title, fontsize=9)
    axes.grid(alpha=0.3, which="both")
    axes.legend(fontsize=7, ncol=2, loc="lower right")
    return save_figure(figure, path, bbox_inches="tight")


def iae_vs_difficulty(ranking: Mapping[str, Sequence[dict[str, Any]]], sweep: Mapping[float, str], path: Path,
                      colour: Mapping[str, Any]) -> Path:  # fmt: skip
    return metric_against_level(ranking, sweep, "iae", "IAE [m s]", "difficulty (disturbance scale; 1 = paper level)",
                                "IAE against disturbance level, random scenario", path, colour)  # fmt: skip
