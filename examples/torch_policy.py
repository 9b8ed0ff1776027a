"""Benchmark your own RL policy: a torch ``nn.Module`` ranked beside FSMC by one command.

What it shows: a policy that is a plain torch module (no SB3 model, no model card), observation batch
(n, 16) in, (v [m/s], omega [rad/s]) (n, 2) out, ranked by

    wmr bench --agent net=examples/torch_policy.py:PolicyNet --agents fsmc --scenarios random --difficulties 1

which this script runs (``--episodes``, ``--out`` passed on). The benchmark builds ``PolicyNet()``, wraps it
(float32 observations, ``torch.no_grad()``, ``eval()`` mode), checks it on two reset observations and runs it on
the held-out seeds 100000.. . ``PolicyNet`` is a residual network over a differentiable PD law: its MLP's last
layer starts at zero, so untrained it is the PD law; train its parameters with your own code and rank the
result the same way (a factory ``def load(): net = PolicyNet(); net.load_state_dict(...); return net`` is
accepted too: ``--agent net=my_file.py:load``).

How long (2-core x86_64, 2026-12-18, load average 5.5 from other jobs): 10.1 s with ``--episodes 4`` (the test's
size) and with the default 100 episodes alike (``/usr/bin/time``; most of it is importing torch).
"""

from __future__ import annotations

import argparse
import sys

import torch
from torch import nn

from wmr_gym import Obs


class PolicyNet(nn.Module):
    """pd(o) + mlp(o): the PD law of examples/pd_controller.py in torch (its gains are parameters), plus a learned residual."""

    def __init__(self, hidden: int = 32) -> None:
        super().__init__()
        self.kp, self.kd, self.k_heading = (nn.Parameter(torch.tensor(value)) for value in (20.0, 0.1, 18.0))
        self.residual = nn.Sequential(nn.Linear(len(Obs), hidden), nn.Tanh(), nn.Linear(hidden, 2))
        nn.init.zeros_(self.residual[-1].weight)
        nn.init.zeros_(self.residual[-1].bias)

    def forward(self, o: torch.Tensor) -> torch.Tensor:
        """:param o: (n, 16) float32, the ``wmr_gym.Obs`` layout. :return: (n, 2) (v [m/s], omega [rad/s])."""
        w_x = o[:, Obs.REF_VELOCITY_X] - self.kp * o[:, Obs.ERROR_X] - self.kd * o[:, Obs.VELOCITY_ERROR_X]
        w_y = o[:, Obs.REF_VELOCITY_Y] - self.kp * o[:, Obs.ERROR_Y] - self.kd * o[:, Obs.VELOCITY_ERROR_Y]
        c, s = o[:, Obs.COS_HEADING], o[:, Obs.SIN_HEADING]
        pd = torch.stack((c * w_x + s * w_y, self.k_heading * torch.atan2(c * w_y - s * w_x, c * w_x + s * w_y)), dim=1)
        return pd + self.residual(o)


def main(argv: list[str] | None = None) -> int:
    from wmr_cli.wmr import main as wmr

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=100, help="held-out episodes (default: %(default)s)")
    parser.add_argument("--out", default="results/net", help="output folder, replaced whole (default: %(default)s)")
    args = parser.parse_args(argv)
    return wmr(["bench", "--agent", f"net={__file__}:PolicyNet", "--agents", "fsmc", "--scenarios", "random", "--difficulties", "1",
                "--episodes", str(args.episodes), "--no-plots", "--no-progress", "--out", args.out])  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())
