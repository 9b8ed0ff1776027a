"""Snapshot ensembles of training runs, against their selected models: the mean of the K newest checkpoints' actions
(:mod:`wmr_train.snapshot_ensemble`) and, for comparison, the mean of their weights.

Per run (a ``wmr train`` folder with ``checkpoints/``; default the leaderboard's tuned TQC runs, at 600,000, 1.2 M
and 1.8 M steps, and its tuned TD3 runs) and per K of ``--members``, on the selection episodes (``--first-seed`` ..
+ ``--episodes`` - 1 of the random scenario at difficulty 1 and the benchmark's 0.01 s; default 1,000,100 on, the
range ``wmr_bench.shipping`` selects the shipped seed on, apart from the held-out and fresh ranges the leaderboard
reports): the mean IAE (eq. 42) and P_avg of

- ``selected``: the run's selected model (``RUN/<algo>``, the lowest J_lambda of its training-time evaluations), what
  the leaderboard ranks without an ensemble;
- ``newest``: its newest checkpoint;
- ``actions-K``: the snapshot ensemble of its K newest checkpoints, built by ``wmr snapshot-ensemble``;
- ``weights-K``: the newest checkpoint with the mean of the K newest checkpoints' acting weights (its own statistics).

Each family of runs (the runs of one folder of runs, such as ``tqc-tuned-1200k``) then gets its K: the one of
``--members`` with the lowest mean IAE of ``actions-K`` over the family's runs, among the K every run of it has
checkpoints for; ``chosen`` in the JSON. With ``--build FAMILY=DIR`` each run ``seed_S`` of the family is then
written, as its snapshot ensemble of the chosen K, to ``DIR/seed_S`` (``wmr snapshot-ensemble``; refused where that
exists): the leaderboard's ``data/leaderboard/<algo>-snapshots``. Writes ``docs/results/snapshot_ensembles.json``
(``--out``).

    .venv/bin/python -m benchmarks.snapshot_ensembles --build tqc-tuned=data/leaderboard/tqc-snapshots \
        --build tqc-tuned-1200k=data/leaderboard/tqc-1200k-snapshots --build tqc-tuned-1800k=data/leaderboard/tqc-1800k-snapshots
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from wmr_bench.choices import model_option
from wmr_bench.episodes import Condition, per_agent, run_condition
from wmr_files.atomic import write_text
from wmr_gym.metrics import mean_metrics
from wmr_train import model_store, snapshot_ensemble
from wmr_train.agent import LearnedAgent
from wmr_train.cli import selected_name

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "results" / "snapshot_ensembles.json"
FAMILIES = ("tqc-tuned", "tqc-tuned-1200k", "tqc-tuned-1800k", "td3-tuned")
RUNS = [ROOT / "runs" / "leaderboard" / family / f"seed_{seed}" for family in FAMILIES for seed in range(5)]
MEMBERS = (4, 6, 10, 16)
FIRST_SEED = 1_000_100
DT = 0.01


def weight_average(newest: Path, members: list[Path], name: str) -> LearnedAgent:
    """The newest checkpoint's agent acting with the mean of ``members``' acting weights (its own statistics)."""
    import torch

    agent = LearnedAgent(newest, name=name, dt=DT)
    weights = [model_store.acting_weights(LearnedAgent(path, dt=DT).policy.state_dict()) for path in members]
    mean = {key: torch.stack([w[key] for w in weights]).mean(0) if weights[0][key].is_floating_point() else weights[-1][key]
            for key in weights[0]}  # fmt: skip
    agent.policy.load_state_dict({**agent.policy.state_dict(), **mean})
    return agent


def run_agents(run: Path, members: list[int], scratch: Path) -> dict[str, Any]:
    """The module docstring's agents of ``run`` (the ensembles built under ``scratch``), those of each K it has checkpoints for."""
    found = model_store.run_checkpoints(run)
    algo = str(model_store.read_model(found[-1][1]).card["algorithm"]).lower()
    agents = {"selected": LearnedAgent(run / selected_name(algo), name="selected", dt=DT),
              "newest": LearnedAgent(found[-1][1], name="newest", dt=DT)}  # fmt: skip
    for k in (k for k in members if k <= len(found)):
        out = scratch / f"{run.parent.name}-{run.name}-{k}"
        snapshot_ensemble.build(run, k, out, command=f"wmr snapshot-ensemble {run} {out} --members {k}")
        agents[f"actions-{k}"] = LearnedAgent(out, name=f"actions-{k}", dt=DT)
        agents[f"weights-{k}"] = weight_average(found[-1][1], [path for _, path in found[-k:]], f"weights-{k}")
    return agents


