"""``python -m wmr_bench.curves RUN [RUN ...]``: learning curves of IAE and P_avg against steps and wall time.

Each run directory of ``wmr train`` holds checkpoints every ``--checkpoint-freq`` steps and its
progress log. Every checkpoint of every run, FSMC and STSMC run on the same random-scenario
episodes (default: 20 from seed 1,000,000, the training-time evaluation range, never the
benchmark's), and the figure shows mean IAE and mean P_avg (eq. 42) with 95 % BCa bootstrap intervals
against environment steps and against the training wall time at that step (read from the run's
``progress.csv``), with the classical agents as horizontal lines, and the base agent of a residual
learner at its gains among them (what a zero residual would score). The JSON beside the figure
gives every point and, per run, the first checkpoint that dominates FSMC (mean IAE below FSMC's
and mean P_avg at or below FSMC's on these episodes). A run of ``wmr distill`` starts with its
distilled model (``RUN/distilled/``) at step 0, at the distillation's wall time, and its PPO wall
times follow it: its curve's clock starts with the expert's first rollout, a from-scratch run's with PPO's.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wmr_bench.episodes import Condition, run_condition
from wmr_bench.ranking import episode_row, rank
from wmr_files.atomic import save_figure, write_text

CHECKPOINT = re.compile(r"^[a-z0-9]+_(?P<steps>\d+)_steps$")  # ppo_<N>_steps, sac_<N>_steps, ...: wmr_train.cli.selected_name
DISTILLED = "distilled"
REFERENCES = ("fsmc", "stsmc")
EVALUATION_SEED = 1_000_000


def checkpoints(run: Path) -> list[tuple[int, Path]]:
    """(steps, model) of a run's checkpoints, its last model and a ``wmr distill`` run's distilled model, by steps."""
    found = [(int(m["steps"]), path) for path in (run / "checkpoints").glob("*_steps") if (m := CHECKPOINT.match(path.name))]
    if not found:
        raise ValueError(f"run {run} has no checkpoints (train with --checkpoint-freq > 0)")
    if (run / DISTILLED / "card.json").is_file():
        found.append((0, run / DISTILLED))
    last = run / "last_model" / "card.json"
    if last.is_file() and (steps := int(json.loads(last.read_text())["num_timesteps"])) not in {s for s, _ in found}:
        found.append((steps, run / "last_model"))  # the run's end, when no checkpoint falls on it
    return sorted(found)


def wall_seconds(run: Path, steps: Sequence[int]) -> np.ndarray:
    """Training wall time [s] at each of ``steps``, interpolated in the run's progress logs."""
    points = []
    for log in sorted((run / "logs").glob("segment_*/progress.csv")):
        for row in csv.DictReader(log.open()):
            if row.get("time/time_elapsed"):
                points.append((float(row["time/total_timesteps"]), float(row["time/time_elapsed"])))
    if not points:
        raise ValueError(f"run {run} has no progress.csv with time/time_elapsed")
    points.sort()
    at, elapsed = np.array([(0.0, 0.0), *points]).T
    return np.interp(steps, at, elapsed) + distillation_seconds(run)


def distillation_seconds(run: Path) -> float:
    """The wall time [s] of a ``wmr distill`` run's distillation (0 for a run of ``wmr train``)."""
    card = run / DISTILLED / "card.json"
    return float(json.loads(card.read_text())["distillation"]["wall_time_s"]) if card.is_file() else 0.0


def evaluate(runs: Sequence[Path], seeds: list[int]) -> dict[str, Any]:
    """Every checkpoint's and each reference agent's ranking entry on ``seeds``."""
    import torch

    from wmr_baselines import make_agent
    from wmr_train.agent import LearnedAgent

    torch.set_num_threads(1)
    references = list(REFERENCES)
    agents: dict[str, Any] = {name: make_agent(name) for name in references}
    index: dict[str, tuple[str, int]] = {}
    for run in runs:
        for steps, model in checkpoints(run):
            name = f"{run}@{steps}"
            agents[name] = LearnedAgent(model, name=name)
            index[name] = (str(run), steps)
            if agents[name].mapped is not None and agents[name].mapped.kind == "residual":
                base = f"base {agents[name].mapped.base_name}"
                if base not in agents:
                    references.append(base)
                    agents[base] = agents[name].mapped.base
    rows = [episode_row(e) for e in run_condition(agents, Condition("random"), seeds, keep_series=0)]
    entries = {entry["agent"]: entry for entry in rank(rows)["random"]}
    result: dict[str, Any] = {"references": {name: entries[name] for name in references}, "runs": {}}
    fsmc = entries["fsmc"]
    for run in runs:
        points = [entries[name] | {"steps": steps} for name, (owner, steps) in index.items() if owner == str(run)]
        points.sort(key=lambda p: p["steps"])
        for point, seconds in zip(points, wall_seconds(run, [p["steps"] for p in points]), strict=True):
            point["wall_s"] = float(seconds)
        dominating = [p for p in points if p["iae_mean"] < fsmc["iae_mean"] and p["p_avg_mean"] <= fsmc["p_avg_mean"]]
        first = dominating[0] if dominating else None
        result["runs"][str(run)] = {"points": points, "checkpoints_dominating_fsmc": len(dominating),
                                    "first_dominates_fsmc": None if first is None else
                                    {"steps": first["steps"], "wall_s": first["wall_s"]}}  # fmt: skip
    return result


