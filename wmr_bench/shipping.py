"""``python -m wmr_bench.shipping SELECTION AGENT [AGENT ...] OUT``: ship a learner's best training seed as a stored model.

SELECTION is the ``results.json`` of a ``wmr bench`` run that ranked the training seeds of learner AGENT as one agent
(``--model AGENT=FOLDER``, a folder of ``wmr train --seeds`` runs or models) on random-scenario episodes of the
selection range: seeds from :data:`SELECTION_SEED` on (``wmr bench --seed 1000100``), apart from the training and
tuning robots, the training-time evaluations (1,000,000 + seed + robot index, 20 robots) and the benchmark's held-out
and fresh episodes (100,000 and 200,000 on), so that the shipped model's rankings there are not biased by its choice.

The rule: the seed of lowest mean IAE (eq. 42) on those episodes, a tie to the lower seed. Given several AGENTs (families
of seeds of one algorithm ranked in the same selection run, such as TQC at two budgets), each family's seed is chosen
so, and the family whose chosen seed's mean IAE is lowest ships (a tie to the first named). Its model is copied to OUT
byte for byte but for its card, which gains a ``from_scratch`` field (:func:`from_scratch`: a model started from
another, distilled or acting over a classical law is refused) and a ``selection`` record (the rule, the episodes, every seed's mean IAE and
P_avg, the chosen seed, the siblings' folders and the selection run's command; with several AGENTs, each family's
choice under ``families``) and its digest anew. OUT must be absent
or a model directory: it is replaced whole and atomically (:func:`wmr_files.atomic.replace_directory_atomically`),
and nothing else is written.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

SELECTION_SEED = 1_000_100
"""The first seed of the selection episodes; a selection run with any seed below it is refused."""
RULE = "of the training seeds' models, the lowest mean IAE on the selection episodes (a tie to the lower seed)"


def selection(document: dict[str, Any], agent: str) -> dict[str, Any]:
    """The ``selection`` record of ``agent``'s training seeds in a ``wmr bench`` document (its ``results.json``);
    ValueError naming what is missing or wrong: the agent, its seeds, the scenario or the episodes' range."""
    settings = document.get("settings", {})
    seeds = settings.get("seeds") or []
    if not seeds or min(seeds) < SELECTION_SEED:
        raise ValueError(f"the selection run's episodes must start at seed {SELECTION_SEED} or later (wmr bench --seed {SELECTION_SEED}), "
                         f"apart from the benchmark's and the training's; this one starts at {min(seeds, default=None)}")  # fmt: skip
    runs = document.get("per_seed", {}).get("random", {}).get(agent)
    if not runs:
        known = sorted(document.get("per_seed", {}).get("random", {}))
        raise ValueError(f"agent {agent!r} has no training seeds in the selection run's random scenario (--model {agent}=FOLDER); "
                         f"it has: {', '.join(known) or 'none'}")  # fmt: skip
    if len(runs) < 2:
        raise ValueError(f"agent {agent!r} has one training seed in the selection run: there is nothing to choose from")
    scores = {int(run["training_seed"]): {"iae_mean": run["iae_mean"], "p_avg_mean": run["p_avg_mean"]} for run in runs}
    chosen = min(scores, key=lambda seed: (scores[seed]["iae_mean"], seed))
    folders = settings.get("models", {}).get(agent, [])
    return {"rule": RULE, "evaluation_seeds": f"{min(seeds)}..{max(seeds)}, random scenario ({len(seeds)} episodes)",
            "training_seeds": sorted(scores), "selected_seed": chosen, "scores": {str(s): scores[s] for s in sorted(scores)},
            "siblings": [str(folder) for folder in folders], "command": settings.get("command")}  # fmt: skip


def family_selection(document: dict[str, Any], agents: Sequence[str]) -> dict[str, Any]:
    """The :func:`selection` record of the family among ``agents`` whose chosen seed has the lowest mean IAE (a tie to
    the first named); with several, it holds each family's choice under ``families`` (agent: chosen seed, its mean IAE
    and P_avg) and the chosen family's name under ``agent``. ValueError as :func:`selection`'s, or for a family named twice."""
    if not agents or len(set(agents)) != len(agents):
        raise ValueError(f"name each family of seeds once, got {list(agents)}")
    records = {agent: selection(document, agent) for agent in agents}
    if len(records) == 1:
        return records[agents[0]]

    def chosen(agent: str) -> dict[str, Any]:
        record = records[agent]
        return {"selected_seed": record["selected_seed"], **record["scores"][str(record["selected_seed"])]}

    families = {agent: chosen(agent) for agent in agents}
    best = min(agents, key=lambda agent: (families[agent]["iae_mean"], agents.index(agent)))
    return {**records[best], "rule": f"{RULE}; of several families of seeds, the one whose chosen seed's is lowest (a tie to the "
                                     f"first named)", "agent": best, "families": families}  # fmt: skip