def label(run: Path) -> str:
    """``run`` as the JSON and the ensembles' cards name it: relative to the repository where it lies in it."""
    return str(run.relative_to(ROOT) if run.is_relative_to(ROOT) else run)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="*", type=Path, default=RUNS, metavar="RUN", help="wmr train runs with checkpoints/")
    parser.add_argument("--members", default=",".join(map(str, MEMBERS)), help="the K to try, comma-separated (each at least 2)")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--first-seed", type=int, default=FIRST_SEED)
    parser.add_argument("--build", action="append", type=model_option, default=[], metavar="FAMILY=DIR",
                        help="write the family's ensembles to DIR/seed_S")  # fmt: skip
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    families_given = {run.parent.name for run in args.runs}
    for family, directories in args.build:
        if family not in families_given or len(directories) != 1:
            parser.error(f"--build must be FAMILY=DIR, one DIR and FAMILY one of {sorted(families_given)}, got {family}="
                         + ",".join(map(str, directories)))  # fmt: skip
    builds = {family: directories[0] for family, directories in args.build}
    existing = [str(builds[run.parent.name] / run.name) for run in args.runs
                if run.parent.name in builds and (builds[run.parent.name] / run.name).exists()]  # fmt: skip
    if existing:
        parser.error(f"--build: {existing[0]} exists; move it away first (an ensemble is written only where nothing is)")
    members = sorted({int(k) for k in args.members.split(",") if k})
    if args.episodes < 1 or not members or min(members) < 2:
        parser.error(f"--episodes must be at least 1 and every --members at least 2, got {args.episodes}, {args.members!r}")
    missing = [str(run) for run in args.runs if not model_store.run_checkpoints(run)]
    if missing:
        parser.error(f"RUN {missing[0]} holds no checkpoints (a wmr train run with --checkpoint-freq)")
    seeds = list(range(args.first_seed, args.first_seed + args.episodes))
    runs: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="snapshot-ensembles-") as scratch:
        for run in args.runs:
            agents = run_agents(run, members, Path(scratch))
            episodes = run_condition(agents, Condition("random", difficulty=1.0), seeds)
            rows = {}
            for name, own in per_agent(episodes).items():
                rows[name] = {f"{key}_mean": value for key, value in mean_metrics([episode.metrics for episode in own]).items()}
                print(f"{run.parent.name}/{run.name} {name:12s} IAE {rows[name]['iae_mean']:.5f} P_avg {rows[name]['p_avg_mean']:.2f}")
            runs[label(run)] = {"family": run.parent.name, "checkpoints": [s for s, _ in model_store.run_checkpoints(run)], "agents": rows}
    families: dict[str, dict[str, Any]] = {}
    for family in dict.fromkeys(entry["family"] for entry in runs.values()):
        own = [entry for entry in runs.values() if entry["family"] == family]
        shared = [k for k in members if all(f"actions-{k}" in entry["agents"] for entry in own)]
        means = {name: float(np.mean([entry["agents"][name]["iae_mean"] for entry in own]))
                 for name in ["selected", "newest", *(f"{kind}-{k}" for k in shared for kind in ("actions", "weights"))]}  # fmt: skip
        chosen = min(shared, key=lambda k: (means[f"actions-{k}"], k))
        improved = sum(entry["agents"][f"actions-{chosen}"]["iae_mean"] < entry["agents"]["selected"]["iae_mean"] for entry in own)
        families[family] = {"runs": len(own), "iae_mean_of_runs": means, "chosen": chosen, "improved_runs": improved}
        print(f"{family}: K = {chosen} (mean IAE over {len(own)} runs " + ", ".join(f"{n} {v:.5f}" for n, v in means.items()) + ")")
    for run in args.runs:
        if run.parent.name in builds:
            k = families[run.parent.name]["chosen"]
            out = builds[run.parent.name] / run.name
            snapshot_ensemble.build(run, k, out, command=f"wmr snapshot-ensemble {label(run)} {out} --members {k}", run_label=label(run))
            print(f"wrote {out} (the {k} newest checkpoints of {run})")
    command = " ".join(["python -m benchmarks.snapshot_ensembles", *(sys.argv[1:] if argv is None else argv)])
    document = {"command": command, "first_seed": args.first_seed, "episodes": args.episodes, "dt": DT, "members": members,
                "families": families, "runs": runs}  # fmt: skip
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_text(args.out, json.dumps(document, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
