"""``wmr pareto``: learned agents trained over effort weights, and the IAE-P_avg plane with every agent.

For each effort weight w of ``--weights``, the conf file's entry is copied with
``env_kwargs.reward.effort_weight = w`` into ``<out>/effort_weight=<w>/conf.yml`` and trained there
by ``wmr train`` (skipped when that run's selected model already exists, so an interrupted sweep
resumes). Then every trained model, every registered agent (the classical ones, and the shipped
learned ones whose models are present), and the base agent of each residual model at its gains
(so the residual's own contribution shows) run on the same random-scenario episodes (default: the
benchmark's 100 held-out seeds 100000..100099), and ``<out>/pareto.json`` and the plot
(``--plot``, default ``<out>/pareto.png``) show mean IAE against mean P_avg (eq. 42) with 95 %
BCa bootstrap intervals on both axes (``wmr_gym.metrics.mean_ci``) and the Pareto front of the means.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import yaml

from wmr_bench.choices import build_agents, registered_agents
from wmr_bench.episodes import Condition, run_condition
from wmr_bench.ranking import PARETO_AXES, episode_row, rank
from wmr_files.atomic import save_figure, write_text
from wmr_files.output_manifest import claim_run_folder
from wmr_gym import ENV_ID

SWEPT = "effort_weight"


def train_weight(args: argparse.Namespace, weight: float) -> Path:
    """The selected model of the run at effort weight ``weight``, trained unless already there."""
    from wmr_train.cli import main as train_main
    from wmr_train.model_store import CARD

    run = args.out / f"{SWEPT}={weight:g}"
    model = run / "ppo"
    if (model / CARD).is_file():
        return model
    try:
        document = yaml.safe_load(args.conf_file.read_text())
        entry = document[ENV_ID]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as error:
        raise ValueError(f"--conf-file {args.conf_file}: no readable {ENV_ID} entry ({error})") from None
    entry.setdefault("env_kwargs", {}).setdefault("reward", {})[SWEPT] = weight
    claim_run_folder(run, "wmr pareto", "--out")
    conf = write_text(run / "conf.yml", yaml.safe_dump(document, sort_keys=False))
    command = ["--conf-file", str(conf), "--out", str(run), "--seed", str(args.seed), "--algo", args.algo,
               "--eval-freq", str(args.eval_freq), "--checkpoint-freq", "0", "--no-progress-bar"]  # fmt: skip
    if args.total_steps is not None:
        command += ["--total-steps", str(args.total_steps)]
    if train_main(command) != 0:
        raise ValueError(f"training at {SWEPT} {weight:g} failed (see above)")
    return model


def compare(models: dict[str, Path], seeds: list[int]) -> list[dict[str, Any]]:
    """Ranking entries (mean and CI of every metric) of the registered agents and ``models`` on ``seeds``."""
    import torch

    from wmr_train.agent import LearnedAgent

    torch.set_num_threads(1)
    from wmr_baselines import make_agent

    agents, _ = build_agents(None, dt=0.01)
    for name, path in models.items():
        agents[name] = LearnedAgent(path, name=name)
        described = agents[name].card.get("action_map") or {}
        if described.get("kind") == "residual":
            gains = described["base_gains"]
            label = f"base {described['base']}" + ("" if not gains else "(" + ",".join(f"{k}={v:g}" for k, v in gains.items()) + ")")
            agents.setdefault(label, make_agent(described["base"], **gains))
    rows = [episode_row(e) for e in run_condition(agents, Condition("random"), seeds, keep_series=0)]
    return rank(rows)["random"]


def draw(entries: list[dict[str, Any]], learned: set[str], path: Path, subtitle: str) -> Path:
    """IAE against P_avg with 95 % intervals on both axes: every agent on log-log axes (left), and a
    linear zoom on the learned points, their bases and the registered agents near them (right), each
    point there in the legend (outside the axes); the sweep joined in weight order, the front of the means
    as a staircase. Each agent in its :mod:`wmr_bench.styles` style."""
    from matplotlib.figure import Figure

    from wmr_bench.plots import interval_label
    from wmr_bench.styles import agent_order, agent_style

    figure = Figure(figsize=(13.0, 5.5), dpi=110, layout="constrained")
    interval = interval_label(entries[0]["n"])
    overview, zoom = figure.subplots(1, 2)
    x_axis, y_axis = PARETO_AXES[1], PARETO_AXES[0]
    registered = set(registered_agents())
    near = [e for e in entries if e["agent"] not in registered]
    x_reach = 2.0 * max(e[f"{x_axis}_mean"] for e in near)
    y_reach = 3.0 * max(e[f"{y_axis}_mean"] for e in near)
    zoomed = [e for e in entries if e[f"{x_axis}_mean"] <= x_reach and e[f"{y_axis}_mean"] <= y_reach]
    sweep = sorted((e for e in entries if e["agent"] in learned), key=lambda e: float(e["agent"].split("=", 1)[1]))
    front = sorted((e for e in entries if e["pareto"]), key=lambda e: e[f"{x_axis}_mean"])
    for axes, shown in ((overview, entries), (zoom, zoomed)):
        by_name = {entry["agent"]: entry for entry in shown}
        for name in agent_order(by_name):
            entry, style = by_name[name], agent_style(name)
            x, y = entry[f"{x_axis}_mean"], entry[f"{y_axis}_mean"]
            xerr = [[x - entry[f"{x_axis}_ci_low"]], [entry[f"{x_axis}_ci_high"] - x]]
            yerr = [[y - entry[f"{y_axis}_ci_low"]], [entry[f"{y_axis}_ci_high"] - y]]
            axes.errorbar(x, y, xerr=xerr, yerr=yerr, fmt=style.marker, color=style.colour, markerfacecolor=style.face, markersize=5,
                          capsize=2, linewidth=0.8, label=name if axes is zoom else None)  # fmt: skip
            if axes is overview and name in registered:
                axes.annotate(name, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
        axes.plot([e[f"{x_axis}_mean"] for e in sweep], [e[f"{y_axis}_mean"] for e in sweep], "--", color="0.4", linewidth=0.8)
        axes.step([e[f"{x_axis}_mean"] for e in front], [e[f"{y_axis}_mean"] for e in front], where="post", color="k", linewidth=1.0,
                  alpha=0.6, label="Pareto front (means)" if axes is zoom else None)  # fmt: skip
        axes.set_xlabel(f"P_avg (eq. 42, u = (v', ω)), {interval}")
        axes.grid(alpha=0.3, which="both")
    overview.set_xscale("log")
    overview.set_yscale("log")
    overview.set_ylabel(f"IAE [m s] (eq. 42), {interval}")
    overview.set_title(f"every agent (learned sweep joined by the dashed line)\n{subtitle}", fontsize=9)
    zoom.set_xlim(right=x_reach)
    zoom.set_ylim(0.0, y_reach)
    zoom.set_title("zoom: the effort-weight sweep (w=...), residual bases, agents near them", fontsize=9)
    zoom.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return save_figure(figure, path, bbox_inches="tight")
