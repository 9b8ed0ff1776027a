"""Where an agent loses its IAE: the start against the steady state, with and without the slip and the wind.

Each agent drives the random scenario's episodes ``--first-seed`` .. + ``--episodes`` - 1 (default 300,000 on: the
diagnostic range, apart from every training, tuning, selection, held-out and fresh seed, so that a probe judged here
is judged on no benchmark episode) at the benchmark's 0.01 s, at difficulties 0 (no slip, no wind: the reference
alone), 0.5 and 1 (the benchmark's). Per agent and difficulty, means over the episodes of

- ``iae_start``: the IAE (eq. 42, rectangle rule on the error samples |e_1| + |e_2|) over the first 0.5 s, where the
  start's offset is closed;
- ``iae_rest``: the IAE over the rest of the episode;
- ``steady_error_mm``: the mean |e_1| + |e_2| after 1 s [mm];
- ``slow_share``: the share of the steady error's variance (after 3 s, each episode's mean removed) below 0.5 Hz, the
  band of the wind's frequencies (0.5 to 3 rad/s), against the share of faster fluctuation.

Agents are registered names (``--agents``) or model directories (``--model NAME=DIR``, a ``wmr train`` model). Writes
``docs/results/steady_state.json`` (``--out``).

    .venv/bin/python -m benchmarks.steady_state
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from wmr_baselines import make_agent
from wmr_bench.choices import model_option
from wmr_bench.episodes import Condition, per_agent, run_condition
from wmr_files.atomic import write_text
from wmr_gym.metrics import mean_metrics
from wmr_train.agent import LearnedAgent

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "results" / "steady_state.json"
AGENTS = ("tqc", "stsmc-tuned", "fsmc-tuned", "ppo")
DIFFICULTIES = (0.0, 0.5, 1.0)
FIRST_SEED = 300_000
START_S, STEADY_S, SPECTRUM_S, SLOW_HZ = 0.5, 1.0, 3.0, 0.5
DT = 0.01


def window_metrics(t: np.ndarray, error: np.ndarray) -> dict[str, float]:
    """The module docstring's metrics of episodes' error samples ``error`` (n, K+1, 2) at times ``t`` (K+1,) [s]."""
    total = np.abs(error).sum(axis=-1)  # |e_1| + |e_2|, (n, K+1)
    dt = float(t[1] - t[0])
    late = error[:, t >= SPECTRUM_S, :]
    fluctuation = late - late.mean(axis=1, keepdims=True)
    power = (np.abs(np.fft.rfft(fluctuation, axis=1)) ** 2).sum(axis=(0, 2))
    frequency = np.fft.rfftfreq(fluctuation.shape[1], d=dt)
    return {
        "iae_start": float(total[:, t < START_S].sum(axis=1).mean() * dt),
        "iae_rest": float(total[:, t >= START_S].sum(axis=1).mean() * dt),
        "steady_error_mm": float(total[:, t >= STEADY_S].mean() * 1e3),
        "slow_share": float(power[(frequency > 0) & (frequency <= SLOW_HZ)].sum() / power[frequency > 0].sum()),
    }


def measure(agents: dict[str, Any], seeds: list[int], difficulty: float) -> dict[str, dict[str, float]]:
    """Each agent's :func:`window_metrics` on ``seeds`` at ``difficulty``, with its episodes' mean IAE and P_avg."""
    episodes = run_condition(agents, Condition("random", difficulty=difficulty), seeds, keep_series=len(seeds))
    rows = {}
    for name, own in per_agent(episodes).items():
        error = np.stack([episode.series.error for episode in own])
        rows[name] = {**window_metrics(own[0].series.t, error), **mean_metrics([episode.metrics for episode in own])}
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", default=",".join(AGENTS), help="registered agents, comma-separated")
    parser.add_argument("--model", action="append", type=model_option, default=[], metavar="NAME=DIR", help="a wmr train model directory")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--first-seed", type=int, default=FIRST_SEED)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    several = [name for name, directories in args.model if len(directories) != 1]
    if several:
        parser.error(f"--model {several[0]}=...: one model directory per name here (its steady state is one model's)")
    models = {name: str(directories[0]) for name, directories in args.model}
    names = [name for name in args.agents.split(",") if name]
    seeds = list(range(args.first_seed, args.first_seed + args.episodes))
    agents = {name: make_agent(name, dt=DT) for name in names}  # built once: each episode starts from its reset
    agents.update({name: LearnedAgent(directory, name=name, dt=DT) for name, directory in models.items()})
    results = {}
    for difficulty in DIFFICULTIES:
        results[f"{difficulty:g}"] = rows = measure(agents, seeds, difficulty)
        for name, row in rows.items():
            print(f"d={difficulty:g} {name:20s} " + " ".join(f"{key} {value:.4g}" for key, value in row.items()))
    command = " ".join(["python -m benchmarks.steady_state", *(sys.argv[1:] if argv is None else argv)])
    document = {"command": command, "first_seed": args.first_seed, "episodes": args.episodes, "dt": DT,
                "windows_s": {"start": START_S, "steady": STEADY_S, "spectrum": SPECTRUM_S}, "slow_hz": SLOW_HZ,
                "models": models, "difficulties": results}  # fmt: skip
    write_text(args.out, json.dumps(document, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
