"""Benchmark your own controller: a PD law in a file of its own, ranked beside FSMC by one command.

What it shows: a controller written against nothing but ``wmr_gym.Obs`` and stable-baselines3's
``predict(observation, state, episode_start, deterministic)``, ranked by

    wmr bench --agent pd=examples/pd_controller.py:PD --agents fsmc --scenarios random --difficulties 1

which this script runs (``--episodes``, ``--out`` passed on): the benchmark builds ``PD`` for the env (it
takes ``dt``), checks it on two reset observations, then runs it on the held-out seeds 100000.. beside FSMC.
The gains are those of ``wmr tune pd=examples/pd_controller.py:PD --trials 30 --episodes 4 --serial``
(training seeds 1000..1003, never the evaluation seeds) started from kp=2, kd=0.1, k_heading=5, rounded.

How long (2-core x86_64, 2026-12-18, load average 5.5 from other jobs): 5.8 s with ``--episodes 4`` (the test's
size), 6.1 s with the default 100 episodes (``/usr/bin/time``; most of it is importing).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from wmr_gym import Obs


class PD:
    """Steer along the desired velocity w = r' - kp e - kd e' (e = p - p_r, eq. 23's flat outputs):
    v = w along the heading, omega = k_heading x (the angle from the heading to w)."""

    def __init__(self, kp: float = 20.0, kd: float = 0.1, k_heading: float = 18.0, dt: float = 0.01) -> None:
        self.kp, self.kd, self.k_heading, self.dt = kp, kd, k_heading, dt

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """:param observation: (16,) or (n, 16), the ``wmr_gym.Obs`` layout. :return: (v [m/s], omega [rad/s]) (2,) or (n, 2)."""
        o = np.atleast_2d(observation)
        w_x = o[:, Obs.REF_VELOCITY_X] - self.kp * o[:, Obs.ERROR_X] - self.kd * o[:, Obs.VELOCITY_ERROR_X]
        w_y = o[:, Obs.REF_VELOCITY_Y] - self.kp * o[:, Obs.ERROR_Y] - self.kd * o[:, Obs.VELOCITY_ERROR_Y]
        c, s = o[:, Obs.COS_HEADING], o[:, Obs.SIN_HEADING]
        v = c * w_x + s * w_y
        omega = self.k_heading * np.arctan2(c * w_y - s * w_x, c * w_x + s * w_y)
        action = np.stack((v, omega), axis=1).astype(np.float32)
        return (action[0] if np.ndim(observation) == 1 else action), state


def main(argv: list[str] | None = None) -> int:
    from wmr_cli.wmr import main as wmr

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=100, help="held-out episodes (default: %(default)s)")
    parser.add_argument("--out", default="results/pd", help="output folder, replaced whole (default: %(default)s)")
    args = parser.parse_args(argv)
    return wmr(["bench", "--agent", f"pd={__file__}:PD", "--agents", "fsmc", "--scenarios", "random", "--difficulties", "1",
                "--episodes", str(args.episodes), "--no-plots", "--no-progress", "--out", args.out])  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())
