"""``wmr compare A/results.json B/results.json ...``: rank the agents of several result sets together.

Files merge when their protocols (:mod:`wmr_bench.protocol`) are equal: same env and fingerprint, scenarios
and conditions, seeds, horizon, metrics, divergence rule, interval definition and metrics version; a
mismatch is refused naming the field. The episode rows are pooled and ranked as ``wmr bench`` ranks a
run's (:func:`wmr_bench.ranking.rank`: means, 95% BCa intervals, ranks, Pareto front, the per-seed entries
and rliable statistics of learned agents), so the merged ranking is the ranking a joint run of every agent
would give, the measured compute time aside. An agent in several files must have the same episodes in each
(the shipped agents of two runs of the same protocol do: it is kept once); an agent whose episodes differ is
refused. So a lab ranks its agent against the shipped ones without rerunning them.

Exit status 0; 2 with one line for an unreadable file, a file without a protocol (schema 2 and older:
rerun it), a protocol mismatch, or an agent with different episodes in two files.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from wmr_bench.bench import DETERMINISTIC, SCHEMA
from wmr_bench.choices import UsageError
from wmr_bench.protocol import mismatch
from wmr_bench.ranking import rank, rank_per_seed
from wmr_bench.regret import add_regrets
from wmr_bench.results import read_results

MEASURED = ("compute_time_us",)
"""Row entries measured on the machine, not computed from the episode: not compared between files."""


def _episodes(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{key: value for key, value in row.items() if key not in MEASURED} for row in rows]


def merge(documents: Sequence[tuple[str, dict[str, Any]]]) -> dict[str, Any]:
    """One results document from (path, schema-3 document) pairs of equal protocol; UsageError naming the problem."""
    from wmr_bench.statistics import across_runs

    if len(documents) < 2:
        raise UsageError("wmr compare needs at least two results.json files")
    first_path, first = documents[0]
    for path, document in documents:
        if document.get("protocol") is None:
            command = document.get("settings", {}).get("command")
            raise UsageError(f"{path} has no protocol block (results schema {document.get('upgraded_from_schema', '?')}); "
                             f"rerun its command with this version to compare it: {command}")  # fmt: skip
        difference = mismatch(first["protocol"], document["protocol"])
        if difference:
            raise UsageError(f"{path} cannot be ranked with {first_path}: {difference}")
        if document.get("front") != first.get("front"):
            raise UsageError(f"{path} cannot be ranked with {first_path}: field 'front' differs (their regrets are against "
                             "different wmr front files)")  # fmt: skip
    rows: list[dict[str, Any]] = []
    owner: dict[str, str] = {}
    learned: list[str] = []
    tuned: list[str] = []
    for path, document in documents:
        by_agent: dict[str, list[dict[str, Any]]] = {}
        for row in document["episodes"]:
            by_agent.setdefault(row["agent"], []).append(row)
        for agent, agent_rows in by_agent.items():
            if agent in owner:
                kept = [row for row in rows if row["agent"] == agent]
                if _episodes(kept) != _episodes(agent_rows):
                    raise UsageError(f"agent {agent!r} is in {owner[agent]} and {path} with different episodes; rename one "
                                     f"(wmr bench --agent NAME=...) to rank both")  # fmt: skip
                continue
            owner[agent] = path
            rows += agent_rows
        learned += [name for name in document["settings"].get("learned") or () if name not in learned]
        tuned += [name for name in document["settings"].get("tuned") or () if name not in tuned]
    rows.sort(key=lambda row: first["protocol"]["conditions"].index(row["condition"]))  # condition order of a joint run
    protocol = first["protocol"]
    random_conditions = [c for c in protocol["conditions"] if c in protocol["scenarios"] and c not in DETERMINISTIC]
    ranking = rank(rows, protocol["intervals"]["confidence"])
    if first.get("front") is not None and "random" in ranking:  # the regret columns, as the joint run computes them
        add_regrets(ranking["random"], first["front"]["fronts"])
    return {
        "schema": SCHEMA,
        "env_id": protocol["env_id"],
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "merged_from": [{"path": path, "command": document["settings"].get("command"), "created": document.get("created"),
                         "agents": sorted({row["agent"] for row in document["episodes"]}), "sha256": document.get("_sha256")}
                        for path, document in documents],  # fmt: skip
        "protocol": protocol,
        "settings": {"agents": list(owner), "learned": learned, "tuned": tuned, "scenarios": protocol["scenarios"],
                     "seeds": protocol["seeds"], "command": "wmr compare " + " ".join(path for path, _ in documents)},  # fmt: skip
        "episodes": rows,
        "ranking": ranking,
        "per_seed": rank_per_seed(rows, learned, protocol["intervals"]["confidence"]),
        "statistics": {condition: across_runs(rows, condition, learned) for condition in random_conditions},
        "front": first.get("front"),
    }


def read(path: str) -> dict[str, Any]:
    try:
        document = read_results(path)
    except ValueError as error:
        raise UsageError(" ".join(str(error).split())) from None
    document["_sha256"] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return document


