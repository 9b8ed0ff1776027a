"""Reading a ``wmr bench`` results.json: schema 4 (this code's), 3 (before the regret columns), 2 (before the protocol
block) and 1 (before per-seed statistics).

:func:`read_results` returns a schema-4 document. A schema-3 file gains ``front`` (null: no regret columns). A
schema-2 file is first upgraded to schema 3: its ``protocol`` is null (``wmr compare`` refuses to merge it: rerun it)
and ``settings.user_agents`` empty. A schema-1 file is first upgraded to schema 2: its episode rows gain
``training_seed`` (null: schema 1 recorded no training seed), ``per_seed`` is empty, and ``statistics`` is null with
``statistics_note`` saying why (a schema-1 file does not say which agents were learned, so the rliable statistics
cannot be recomputed from it). Any other schema is refused with
a ValueError naming it and the schemas this code reads.

A file a user hands over is data, parsed strictly (:func:`wmr_files.data_files.read_strict_json`: no NaN, no repeated
key, a regular file of at most :data:`MAX_BYTES`, nesting bounded) and checked against the schema before anything is
computed from it (:func:`check_document`): every episode row's agent and condition printable strings, its condition
one of the protocol's, its metrics finite numbers in [0, :data:`LARGEST_METRIC`]; a ValueError names the first field
that is not.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from wmr_bench.bench import SCHEMA
from wmr_gym.metrics import METRICS

READABLE = (1, 2, 3, SCHEMA)
MAX_BYTES = 256 << 20
"""Largest results.json read (256 MiB: a run of every stressor sweep writes about 20 MiB)."""
LARGEST_METRIC = 1e12
"""Bound on every per-episode metric: an IAE is at most 2 x max_position_error (<= 1e4 m) x the horizon's seconds, a
P_avg a few 1e4; beyond this a figure is not an episode's (and its mean could overflow to infinity)."""


def upgrade(document: dict[str, Any]) -> dict[str, Any]:
    """A schema-1, -2 or -3 document as schema 4 (see the module docstring); a schema-4 one unchanged."""
    schema = document.get("schema")
    if schema == SCHEMA:
        return document
    if schema == 3:  # schema 4 only adds: no front, no privileged agent, no solver
        return {"upgraded_from_schema": 3, **document, "schema": SCHEMA, "front": None}
    if schema == 2:
        settings = {**document.get("settings", {}), "user_agents": {}}
        return upgrade({"upgraded_from_schema": 2, **document, "schema": 3, "settings": settings, "protocol": None})
    if schema != 1:
        raise ValueError(f"results schema {schema!r} is not one this code reads (schemas {', '.join(map(str, READABLE))})")
    settings = {**document.get("settings", {}), "tuned": [], "learned": None}
    return upgrade({**document, "schema": 2, "upgraded_from_schema": 1, "settings": settings,
            "episodes": [{**row, "training_seed": None} for row in document.get("episodes", [])], "per_seed": {},
            "statistics": None, "statistics_note": "schema 1 records neither training seeds nor which agents were learned"})  # fmt: skip


def read_results(path: str | Path) -> dict[str, Any]:
    """A results.json as a schema-4 document; ValueError (one line) for an unreadable or malformed file or a schema this
    code does not read."""
    from wmr_files.data_files import read_strict_json

    path = Path(path)
    try:
        document = read_strict_json(path, "results file", MAX_BYTES)
    except FileNotFoundError:
        raise ValueError(f"results file {path} does not exist") from None
    if not isinstance(document, dict) or "schema" not in document:
        raise ValueError(f"results file {path} has no 'schema' field: not a wmr bench results.json")
    try:
        document = upgrade(document)
        check_document(document)
    except (ValueError, TypeError, AttributeError) as error:
        raise ValueError(f"results file {path}: {' '.join(str(error).split())}") from None
    return document


def _text(value: Any) -> bool:
    """A string that can be printed and encoded (no lone surrogate)."""
    if not isinstance(value, str):
        return False
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def check_document(document: dict[str, Any]) -> None:
    """ValueError naming the first field of a schema-4 ``document`` that is not what ``wmr bench`` writes (see the
    module docstring)."""
    settings, protocol, episodes = document.get("settings"), document.get("protocol"), document.get("episodes")
    if not isinstance(settings, dict):
        raise ValueError("'settings' must be an object")
    if protocol is not None and not (isinstance(protocol, dict) and isinstance(protocol.get("conditions"), list)
                                     and all(_text(c) for c in protocol["conditions"])):  # fmt: skip
        raise ValueError("'protocol' must be an object with a list of condition names")
    if not isinstance(episodes, list) or not episodes:
        raise ValueError("'episodes' must be a non-empty list of episode rows")
    conditions = None if protocol is None else set(protocol["conditions"])
    for index, row in enumerate(episodes):
        where = f"episodes[{index}]"
        if not isinstance(row, dict):
            raise ValueError(f"{where} must be an object")
        for key in ("agent", "condition"):
            if not _text(row.get(key)) or not row[key]:
                raise ValueError(f"{where}.{key} must be a non-empty string, got {str(row.get(key))[:40]!r}")
        if conditions is not None and row["condition"] not in conditions:
            raise ValueError(f"{where}.condition {row['condition'][:40]!r} is not one of the protocol's conditions")
        seed = row.get("seed")
        if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool)):
            raise ValueError(f"{where}.seed must be an integer or null")
        for metric in METRICS:
            value = row.get(metric)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= LARGEST_METRIC:
                raise ValueError(f"{where}.{metric} must be a number in [0, {LARGEST_METRIC:g}], got {str(value)[:40]!r}")
        if not isinstance(row.get("diverged"), bool) or not isinstance(row.get("steps"), int) or isinstance(row["steps"], bool):
            raise ValueError(f"{where}: 'diverged' must be true or false and 'steps' an integer")
