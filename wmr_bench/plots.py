"""The benchmark's figures (matplotlib, no display needed), each saved atomically as PNG and PDF
(``wmr_files.atomic.save_figure``).

- ``xy_paths``: robot paths against the reference (the paper's Fig. 2) at three scales (whole, the reference's
  extent, a close-up at the end), beside each agent's |e(t)| (log axis).
- ``control_signals``: applied v and omega over time (the paper's Fig. 3; chattering shows), small multiples of at
  most eight agents.
- ``metric_dots``: a metric's mean per agent as a dot with its 95 % interval as whiskers (log axis), one
  panel per condition, the agents in the same rows in every panel.
- ``performance_profiles``: fraction of episodes with IAE below tau, every agent (rliable's profiles).
- ``metric_against_level``: an agent's mean metric with its CI against a sweep's levels;
  ``iae_vs_difficulty``: IAE against the env's ``difficulty`` knob (the stressor sweeps use the
  former for IAE and P_avg against each stressor's level).

Every figure draws its agents in :func:`wmr_bench.styles.agent_order` with their
:func:`wmr_bench.styles.agent_style`, and keeps its legend outside the data (right of the axes).
An interval is labelled as what it is: over n > 1 episodes the 95 % BCa bootstrap interval of the mean
(``wmr_gym.metrics.mean_ci``); a single (deterministic) episode has none and says so.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from wmr_bench.episodes import Series
from wmr_bench.styles import MAX_SMALL_MULTIPLES, agent_order, agent_style, split_variant
from wmr_files.atomic import save_figure

DPI = 110
PAD = 0.05
"""Fraction of the drawn extent added on each side of the XY axes, so every path lies inside them."""
CLOSE_UP_MARGIN = 1.5
CLOSE_UP_MIN = 0.005
"""The XY figure's close-up: 1.5 times the median agent's final distance to the reference, at least 5 mm."""
OUTSIDE = {"loc": "upper left", "bbox_to_anchor": (1.02, 1.0), "borderaxespad": 0.0, "fontsize": 8}
"""Legend placement: right of the axes, never over the data."""


def label_width(labels: Sequence[str], fontsize: float = OUTSIDE["fontsize"]) -> float:
    """About the width [in] of the widest of ``labels`` at ``fontsize`` (DejaVu Sans: 0.6 em per character at most)."""
    return 0.6 * fontsize / 72.0 * max((len(label) for label in labels), default=0)


def legend_width(labels: Sequence[str]) -> float:
    """Room [in] for a legend of ``labels`` right of the axes (:data:`OUTSIDE`): handle, gaps and the widest label."""
    return 0.95 + label_width(labels)


def arrange(figure: Figure, rows: int, columns: int, left: float = 0.8, right: float = 0.25, bottom: float = 0.6,
            top: float = 0.55, wspace: float = 0.75, hspace: float = 0.7) -> None:  # fmt: skip
    """A fixed layout, every margin and gap in inches: the axes grid fills what is left. Drawn once per format,
    this is a third of the cost of matplotlib's constrained layout, which measures every text of every axes first."""
    width, height = figure.get_size_inches()
    cell_width = (width - left - right - (columns - 1) * wspace) / columns
    cell_height = (height - top - bottom - (rows - 1) * hspace) / rows
    figure.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height, top=1 - top / height,
                           wspace=wspace / cell_width, hspace=hspace / cell_height)  # fmt: skip


def interval_label(n: int) -> str:
    """What a value with whiskers is, for ``n`` episodes per agent."""
    return "one deterministic episode, no interval" if n == 1 else f"mean and 95 % BCa CI over {n} episodes"


def shown_name(name: str) -> str:
    """An agent's name in a figure: a privileged one (``wmr_baselines.PRIVILEGED``, e.g. ``mpc-oracle``) marked so."""
    from wmr_baselines import PRIVILEGED

    return f"{name} (privileged)" if name in PRIVILEGED else name


