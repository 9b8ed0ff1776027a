"""How much of a user's run the environment's physics takes: the share of wall time inside ``step``.

Runs three workloads as a user starts them, in this process, with ``WMRSlipEnv.step`` and
``WMRSlipVectorEnv.step`` timed (their own time: everything the env does for a step, autoresets
included, and nothing of the agent, the learner or the wrappers around the env):

1. ``wmr train`` with the shipped ``train/ppo.yml`` (32 native vector envs), a short run with no
   evaluations or checkpoints;
2. the same with ``--vec-env dummy`` (SB3's DummyVecEnv over ``gymnasium.make``'d single envs);
3. ``wmr bench`` as the README's default run.

For each it prints the wall time, the time in ``step`` and its share, and the largest speed-up
any faster env could give the whole run, wall / (wall - step) (Amdahl's law).

    .venv/bin/python -m benchmarks.env_share                          # about 2 minutes here
    .venv/bin/python -m benchmarks.env_share --train-steps 1000000    # a longer training run
"""

from __future__ import annotations

import argparse
import io
import platform
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, redirect_stdout
from pathlib import Path

import numpy as np

from wmr_cli.wmr import main as wmr
from wmr_gym.env import WMRSlipEnv
from wmr_gym.vector_env import WMRSlipVectorEnv


@contextmanager
def step_time(*env_classes: type) -> Iterator[list[float]]:
    """Within the block, each class's ``step`` adds its duration [s] to the yielded one-item list."""
    spent = [0.0]
    originals = {cls: cls.step for cls in env_classes}

    def timed(step: Callable) -> Callable:
        def wrapper(self, action):
            start = time.perf_counter()
            try:
                return step(self, action)
            finally:
                spent[0] += time.perf_counter() - start

        return wrapper

    for cls, step in originals.items():
        cls.step = timed(step)
    try:
        yield spent
    finally:
        for cls, step in originals.items():
            cls.step = step


def measured(argv: list[str]) -> tuple[float, float]:
    """(wall [s], time in the envs' step [s]) of ``wmr`` with these arguments (its own output
    dropped); exits on its error."""
    with step_time(WMRSlipEnv, WMRSlipVectorEnv) as spent, redirect_stdout(io.StringIO()):
        start = time.perf_counter()
        status = wmr(argv)
        wall = time.perf_counter() - start
    if status != 0:
        raise SystemExit(f"wmr {' '.join(argv)} exited with {status}")
    return wall, spent[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--train-steps", type=int, default=409_600, help="env steps of each training run (100 PPO updates)")
    args = parser.parse_args()
    print(f"machine: {platform.machine()}, python {platform.python_version()}, numpy {np.__version__}")
    print(f"{'workload':34s} {'wall [s]':>9s} {'in step [s]':>12s} {'share':>6s} {'speed-up bound':>15s}")
    with tempfile.TemporaryDirectory() as out:
        train = ["train", "--total-steps", str(args.train_steps), "--eval-freq", "0", "--checkpoint-freq", "0", "--no-progress-bar"]
        workloads = {
            "wmr train (native vector env)": [*train, "--out", str(Path(out, "native"))],
            "wmr train --vec-env dummy": [*train, "--vec-env", "dummy", "--out", str(Path(out, "dummy"))],
            "wmr bench (default run)": ["bench", "--no-progress", "--out", str(Path(out, "bench"))],
        }
        for name, argv in workloads.items():
            wall, stepping = measured(argv)
            print(f"{name:34s} {wall:9.1f} {stepping:12.2f} {100 * stepping / wall:5.1f}% {wall / (wall - stepping):14.2f}x")


if __name__ == "__main__":
    main()
