"""``wmr front``: the achievable IAE-effort fronts, ``mpc``, ``mpc-oracle`` and the clairvoyant bound over effort weights lambda.

Both MPCs (:mod:`wmr_baselines.mpc`) run at every lambda of ``--lambdas`` on the same random-scenario
episodes (default: the benchmark's held-out seeds 100000..100099), all of them in one vector env, so
every point meets the same slip, wind, reference and start. Each point is the mean IAE and mean P_avg
(eq. 42) with 95 % BCa bootstrap intervals (:func:`wmr_bench.ranking.summarise`), its divergences,
fallbacks and per-solve times. The result is a JSON file of data (:data:`SHIPPED` is the one
``wmr bench`` reads for its regret columns, :mod:`wmr_bench.regret`); ``mpc-oracle``'s front is
privileged (it knows the disturbance), the realistic one is what the observation allows. ``bound`` is each episode's
whole-horizon optimal control knowing all of it (:mod:`wmr_bench.bound`, :mod:`wmr_bench.bound_front`): the front no
controller can pass, privileged too. On another env (``--env WMRSlipRealistic-v0``) the episodes are its own, the bound
knows its real loop, the realistic front is traced by :data:`REALISTIC_TRACER`'s agent (``mpc-predicted``) unless
``--realistic-agent`` names another (the file's ``tracers``), and :data:`SHIPPED_REALISTIC` is the shipped file.

File format ``wmr-front`` version 2 (version 1, without the bound, is still read): ``lambdas`` per front, a ``protocol``
block (env id and fingerprint, scenario, difficulty, dt, horizon) that ``wmr bench --front`` checks, ``runs`` (each
command that wrote fronts into the file, with its provenance: ``--merge`` keeps the other fronts of the file it
writes, ``--merge-lambdas`` also the points of a front at the lambdas a piece did not run), ``tracers`` (front -> the
agent that traced it; absent in files written before) and ``bound_episodes`` (the bound per
episode and lambda, with every warm-start agent's J).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from wmr_bench.choices import UsageError
from wmr_bench.engine import seed_groups
from wmr_bench.episodes import Condition, run_condition
from wmr_bench.ranking import episode_row, summarise
from wmr_files.atomic import write_text
from wmr_gym import ENV_ID

FORMAT, VERSION = "wmr-front", 2
READABLE_VERSIONS = (1, VERSION)
SHIPPED = Path(__file__).with_name("front.json")
"""The fronts of WMRSlip-v0 shipped with the package; ``wmr front --replace-shipped`` regenerates them in a checkout,
never in an installed wheel."""
SHIPPED_REALISTIC = Path(__file__).with_name("front_realistic.json")
"""The fronts of WMRSlipRealistic-v0 shipped with the package: the bound on the real loop (latency, actuator lag, model
mismatch, :mod:`wmr_bench.bound`) and the realistic front traced by ``mpc-predicted``."""
SHIPPED_ENVS = ("WMRSlip-v0", "WMRSlipRealistic-v0")
"""The env ids with a shipped front file (:func:`shipped_front`), which ``wmr bench --env`` reads for the regret columns."""
DEFAULT_OUT = Path("runs/front/front.json")
FRONTS = {"realistic": "mpc", "oracle": "mpc-oracle"}
"""Front name -> the agent that traces it (``--realistic-agent`` may name another for the realistic front)."""
REALISTIC_TRACER = {"WMRSlip-v0": "mpc", "WMRSlipRealistic-v0": "mpc-predicted"}
"""env id -> the agent tracing its realistic front by default: on the real loop the delay-compensated MPC
(:mod:`wmr_baselines.prediction`, built for the loop's nominal latency, lag, r and b)."""
BOUND = "bound"
"""The clairvoyant bound's front (:mod:`wmr_bench.bound_front`), traced by no agent."""
DEFAULT_LAMBDAS = (1e-7, 3e-7, 1e-6, 2e-6, 3e-6, 5e-6, 1e-5, 3e-5, 1e-4, 1e-3)
"""Half a decade apart, with 2e-6 and 5e-6 between where the classical agents lie (P_avg 30-150), up to 1e-3, where
tracking is given up."""


def tracers(env_id: str | None = None, realistic_agent: str | None = None) -> dict[str, str]:
    """Front name -> the agent tracing it on ``env_id`` (default WMRSlip-v0): :data:`FRONTS`, the realistic front's agent
    ``realistic_agent`` (default :data:`REALISTIC_TRACER` of the env)."""
    env_id = env_id or ENV_ID
    return {**FRONTS, "realistic": realistic_agent or REALISTIC_TRACER.get(env_id, FRONTS["realistic"])}


def measure(names: Sequence[str], lams: Sequence[float], seeds: Sequence[int], gains: dict[str, Any] | None = None,
            engine: Any = None, env_id: str | None = None, realistic_agent: str | None = None) -> dict[str, list]:  # fmt: skip
    """front name -> one entry per lambda (mean and CI of every metric, ``lam``, solver figures) on ``seeds`` of
    ``env_id`` (default WMRSlip-v0), each front traced by its agent of :func:`tracers`.

    ``engine`` (:mod:`wmr_bench.engine`; None: this process) runs the seeds in :func:`wmr_bench.engine.seed_groups`, each group all
    the agents in one vector env; an episode depends on its seed alone, so the split changes no figure. A ``-predicted``
    agent is rebuilt for the env's loop (:func:`wmr_bench.episodes.for_loop`)."""
    from wmr_baselines import make_agent

    by = tracers(env_id, realistic_agent)
    condition = Condition("random", env_id=env_id or ENV_ID)
    agents = {f"{by[name]}@lam={lam:g}": make_agent(by[name], lam=lam, **(gains or {})) for name in names for lam in lams}
    groups = seed_groups(list(seeds), 1 if engine is None else engine.describe()["cpus"])
    if engine is None:
        ran = [run_condition(agents, condition, group, keep_series=0) for group in groups]
    else:
        ran = [future.result() for future in [engine.submit(run_condition, agents, condition, group, keep_series=0)
                                              for group in groups]]  # fmt: skip
    rows = [episode_row(e) for episodes in ran for e in episodes]
    fronts: dict[str, list] = {}
    for name in names:
        fronts[name] = []
        for lam in lams:
            label = f"{by[name]}@lam={lam:g}"
            entry = summarise([row for row in rows if row["agent"] == label])
            fronts[name].append({"lam": lam, **entry})
    return fronts


def shipped_front(env_id: str | None = None) -> Path | None:
    """The shipped front file of ``env_id`` (default WMRSlip-v0): :data:`SHIPPED` or :data:`SHIPPED_REALISTIC`; None for an
    env without one."""
    return {ENV_ID: SHIPPED, "WMRSlipRealistic-v0": SHIPPED_REALISTIC}.get(env_id or ENV_ID)


def output_file(out: Path | None, replace_shipped: bool, env_id: str | None = None) -> Path:
    """Where ``wmr front`` writes: ``out`` (None: :data:`DEFAULT_OUT`), outside the installed packages, absent or a wmr
    front file already (never a user's file); with ``replace_shipped``, the shipped front file of ``env_id``
    (:func:`shipped_front`) of a checkout. UsageError otherwise."""
    from wmr_files.output_manifest import OutputFolderError, check_outside_packages
    from wmr_files.provenance import git_commit

    if replace_shipped:
        shipped = shipped_front(env_id)
        if out is not None:
            raise UsageError("--replace-shipped writes the shipped front file; give it without --out")
        if shipped is None:
            raise UsageError(f"--replace-shipped: {env_id} has no shipped front file; write with --out")
        if "site-packages" in shipped.resolve().parts or git_commit(shipped.parent) is None:
            raise UsageError(f"--replace-shipped: {shipped} is an installed package's file, not a checkout's; write with --out "
                             "and pass the file to `wmr bench --front FILE`")  # fmt: skip
        return shipped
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
    from wmr_files.data_files import sha256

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


SEAL = SHIPPED.with_name("front.json.sha256")
"""The shipped front's seal, as a model card's (:mod:`wmr_train.model_store`): ``<sha256>  front.json``, written by
``wmr front --replace-shipped`` beside the file and checked whenever the shipped file is read."""
SEAL_REALISTIC = SHIPPED_REALISTIC.with_name("front_realistic.json.sha256")
""":data:`SHIPPED_REALISTIC`'s seal, as :data:`SEAL`."""


def sealed_files() -> dict[Path, Path]:
    """Each shipped front file -> its seal."""
    return {SHIPPED: SEAL, SHIPPED_REALISTIC: SEAL_REALISTIC}


def seal_shipped(shipped: Path | None = None) -> None:
    """Write the seal of the shipped front file ``shipped`` (default :data:`SHIPPED`) as it is now."""
    from wmr_files.data_files import sha256

    shipped = SHIPPED if shipped is None else shipped
    write_text(sealed_files()[shipped], f"{sha256(shipped)}  {shipped.name}\n")


def read_front(path: str | Path = SHIPPED) -> dict[str, Any] | None:
    """A ``wmr front`` JSON (None if the file is absent), version 1 upgraded to 2 (``lambdas`` per front, no protocol,
    one run), parsed strictly (:func:`wmr_files.data_files.read_strict_json`) and checked against its schema
    (:func:`check_schema`); the shipped file's seal checked. ValueError (one line) otherwise."""
    from wmr_files.data_files import read_strict_json, sha256

    path = Path(path)
    if not path.exists() and not path.is_symlink():
        return None
    for shipped, seal in ((s, seal) for s, seal in sealed_files().items() if path.resolve() == s.resolve()):
        sealed = seal.read_text(encoding="ascii").split()[0] if seal.is_file() else None
        if sealed != sha256(shipped):
            raise ValueError(f"the shipped front file {shipped} does not match its seal {seal.name} (changed since it was written); "
                             "reinstall wmr-gym, or regenerate it in a checkout with wmr front --replace-shipped")  # fmt: skip
    document = read_strict_json(path, "front file")
    if not isinstance(document, dict) or document.get("format") != FORMAT or document.get("version") not in READABLE_VERSIONS:
        raise ValueError(f"front file {path} is not a {FORMAT} file of version {' or '.join(map(str, READABLE_VERSIONS))}")
    if document["version"] == 1:
        run = {key: document.get(key) for key in ("command", "elapsed_s", "engine", "machine", "versions", "created")}
        lambdas = document.get("lambdas")
        document = {**document, "version": VERSION, "upgraded_from_version": 1, "protocol": None,
                    "runs": [{**run, "fronts": list(document.get("fronts") or ())}],
                    "lambdas": {name: lambdas for name in document.get("fronts") or ()}}  # fmt: skip
    check_schema(document, path)
    return document


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def check_schema(document: dict[str, Any], path: str | Path) -> None:
    """ValueError naming the first field of ``document`` (a version-2 front file) that is missing or of the wrong type:
    the command a string, the seeds two integers and the episodes a positive one, and every front a non-empty list of
    points whose ``lam`` is positive and whose mean IAE and P_avg are finite, non-negative and inside their intervals."""
    def fail(field: str, what: str) -> None:
        raise ValueError(f"front file {path}: {field} {what}")

    if not isinstance(document.get("command"), str):
        fail("'command'", "must be a string")
    seeds, episodes = document.get("seeds"), document.get("episodes")
    if not (isinstance(seeds, list) and len(seeds) == 2 and all(isinstance(s, int) and not isinstance(s, bool) for s in seeds)):
        fail("'seeds'", "must be [first, last], two integers")
    if not (isinstance(episodes, int) and not isinstance(episodes, bool) and episodes == seeds[1] - seeds[0] + 1 >= 1):
        fail("'episodes'", "must be the positive number of seeds from first to last")
    fronts, privileged = document.get("fronts"), document.get("privileged")
    if not isinstance(fronts, dict) or not fronts:
        fail("'fronts'", "must be an object of one front or more")
    if not isinstance(privileged, dict) or set(privileged) != set(fronts) or not all(isinstance(v, bool) for v in privileged.values()):
        fail("'privileged'", "must say true or false for each front")
    if document.get("protocol") is not None and not isinstance(document["protocol"], dict):
        fail("'protocol'", "must be an object or null")
    for name, points in fronts.items():
        if not isinstance(points, list) or not points:
            fail(f"'fronts.{name}'", "must be a non-empty list of points")
        for index, point in enumerate(points):
            where = f"'fronts.{name}[{index}]'"
            if not isinstance(point, dict):
                fail(where, "must be an object")
            if not (_number(point.get("lam")) and point["lam"] > 0):
                fail(f"{where}.lam", "must be a positive number")
            for metric in ("iae", "p_avg"):
                low, mean, high = (point.get(f"{metric}_{key}") for key in ("ci_low", "mean", "ci_high"))
                if not all(_number(value) for value in (low, mean, high)) or not 0 <= low <= mean <= high:
                    fail(f"{where}.{metric}_mean", "must be a finite non-negative mean inside its interval [ci_low, ci_high]")


def BOUND_LAMBDAS() -> tuple[float, ...]:  # noqa: N802 (a constant of the lazily imported bound module)
    from wmr_bench.bound_front import BOUND_LAMBDAS as lams

    return lams


def bound_warm_starts(text: str | None, env_id: str | None = None) -> tuple[str, ...]:
    """``--warm-starts``: agent names (UsageError for an unknown one), default :data:`wmr_bench.bound.WARM_START_AGENTS`
    (on WMRSlipRealistic-v0 :data:`wmr_bench.bound.REALISTIC_WARM_START_AGENTS`)."""
    from wmr_bench.bound import REALISTIC_WARM_START_AGENTS, WARM_START_AGENTS

    if text is None:
        return REALISTIC_WARM_START_AGENTS if env_id == "WMRSlipRealistic-v0" else WARM_START_AGENTS
    from wmr_baselines import AGENTS, PRIVILEGED
    from wmr_baselines.tuned import shipped_names

    names = tuple(name.strip() for name in text.split(",") if name.strip())
    known = [name for name in (*AGENTS, *shipped_names()) if name not in PRIVILEGED]
    unknown = [name for name in names if name not in known]
    if unknown or not names:
        raise UsageError(f"--warm-starts: unknown agent {unknown[0] if unknown else ''!r}; choices: {', '.join(known)}")
    return names


def bound_settings() -> dict[str, Any]:
    """The bound's solver settings (:mod:`wmr_bench.bound`), as a front file records them."""
    from wmr_bench import bound

    return {"solves_per_point": bound.SOLVES_PER_POINT, "max_iterations": bound.MAX_ITERATIONS, "tolerance": bound.TOLERANCE,
            "solver": "IPOPT (CasADi nlpsol, exact sparse Hessian, MUMPS), direct multiple shooting over every period"}  # fmt: skip


def front_protocol(env_id: str | None = None) -> dict[str, Any]:
    """What a front's episodes share with a benchmark run for its regrets to mean anything: the env id and fingerprint
    (:func:`wmr_train.card.fingerprint` of its registered kwargs), scenario, difficulty, dt and horizon."""
    import gymnasium

    from wmr_gym.fingerprint import fingerprint
    from wmr_gym.scenarios import WMRConfig

    env_id = env_id or ENV_ID
    config = WMRConfig()
    return {"env_id": env_id, "env_fingerprint": fingerprint(dict(gymnasium.spec(env_id).kwargs)), "scenario": "random",
            "difficulty": 1.0, "dt": config.dt, "horizon_steps": config.max_episode_steps}  # fmt: skip


def check_front(path: str | Path, env_id: str | None = None) -> dict[str, Any] | None:
    """The front file at ``path`` read (:func:`read_front`) and its protocol checked against ``env_id``'s: UsageError (one
    line) for an unreadable file, another format, or another protocol. A version-1 file has no protocol to check."""
    from wmr_bench.protocol import mismatch

    try:
        document = read_front(path)
    except ValueError as error:
        raise UsageError(f"--front: {error}") from None
    if document is not None and document.get("protocol") is not None:
        differs = mismatch(document["protocol"], front_protocol(env_id))
        if differs is not None:
            raise UsageError(f"--front: front file {path} is of another protocol ({differs})")
    return document


def merged_fronts(path: Path, seed: int, episodes: int, env_id: str | None = None) -> dict[str, Any] | None:
    """``--merge``: the front file at ``path`` (None if absent), refused unless it holds the same episodes and protocol
    (of ``env_id``, default WMRSlip-v0)."""
    document = check_front(path, env_id) if Path(path).is_file() else None
    if document is not None and (document["seeds"] != [seed, seed + episodes - 1] or document["episodes"] != episodes):
        raise UsageError(f"--merge: {path} holds seeds {document['seeds']} ({document['episodes']} episodes), not {seed}.. ({episodes})")
    return document


def merge(kept: dict[str, Any], document: dict[str, Any], by_lambda: bool = False) -> dict[str, Any]:
    """``document``'s fronts over those of ``kept``: the fronts it did not compute, their lambdas and privilege, and the runs
    that wrote them stay. ``by_lambda`` (``--merge-lambdas``, a front computed in pieces): a front both hold keeps
    ``kept``'s points at the lambdas ``document`` did not run (and the bound's episodes at them), the bound's
    ``dominated`` flags recomputed over the union."""
    fronts = {**{k: v for k, v in kept["fronts"].items() if k not in document["fronts"]}, **document["fronts"]}
    lambdas = {**kept["lambdas"], **document["lambdas"]}
    if by_lambda:
        for name in set(kept["fronts"]) & set(document["fronts"]):
            ran = {entry["lam"] for entry in document["fronts"][name]}
            points = [e for e in kept["fronts"][name] if e["lam"] not in ran] + document["fronts"][name]
            fronts[name] = sorted(points, key=lambda e: e["lam"])
            lambdas[name] = [e["lam"] for e in fronts[name]]
        if BOUND in kept["fronts"] and BOUND in document["fronts"]:
            ran = {entry["lam"] for entry in document["fronts"][BOUND]}
            document = {**document, "bound_episodes": [e for e in kept.get("bound_episodes", []) if e["lam"] not in ran]
                        + document.get("bound_episodes", []), "bound": {**document["bound"], "elapsed_s": round(
                            kept.get("bound", {}).get("elapsed_s", 0.0) + document["bound"]["elapsed_s"], 1)}}  # fmt: skip
            from wmr_bench.bound_front import mark_dominated

            mark_dominated(fronts[BOUND])
    merged = {**kept, **{k: v for k, v in document.items() if k not in ("settings", "gains_of", "tracers")}, "fronts": fronts,
              "lambdas": lambdas, "privileged": {**kept["privileged"], **document["privileged"]},
              "runs": [*kept.get("runs", []), *document["runs"]]}  # fmt: skip
    if set(document["fronts"]) & set(FRONTS):  # the MPC fronts were rerun: their settings are this run's
        merged["settings"], merged["gains_of"], merged["tracers"] = document["settings"], document["gains_of"], document.get("tracers")
    merged.pop("upgraded_from_version", None)
    return merged