def _line(name: str, **extra: Any) -> dict[str, Any]:
    style = agent_style(name)
    return {"color": style.colour, "linestyle": style.linestyle, "label": shown_name(name), **extra}


def _square(arrays: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) corners of the square around every (x, y) point of ``arrays``, padded by :data:`PAD`."""
    points = np.concatenate(arrays)
    low, high = points.min(axis=0), points.max(axis=0)
    half = (0.5 + PAD) * max(float((high - low).max()), 1e-3)
    centre = (low + high) / 2.0
    return centre - half, centre + half


def _zoom(centre: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
    return centre - half, centre + half


def close_up_half_width(final_errors: Sequence[float]) -> float:
    """Half-width [m] of the close-up around the reference's last point: the median agent's final |e| times
    :data:`CLOSE_UP_MARGIN`, so the better half of the agents end inside it, at least :data:`CLOSE_UP_MIN`."""
    return max(CLOSE_UP_MIN, CLOSE_UP_MARGIN * float(np.median(final_errors)))


def _paths(axes: Any, series: Mapping[str, Series], names: Sequence[str], reference: np.ndarray, ends: bool) -> None:
    """Every agent's path and the reference on ``axes``; a marker at each start, or at each end (``ends``)."""
    for agent in names:
        s, style = series[agent], agent_style(agent)
        axes.plot(s.pose[:, 0], s.pose[:, 1], **_line(agent, linewidth=1.2))
        mark = s.pose[-1] if ends else s.pose[0]
        axes.plot(mark[0], mark[1], style.marker, color=style.colour, markerfacecolor=style.face, markersize=5 if ends else 4)
    axes.plot(reference[:, 0], reference[:, 1], color="k", linestyle=(0, (2, 2)), linewidth=1.0, label="reference", zorder=5)
    axes.set_aspect("equal")
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    axes.grid(alpha=0.3)


def _limits(axes: Any, low: np.ndarray, high: np.ndarray) -> None:
    axes.set_xlim(low[0], high[0])
    axes.set_ylim(low[1], high[1])


def xy_paths(series: Mapping[str, Series], title: str, path: Path) -> Path:
    """The paths at three scales beside each agent's position error, so every agent is readable at its own scale:
    every path whole (the axes reach every point drawn); the reference's extent (where the trackers run, paths that
    leave it cut at its edges); a close-up around the reference's last point (:func:`close_up_half_width`), each
    agent's end marked; and |e(t)| on a log axis, where trackers that lie on the reference at full scale separate by
    decades."""
    names = agent_order(series)
    room = legend_width([*names, "reference"])
    figure = Figure(figsize=(10.5 + room, 9.5), dpi=DPI)
    (whole, near), (close, error) = figure.subplots(2, 2)
    arrange(figure, 2, 2, right=room, top=0.7, hspace=0.8, wspace=0.9)
    reference = max(series.values(), key=lambda s: len(s.t)).reference  # a diverged episode's series stops early
    _paths(whole, series, names, reference, ends=False)
    _limits(whole, *_square([reference, *(series[agent].pose[:, :2] for agent in names)]))
    whole.set_title("every path whole (start: marker)", fontsize=9)
    _paths(near, series, names, reference, ends=False)
    _limits(near, *_square([reference]))
    near.set_title("the reference's extent (paths beyond it cut)", fontsize=9)
    last = reference[-1]
    final = [float(np.hypot(*(series[agent].pose[-1, :2] - last))) for agent in names]
    half = close_up_half_width(final)
    _paths(close, series, names, reference, ends=True)
    _limits(close, *_zoom(last, half))
    close.plot(last[0], last[1], "o", color="k", markerfacecolor="white", markersize=7, zorder=6)
    close.locator_params(nbins=5)  # millimetre tick labels are long
    close.set_title(f"close-up, ±{half:.2g} m around the reference at the end (end: marker)", fontsize=9)
    _draw_error(error, series)
    error.set_title("position error, log scale", fontsize=9)
    handles, labels = whole.get_legend_handles_labels()
    error.legend(handles, labels, **OUTSIDE)
    figure.suptitle(title)
    return save_figure(figure, path)


