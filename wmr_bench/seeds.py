"""``wmr train --seeds 0-4``: one training run per seed, in parallel local processes, each its own run directory.

Seed s trains exactly as ``wmr train --seed s --out OUT/seed_s`` would (the same code, so the run
directory holds ``ppo/``, ``best_model/``, ``last_model/``, ``checkpoints/``, logs, and each model's
card records that single-seed command: rerunning it rebuilds the seed's model). The seeds run as
tasks of one CPU each (:mod:`wmr_bench.engine`): a pool of local processes sized to the machine by
default, ``--num-cpus`` of them, a local Ray instance with ``--ray``, an existing cluster with
``--ray-address``, or one after the other in this process with ``--serial``. OUT must be new, empty or
a run folder of wmr (:func:`wmr_files.output_manifest.claim_run_folder`), and at most
:data:`MAX_SEEDS` seeds are trained at once. ``OUT/seeds.json`` lists the seeds, their run directories and
what happened to each.

``--resume DIR`` continues the killed multi-seed run in DIR (its ``--out``): a seed whose selected model ``ppo/`` has reached
the total steps is not trained again, a seed with checkpoints continues from its latest
(``--resume OUT/seed_s/checkpoints/ppo_<N>_steps``, or ``OUT/seed_s/last_model`` where that has more steps, as when a
finished run is trained on to a larger ``--total-steps``: resumed training draws other random numbers
than an uninterrupted one, so that seed is no longer bit-reproducible by its first command; its
card lists both segments), and a seed without any starts anew. Without ``--resume`` an existing
seed directory is refused.
"""

from __future__ import annotations

import argparse
import json
import re
import time
from pathlib import Path
from typing import Any

from wmr_files.atomic import write_text
from wmr_files.output_manifest import claim_run_folder
from wmr_train import hyperparams

SUMMARY = "seeds.json"
ENGINE_OPTIONS = ("--seeds", "--out", "--resume", "--ray-address", "--num-cpus")
"""Options of a multi-seed run that are not passed on to each seed's run (``--serial``, ``--ray``: flags, dropped too)."""
MAX_SEEDS = 1000
"""Most seeds of one ``--seeds``."""


def parse_seeds(text: str) -> list[int]:
    """``0-4``, ``0,2,7`` or ``0-2,7``: the seeds in order, each once; ValueError naming ``--seeds`` otherwise."""
    seeds: list[int] = []
    for part in (piece.strip() for piece in str(text).split(",")):
        match = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if match is None or (match[2] is not None and int(match[2]) < int(match[1])):
            raise ValueError(f"--seeds must be non-negative integers and ranges like 0-4 or 0,2,7, got {text[:80]!r}")
        if len(seeds) + int(match[2] or match[1]) - int(match[1]) + 1 > MAX_SEEDS:
            raise ValueError(f"--seeds names more than {MAX_SEEDS} seeds, got {text[:80]!r}")
        seeds += range(int(match[1]), int(match[2] or match[1]) + 1)
    return list(dict.fromkeys(seeds))


def seed_argv(argv: list[str], seed: int, out: Path) -> list[str]:
    """The single-seed ``wmr train`` arguments of ``seed``: ``argv`` without the multi-seed options, then ``--seed`` and ``--out``."""
    kept, skip = [], False
    for argument in argv:
        if skip:
            skip = False
            continue
        name = argument.split("=", 1)[0]
        if name in (*ENGINE_OPTIONS, "--seed"):
            skip = "=" not in argument
            continue
        if name in ("--serial", "--ray"):
            continue
        kept.append(argument)
    return [*kept, "--seed", str(seed), "--out", str(out / f"seed_{seed}")]


def seed_state(run: Path, total_steps: int, name: str = "ppo") -> tuple[str, Path | None]:
    """("done", None) when ``run/<name>`` (the selected model, ``wmr_train.cli.selected_name``) has ``total_steps``;
    ("checkpoint", its directory) for the latest checkpoint short of ``total_steps``, or ``run/last_model`` where that
    has more steps (a finished run trained on to a larger ``total_steps`` without checkpoints); ("new", None) otherwise.
    A model at ``total_steps`` without the selected model (a run killed between its last checkpoint and its end) has no
    step left to train, which ``--resume`` refuses: the one before it is resumed and the rest trained again."""
    from wmr_train.model_store import CARD, run_checkpoints

    card = run / name / CARD
    if card.is_file() and json.loads(card.read_text()).get("total_steps", 0) >= total_steps:
        return "done", None
    saved = [(steps, 1, path) for steps, path in run_checkpoints(run, name) if (path / CARD).is_file()]
    if (last := run / "last_model" / CARD).is_file():
        saved.append((int(json.loads(last.read_text())["model_steps"]), 0, last.parent))  # a checkpoint of as many steps first
    saved = [model for model in saved if model[0] < total_steps]
    if saved:
        return "checkpoint", max(saved)[2]
    return "new", None


def train_one(argv: list[str]) -> dict[str, Any]:
    """One seed's ``wmr train`` (an engine task); its exit status and wall time."""
    from wmr_train.cli import main

    began = time.perf_counter()
    status = main(argv)
    return {"status": status, "wall_time_s": round(time.perf_counter() - began, 1)}


def train_seeds(args: argparse.Namespace, argv: list[str]) -> int:
    """Run ``args.seeds`` (a ``wmr train`` namespace) as described in the module docstring; 0 if every seed trained."""
    from wmr_bench.engine import make_engine
    from wmr_train.cli import selected_name

    seeds = parse_seeds(args.seeds)
    resume = args.resume is not None
    out = Path(args.resume if resume else args.out)
    if resume and any(a.split("=", 1)[0] == "--out" for a in argv) and Path(args.out) != out:
        raise ValueError(f"--resume {args.resume} and --out {args.out} differ: with --seeds, --resume names the multi-seed run's folder")
    params = hyperparams.load(args.conf_file or hyperparams.conf_file(args.algo))
    total_steps = params.n_timesteps if args.total_steps is None else args.total_steps
    plan: dict[int, dict[str, Any]] = {}
    for seed in seeds:
        run = out / f"seed_{seed}"
        state, checkpoint = seed_state(run, total_steps, selected_name(args.algo))
        if run.exists() and not resume:
            raise ValueError(f"{run} exists; pass --resume to continue the multi-seed run in {out}, or choose another --out")
        command = seed_argv(argv, seed, out)
        if state == "checkpoint":
            command += ["--resume", str(checkpoint)]
        plan[seed] = {"run": str(run), "state": state, "argv": command}
    claim_run_folder(out, "wmr train " + " ".join(argv))
    engine = make_engine(args.serial, args.ray_address, args.num_cpus, args.ray)
    try:
        futures = {seed: engine.submit(train_one, entry["argv"]) for seed, entry in plan.items() if entry["state"] != "done"}
        for seed, entry in plan.items():
            if seed in futures:
                entry.update(futures[seed].result())
            print(f"wmr train --seeds: seed {seed} {'already done' if entry['state'] == 'done' else 'status ' + str(entry['status'])}"
                  f" -> {entry['run']}", flush=True)  # fmt: skip
        summary = {"command": "wmr train " + " ".join(argv), "seeds": seeds, "total_steps": total_steps, "engine": engine.describe(),
                   "runs": {str(seed): entry for seed, entry in plan.items()}}  # fmt: skip
    finally:
        engine.close()
    write_text(out / SUMMARY, json.dumps(summary, indent=1) + "\n")
    return 0 if all(entry.get("status", 0) == 0 for entry in plan.values()) else 2
