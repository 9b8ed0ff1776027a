"""The ``wmr`` command: ``wmr bench``, ``wmr paper`` and ``wmr tune`` parsed here; ``wmr train ...`` forwarded to
``wmr_train.cli`` (its ``--seeds`` run by :mod:`wmr_bench.seeds`), ``wmr import-model ...`` to ``wmr_train.importing``,
``wmr snapshot-ensemble ...`` to ``wmr_train.snapshot_ensemble``,
and ``wmr compare``, ``wmr distill``, ``wmr front``, ``wmr pareto``, ``wmr tune-learner`` to their modules of this package.
Your own agents come in by ``wmr bench --agent NAME=module:attr`` and ``wmr tune NAME=module:Class``
(:mod:`wmr_bench.agent_spec`); no option is read as an abbreviation of a longer one.

Exit status: 0 on success, 2 on bad input (an unknown agent or scenario, ``ppo`` without a model, a model that is not
a stored model directory, an ``--agent`` that does not load, build or act, a malformed option, an output folder that
is a file, under a file, not writable, holding files no wmr result set wrote, or locked by another run, difficulties
outside [0, 10], more than ``MAX_EPISODES`` episodes), with a one-line message, all checked before the first episode;
1 when the environment fails the run (a full disk, a permission refused), with a one-line message, the output folder
left as it was; 3 when ``wmr bench`` ran but an agent failed on a condition (an exception, an exit, a fork, a timeout,
or actions of the wrong shape, type or value: :mod:`wmr_bench.guard`), each failure said in a note and listed in
results.json's ``failures``, every other agent's results written; 130 on Ctrl-C (SIGINT), with a one-line message, the
output folder left as it was.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from wmr_bench.agent_spec import agent_option
from wmr_bench.bench import (
    DEFAULT_DIFFICULTIES,
    DEFAULT_EPISODES,
    DEFAULT_SEED,
    ENV_IDS,
    MAX_EPISODES,
    STRESSOR_LEVELS,
    BenchSettings,
    run_bench,
)
from wmr_bench.choices import DEFAULT_SCENARIOS, check_output_folder, check_scenarios, model_option, split_names
from wmr_bench.guard import DEFAULT_TIMEOUT_S
from wmr_bench.usage import UsageError, did_you_mean
from wmr_cli.arguments import (
    AGENT_FAILED,
    ENVIRONMENT_ERROR,
    INTERRUPTED,
    USAGE_ERROR,
    Parser,
    add_engine_arguments,
    environment_failure,
    lambdas,
    non_negative_numbers,
)
from wmr_files.output_manifest import OutputFolderError, claim_run_folder, exclusive


def run_tune(args: argparse.Namespace, argv: list[str]) -> None:
    from wmr_baselines import CLASSICAL, PREDICTED
    from wmr_bench import agent_spec
    from wmr_bench.engine import make_engine
    from wmr_bench.tuning import TuneSettings

    names = list(CLASSICAL) if args.names == "all" else split_names(args.names, "NAMES")
    laws = {}  # your own laws, NAME=module:Class
    for entry in [name for name in names if "=" in name]:
        try:
            name, target = agent_option(entry)
        except argparse.ArgumentTypeError as error:
            raise UsageError(str(error)) from None
        laws[name] = agent_spec.load_target(target)
        names[names.index(entry)] = name
    unknown = [name for name in names if name not in CLASSICAL and name not in PREDICTED and name not in laws]
    if unknown:
        raise UsageError(f"unknown classical agent {unknown[0]!r}{did_you_mean(unknown[0], (*CLASSICAL, *PREDICTED))}; valid choices: "
                         f"{', '.join(CLASSICAL)}, a law's LAW-predicted, all, or your own law as NAME=module:Class")  # fmt: skip
    try:
        every = [TuneSettings(agent=name, trials=args.trials, episodes=args.episodes, env_steps=args.env_steps, lambdas=args.lambdas,
                              objective=args.objective, sampler=args.sampler, seed=args.seed, out=args.out, resume=args.resume,
                              command="wmr " + " ".join(argv), law=laws.get(name), env_id=args.env) for name in names]  # fmt: skip
        for settings in every:
            settings.space()  # a law without a gain to search is refused before any engine starts
        with exclusive(args.out):
            claim_run_folder(args.out, "wmr " + " ".join(argv))
            engine = make_engine(args.serial, args.ray_address, args.num_cpus, args.ray)
            try:
                agent_spec.ship_by_value(laws.values(), engine)
                _tune_each(every, engine, args.verbose)
            finally:
                engine.close()
    except (ValueError, TypeError) as error:
        raise UsageError(str(error)) from None


def _tune_each(every: list, engine: object, verbose: bool) -> None:
    """Tune each agent's settings on ``engine``, printing each result."""
    from wmr_bench.tuning import tune

    for settings in every:
        for document in tune(settings, engine, progress=print if verbose else None):
            result, budget = document["result"], document["card"]["budget"]
            where = f" -> {document['path']}" if "path" in document else ""
            print(f"{document['name']} [{document['objective']['formula']}]: best {result['value']:.5g} (tuning IAE "
                  f"{result['tuning_iae']:.4g}, P_avg {result['tuning_p_avg']:.4g}) vs defaults {result['defaults_value']}; "
                  f"{budget['trials_completed']} trials, {budget['env_steps_used']} env steps{where}", flush=True)  # fmt: skip
            if settings.sampler == "grid":
                for trial in sorted(document["trials"], key=lambda t: t.value, reverse=settings.objective == "return"):
                    print(f"  {trial.value:10.4f}  IAE {trial.user_attrs.get('iae', float('nan')):8.4f}  "
                          f"P_avg {trial.user_attrs.get('p_avg', float('nan')):9.2f}  {trial.params}")  # fmt: skip