def plotted_agents(agents: Sequence[str], chosen: Sequence[str] | None = None) -> list[str]:
    """The agents of the control-signal figure, at most :data:`MAX_SMALL_MULTIPLES`: the ``chosen`` ones present in
    ``agents`` (``wmr bench --plot-agents``), else the laws themselves without their tuned twins, in the one order."""
    picked = [name for name in chosen if name in agents] if chosen else [name for name in agents if not split_variant(name)[1]]
    return agent_order(picked)[:MAX_SMALL_MULTIPLES]


def control_signals(series: Mapping[str, Series], title: str, path: Path, chosen: Sequence[str] | None = None) -> Path:
    """Small multiples of at most :data:`MAX_SMALL_MULTIPLES` agents (:func:`plotted_agents`): one row per agent,
    applied v (left) and omega (right) over time, so each agent's chattering shows."""
    names = plotted_agents(list(series), chosen)
    figure = Figure(figsize=(9.0, 1.3 + 1.1 * len(names)), dpi=DPI)
    grid = np.atleast_2d(figure.subplots(len(names), 2, sharex=True, squeeze=False))
    arrange(figure, len(names), 2, left=0.75, top=0.65, bottom=0.55, hspace=0.4, wspace=0.8)
    for (speed, turn), agent in zip(grid, names, strict=True):
        s = series[agent]
        speed.plot(s.t, s.applied[:, 0], **_line(agent, linewidth=0.7))
        turn.plot(s.t, s.applied[:, 1], **_line(agent, linewidth=0.7))
        speed.set_ylabel("v [m/s]", fontsize=8)
        turn.set_ylabel("ω [rad/s]", fontsize=8)
        speed.set_title(shown_name(agent), fontsize=9, loc="left", pad=2)
        for axes in (speed, turn):
            axes.grid(alpha=0.3)
            axes.tick_params(labelsize=7)
    grid[-1, 0].set_xlabel("t [s]")
    grid[-1, 1].set_xlabel("t [s]")
    figure.suptitle(title)
    return save_figure(figure, path)


def _draw_error(axes: Any, series: Mapping[str, Series]) -> None:
    """|e(t)| of every agent on a log axis (floored at 1 um, where the nominal scenario's trackers sit)."""
    for agent in agent_order(series):
        s = series[agent]
        axes.semilogy(s.t, np.maximum(np.hypot(s.error[:, 0], s.error[:, 1]), 1e-6), **_line(agent, linewidth=1.0))
    axes.set_xlabel("t [s]")
    axes.set_ylabel("|e| = |p - p_r| [m]")
    axes.grid(alpha=0.3, which="both")


def metric_dots(ranking: Mapping[str, Sequence[dict[str, Any]]], conditions: Sequence[str], metric: str, label: str, path: Path) -> Path:
    """One panel per condition: each agent's mean ``metric`` as a dot, its 95 % CI as whiskers, on a log axis (the
    agents differ by decades; a dot's position means what a bar's length on a log axis does not). The agents sit
    in the same rows of every panel (:func:`agent_order`, top to bottom); a panel of single episodes has no whiskers."""
    names = agent_order(entry["agent"] for condition in conditions for entry in ranking[condition])
    row = {name: i for i, name in enumerate(names)}
    names_room = 0.3 + label_width(names)
    figure = Figure(figsize=(names_room + 0.2 + 3.4 * len(conditions), 1.3 + 0.28 * len(names)), dpi=DPI)
    panels = np.atleast_1d(figure.subplots(1, len(conditions), sharey=True))
    arrange(figure, 1, len(conditions), left=names_room, bottom=0.8, top=0.4, wspace=0.25)
    for axes, condition in zip(panels, conditions, strict=True):
        entries = ranking[condition]
        for entry in entries:
            style = agent_style(entry["agent"])
            mean = entry[f"{metric}_mean"]
            whiskers = None if entry["n"] == 1 else [[mean - entry[f"{metric}_ci_low"]], [entry[f"{metric}_ci_high"] - mean]]
            axes.errorbar(mean, row[entry["agent"]], xerr=whiskers, fmt=style.marker, color=style.colour,
                          markerfacecolor=style.face, markersize=5, capsize=2.5, linewidth=1.0)  # fmt: skip
        axes.set_xscale("log")
        axes.set_title(condition, fontsize=9)
        axes.set_xlabel(f"{label}\n{interval_label(entries[0]['n'])}", fontsize=8)
        axes.grid(alpha=0.3, which="both", axis="x")
        axes.grid(alpha=0.15, axis="y")
    panels[0].set_yticks(range(len(names)), [shown_name(name) for name in names], fontsize=8)
    panels[0].set_ylim(len(names) - 0.5, -0.5)  # the first agent on top
    return save_figure(figure, path)


