"""``wmr tune-learner``: its command line (the work is :mod:`wmr_bench.learner_tuning`)."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from wmr_bench import learner_tuning
from wmr_bench.engine import make_engine
from wmr_bench.learner_tuning import ALGORITHMS, LearnerTuneSettings, tune_learner
from wmr_cli.arguments import ENVIRONMENT_ERROR, USAGE_ERROR, Parser, add_engine_arguments, environment_failure
from wmr_files.output_manifest import OutputFolderError, claim_run_folder, exclusive
from wmr_train.sbx_backend import BACKENDS


def parser() -> Parser:
    p = Parser(prog="wmr tune-learner", description=learner_tuning.__doc__.splitlines()[0].replace("``", ""))
    p.add_argument("algo", choices=ALGORITHMS, help="the algorithm whose hyperparameters are searched")
    p.add_argument("--trials", type=int, default=16, help="completed trials (default: %(default)s)")
    p.add_argument("--steps", type=int, default=200_000, help="training env steps per trial, from scratch (default: %(default)s)")
    p.add_argument("--episodes", type=int, default=16, help="tuning robots per trial, seeded from 1000 (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="the training seed of every trial (default: %(default)s)")
    p.add_argument("--sampler-seed", type=int, default=0, help="the TPE sampler's seed (default: %(default)s)")
    p.add_argument("--conf-file", type=Path, help="the base YAML (default: train/<algo>.yml, PPO's train/ppo_objective.yml)")
    p.add_argument("--out", type=Path, default=Path("runs/tune-learner"), help="study and result: OUT/ALGO/ (default: %(default)s)")
    p.add_argument("--backend", choices=BACKENDS, default="torch",
                   help="train the trials with wmr train --backend (sbx: SAC, TD3, TQC or CrossQ by SBX; default: %(default)s)")
    p.add_argument("--resume", action="store_true", help="continue the study in OUT (a killed run): finished trials are kept")
    add_engine_arguments(p)
    p.add_argument("--verbose", action="store_true", help="print every trial")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(argv)
    command = "wmr tune-learner " + " ".join(argv)
    try:
        settings = LearnerTuneSettings(args.algo, args.trials, args.steps, args.episodes, args.seed, args.sampler_seed, args.conf_file,
                                       args.out, args.resume, command, args.backend)  # fmt: skip
        with exclusive(args.out):
            claim_run_folder(args.out, command)
            engine = make_engine(args.serial, args.ray_address, args.num_cpus, args.ray)
            try:
                card = tune_learner(settings, engine, progress=print if args.verbose else None)
            finally:
                engine.close()
    except (ValueError, OutputFolderError) as error:
        print(f"wmr tune-learner: error: {' '.join(str(error).split())}", file=sys.stderr)
        return USAGE_ERROR
    except OSError as error:
        print(f"wmr tune-learner: error: {environment_failure(error)}", file=sys.stderr)
        return ENVIRONMENT_ERROR
    result, budget = card["result"], card["budget"]
    print(f"{args.algo}: best {result['value']:.5g} (trial {result['best_trial']}: tuning IAE {result['tuning_iae']:.4g}, P_avg "
          f"{result['tuning_p_avg']:.4g}) vs the base YAML's {result['base_value']}; {budget['trials_completed']} trials, "
          f"{budget['env_steps_used']} env steps -> {settings.directory / (args.algo + '-tuned.yml')}")  # fmt: skip
    return 0
