"""``wmr import-model``: convert an SB3 model or an rl-zoo3 run into a model directory of data only.

SB3 stores a model as a zip whose ``data`` entry holds cloudpickled objects, and VecNormalize's
statistics as a pickle: reading either runs whatever code the file holds. This command is the one
place that reads them, and only when the user says the files are trusted (``--trusted``); what it
writes (:mod:`wmr_train.model_store`) is tensors and JSON, loadable anywhere without that risk.

Sources:

- an **rl-zoo3 run folder** (``logs/<algo>/<env id>_<n>/``): the model ``best_model.zip`` (or
  ``<env id>.zip`` with ``--which last``), ``<env id>/vecnormalize.pkl``, the hyperparameters of
  ``<env id>/config.yml`` (env kwargs, env wrappers) and the algorithm of ``<env id>/args.yml``;
- a **model directory** written before card digests existed: copied byte for byte with its card's digest
  ``card.sha256`` added (:func:`wmr_train.model_store.seal_model`; no pickle is read, so no ``--trusted``);
- an **SB3 zip** of any algorithm of :data:`wmr_train.model_store.ALGORITHMS` (``--algo``), with its
  VecNormalize file (``--vecnormalize``; ``<name>_vecnormalize.pkl`` beside the zip by default) and
  the env kwargs it was trained with (``--env-kwargs``); a card ``<name>.json`` beside the zip
  written by an earlier ``wmr train`` supplies all of these and is carried over.

OUT must be new, empty, or a model directory (which is replaced whole); a folder of other files or a file is
refused, and two imports into one OUT at once are refused by a lock (:mod:`wmr_files.output_manifest`).

The action map: a policy whose action box is the env's own acts in env units (``identity``); a
policy on [-1, 1]^2 is rescaled by ``--action-scale``, or by the RescaledAction of its config, or by the
env's bounds when its env kwargs (``--env-kwargs '{"action_scale": "normalized"}'``, or those its config or
card carries) say it was trained on the normalized env. Every refusal names the flag that fixes it.
"""

from __future__ import annotations

import argparse
import json
import pickle
import shlex
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from wmr_files.output_manifest import exclusive
from wmr_train.card import CARD_VERSION, ModelFileError, current_name, fingerprint, layout, library_versions
from wmr_train.model_store import (
    ALGORITHMS,
    CARD,
    Normalization,
    algorithm_class,
    is_model_directory,
    optimizer_state,
    seal_model,
    sha256,
    write_model,
)

RISK = ("--trusted: SB3 zips and VecNormalize .pkl files are Python pickles; reading one runs any code it holds, with your "
        "permissions. Pass it only for files you made yourself or whose source you trust as you would trust a program.")  # fmt: skip
INFERENCE_ONLY_WRAPPERS = ("wmr_train.shaping.SurvivalBonus",)
"""Env wrappers of a YAML that change only the reward, not what the policy sees or does."""
RESCALE_WRAPPER = "wmr_train.action_scaling.RescaledAction"


class ZooConfigLoader(yaml.SafeLoader):
    """yaml's safe loader, plus the one tag rl-zoo3 writes (an OrderedDict, read as a dict)."""


ZooConfigLoader.add_constructor(
    "tag:yaml.org,2002:python/object/apply:collections.OrderedDict",
    lambda loader, node: dict(loader.construct_sequence(node, deep=True)[0]),
)