def metric_against_level(ranking: Mapping[str, Sequence[dict[str, Any]]], sweep: Mapping[float, str], metric: str, label: str,
                         level_label: str, title: str, path: Path) -> Path:  # fmt: skip
    """Each agent's mean ``metric`` with its 95 % CI (shaded) against a sweep's levels (level -> condition), log scale."""
    room = legend_width([entry["agent"] for entry in ranking[next(iter(sweep.values()))]])
    figure = Figure(figsize=(6.5 + room, 4.5), dpi=DPI)
    axes = figure.subplots()
    arrange(figure, 1, 1, left=1.0, right=room)
    levels = np.array(list(sweep))
    by_condition = {condition: {entry["agent"]: entry for entry in ranking[condition]} for condition in sweep.values()}
    everywhere = [name for name in agent_order(by_condition[next(iter(sweep.values()))])
                  if all(name in entries for entries in by_condition.values())]  # fmt: skip
    for agent in everywhere:
        entries = [by_condition[condition][agent] for condition in sweep.values()]
        axes.plot(levels, [e[f"{metric}_mean"] for e in entries], marker=agent_style(agent).marker, markersize=4, **_line(agent))
        axes.fill_between(levels, [e[f"{metric}_ci_low"] for e in entries], [e[f"{metric}_ci_high"] for e in entries],
                          color=agent_style(agent).colour, alpha=0.15, linewidth=0)  # fmt: skip
    n = next(iter(by_condition.values()))[everywhere[0]]["n"] if everywhere else 1
    axes.set_yscale("log")
    axes.set_xlabel(level_label)
    axes.set_ylabel(f"{label}\n{interval_label(n)}")
    axes.set_title(title)
    axes.grid(alpha=0.3)
    axes.legend(**OUTSIDE)
    return save_figure(figure, path)


def performance_profiles(statistics: Mapping[str, Any], title: str, path: Path) -> Path:
    """rliable's score distributions (:mod:`wmr_bench.statistics`): fraction of runs x episodes with IAE < tau
    against tau (log), a line per agent, the learned agents' 95% bootstrap band shaded and their lines thicker."""
    room = legend_width(list(statistics["agents"]))
    figure = Figure(figsize=(6.5 + room, 4.8), dpi=DPI)
    axes = figure.subplots()
    arrange(figure, 1, 1, left=0.8, right=room)
    tau = np.array(statistics["tau"])
    for agent in agent_order(statistics["agents"]):
        entry = statistics["agents"][agent]
        profile = entry["performance_profile"]
        axes.plot(tau, profile["fraction"], **_line(agent, linewidth=2.0 if entry["learned"] else 1.1))
        if "ci_low" in profile:
            axes.fill_between(tau, profile["ci_low"], profile["ci_high"], color=agent_style(agent).colour, alpha=0.2, linewidth=0)
    axes.set_xscale("log")
    axes.set_ylim(-0.02, 1.02)
    axes.set_xlabel("tau: IAE threshold [m s]")
    axes.set_ylabel("fraction of episodes with IAE < tau")
    axes.set_title(title, fontsize=9)
    axes.grid(alpha=0.3, which="both")
    axes.legend(**OUTSIDE)
    return save_figure(figure, path)