def seed_model(record: dict[str, Any]) -> Path:
    """The model directory of a :func:`selection` record's chosen seed among its siblings (the selection run's
    ``--model`` paths; each model's card names its seed)."""
    from wmr_bench.choices import model_directories
    from wmr_train.model_store import CARD

    seed = record["selected_seed"]
    paths = [model for folder in record["siblings"] for model in model_directories(Path(folder))]
    matching = [path for path in paths if (path / CARD).is_file() and json.loads((path / CARD).read_text()).get("seed") == seed]
    if len(matching) != 1:
        raise ValueError(f"{len(matching)} models of training seed {seed} under {', '.join(map(str, paths))}: expected one "
                         f"(run this where the selection run ran)")  # fmt: skip
    return matching[0]


def from_scratch(card: dict[str, Any]) -> str:
    """What a learner's card shows of its training from scratch, the ``from_scratch`` field of a shipped card;
    ValueError naming what the card shows otherwise: a start from a stored model (``init_from``: cloning, bc-ppo), a
    distillation, or an action map over a classical law (``residual``)."""
    kind = card.get("action_map", {}).get("kind")
    for key, shown in (("init_from", "started from a stored model"), ("distillation", "distilled from an expert")):
        if card.get(key):
            raise ValueError(f"the chosen model was {shown} (its card's {key}): the leaderboard ships learners from scratch only")
    if kind == "residual":
        raise ValueError("the chosen model acts through a residual over a classical law (its card's action_map): "
                         "the leaderboard ships learners from scratch only")  # fmt: skip
    snapshots = card.get("snapshots")
    ensemble = (f"; it acts by the mean action of its run's {len(snapshots['steps']) + 1} newest checkpoints (a snapshot ensemble, "
                f"wmr snapshot-ensemble)" if isinstance(snapshots, dict) else "")  # fmt: skip
    return (f"trained from random weights by {card.get('algorithm')} on {card.get('env_id')}'s reward: no expert data, "
            f"no classical base (its action map: {kind or 'the env action'}), no demonstrations{ensemble}")  # fmt: skip


def ship(selection_file: Path, agents: Sequence[str], out: Path) -> dict[str, Any]:
    """Copy the chosen training seed of ``agents`` (:func:`family_selection`) to ``out`` with its card's ``selection``
    record, which it returns. ``out`` must be absent or a model directory (:func:`wmr_train.model_store.is_model_directory`)."""
    from wmr_train.model_store import is_model_directory, read_model, rewrite_card

    if out.exists() and not is_model_directory(out):
        raise ValueError(f"OUT {out} exists and is not a model directory: shipping replaces only a model")
    document = json.loads(selection_file.read_text())
    record = family_selection(document, agents)
    chosen = read_model(seed_model(record))
    rewrite_card(chosen, into=out, from_scratch=from_scratch(chosen.card), selection=record)
    read_model(out)
    return record


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m wmr_bench.shipping", description=__doc__.splitlines()[0])
    p.add_argument("selection", type=Path, help="results.json of the wmr bench run over the selection episodes")
    p.add_argument("agents", nargs="+", metavar="AGENT", help="the --model name of the learner's seeds in that run; several: "
                   "families of one algorithm's seeds, the lowest chosen seed's family ships")  # fmt: skip
    p.add_argument("out", type=Path, help="the shipped model directory (absent, or a model directory it replaces)")
    args = p.parse_args(argv)
    try:
        record = ship(args.selection, args.agents, args.out)
    except (ValueError, OSError) as error:
        print(f"python -m wmr_bench.shipping: error: {error}", file=sys.stderr)
        return 2
    print(f"{record.get('agent', args.agents[0])}: training seed {record['selected_seed']} of {record['training_seeds']} -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
