"""Amortization: the distilled policy's inference cost per robot-step against its expert's, as a ratio in one process.

Robots of the random scenario (robot i seeded i) are driven by the expert for a stretch of their episodes, from the
reset; then, interleaved so that load on a shared machine hits both, the student and the expert each act on that
recorded stretch in order, their state carried (an MPC's warm start, the student's base agent), so that the expert's
law, the student's normalization, MLP and action map are all inside the timed calls. At one robot (the cost of a
controller on the robot) and at 128 robots (a vector env's batch). The expert is the one the model's card names
(``distillation.expert``, with its ``expert_gains``). One torch thread.

    .venv/bin/python -m benchmarks.distilled_cost [MODEL_DIR]     (default: train/models/distilled)
"""

from __future__ import annotations

import functools
import platform
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks._timing import interleaved
from wmr_baselines import make_agent
from wmr_gym.vector_env import WMRSlipVectorEnv

STRETCHES = ((1, 300), (128, 20))
"""(robots, steps) of each measured stretch: an MPC solves one program per robot-step, so the batch's stretch is short."""


def recorded(expert: Any, robots: int, steps: int) -> list[np.ndarray]:
    """The observations (steps of (robots, 16)) of robots 0..robots-1 driven by ``expert`` from their reset."""
    env = WMRSlipVectorEnv(num_envs=robots)
    observation, _ = env.reset(seed=0)
    state, seen = None, []
    for k in range(steps):
        seen.append(observation)
        action, state = expert.predict(observation, state=state, episode_start=np.full(robots, k == 0))
        observation, *_ = env.step(action)
    return seen


def act_along(agent: Any, observations: list[np.ndarray]) -> None:
    state = None
    for k, observation in enumerate(observations):
        _, state = agent.predict(observation, state=state, episode_start=np.full(len(observation), k == 0))


def main(argv: list[str]) -> None:
    torch.set_num_threads(1)
    model = Path(argv[0]) if argv else Path(__file__).resolve().parent.parent / "train" / "models" / "distilled"
    student = make_agent("distilled", model_path=model)
    card = student.card
    record = card["init_from"]["distillation"] if "init_from" in card else card["distillation"]
    expert_name = record["expert"]
    expert = make_agent(expert_name, **record.get("expert_gains", {}))
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}, torch {torch.__version__}, 1 thread")
    expert_column = f"expert {expert_name} [us/robot-step]"
    print(f"{'robots':>6s} {'steps':>5s} {'student [us/robot-step]':>24s} {expert_column:>32s} {'ratio':>7s}")
    for robots, steps in STRETCHES:
        observations = recorded(expert, robots, steps)
        ours, theirs, ratio = interleaved(functools.partial(act_along, student, observations),
                                          functools.partial(act_along, expert, observations), calls=1, rounds=5)  # fmt: skip
        per = robots * steps / 1e6
        print(f"{robots:6d} {steps:5d} {ours / per:24.2f} {theirs / per:32.2f} {ratio:7.4f}")


if __name__ == "__main__":
    main(sys.argv[1:])