def unique_agents(pairs: list[tuple[str, str]]) -> dict[str, str]:
    """``--agent`` values by name; UsageError if a name is given twice."""
    names = [name for name, _ in pairs]
    repeated = next((name for name in names if names.count(name) > 1), None)
    if repeated is not None:
        raise UsageError(f"--agent {repeated}=... is given twice; give each agent its own name")
    return dict(pairs)


def stressor_names(text: str) -> list[str]:
    """``--stressors``: '' (none), 'all', or comma-separated names (checked by BenchSettings)."""
    if not text.strip():
        return []
    return list(STRESSOR_LEVELS) if text.strip() == "all" else split_names(text, "--stressors")


def parser() -> Parser:
    wmr = Parser(prog="wmr", description="WMRSlip-v0 benchmark: rank the controllers, reproduce the paper, train PPO.")
    commands = wmr.add_subparsers(dest="command", required=True, parser_class=Parser)
    bench = commands.add_parser("bench", help="rank every agent on IAE and effort, write results/", description=(
        "Run every agent on the same episodes (paper, nominal, and held-out seeds of the random scenario, plus a "
        "difficulty sweep), rank them by mean IAE with 95% CIs and the IAE-effort Pareto front, and write "
        "results.json, results.csv, report.md and PNG plots."))  # fmt: skip
    bench.add_argument("--agents", help="comma-separated agent names, yours of --agent too (default: every shipped agent with its "
                                        "model present, and yours)")  # fmt: skip
    bench.add_argument("--agent", type=agent_option, action="append", default=[], metavar="NAME=module:attr",
                       help="rank your own agent as NAME (repeatable): module:attr or path/to/file.py:attr naming a controller "
                            "class or factory (built with env= / dt= when it takes them), an object with SB3's predict, a function "
                            "from an observation batch (n, 16) to actions (n, 2), or a torch nn.Module; checked first. NAME#SEED=... "
                            "(repeated, one per training seed) ranks several runs of your agent as one entry, with the across-seed "
                            "statistics of --model")  # fmt: skip
    bench.add_argument("--list-agents", action="store_true", help="list every agent name and where it comes from, and exit")
    bench.add_argument("--model", type=model_option, action="append", default=[], metavar="NAME=DIR[,DIR...]",
                       help="rank the stored model DIR as agent NAME (repeatable; ppo=DIR replaces the shipped ppo); several DIRs, "
                            "or a folder of runs (wmr train --seeds), are one agent's training runs, ranked together and per "
                            "seed; convert SB3 zips and rl-zoo3 runs with `wmr import-model`")  # fmt: skip
    bench.add_argument("--scenarios", default=",".join(DEFAULT_SCENARIOS), help="comma-separated scenarios (default: %(default)s)")
    bench.add_argument("--episodes", type=int, default=DEFAULT_EPISODES,
                       help=f"held-out random-scenario seeds, per sweep level too, at most {MAX_EPISODES} "
                            "(default: %(default)s)")  # fmt: skip
    bench.add_argument("--seed", type=int, default=DEFAULT_SEED, help="first held-out seed (default: %(default)s)")
    bench.add_argument("--difficulties", type=non_negative_numbers, default=list(DEFAULT_DIFFICULTIES),
                       help="levels of the random scenario's difficulty sweep; '1' skips it (default: 0,0.5,1,1.5,2)")  # fmt: skip
    bench.add_argument("--stressors", default="", metavar="NAMES",
                       help="sweep each of these stressors alone on the random scenario's seeds, at the levels of "
                            "wmr_bench.bench.STRESSOR_LEVELS: 'all' or comma-separated names of "
                            f"{', '.join(STRESSOR_LEVELS)} (default: none)")  # fmt: skip
    bench.add_argument("--env", default=ENV_IDS[0], metavar="ENV_ID",
                       help=f"the env every condition runs on: {' or '.join(ENV_IDS)} (default: %(default)s)")  # fmt: skip
    bench.add_argument("--out", type=Path, default=Path("results"),
                       help="output folder, replaced whole by the new result set (default: %(default)s)")  # fmt: skip
    bench.add_argument("--front", type=Path, default=None,
                       help="the `wmr front` JSON of the regret columns (default: the shipped wmr_bench/front.json)")
    bench.add_argument("--no-plots", action="store_true", help="write no PNG plots")
    bench.add_argument("--plot-agents", metavar="NAMES",
                       help="comma-separated agents of the control-signal figures, at most 8 (default: the laws without their tuned twins)")
    bench.add_argument("--json-only", action="store_true", help="write results.json only (no CSV, report or plots)")
    bench.add_argument("--no-progress", action="store_true", help="no progress bar")
    bench.add_argument("--agent-timeout", type=float, default=DEFAULT_TIMEOUT_S, metavar="SECONDS",
                       help="longest predict call before the agent is failed (default: %(default)s; 0: no limit)")
    bench.add_argument("--no-tuned", action="store_true", help="without --agents: no shipped tuned gains beside the classical agents")
    bench.add_argument("--ray", action="store_true", help="run each condition as a task on a local Ray instance")
    bench.add_argument("--ray-address", help="run each condition as a task on this Ray cluster (HOST:PORT or 'auto')")
    bench.add_argument("--num-cpus", type=int, default=os.cpu_count() or 1,
                       help="processes forked from this one that run the conditions (default: every CPU, here %(default)s)")
    bench.add_argument("--serial", action="store_true", help="run every condition in this process")
    paper = commands.add_parser("paper", help="reproduce the paper's Table I and Fig. 2-3, check its claims", description=(
        "Run FBTC, both BSMC stand-ins and FSMC on the paper scenario; write Table I beside the paper's values, the assumptions made "
        "where the paper is silent, the check of its qualitative claims, and Fig. 2-3 style plots."))  # fmt: skip
    paper.add_argument("--out", type=Path, default=Path("results-paper"), help="output folder (default: %(default)s)")
    paper.add_argument("--no-plots", action="store_true", help="write no PNG plots")
    tune = commands.add_parser("tune", help="tune classical agents' gains with Optuna on training seeds", description=(
        "Search a classical agent's gains with Optuna (TPE) on the random scenario's training robots (seeded from 1000), "
        "for mean IAE or, with --lambdas, mean IAE + lambda P_avg per lambda (a tuned front); trials run in local processes "
        "(on Ray with --ray or --ray-address). "
        "Writes OUT/AGENT/AGENT-tuned[-lamL].json with its card (budget, seeds, objective, command, versions, env "
        "fingerprint); copy them into baselines/tuned/ to ship them."))  # fmt: skip
    tune.add_argument("names", help="comma-separated classical agents, or 'all' (every classical agent of wmr_baselines.AGENTS), "
                                    "or your own law NAME=module:Class (or NAME=path/to/file.py:Class): its keyword gains are tuned")
    tune.add_argument("--trials", type=int, default=200, help="completed trials per study (default: %(default)s)")
    tune.add_argument("--episodes", type=int, default=32, help="training robots per trial (default: %(default)s)")
    tune.add_argument("--env-steps", type=int, help="cap on env steps per study (default: trials x episodes x horizon)")
    tune.add_argument("--lambdas", type=lambdas, default=[0.0], help="objective IAE + lambda P_avg, one study per lambda (default: 0)")
    tune.add_argument("--objective", choices=("iae", "return"), default="iae", help="iae (+ lambda P_avg), or the env's return")
    tune.add_argument("--sampler", choices=("tpe", "grid"), default="tpe", help="Optuna TPE, or the agent's documented grid")
    tune.add_argument("--seed", type=int, default=0, help="the sampler's seed (default: %(default)s)")
    tune.add_argument("--out", type=Path, default=Path("runs/tune"), help="studies and gains go to OUT/AGENT/ (default: %(default)s)")
    tune.add_argument("--env", default=ENV_IDS[0], choices=ENV_IDS, metavar="ENV_ID",
                      help=f"the env tuned on, its training seeds: {' or '.join(ENV_IDS)}; gains tuned on the realistic one are "
                           f"named AGENT-realistic-tuned (default: %(default)s)")  # fmt: skip
    tune.add_argument("--resume", action="store_true", help="continue the studies in OUT (a killed run): finished trials are kept")
    add_engine_arguments(tune)
    tune.add_argument("--verbose", action="store_true", help="print every trial")
    commands.add_parser("train", help="train PPO (arguments forwarded to wmr_train.cli; see `wmr train --help`)", add_help=False)
    commands.add_parser("tune-learner", help="tune an RL algorithm's hyperparameters with Optuna on one budget (see `wmr tune-learner "
                        "--help`)", add_help=False)  # fmt: skip
    commands.add_parser("distill", help="distil an expert agent into PPO, then fine-tune it (see `wmr distill --help`)", add_help=False)
    commands.add_parser("pareto", help="learned agents over effort weights on the IAE-P_avg plane (see `wmr pareto --help`)",
                        add_help=False)  # fmt: skip
    commands.add_parser("compare", help="rank the agents of several results.json files of the same protocol together "
                        "(see `wmr compare --help`)", add_help=False)  # fmt: skip
    commands.add_parser("front", help="the achievable IAE-effort front: mpc and mpc-oracle over effort weights (see `wmr front --help`)",
                        add_help=False)  # fmt: skip
    commands.add_parser("snapshot-ensemble", help="one run's newest checkpoints as one agent, acting by their mean action "
                        "(see `wmr snapshot-ensemble --help`)", add_help=False)  # fmt: skip
    commands.add_parser("import-model", help="convert a trusted SB3 zip or rl-zoo3 run into a model directory of data only "
                        "(see `wmr import-model --help`)", add_help=False)  # fmt: skip
    return wmr


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "train":
        from wmr_bench.seeds import train_seeds
        from wmr_train.cli import main as train_main  # torch is imported only for training

        return int(train_main(argv[1:], several_seeds=train_seeds) or 0)
    if argv and argv[0] == "import-model":
        from wmr_train.importing import main as import_main

        return int(import_main(argv[1:]) or 0)
    if argv and argv[0] == "snapshot-ensemble":
        from wmr_train.snapshot_ensemble import main as snapshot_ensemble_main

        return int(snapshot_ensemble_main(argv[1:]) or 0)
    if argv and argv[0] == "compare":
        from wmr_cli.compare import main as compare_main

        return compare_main(argv[1:])
    if argv and argv[0] == "distill":
        from wmr_cli.distill import main as distill_main

        return distill_main(argv[1:])
    if argv and argv[0] == "front":
        from wmr_cli.front import main as front_main

        return front_main(argv[1:])
    if argv and argv[0] == "tune-learner":
        from wmr_cli.tune_learner import main as tune_learner_main

        return tune_learner_main(argv[1:])
    if argv and argv[0] == "pareto":
        from wmr_cli.pareto import main as pareto_main

        return pareto_main(argv[1:])
    wmr = parser()
    args = wmr.parse_args(argv)
    try:
        if args.command == "bench" and args.list_agents:
            from wmr_bench.choices import agent_sources

            sources = agent_sources()
            width = max(map(len, sources))
            print("\n".join(f"{name:<{width}}  {source}" for name, source in sources.items()))
        elif args.command == "bench":
            settings = BenchSettings(
                agents=None if args.agents is None else split_names(args.agents, "--agents"),
                models=dict(args.model),
                user_agents=unique_agents(args.agent),
                scenarios=check_scenarios(split_names(args.scenarios, "--scenarios")),
                episodes=args.episodes,
                seed=args.seed,
                difficulties=args.difficulties,
                stressors=stressor_names(args.stressors),
                env_id=args.env,
                out=args.out,
                plots=not args.no_plots,
                plot_agents=None if args.plot_agents is None else split_names(args.plot_agents, "--plot-agents"),
                json_only=args.json_only,
                command="wmr " + " ".join(argv),
                progress=not args.no_progress,
                tuned=not args.no_tuned,
                front=args.front,
                agent_timeout=args.agent_timeout,
                workers=1 if args.serial else args.num_cpus,
            )
            if args.serial and (args.ray or args.ray_address):
                raise UsageError("--serial excludes --ray and --ray-address")
            if args.ray or args.ray_address:
                from wmr_bench.agent_spec import ship_by_value
                from wmr_bench.engine import make_engine

                try:
                    settings.engine = make_engine(False, args.ray_address, None, args.ray)
                except ValueError as error:
                    raise UsageError(str(error)) from None
                ship_by_value(settings.user_agents.values(), settings.engine)
            try:
                if run_bench(settings)["failures"]:
                    return AGENT_FAILED
            finally:
                if settings.engine is not None:
                    settings.engine.close()
        elif args.command == "tune":
            run_tune(args, argv)
        else:
            from wmr_bench.paper import run_paper

            run_paper(check_output_folder(args.out), plots=not args.no_plots, command="wmr " + " ".join(argv))
    except (UsageError, OutputFolderError) as error:
        print(f"wmr {args.command}: error: {error}", file=sys.stderr)
        return USAGE_ERROR
    except OSError as error:  # a full disk, a permission refused: the atomic writes left the output folder as it was
        print(f"wmr {args.command}: error: {environment_failure(error)}; {args.out} left as it was", file=sys.stderr)
        return ENVIRONMENT_ERROR
    except KeyboardInterrupt:
        print(f"wmr {args.command}: interrupted; {args.out} left as it was", file=sys.stderr)
        return INTERRUPTED
    return 0