def json_object(text: str) -> dict[str, Any]:
    """``--env-kwargs``: a JSON object."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        value = None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"expected a JSON object such as '{{\"action_scale\": \"normalized\"}}', got {text!r}")
    return value


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="wmr import-model", description=__doc__.split("\n\n")[0] + " " + RISK)
    p.add_argument("source", type=Path, help="an SB3 .zip, or an rl-zoo3 run folder (logs/<algo>/<env id>_<n>)")
    p.add_argument("out", type=Path, help="the model directory to write")
    p.add_argument("--trusted", action="store_true", help="the source files are trusted: allow reading their pickles")
    p.add_argument("--algo", choices=sorted(ALGORITHMS), help="the SB3 algorithm of a zip (an rl-zoo3 run and a wmr card say it)")
    p.add_argument("--vecnormalize", type=Path, help="the VecNormalize .pkl of a zip (default: <name>_vecnormalize.pkl beside it)")
    p.add_argument("--env-kwargs", type=json_object, help="JSON env kwargs the model was trained with (default: {} or its config)")
    p.add_argument("--action-scale", help="V,OMEGA: the scale of a policy acting in [-1, 1]^2 (default: from its config)")
    p.add_argument("--which", choices=("best", "last"), default="best", help="rl-zoo3 run: best_model.zip or the final model")
    return p


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser().parse_args(argv)
    sealing = Path(args.source).is_dir() and (Path(args.source) / CARD).is_file()
    if not args.trusted and not sealing:
        print(f"wmr import-model: error: refusing to read {args.source} without --trusted. {RISK}", file=sys.stderr)
        return 2
    return write_model_command("wmr import-model", args.out, lambda: seal_model(args.source, args.out) if sealing
                               else import_model(args, command="wmr import-model " + shlex.join(argv)))  # fmt: skip


def write_model_command(prog: str, out: Path, write: Callable[[], Path]) -> int:
    """A command writing the model directory ``out`` by ``write()``: ``out`` checked (:func:`check_out`) before and
    again under its lock; exit 0 once written, 2 on bad input (a ValueError or ModelFileError, said in one line), 1
    when the disk refuses (``out`` left as it was)."""
    try:
        check_out(out)
        with exclusive(out, "OUT"):
            check_out(out)
            written = write()
    except (ValueError, ModelFileError) as error:
        print(f"{prog}: error: {' '.join(str(error).split())}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"{prog}: error: {error.strerror or error} ({error.filename}); {out} left as it was", file=sys.stderr)
        return 1
    print(f"{prog}: wrote {written}")
    return 0


def check_out(out: Path) -> None:
    """ModelFileError unless ``out`` is new, an empty folder, or a model directory (the only things import-model replaces)."""
    out = Path(out)
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise ModelFileError(f"OUT {out} is a {'symbolic link' if out.is_symlink() else 'file'}; give a new folder for the model")
    if out.is_dir() and any(out.iterdir()) and not is_model_directory(out):
        first = sorted(entry.name for entry in out.iterdir())[0]
        raise ModelFileError(f"OUT {out} holds {first!r} and is not a model directory; the model replaces OUT whole, so choose "
                             f"a new or empty folder")  # fmt: skip


def import_model(args: argparse.Namespace, command: str) -> Path:
    """Convert ``args.source`` (trusted) into the model directory ``args.out``; returns it."""
    source = Path(args.source)
    if source.is_dir():
        model_file, statistics_file, carried, algo = _zoo_run(source, args.which)
    elif source.is_file():
        model_file, statistics_file, carried, algo = _sb3_zip(source, args.vecnormalize)
    else:
        raise ModelFileError(f"{source} does not exist")
    algo = args.algo or algo
    if algo is None:
        raise ValueError(f"--algo is needed for {source}: an SB3 zip does not say which algorithm made it")
    env_kwargs = carried.get("env_kwargs", {}) if args.env_kwargs is None else args.env_kwargs
    if not isinstance(env_kwargs, dict):
        raise ValueError(f"--env-kwargs must be a JSON object, got {env_kwargs!r}")
    try:
        fingerprint(env_kwargs)
    except (TypeError, ValueError) as error:
        raise ValueError(f"--env-kwargs {json.dumps(env_kwargs)} is refused by the env: {error}") from None
    model = algorithm_class(algo).load(str(model_file), device="cpu")  # unpickles: trusted by the user
    statistics = None if statistics_file is None else _vec_normalize(statistics_file)
    card = {
        **carried.get("card", {}),
        "card_version": CARD_VERSION,
        "env_id": "WMRSlip-v0",
        "env_kwargs": env_kwargs,
        "fingerprint": fingerprint(env_kwargs),
        "observation_layout": layout(),
        "action_map": _action_map(model.policy.action_space, env_kwargs, args.action_scale, carried.get("action_scale")),
        "num_timesteps": int(model.num_timesteps),
        "n_updates": int(getattr(model, "_n_updates", 0)),
        "imported": {"command": command, "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                     "libraries": library_versions(),
                     "files": {str(path): sha256(path) for path in (model_file, statistics_file) if path is not None}},
    }  # fmt: skip
    card.pop("action_scale", None)
    if "hyperparameters" in carried:
        card["hyperparameters"] = carried["hyperparameters"]
    return write_model(args.out, card, model.policy, optimizer_state(model), statistics, algo)


def _zoo_run(run: Path, which: str) -> tuple[Path, Path | None, dict[str, Any], str | None]:
    """An rl-zoo3 run folder's model, statistics, hyperparameters and algorithm."""
    configs = sorted(run.glob("*/config.yml"))
    if not configs:
        raise ModelFileError(f"{run} is not an rl-zoo3 run folder (no <env id>/config.yml inside)")
    settings = configs[0].parent
    env_id = settings.name
    model_file = run / "best_model.zip" if which == "best" and (run / "best_model.zip").is_file() else run / f"{env_id}.zip"
    if not model_file.is_file():
        raise ModelFileError(f"{run}: no model {model_file.name}")
    hyperparameters = yaml.load(configs[0].read_text(), Loader=ZooConfigLoader)  # noqa: S506 - safe loader plus one data tag
    arguments = yaml.load((settings / "args.yml").read_text(), Loader=ZooConfigLoader) if (settings / "args.yml").is_file() else {}
    algo = {name.lower(): name for name in ALGORITHMS}.get(str(arguments.get("algo", "")).lower())
    statistics = settings / "vecnormalize.pkl"
    carried = {"env_kwargs": {**(hyperparameters.get("env_kwargs") or {}), **(arguments.get("env_kwargs") or {})},
               "hyperparameters": hyperparameters, "action_scale": _zoo_action_scale(hyperparameters.get("env_wrapper")),
               "card": {"trained_by": "rl-zoo3", "command": (settings / "command.txt").read_text().strip()
                        if (settings / "command.txt").is_file() else None, "seed": arguments.get("seed")}}  # fmt: skip
    return model_file, statistics if statistics.is_file() else None, carried, algo


