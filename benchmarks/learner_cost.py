"""Inference cost per step of each learner against the MPC's, as ratios in one process.

One robot of the random scenario (seed 0) is driven by FSMC for 300 periods from its reset; then, interleaved so that
load on a shared machine hits both, each learner and the realistic MPC (``mpc``, compiled) act on that recorded stretch
in order, their state carried (the MPC's warm start), one robot per call: the cost of the controller on the robot.
The learners: the shipped ``ppo`` and ``tqc``, and SAC, TD3, TQC and CrossQ with the networks of ``train/<algo>.yml``
(stored by ``wmr train`` after a handful of steps: the cost of a forward pass does not depend on what the weights
learned), each row named by its agent or its YAML.
One torch thread. Writes ``docs/results/performance/learner_cost.json`` (``--out``) with the machine and the date.

    .venv/bin/python -m benchmarks.learner_cost
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import tempfile
from datetime import UTC, datetime
from pathlib import Path

import torch

from benchmarks._timing import interleaved
from benchmarks.distilled_cost import act_along, recorded
from wmr_baselines import make_agent
from wmr_files.atomic import write_text
from wmr_train.agent import LearnedAgent
from wmr_train.cli import OFF_POLICY
from wmr_train.cli import main as train

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "results" / "performance" / "learner_cost.json"
STEPS = 300


def learners(scratch: Path) -> dict[str, LearnedAgent]:
    agents = {"ppo": make_agent("ppo"), "tqc": make_agent("tqc")}
    for algo in OFF_POLICY:
        run = scratch / algo
        train(["--algo", algo, "--total-steps", "8", "--n-envs", "8", "--eval-freq", "0", "--checkpoint-freq", "0", "--no-progress-bar",
               "--out", str(run)])  # fmt: skip
        agents[f"train/{algo}.yml"] = LearnedAgent(run / algo, name=algo)
    return agents


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    observations = recorded(make_agent("fsmc"), 1, STEPS)
    mpc = make_agent("mpc")
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        for name, agent in learners(Path(scratch)).items():
            ours, theirs, ratio = interleaved(functools.partial(act_along, agent, observations),
                                              functools.partial(act_along, mpc, observations), calls=1, rounds=5)  # fmt: skip
            rows.append({"learner": name, "us_per_step": round(ours / STEPS * 1e6, 1), "mpc_us_per_step": round(theirs / STEPS * 1e6, 1),
                         "ratio_to_mpc": round(ratio, 5)})  # fmt: skip
            print(f"{name:18s} {rows[-1]['us_per_step']:9.1f} us/step   mpc {rows[-1]['mpc_us_per_step']:9.1f} us/step   ratio {ratio:.4f}")
    document = {"command": "python -m benchmarks.learner_cost", "machine": platform.processor() or platform.machine(),
                "cpu_count": os.cpu_count(), "python": platform.python_version(), "torch": torch.__version__,
                "threads": 1, "steps": STEPS, "mpc_mode": mpc.solver_mode, "date": datetime.now(UTC).strftime("%Y-%m-%d"),
                "rows": rows}  # fmt: skip
    write_text(args.out, json.dumps(document, indent=1) + "\n")


if __name__ == "__main__":
    main()
