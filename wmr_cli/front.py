"""``wmr front``: its command line (the work is :mod:`wmr_bench.front`)."""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path

from wmr_bench import front
from wmr_bench.bench import DEFAULT_SEED
from wmr_bench.engine import make_engine
from wmr_bench.front import (
    BOUND,
    BOUND_LAMBDAS,
    DEFAULT_LAMBDAS,
    DEFAULT_OUT,
    FORMAT,
    FRONTS,
    SHIPPED_ENVS,
    VERSION,
    bound_settings,
    bound_warm_starts,
    describe_file,
    front_gains,
    front_protocol,
    measure,
    merge,
    merged_fronts,
    mpc_settings,
    output_file,
    seal_shipped,
    tracers,
)
from wmr_bench.usage import UsageError
from wmr_cli.arguments import Parser, add_engine_arguments, lambdas
from wmr_files import provenance
from wmr_files.atomic import write_text
from wmr_gym import ENV_ID, REALISTIC_ENV_ID


def parser() -> Parser:
    p = Parser(prog="wmr front", description=front.__doc__.splitlines()[0].replace("``", ""))
    p.add_argument("--lambdas", type=lambdas, default=None, help="comma-separated effort weights (default: the MPCs' "
                   f"{list(DEFAULT_LAMBDAS)}, the bound's 1e-2 .. 1e-9 half a decade apart)")
    p.add_argument("--episodes", type=int, default=100, help="random-scenario episodes (default: %(default)s)")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED, help="their first seed (default: %(default)s, the benchmark's held-out ones)")
    p.add_argument("--fronts", default=",".join(FRONTS), help=f"which fronts, of {', '.join([*FRONTS, BOUND])} (default: %(default)s)")
    p.add_argument("--warm-starts", default=None, help="the bound's warm-start agents, comma-separated (default: fsmc, stsmc, bsmc and "
                   "their tuned gains; add mpc to include the realistic MPC's rollouts)")
    p.add_argument("--env", default=ENV_ID, help="the registered env whose fronts to trace (default: %(default)s; "
                   f"{REALISTIC_ENV_ID}: the bound on its real loop, the realistic front by mpc-predicted)")
    p.add_argument("--realistic-agent", default=None, help="the agent tracing the realistic front over --lambdas (default: mpc, "
                   f"on {REALISTIC_ENV_ID} mpc-predicted, built for its loop)")
    p.add_argument("--merge", action="store_true", help="keep the other fronts of the --out file (of the same protocol and seeds)")
    p.add_argument("--merge-lambdas", action="store_true", help="as --merge, and a front computed in pieces keeps the file's points "
                   "at the lambdas this run did not compute")
    p.add_argument("--gains-of", metavar="NAME", help="run both MPCs with the gains (all but lambda) of this shipped tuned-gains "
                   "file, e.g. mpc-tuned (default: the MPCs' own defaults)")
    p.add_argument("--out", type=Path, help="the JSON to write, read by `wmr bench --front FILE` (default: "
                   f"{DEFAULT_OUT}); an existing file there is replaced only if it is a wmr front file")
    p.add_argument("--replace-shipped", action="store_true", help="development: write the shipped front file of a checkout "
                   "(wmr_bench/front.json, which `wmr bench` reads by default) instead of --out, saying what it replaces")
    add_engine_arguments(p)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(argv)
    try:
        names = [name.strip() for name in args.fronts.split(",") if name.strip()]
        unknown = [name for name in names if name not in FRONTS and name != BOUND]
        if unknown or not names:
            raise UsageError(f"--fronts: unknown front {unknown[0] if unknown else ''!r}; valid choices: {', '.join([*FRONTS, BOUND])}")
        if not isinstance(args.episodes, int) or args.episodes < 1:
            raise UsageError(f"--episodes must be a positive integer, got {args.episodes}")
        if args.lambdas is not None and len(args.lambdas) < 2 and not args.merge_lambdas:
            raise UsageError("--lambdas needs two or more effort weights for a front (or --merge-lambdas, a piece of one)")
        if BOUND in names and args.lambdas is not None and min(args.lambdas) <= 0.0:
            raise UsageError(f"--lambdas: the bound needs every lam > 0, got {min(args.lambdas):g}")
        if args.env not in SHIPPED_ENVS:
            raise UsageError(f"--env: unknown env {args.env!r}; valid choices: {', '.join(SHIPPED_ENVS)}")
        from wmr_baselines import AGENTS, PRIVILEGED

        if args.realistic_agent is not None and (args.realistic_agent not in AGENTS or args.realistic_agent in PRIVILEGED):
            raise UsageError(f"--realistic-agent: {args.realistic_agent!r} is no agent that runs from the observation")
        gains = front_gains(args.gains_of)
        out = output_file(args.out, args.replace_shipped, args.env)
        warm_starts = bound_warm_starts(args.warm_starts, args.env)
        kept = merged_fronts(out, args.seed, args.episodes, args.env) if args.merge or args.merge_lambdas else None
    except UsageError as error:
        print(f"wmr front: error: {error}", file=sys.stderr)
        return 2
    seeds = list(range(args.seed, args.seed + args.episodes))
    started = time.perf_counter()
    try:
        engine = make_engine(args.serial, args.ray_address, args.num_cpus, args.ray)
    except ValueError as error:
        print(f"wmr front: error: {error}", file=sys.stderr)
        return 2
    mpcs = [name for name in names if name in FRONTS]
    sweep = {name: sorted(args.lambdas or (BOUND_LAMBDAS() if name == BOUND else DEFAULT_LAMBDAS)) for name in names}
    bound_run = None
    try:
        fronts = {} if not mpcs else measure(mpcs, sweep[mpcs[0]], seeds, gains, engine=engine, env_id=args.env,
                                             realistic_agent=args.realistic_agent)  # fmt: skip
        if BOUND in names:
            from wmr_bench.bound_front import measure_bound

            bound_run = measure_bound(sweep[BOUND], seeds, engine, warm_starts, env_id=args.env)
            fronts[BOUND] = bound_run["entries"]
    finally:
        engine.close()
    run = {"command": "wmr front " + " ".join(argv), "fronts": names, "elapsed_s": round(time.perf_counter() - started, 1),
           "engine": engine.describe(), "machine": provenance.machine(), "versions": provenance.versions(),
           "created": datetime.now(UTC).isoformat(timespec="seconds")}  # fmt: skip
    document = {"format": FORMAT, "version": VERSION, "command": run["command"], "scenario": "random", "protocol": front_protocol(args.env),
                "seeds": [seeds[0], seeds[-1]], "episodes": len(seeds), "lambdas": sweep,
                "privileged": {name: name != "realistic" for name in names}, "settings": mpc_settings(gains),
                "gains_of": args.gains_of, "tracers": {name: tracers(args.env, args.realistic_agent)[name] for name in mpcs},
                "fronts": fronts, "elapsed_s": run["elapsed_s"], "engine": run["engine"],
                "machine": run["machine"], "versions": run["versions"], "created": run["created"], "runs": [run]}  # fmt: skip
    if bound_run is not None:
        document["bound"] = {"warm_starts": list(warm_starts), **bound_settings(), "elapsed_s": bound_run["elapsed_s"]}
        document["bound_episodes"] = bound_run["episodes"]
    if kept is not None:
        document = merge(kept, document, by_lambda=args.merge_lambdas)
    replaced = describe_file(out) if args.replace_shipped else None
    write_text(out, json.dumps(document, indent=1, allow_nan=False) + "\n")
    if args.replace_shipped:
        seal_shipped(out)
    for name, entries in fronts.items():
        for e in entries:
            if name == BOUND:
                print(f"{name:>9} lam {e['lam']:<8g} IAE {e['iae_mean']:.4f} [{e['iae_ci_low']:.4f}, {e['iae_ci_high']:.4f}]  "
                      f"P_avg {e['p_avg_mean']:.1f} [{e['p_avg_ci_low']:.1f}, {e['p_avg_ci_high']:.1f}]  J {e['j_mean']:.5f}  "
                      f"failed solves {e['failed_solves']}/{e['solves']}  solve {e['solve_time_median_s']:.2f} s"
                      f"{'  (dominated)' * e['dominated']}")
                continue
            print(f"{name:>9} lam {e['lam']:<8g} IAE {e['iae_mean']:.4f} [{e['iae_ci_low']:.4f}, {e['iae_ci_high']:.4f}]  "
                  f"P_avg {e['p_avg_mean']:.1f} [{e['p_avg_ci_low']:.1f}, {e['p_avg_ci_high']:.1f}]"
                  + (f"  fallbacks {e['fallbacks']}  solve {e['solve_time_median_us']:.0f} us (p99 {e['solve_time_p99_us']:.0f})"
                     if "fallbacks" in e else f"  compute {e['compute_time_us_mean']:.0f} us per step"))  # fmt: skip
    if replaced is not None:
        print(f"replaced the shipped {out} (was {replaced}; now {describe_file(out)})")
    print(f"wrote {out} in {document['elapsed_s']} s")
    return 0