def iae_vs_difficulty(ranking: Mapping[str, Sequence[dict[str, Any]]], sweep: Mapping[float, str], path: Path) -> Path:
    return metric_against_level(ranking, sweep, "iae", "IAE [m s]", "difficulty (disturbance scale; 1 = paper level)",
                                "IAE against disturbance level, random scenario", path)  # fmt: skip


def non_dominated(name: str, points: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """A front's points on the front, by increasing P_avg: the bound's not dominated by a supporting line
    (:func:`wmr_bench.bound_front.front_points`), an MPC front's not beaten on both axes (:func:`wmr_bench.regret.envelope`)."""
    if name == "bound":
        from wmr_bench.bound_front import front_points

        return list(front_points(points))
    from wmr_bench.regret import envelope

    kept = set(envelope([(e["p_avg_mean"], e["iae_mean"]) for e in points]))
    return sorted((e for e in points if (e["p_avg_mean"], e["iae_mean"]) in kept), key=lambda e: e["p_avg_mean"])


def iae_against_effort(entries: Sequence[dict[str, Any]], fronts: Mapping[str, Sequence[dict[str, Any]]], caption: str, path: Path) -> Path:
    """Each agent's mean IAE against its mean P_avg with 95 % CIs on both axes (log-log), and the achievable fronts of
    ``wmr front`` (:mod:`wmr_bench.front`) as lines through their non-dominated lambda points (:func:`non_dominated`; the
    dominated ones hollow, apart): the bound's (privileged) dotted, the oracle's (privileged) dashed, the realistic MPC's
    solid. A privileged agent's point is hollow and labelled so."""
    figure = Figure(figsize=(8.5, 5.0), dpi=DPI, layout="constrained")
    axes = figure.subplots()
    for name, points in fronts.items():
        ordered = non_dominated(name, points)
        line = {"oracle": "--", "bound": ":"}.get(name, "-")
        privileged = name in ("oracle", "bound")
        axes.plot([e["p_avg_mean"] for e in ordered], [e["iae_mean"] for e in ordered], line, color="0.1" if name == "bound" else "0.3",
                  marker=".", linewidth=1.2 if name == "bound" else 1.0,
                  label=f"{name} front{' (privileged)' if privileged else ''}")  # fmt: skip
        left = [e for e in points if e not in ordered]  # dominated lambda points: listed in the file, never on a front
        if left:
            axes.plot([e["p_avg_mean"] for e in left], [e["iae_mean"] for e in left], "o", color="0.5", markerfacecolor="none",
                      markersize=3, linestyle="none", label=f"{name}: dominated lambda points")  # fmt: skip
    for entry in entries:
        style = agent_style(entry["agent"])
        x, y = entry["p_avg_mean"], entry["iae_mean"]
        xerr = [[x - entry["p_avg_ci_low"]], [entry["p_avg_ci_high"] - x]]
        yerr = [[y - entry["iae_ci_low"]], [entry["iae_ci_high"] - y]]
        privileged = entry.get("privileged", False)
        axes.errorbar(x, y, xerr=xerr, yerr=yerr, fmt=style.marker, color=style.colour, markersize=5, capsize=2, linewidth=0.8,
                      markerfacecolor="white" if privileged else style.face,
                      label=shown_name(entry["agent"]))  # fmt: skip
    axes.set_xscale("log")
    axes.set_yscale("log")
    axes.set_xlabel(f"P_avg (eq. 42, u = (v', ω)), {interval_label(entries[0]['n'])}")
    axes.set_ylabel("IAE [m s] (eq. 42)")
    axes.set_title(caption, fontsize=9)
    axes.grid(alpha=0.3, which="both")
    axes.legend(**OUTSIDE)
    return save_figure(figure, path, bbox_inches="tight")