def draw(result: dict[str, Any], path: Path, subtitle: str) -> Path:
    """IAE (top) and P_avg (bottom) against steps (left) and wall time (right): each run's checkpoints with their 95 %
    intervals shaded, the references as horizontal lines, each in its :mod:`wmr_bench.styles` colour (a run by its folder's
    name); the legend outside the axes."""
    from matplotlib.figure import Figure

    from wmr_bench.plots import OUTSIDE, interval_label
    from wmr_bench.styles import agent_order, agent_style

    figure = Figure(figsize=(11.5, 7.0), dpi=110, layout="constrained")
    grid = figure.subplots(2, 2, sharey="row")
    n = next(iter(result["references"].values()))["n"]
    for row, (metric, label) in enumerate((("iae", "IAE [m s]"), ("p_avg", "P_avg"))):
        for column, (axis, xlabel) in enumerate((("steps", "environment steps"), ("wall_s", "training wall time [s]"))):
            axes = grid[row, column]
            for run, curve in result["runs"].items():
                colour = agent_style(Path(run).name).colour
                x = np.array([p[axis] for p in curve["points"]])
                mean = np.array([p[f"{metric}_mean"] for p in curve["points"]])
                axes.plot(x, mean, "o-", color=colour, markersize=3, label=Path(run).name)
                axes.fill_between(x, [p[f"{metric}_ci_low"] for p in curve["points"]], [p[f"{metric}_ci_high"] for p in curve["points"]],
                                  color=colour, alpha=0.15, linewidth=0)  # fmt: skip
            for name in agent_order(result["references"]):
                style = agent_style(name)
                axes.axhline(result["references"][name][f"{metric}_mean"], color=style.colour, linestyle="--", linewidth=1.0, label=name)
            axes.set_yscale("log")
            axes.set_xlabel(xlabel)
            axes.grid(alpha=0.3, which="both")
        grid[row, 0].set_ylabel(f"{label}\n{interval_label(n)}")
    grid[0, 1].legend(**OUTSIDE)
    figure.suptitle(f"Learning curves: {subtitle}", fontsize=10)
    return save_figure(figure, path, bbox_inches="tight")


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m wmr_bench.curves", description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path, help="wmr train run directories")
    p.add_argument("--episodes", type=int, default=20, help="random-scenario episodes per checkpoint")
    p.add_argument("--first-seed", type=int, default=EVALUATION_SEED, help="their first seed")
    p.add_argument("--out", type=Path, default=Path("results/learning_curves.png"), help="PNG to write (JSON beside it)")
    args = p.parse_args(argv)
    try:
        result = evaluate(args.runs, list(range(args.first_seed, args.first_seed + args.episodes)))
    except ValueError as error:
        print(f"curves: error: {error}", file=sys.stderr)
        return 2
    result["command"] = "python -m wmr_bench.curves " + " ".join(sys.argv[1:] if argv is None else argv)
    write_text(args.out.with_suffix(".json"), json.dumps(result, indent=1, allow_nan=False) + "\n")
    draw(result, args.out, f"random scenario, seeds {args.first_seed}..{args.first_seed + args.episodes - 1}")
    for run, curve in result["runs"].items():
        first = curve["first_dominates_fsmc"]
        last = curve["points"][-1]
        print(f"{run}: last IAE {last['iae_mean']:.4f} P_avg {last['p_avg_mean']:.1f}; first dominates FSMC: "
              + ("never" if first is None else f"at {first['steps']} steps, {first['wall_s']:.0f} s")
              + f"; {curve['checkpoints_dominating_fsmc']} of {len(curve['points'])} checkpoints dominate it")
    print(f"wrote {args.out} and {args.out.with_suffix('.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