def _zoo_action_scale(wrappers: Any) -> list[float] | None:
    scale = None
    for item in wrappers if isinstance(wrappers, list) else [wrappers] if wrappers else []:
        name, kwargs = next(iter(item.items())) if isinstance(item, dict) else (item, {})
        name = current_name(str(name))  # a run from before the 0.2 rename names train.action_scaling...
        if name == RESCALE_WRAPPER:
            from gymnasium import make

            from wmr_train.action_scaling import action_scale

            scale = action_scale(make("WMRSlip-v0").action_space, **(kwargs or {})).tolist()
        elif name not in INFERENCE_ONLY_WRAPPERS:
            raise ValueError(f"env_wrapper {name} may change what the policy sees or does; only {RESCALE_WRAPPER} and "
                             f"{', '.join(INFERENCE_ONLY_WRAPPERS)} can be imported")  # fmt: skip
    return scale


ZIP_LIMITS = {"entries": 64, "bytes": 1 << 30, "ratio": 200}
"""What an SB3 zip may hold before it is opened by SB3: at most 64 entries (SB3 writes 4 to 6) of at most 1 GiB
uncompressed in all, none compressed more than 200 times (a zip bomb's ratio is thousands), no path leaving the
archive (absolute, ``..``) and no symbolic link."""


def check_sb3_zip(path: Path) -> None:
    """ModelFileError (one line) unless ``path`` is a zip within :data:`ZIP_LIMITS` holding SB3's ``data`` and
    ``policy.pth``: read from its directory only, before any member is decompressed."""
    import stat
    import zipfile

    try:
        with zipfile.ZipFile(path) as archive:
            members = archive.infolist()
    except (OSError, zipfile.BadZipFile, ValueError) as error:
        raise ModelFileError(f"{path} is not a readable zip ({error})") from None
    if len(members) > ZIP_LIMITS["entries"]:
        raise ModelFileError(f"{path} holds {len(members)} entries; an SB3 zip holds a few (at most {ZIP_LIMITS['entries']})")
    for member in members:
        name = member.filename
        if name.startswith(("/", "\\")) or ".." in Path(name).parts or ":" in name.split("/")[0]:
            raise ModelFileError(f"{path}: entry {name[:60]!r} points outside the archive; refused")
        if stat.S_ISLNK(member.external_attr >> 16):
            raise ModelFileError(f"{path}: entry {name[:60]!r} is a symbolic link; refused")
        if member.file_size > ZIP_LIMITS["ratio"] * max(member.compress_size, 1):
            raise ModelFileError(f"{path}: entry {name[:60]!r} expands {member.file_size // max(member.compress_size, 1)} times; "
                                 "a zip bomb is refused")  # fmt: skip
    if sum(member.file_size for member in members) > ZIP_LIMITS["bytes"]:
        raise ModelFileError(f"{path} expands to more than {ZIP_LIMITS['bytes'] >> 30} GiB; refused")
    missing = {"data", "policy.pth"} - {member.filename for member in members}
    if missing:
        raise ModelFileError(f"{path} is not an SB3 model zip: it lacks {', '.join(sorted(missing))}")


