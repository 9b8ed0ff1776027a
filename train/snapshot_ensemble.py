"""A snapshot ensemble: one training run's last checkpoints acting as one agent, its action their mean.

``wmr snapshot-ensemble RUN OUT --members K`` takes the ``K`` newest checkpoints of a ``wmr train`` run
(``RUN/checkpoints/<algo>_<N>_steps/``, :func:`wmr_train.model_store.run_checkpoints`) and writes one model directory
``OUT`` (:mod:`wmr_train.model_store`): the newest checkpoint's card, policy and statistics, the weights its K - 1
predecessors act with in ``snapshots.pt`` (an off-policy policy's actor: :func:`wmr_train.model_store.acting_weights`)
and their statistics in ``snapshots_normalization.json``, and the card field ``snapshots`` naming their steps.
:class:`wmr_train.agent.LearnedAgent` runs it: each member normalizes the observation by its own statistics, and the
agent's action (before the card's action map) is the mean of the members' deterministic actions.

It averages actions, not weights. The members are one run's policies at successive times; their mean cancels the part
of each one's error that differs between them (for TQC on WMRSlip-v0, a slow wander of the steady state:
``benchmarks/steady_state.py``). A mean of the weights (stochastic weight averaging) is another thing: checkpoints far
apart no longer lie in one basin of the weights, and on the leaderboard's TQC runs it was at best about as good as the
mean of the actions and often several times worse (``benchmarks/snapshot_ensembles.py``; docs: learning, "Snapshot
ensembles"). The ensemble trains nothing and reads nothing but the run's own checkpoints; it is not resumable (it
holds no optimizer state or replay buffer).
"""

from __future__ import annotations

import argparse
import json
import shlex
import shutil
import sys
from pathlib import Path

from wmr_files.atomic import replace_directory_atomically
from wmr_files.data_files import sha256
from wmr_train import model_store as store
from wmr_train.card import ModelFileError

RULE = ("the mean of the deterministic actions of the model's own policy (the newest checkpoint) and of its snapshots' (the "
        "run's earlier checkpoints), each on the observation normalized by its own statistics")  # fmt: skip
SAME_RUN = ("fingerprint", "policy", "action_map", "seed")
"""Card fields a snapshot ensemble's members share: one run's checkpoints."""


def build(run: Path, members: int, out: Path, command: str, run_label: str | None = None) -> Path:
    """Write the snapshot ensemble of ``run``'s ``members`` newest checkpoints to ``out`` (replaced whole, as a model
    directory is: :func:`main` says what ``out`` may be), its card naming the run ``run_label`` (default: ``run`` as
    given) and the ``command``; returns ``out``."""
    if isinstance(members, bool) or not isinstance(members, int) or members < 2:
        raise ValueError(f"--members must be an integer of at least 2 (an ensemble of one is its checkpoint), got {members!r}")
    found = store.run_checkpoints(run)
    if len(found) < members:
        raise ValueError(f"--members {members}: RUN {run} holds {len(found)} checkpoints ({Path(run) / 'checkpoints'}/<algo>_<N>_steps; "
                         f"train with --checkpoint-freq)")  # fmt: skip
    chosen = [(steps, store.read_model(path)) for steps, path in found[-members:]]
    (newest_steps, newest), earlier = chosen[-1], chosen[:-1]
    for _, model in earlier:
        differing = [field for field in SAME_RUN if model.card.get(field) != newest.card.get(field)]
        if differing:
            raise ModelFileError(f"{model.directory} is not of the run of {newest.directory} (card field {differing[0]!r} differs); "
                                 f"a snapshot ensemble is one run's checkpoints")  # fmt: skip
    inputs = {int(model.policy().observation_space.shape[0]) for _, model in chosen}  # each member loads before anything is written
    if len(inputs) != 1:
        raise ModelFileError(f"RUN {run}: its checkpoints' policies read inputs of different sizes {sorted(inputs)}")

    def write(temporary: Path) -> None:
        import torch

        for name in (store.POLICY, store.NORMALIZATION):
            if name in newest.card["files"]:
                shutil.copyfile(newest.directory / name, temporary / name)
        torch.save([store.acting_weights(model.tensors(store.POLICY)) for _, model in earlier], temporary / store.SNAPSHOTS)
        statistics = [json.loads((model.directory / store.NORMALIZATION).read_text()) if store.NORMALIZATION in model.card["files"]
                      else None for _, model in earlier]  # fmt: skip
        (temporary / store.SNAPSHOT_NORMALIZATION).write_text(json.dumps(statistics, indent=1, allow_nan=False) + "\n")
        snapshots = {"steps": [steps for steps, _ in earlier], "newest_steps": newest_steps, "run": run_label or str(run), "rule": RULE,
                     "command": command}  # fmt: skip
        card = {**newest.card, "files": {path.name: sha256(path) for path in sorted(temporary.iterdir())}, "snapshots": snapshots}
        (temporary / store.CARD).write_text(json.dumps(card, indent=2, allow_nan=False, default=str) + "\n")
        (temporary / store.CARD_DIGEST).write_text(store.digest_line(temporary / store.CARD), encoding="ascii")

    replace_directory_atomically(out, write)
    written = store.read_model(out)
    written.snapshots(written.policy(), observation_dim=inputs.pop())  # what was written reads back, every member loading
    return Path(out)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="wmr snapshot-ensemble", description=__doc__.splitlines()[0], allow_abbrev=False)
    p.add_argument("run", type=Path, metavar="RUN", help="a `wmr train` run's folder, holding checkpoints/")
    p.add_argument("out", type=Path, metavar="OUT", help="the model directory to write: a new or empty folder, or a model directory")
    p.add_argument("--members", type=int, required=True, help="how many of the run's newest checkpoints (at least 2)")
    return p


def main(argv: list[str] | None = None) -> int:
    """``wmr snapshot-ensemble``: exit 0 on success, 2 on bad input (one line naming it), 1 when the disk refuses. OUT
    is replaced whole, and only when it is new, an empty folder or a model directory (as ``wmr import-model``'s)."""
    from wmr_train.importing import write_model_command

    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser().parse_args(argv)
    return write_model_command("wmr snapshot-ensemble", args.out,
                               lambda: build(args.run, args.members, args.out, command="wmr snapshot-ensemble " + shlex.join(argv)))
