"""Amortization: the distilled policy's inference cost per robot-step against its expert's, as a ratio in one process.

Both act on the same raw observations (a batch of robots of the random scenario, so the expert's law
and the student's normalization, MLP and action map are all inside the timed call), at one robot
(the cost of a controller on the robot) and at 128 robots (a vector env's batch). The expert is the
one the model's card names (``distillation.expert``). One torch thread.

    .venv/bin/python -m benchmarks.distilled_cost [MODEL_DIR]     (default: train/models/distilled)
"""

from __future__ import annotations

import platform
import sys
from pathlib import Path

import torch

from benchmarks._timing import interleaved
from wmr_baselines import make_agent
from wmr_gym.vector_env import WMRSlipVectorEnv


def main(argv: list[str]) -> None:
    torch.set_num_threads(1)
    model = Path(argv[0]) if argv else Path(__file__).resolve().parent.parent / "train" / "models" / "distilled"
    student = make_agent("distilled", model_path=model)
    card = student.card
    expert_name = (card["init_from"]["distillation"] if "init_from" in card else card["distillation"])["expert"]
    expert = make_agent(expert_name)
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}, torch {torch.__version__}, 1 thread")
    print(f"{'robots':>6s} {'student [us/robot-step]':>24s} {'expert ' + expert_name + ' [us/robot-step]':>32s} {'ratio':>6s}")
    for robots, calls in ((1, 3000), (128, 300)):
        observation, _ = WMRSlipVectorEnv(num_envs=robots).reset(seed=0)
        ours, theirs, ratio = interleaved(lambda o=observation: student.predict(o), lambda o=observation: expert.predict(o), calls=calls)
        print(f"{robots:6d} {ours / robots * 1e6:24.2f} {theirs / robots * 1e6:32.2f} {ratio:6.2f}")


if __name__ == "__main__":
    main(sys.argv[1:])