def _sb3_zip(model_file: Path, vecnormalize: Path | None) -> tuple[Path, Path | None, dict[str, Any], str | None]:
    """An SB3 zip (checked first, :func:`check_sb3_zip`), its statistics, and what a ``wmr train`` card of the same
    name beside it says."""
    check_sb3_zip(model_file)
    stem = model_file.name.removesuffix(".zip")
    statistics = vecnormalize or model_file.with_name(f"{stem}_vecnormalize.pkl")
    if vecnormalize is not None and not vecnormalize.is_file():
        raise ModelFileError(f"--vecnormalize {vecnormalize} does not exist")
    carried: dict[str, Any] = {}
    algo = None
    legacy = model_file.with_name(f"{stem}.json")
    if legacy.is_file():
        card = json.loads(legacy.read_text())
        if isinstance(card, dict) and {"env_kwargs", "fingerprint"} <= set(card):
            carried = {"env_kwargs": card["env_kwargs"], "action_scale": card.get("action_scale"),
                       "card": {k: v for k, v in card.items() if k not in ("card_version", "fingerprint")}}  # fmt: skip
            algo = "PPO"  # wmr train trains PPO
    return model_file, statistics if statistics.is_file() else None, carried, algo


def _vec_normalize(path: Path) -> Normalization:
    from stable_baselines3.common.vec_env import VecNormalize

    with open(path, "rb") as file:
        statistics = pickle.load(file)  # noqa: S301 - trusted by the user (--trusted)
    if not isinstance(statistics, VecNormalize):
        raise ModelFileError(f"{path} does not hold VecNormalize statistics")
    return Normalization.of(statistics)


def _action_map(policy_space: Any, env_kwargs: dict[str, Any], given: str | None, configured: Any) -> dict[str, Any]:
    from gymnasium import make

    env_space = make("WMRSlip-v0", **{**env_kwargs, "action_scale": "physical"}).action_space  # what the agent must output
    if given is not None:
        try:
            scale = [float(part) for part in given.split(",")]
        except ValueError:
            scale = []
        if len(scale) != 2 or not all(np.isfinite(scale)) or min(scale) <= 0:
            raise ValueError(f"--action-scale must be two positive numbers V,OMEGA, got {given!r}")
        return {"kind": "rescale", "scale": scale}
    if np.allclose(policy_space.low, env_space.low) and np.allclose(policy_space.high, env_space.high):
        return {"kind": "identity"}
    if np.allclose(policy_space.low, -1.0) and np.allclose(policy_space.high, 1.0):
        from wmr_gym import WMRConfig
        from wmr_gym.env import action_scale_of

        configured = configured if configured is not None else action_scale_of(WMRConfig.from_kwargs(**env_kwargs))
        if configured is None:
            raise ValueError("the policy acts in [-1, 1]^2 and neither its config's RescaledAction nor its env kwargs say how to scale "
                             "it: pass --env-kwargs '{\"action_scale\": \"normalized\"}' if it was trained on that env, else "
                             "--action-scale V,OMEGA")  # fmt: skip
        return {"kind": "rescale", "scale": [float(s) for s in configured]}
    raise ValueError(f"the policy's action box {policy_space} is neither the env's {env_space} nor [-1, 1]^2; pass --action-scale "
                     f"V,OMEGA if it acts in a box scaled by V and OMEGA")  # fmt: skip
