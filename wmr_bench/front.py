"""``wmr front``: the achievable IAE-effort front, ``mpc`` and ``mpc-oracle`` over effort weights lambda.

Both MPCs (:mod:`wmr_baselines.mpc`) run at every lambda of ``--lambdas`` on the same random-scenario
episodes (default: the benchmark's held-out seeds 100000..100099), all of them in one vector env, so
every point meets the same slip, wind, reference and start. Each point is the mean IAE and mean P_avg
(eq. 42) with 95 % BCa bootstrap intervals (:func:`wmr_bench.ranking.summarise`), its divergences,
fallbacks and per-solve times. The result is a JSON file of data (:data:`SHIPPED` is the one
``wmr bench`` reads for its regret columns, :mod:`wmr_bench.regret`); ``mpc-oracle``'s front is
privileged (it knows the disturbance), the realistic one is what the observation allows.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from wmr_bench.bench import DEFAULT_SEED
from wmr_bench.choices import UsageError
from wmr_bench.cli import Parser, add_engine_arguments, lambdas
from wmr_bench.engine import make_engine
from wmr_bench.episodes import Condition, run_condition
from wmr_bench.ranking import episode_row, summarise
from wmr_gym import provenance
from wmr_gym.atomic import write_text

FORMAT, VERSION = "wmr-front", 1
SHIPPED = Path(__file__).with_name("front.json")
"""The fronts shipped with the package; ``wmr front --replace-shipped`` regenerates them in a checkout, never in an
installed wheel."""
DEFAULT_OUT = Path("runs/front/front.json")
FRONTS = {"realistic": "mpc", "oracle": "mpc-oracle"}
"""Front name -> the agent that traces it."""
DEFAULT_LAMBDAS = (1e-7, 3e-7, 1e-6, 2e-6, 3e-6, 5e-6, 1e-5, 3e-5, 1e-4, 1e-3)
"""Half a decade apart, with 2e-6 and 5e-6 between where the classical agents lie (P_avg 30-150), up to 1e-3, where
tracking is given up."""


def parser() -> Parser:
    p = Parser(prog="wmr front", description=__doc__.splitlines()[0].replace("``", ""))
    p.add_argument("--lambdas", type=lambdas, default=list(DEFAULT_LAMBDAS), help="comma-separated effort weights (default: %(default)s)")
    p.add_argument("--episodes", type=int, default=100, help="random-scenario episodes (default: %(default)s)")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED, help="their first seed (default: %(default)s, the benchmark's held-out ones)")
    p.add_argument("--fronts", default=",".join(FRONTS), help="which fronts (default: %(default)s)")
    p.add_argument("--gains-of", metavar="NAME", help="run both MPCs with the gains (all but lambda) of this shipped tuned-gains "
                   "file, e.g. mpc-tuned (default: the MPCs' own defaults)")
    p.add_argument("--out", type=Path, help="the JSON to write, read by `wmr bench --front FILE` (default: "
                   f"{DEFAULT_OUT}); an existing file there is replaced only if it is a wmr front file")
    p.add_argument("--replace-shipped", action="store_true", help="development: write the shipped front file of a checkout "
                   "(wmr_bench/front.json, which `wmr bench` reads by default) instead of --out, saying what it replaces")
    add_engine_arguments(p)
    return p


def measure(names: Sequence[str], lams: Sequence[float], seeds: Sequence[int], gains: dict[str, Any] | None = None,
            engine: Any = None) -> dict[str, list]:  # fmt: skip
    """front name -> one entry per lambda (mean and CI of every metric, ``lam``, solver figures) on ``seeds``.

    ``engine`` (:mod:`wmr_bench.engine`; None: this process) runs the seeds in :func:`seed_groups`, each group all
    the agents in one vector env; an episode depends on its seed alone, so the split changes no figure."""
    from wmr_baselines import make_agent

    agents = {f"{FRONTS[name]}@lam={lam:g}": make_agent(FRONTS[name], lam=lam, **(gains or {})) for name in names for lam in lams}
    groups = seed_groups(list(seeds), 1 if engine is None else engine.describe()["cpus"])
    if engine is None:
        ran = [run_condition(agents, Condition("random"), group, keep_series=0) for group in groups]
    else:
        ran = [future.result() for future in [engine.submit(run_condition, agents, Condition("random"), group, keep_series=0)
                                              for group in groups]]  # fmt: skip
    rows = [episode_row(e) for episodes in ran for e in episodes]
    fronts: dict[str, list] = {}
    for name in names:
        fronts[name] = []
        for lam in lams:
            label = f"{FRONTS[name]}@lam={lam:g}"
            entry = summarise([row for row in rows if row["agent"] == label])
            fronts[name].append({"lam": lam, **entry})
    return fronts


def seed_groups(seeds: list[int], workers: int) -> list[list[int]]:
    """``seeds`` in consecutive groups, two per worker (so a slow group leaves no worker idle for long), at most one
    group per seed."""
    count = max(1, min(len(seeds), 2 * workers if workers > 1 else 1))
    size = -(-len(seeds) // count)
    return [seeds[first : first + size] for first in range(0, len(seeds), size)]


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(argv)
    try:
        names = [name.strip() for name in args.fronts.split(",") if name.strip()]
        unknown = [name for name in names if name not in FRONTS]
        if unknown or not names:
            raise UsageError(f"--fronts: unknown front {unknown[0] if unknown else ''!r}; valid choices: {', '.join(FRONTS)}")
        if not isinstance(args.episodes, int) or args.episodes < 1:
            raise UsageError(f"--episodes must be a positive integer, got {args.episodes}")
        if len(args.lambdas) < 2:
            raise UsageError("--lambdas needs two or more effort weights for a front")
        gains = front_gains(args.gains_of)
        out = output_file(args.out, args.replace_shipped)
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
    try:
        fronts = measure(names, sorted(args.lambdas), seeds, gains, engine=engine)
    finally:
        engine.close()
    document = {"format": FORMAT, "version": VERSION, "command": "wmr front " + " ".join(argv), "scenario": "random",
                "seeds": [seeds[0], seeds[-1]], "episodes": len(seeds), "lambdas": sorted(args.lambdas),
                "privileged": {name: name == "oracle" for name in names}, "settings": mpc_settings(gains),
                "gains_of": args.gains_of, "fronts": fronts,
                "elapsed_s": round(time.perf_counter() - started, 1),
                "engine": engine.describe(), "machine": provenance.machine(),
                "versions": provenance.versions(), "created": datetime.now(UTC).isoformat(timespec="seconds")}  # fmt: skip
    replaced = describe_file(out) if args.replace_shipped else None
    write_text(out, json.dumps(document, indent=1, allow_nan=False) + "\n")
    for name, entries in fronts.items():
        for e in entries:
            print(f"{name:>9} lam {e['lam']:<8g} IAE {e['iae_mean']:.4f} [{e['iae_ci_low']:.4f}, {e['iae_ci_high']:.4f}]  "
                  f"P_avg {e['p_avg_mean']:.1f} [{e['p_avg_ci_low']:.1f}, {e['p_avg_ci_high']:.1f}]  fallbacks {e['fallbacks']}  "
                  f"solve {e['solve_time_median_us']:.0f} us (p99 {e['solve_time_p99_us']:.0f})")
    if replaced is not None:
        print(f"replaced the shipped {out} (was {replaced}; now {describe_file(out)})")
    print(f"wrote {out} in {document['elapsed_s']} s")
    return 0


def output_file(out: Path | None, replace_shipped: bool) -> Path:
    """Where ``wmr front`` writes: ``out`` (None: :data:`DEFAULT_OUT`), outside the installed packages, absent or a wmr
    front file already (never a user's file); with ``replace_shipped``, :data:`SHIPPED` of a checkout. UsageError
    otherwise."""
    from wmr_gym.output_manifest import OutputFolderError, check_outside_packages
    from wmr_gym.provenance import git_commit

    if replace_shipped:
        if out is not None:
            raise UsageError("--replace-shipped writes the shipped front file; give it without --out")
        if "site-packages" in SHIPPED.resolve().parts or git_commit(SHIPPED.parent) is None:
            raise UsageError(f"--replace-shipped: {SHIPPED} is an installed package's file, not a checkout's; write with --out "
                             "and pass the file to `wmr bench --front FILE`")  # fmt: skip
        return SHIPPED
    out = DEFAULT_OUT if out is None else out
    try:
        check_outside_packages(out)
    except OutputFolderError as error:
        raise UsageError(f"{error}; to regenerate the shipped fronts of a checkout use --replace-shipped") from None
    if out.is_dir() or out.is_symlink():
        raise UsageError(f"--out {out} is a {'folder' if out.is_dir() else 'symbolic link'}; give the JSON file to write")
    if out.exists():
        try:
            own = read_front(out) is not None
        except ValueError:
            own = False
        if not own:
            raise UsageError(f"--out {out} exists and is not a wmr front file; choose another path (nothing was written)")
    return out


def describe_file(path: Path) -> str:
    """``N bytes, sha256 <first 12 hex digits>``, or ``absent``."""
    from wmr_gym.data_files import sha256

    return f"{path.stat().st_size} bytes, sha256 {sha256(path)[:12]}" if path.is_file() else "absent"


def front_gains(name: str | None) -> dict[str, Any]:
    """The gains but lambda of the shipped tuned-gains file ``name`` of the realistic MPC (none for None); UsageError
    for another file."""
    if name is None:
        return {}
    from wmr_baselines.tuned import shipped_names, tuned_gains

    tuned = tuned_gains(name) if name in shipped_names() else None
    if tuned is None or tuned.agent != FRONTS["realistic"]:
        mpcs = [n for n in shipped_names() if tuned_gains(n).agent == FRONTS["realistic"]]
        raise UsageError(f"--gains-of: {name!r} is not a shipped tuned-gains file of {FRONTS['realistic']!r} (shipped: {', '.join(mpcs)})")
    return {key: value for key, value in tuned.gains.items() if key != "lam"}


def mpc_settings(gains: dict[str, Any] | None = None) -> dict[str, Any]:
    """The MPCs' arguments but lambda, as the front ran them (their defaults, and ``gains``)."""
    import inspect

    from wmr_baselines.mpc import MPC

    return {name: (gains or {}).get(name, p.default) for name, p in inspect.signature(MPC).parameters.items() if name != "lam"}


def read_front(path: str | Path = SHIPPED) -> dict[str, Any] | None:
    """A ``wmr front`` JSON (None if the file is absent); ValueError for a file of another format."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"front file {path} is unreadable ({error})") from None
    if not isinstance(document, dict) or document.get("format") != FORMAT or document.get("version") != VERSION:
        raise ValueError(f"front file {path} is not a {FORMAT} version {VERSION} file")
    return document
