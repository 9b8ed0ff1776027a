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

A run without checkpoints, or every run with ``--from-logs``, is read from its logs (with ``--logs-too``, every run is read
from its logs as well as evaluated at its checkpoints, so the figure has both its IAE and P_avg rows and its J row): SB3's evaluation record
(``evaluations.npz``, the EvalCallback's, read as plain arrays) of an rl-zoo3 run folder (``logs/<algo>/<env id>_<n>/``)
or of ``wmr train`` (``RUN/evaluations/``). When
its evaluation env had the objective reward (``reward={"objective_lambda": lam}``, :mod:`wmr_gym.reward`), each
evaluation's return R is minus its objective over the unit: J_lam = -R e_u dt (e_u = 0.1 m; IAE + lam t_f P_avg but
for the trapezoid's half end samples), and the figure gains a row of J_lam with the references' J at that lambda
(mean IAE + lam t_f mean P_avg); another reward's returns are no J and are refused. Its wall time comes from the run's
``progress.csv`` or, for rl-zoo3, from its Monitor files (``*.monitor.csv``: each episode's end time and length).
rl-zoo3 2.9 evaluates on its command line's ``--eval-env-kwargs`` (else ``--env-kwargs``), not on the YAML's
``env_kwargs``, so such a run needs ``--eval-env-kwargs`` the same as the YAML's (docs/learning.md); the reader takes the
env rl-zoo3 recorded in ``args.yml``.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wmr_bench.episodes import Condition, run_condition
from wmr_bench.ranking import episode_row, rank
from wmr_files.atomic import save_figure, write_text

DISTILLED = "distilled"
REFERENCES = ("fsmc", "stsmc")
EVALUATION_SEED = 1_000_000


EVALUATIONS = ("evaluations.npz", "evaluations/evaluations.npz")
"""Where SB3's evaluation record lies in a run: an rl-zoo3 run folder's top, ``wmr train``'s ``evaluations/``."""


def has_checkpoints(run: Path) -> bool:
    """Whether ``run`` holds ``wmr train`` checkpoints (else its curve comes from its logs)."""
    from wmr_train.model_store import run_checkpoints

    return bool(run_checkpoints(run))


def wmr_train_evaluation_env(card: dict[str, Any]) -> dict[str, Any]:
    """The env a ``wmr train`` run evaluated on, from its card: the training env, at its ``evaluation_dt`` if it has one
    (``wmr train --eval-dt``: :func:`wmr_train.cli.evaluation_env`)."""
    from wmr_train.cli import evaluation_env

    evaluation_dt = card.get("evaluation_dt")
    return evaluation_env(dict(card.get("env_kwargs") or {}), None if evaluation_dt is None else float(evaluation_dt))


def evaluation_env_kwargs(run: Path) -> dict[str, Any]:
    """The arguments of the env ``run``'s evaluations ran on: a ``wmr train`` run's card (at its ``evaluation_dt``); an
    rl-zoo3 run's ``args.yml``:
    its ``eval_env_kwargs``, or its ``env_kwargs`` without them (module docstring)."""
    import yaml

    from wmr_train.importing import ZooConfigLoader

    for card in (run / "last_model" / "card.json", run / "best_model" / "card.json"):
        if card.is_file():
            return wmr_train_evaluation_env(json.loads(card.read_text()))
    arguments = sorted(run.glob("*/args.yml"))
    if not arguments:
        raise ValueError(f"run {run} has neither a wmr train card nor an rl-zoo3 <env id>/args.yml: its evaluation env is unknown")
    recorded = yaml.load(arguments[0].read_text(), Loader=ZooConfigLoader) or {}  # noqa: S506 - safe loader plus one data tag
    return dict(recorded.get("eval_env_kwargs") or recorded.get("env_kwargs") or {})


def logged_curve(run: Path) -> dict[str, Any]:
    """J_lam per evaluation of ``run``'s ``evaluations.npz`` (module docstring): lambda, dt and one point per evaluation
    (steps, wall time, mean J with its 95 % BCa interval over the evaluation's episodes)."""
    from wmr_gym.metrics import mean_ci
    from wmr_gym.reward import OBJECTIVE_UNIT
    from wmr_gym.scenarios import WMRConfig

    record = next((run / name for name in EVALUATIONS if (run / name).is_file()), None)
    if record is None:
        raise ValueError(f"run {run} has no checkpoints and no evaluations.npz (train with --checkpoint-freq or an evaluation)")
    with np.load(record, allow_pickle=False) as data:
        steps, returns = np.asarray(data["timesteps"], dtype=np.int64), np.asarray(data["results"], dtype=float)
    env_kwargs = evaluation_env_kwargs(run)
    reward = env_kwargs.get("reward") if isinstance(env_kwargs.get("reward"), dict) else {}
    lam = reward.get("objective_lambda")
    if lam is None:
        raise ValueError(f"run {run}: its evaluation env's reward is not the objective one (reward objective_lambda), so its returns "
                         "are no J; evaluate with it (rl-zoo3: --eval-env-kwargs) or keep checkpoints")  # fmt: skip
    dt = WMRConfig.from_kwargs(**env_kwargs).dt
    objective = -returns * OBJECTIVE_UNIT * dt
    points = []
    for at, seconds, values in zip(steps, logged_wall_seconds(run, steps), objective, strict=True):
        mean, low, high = mean_ci(values) if len(values) > 1 else (float(values[0]),) * 3
        points.append({"steps": int(at), "wall_s": float(seconds), "j_mean": float(mean), "j_ci_low": float(low),
                       "j_ci_high": float(high), "episodes": len(values)})  # fmt: skip
    return {"lambda": float(lam), "dt": dt, "record": str(record), "points": points}


def logged_wall_seconds(run: Path, steps: Sequence[int]) -> np.ndarray:
    """Wall time [s] at ``steps``: from the run's ``progress.csv`` (:func:`wall_seconds`), else from its Monitor files, the
    env steps done by each episode's end (the lengths of every robot's episodes ended by then) against its end time."""
    if any((run / "logs").glob("segment_*/progress.csv")):
        return wall_seconds(run, steps)
    ends = []
    for monitor in run.glob("*.monitor.csv"):
        lines = monitor.read_text().splitlines()[1:]  # the first is Monitor's JSON header
        ends += [(float(row["t"]), int(row["l"])) for row in csv.DictReader(lines)]
    if not ends:
        raise ValueError(f"run {run} has no progress.csv and no ended episode in its *.monitor.csv: its wall time is unknown")
    ends.sort()
    elapsed = np.array([0.0, *(t for t, _ in ends)])
    done = np.concatenate(([0], np.cumsum([length for _, length in ends])))
    return np.interp(steps, done, elapsed)


def checkpoints(run: Path) -> list[tuple[int, Path]]:
    """(steps, model) of a run's checkpoints, its last model and a ``wmr distill`` run's distilled model, by steps."""
    from wmr_train.model_store import run_checkpoints

    found = run_checkpoints(run)
    if not found:
        raise ValueError(f"run {run} has no checkpoints (train with --checkpoint-freq > 0)")
    if (run / DISTILLED / "card.json").is_file():
        found.append((0, run / DISTILLED))
    last = run / "last_model" / "card.json"
    if last.is_file() and (steps := int(json.loads(last.read_text())["num_timesteps"])) not in {s for s, _ in found}:
        found.append((steps, run / "last_model"))  # the run's end, when no checkpoint falls on it
    return sorted(found)


def wall_seconds(run: Path, steps: Sequence[int]) -> np.ndarray:
    """Training wall time [s] at each of ``steps``, interpolated in the run's progress logs: one per segment
    (``logs/segment_<first step>/``), each segment's clock starting at 0, so a resumed segment's times follow the
    earlier segments' time at its first step (of a killed segment, the steps it ran past its checkpoint were run again)."""
    segments = sorted((int(log.parent.name.removeprefix("segment_")), log) for log in (run / "logs").glob("segment_*/progress.csv")
                      if log.parent.name.removeprefix("segment_").isdigit())  # fmt: skip
    at, elapsed, logged = [0.0], [0.0], False
    for first, log in segments:
        rows = [(float(row["time/total_timesteps"]), float(row["time/time_elapsed"])) for row in csv.DictReader(log.open())
                if row.get("time/time_elapsed")]  # fmt: skip
        if not rows:
            continue
        logged = True
        offset = float(np.interp(first, at, elapsed))
        kept = [index for index, value in enumerate(at) if value <= first]
        at, elapsed = [at[i] for i in kept] + [first], [elapsed[i] for i in kept] + [offset]
        for done, seconds in sorted(rows):
            at.append(done)
            elapsed.append(offset + seconds)
    if not logged:
        raise ValueError(f"run {run} has no progress.csv with time/time_elapsed")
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


def run_labels(runs: Sequence[str]) -> dict[str, str]:
    """Each run's name in a figure: its folder's name, or, where two runs' folders share a name, the fewest last parts of
    their paths that tell every run apart (``sac/seed_0`` beside ``ppo/seed_0``)."""
    parts = {run: Path(run).parts for run in runs}
    depth = 1
    while len({own[-depth:] for own in parts.values()}) < len(parts) and depth < max(map(len, parts.values())):
        depth += 1
    return {run: "/".join(own[-depth:]) for run, own in parts.items()}


MARKERS = "os^Dv<>ph*"
"""The markers that tell the runs of one family apart in a figure."""


def run_families(labels: dict[str, str]) -> dict[str, tuple[str, str]]:
    """Each run's family, whose colour it is drawn in, and its marker: a label of several parts (``sac/seed_0``) is of the
    family of its first part (``sac``), its seeds told apart by their markers, in turn; any other label is its own family."""
    seen: dict[str, int] = {}
    families = {}
    for run, label in labels.items():
        family = label.split("/")[0] if "/" in label else label
        families[run] = (family, MARKERS[seen.get(family, 0) % len(MARKERS)])
        seen[family] = seen.get(family, 0) + 1
    return families


def family_colours(families: Sequence[str], taken: Sequence[str] = ()) -> dict[str, str]:
    """Each family's colour, in order: its :mod:`wmr_bench.styles` colour, or, where an earlier family or ``taken`` (the
    references' lines) holds that colour already (two unregistered names whose CRC-32s meet, ``sac`` and ``td3``), the
    first colour of the unregistered palette not yet held, so that no two families of a figure share one."""
    from wmr_bench.styles import OTHER_PALETTE, agent_style

    held, colours = list(taken), {}
    for family in dict.fromkeys(families):
        colour = agent_style(family).colour
        if colour in held:
            colour = next((c for c in OTHER_PALETTE if c not in held), colour)
        colours[family] = colour
        held.append(colour)
    return colours


def draw(result: dict[str, Any], path: Path, subtitle: str) -> Path:
    """IAE (top) and P_avg (middle) against steps (left) and wall time (right): each run's checkpoints with their 95 %
    intervals shaded, the references as horizontal lines, each in its :mod:`wmr_bench.styles` colour (a run in its
    family's, :func:`run_families` and :func:`family_colours`, named by :func:`run_labels`); with runs read from their
    logs, J_lam (bottom) of their evaluations and the references' J at each run's lambda (the only row when every run is
    read from its logs); the legend outside the axes."""
    from matplotlib.figure import Figure

    from wmr_bench.plots import OUTSIDE, interval_label
    from wmr_bench.styles import agent_order, agent_style
    from wmr_gym import MAX_EPISODE_STEPS

    logged = result.get("logged") or {}
    labels = run_labels([*result["runs"], *logged])
    families = run_families(labels)
    colours = family_colours([family for family, _ in families.values()], [agent_style(name).colour for name in result["references"]])
    rows = [("iae", "IAE [m s]", result["runs"]), ("p_avg", "P_avg", result["runs"])] if result["runs"] or not logged else []
    rows += [("j", "J_lambda [m s]", logged)] if logged else []
    figure = Figure(figsize=(11.5, 3.5 * len(rows)), dpi=110, layout="constrained")
    grid = figure.subplots(len(rows), 2, sharey="row", squeeze=False)
    n = next(iter(result["references"].values()))["n"]
    for row, (metric, label, curves) in enumerate(rows):
        for column, (axis, xlabel) in enumerate((("steps", "environment steps"), ("wall_s", "training wall time [s]"))):
            axes = grid[row, column]
            for run, curve in curves.items():
                family, marker = families[run]
                colour = colours[family]
                x = np.array([p[axis] for p in curve["points"]])
                mean = np.array([p[f"{metric}_mean"] for p in curve["points"]])
                axes.plot(x, mean, f"{marker}-", color=colour, markersize=3, label=labels[run])
                axes.fill_between(x, [p[f"{metric}_ci_low"] for p in curve["points"]], [p[f"{metric}_ci_high"] for p in curve["points"]],
                                  color=colour, alpha=0.15, linewidth=0)  # fmt: skip
            for name in agent_order(result["references"]):
                style, entry = agent_style(name), result["references"][name]
                if metric != "j":
                    axes.axhline(entry[f"{metric}_mean"], color=style.colour, linestyle="--", linewidth=1.0, label=name)
                    continue
                for lam, dt in sorted({(c["lambda"], c["dt"]) for c in logged.values()}):
                    axes.axhline(entry["iae_mean"] + lam * MAX_EPISODE_STEPS * dt * entry["p_avg_mean"], color=style.colour,
                                 linestyle="--", linewidth=1.0, label=f"{name} (lambda {lam:g})")  # fmt: skip
            axes.set_yscale("log")
            axes.set_xlabel(xlabel)
            axes.grid(alpha=0.3, which="both")
        grid[row, 0].set_ylabel(f"{label}\n{interval_label(n) if metric != 'j' else 'per evaluation, 95 % BCa'}")
    grid[0, 1].legend(**OUTSIDE)
    if logged and len(rows) > 1:
        grid[-1, 1].legend(**OUTSIDE)
    figure.suptitle(f"Learning curves: {subtitle}", fontsize=10)
    return save_figure(figure, path, bbox_inches="tight")


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m wmr_bench.curves", description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path, help="wmr train run directories, or rl-zoo3 run folders (read from their logs)")
    p.add_argument("--episodes", type=int, default=20, help="random-scenario episodes per checkpoint")
    p.add_argument("--first-seed", type=int, default=EVALUATION_SEED, help="their first seed")
    p.add_argument("--out", type=Path, default=Path("results/learning_curves.png"), help="PNG to write (JSON beside it)")
    source = p.add_mutually_exclusive_group()
    source.add_argument("--from-logs", action="store_true", help="read every run from its logs, one with checkpoints too")
    source.add_argument("--logs-too", action="store_true",
                        help="evaluate the checkpoints of a run that has them (IAE, P_avg) and read every run's logs too (J_lambda)")
    args = p.parse_args(argv)
    evaluated = [run for run in args.runs if has_checkpoints(run) and not args.from_logs]
    try:
        result = evaluate(evaluated, list(range(args.first_seed, args.first_seed + args.episodes)))
        result["logged"] = {str(run): logged_curve(run) for run in args.runs if args.logs_too or run not in evaluated}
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
    for run, curve in result["logged"].items():
        last = curve["points"][-1]
        print(f"{run}: from its logs, J_lam (lambda {curve['lambda']:g}) {last['j_mean']:.4f} at {last['steps']} steps, "
              f"{last['wall_s']:.0f} s")
    print(f"wrote {args.out} and {args.out.with_suffix('.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
