"""``wmr pareto``: its command line (the work is :mod:`wmr_bench.pareto`)."""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path

from wmr_bench import pareto
from wmr_bench.bench import DEFAULT_EPISODES, DEFAULT_SEED
from wmr_bench.pareto import compare, draw, train_weight
from wmr_bench.usage import UsageError
from wmr_cli.arguments import Parser, non_negative_numbers
from wmr_files.atomic import write_text
from wmr_files.output_manifest import claim_run_folder


def parser() -> Parser:
    p = Parser(prog="wmr pareto", description=pareto.__doc__.splitlines()[0].replace("``", ""))
    p.add_argument("--conf-file", type=Path, required=True, help="rl-zoo3 YAML of the learner whose reward effort_weight is swept")
    p.add_argument("--weights", type=non_negative_numbers, required=True, help="comma-separated effort weights (4 or more for a front)")
    p.add_argument("--total-steps", type=int, help="training steps per weight (default: the YAML's n_timesteps)")
    p.add_argument("--seed", type=int, default=0, help="training seed of every run (default: %(default)s)")
    p.add_argument("--algo", choices=("ppo", "caps-ppo"), default="ppo", help="wmr train --algo (default: %(default)s)")
    p.add_argument("--eval-freq", type=int, default=100_000, help="wmr train --eval-freq (default: %(default)s)")
    p.add_argument("--out", type=Path, default=Path("runs/pareto"), help="sweep directory (default: %(default)s)")
    p.add_argument("--episodes", type=int, default=DEFAULT_EPISODES, help="episodes of the comparison (default: %(default)s)")
    p.add_argument("--first-seed", type=int, default=DEFAULT_SEED,
                   help="their first seed (default: %(default)s, the benchmark's held-out ones)")  # fmt: skip
    p.add_argument("--plot", type=Path, default=None, help="PNG to write (default: <out>/pareto.png)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(argv)
    if args.episodes < 1:
        print(f"wmr pareto: error: --episodes must be positive, got {args.episodes}", file=sys.stderr)
        return 2
    try:
        if args.plot is not None and (args.plot.exists() or args.plot.is_symlink()) and \
                not args.plot.resolve().is_relative_to(args.out.resolve()):  # fmt: skip
            raise UsageError(f"--plot {args.plot} exists outside the run folder {args.out}; wmr pareto writes over only its "
                             "own files, so choose a new path")  # fmt: skip
        claim_run_folder(args.out, "wmr pareto " + " ".join(argv))
        models = {f"w={w:g}": train_weight(args, w) for w in dict.fromkeys(args.weights)}
        entries = compare(models, list(range(args.first_seed, args.first_seed + args.episodes)))
    except (UsageError, ValueError) as error:
        print(f"wmr pareto: error: {error}", file=sys.stderr)
        return 2
    plot = args.plot or args.out / "pareto.png"
    document = {"command": "wmr pareto " + " ".join(argv), "conf_file": str(args.conf_file), "weights": args.weights,
                "training_seed": args.seed, "episode_seeds": [args.first_seed, args.first_seed + args.episodes - 1],
                "models": {name: str(path) for name, path in models.items()}, "entries": entries}  # fmt: skip
    write_text(args.out / "pareto.json", json.dumps(document, indent=1, allow_nan=False) + "\n")
    draw(entries, set(models), plot, f"random scenario, seeds {args.first_seed}..{args.first_seed + args.episodes - 1}")
    for entry in entries:
        front = "  front" if entry["pareto"] else ""
        print(f"{entry['agent']:>16}  IAE {entry['iae_mean']:.4f} [{entry['iae_ci_low']:.4f}, {entry['iae_ci_high']:.4f}]  "
              f"P_avg {entry['p_avg_mean']:.1f} [{entry['p_avg_ci_low']:.1f}, {entry['p_avg_ci_high']:.1f}]{front}")
    print(f"wrote {args.out / 'pareto.json'} and {plot}")
    return 0
