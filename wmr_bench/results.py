"""Reading a ``wmr bench`` results.json: schema 4 (this code's), 3 (before the regret columns), 2 (before the protocol
block) and 1 (before per-seed statistics).

:func:`read_results` returns a schema-4 document. A schema-3 file gains ``front`` (null: no regret columns). A
schema-2 file is first upgraded to schema 3: its ``protocol`` is null (``wmr compare`` refuses to merge it: rerun it)
and ``settings.user_agents`` empty. A schema-1 file is first upgraded to schema 2: its episode rows gain
``training_seed`` (null: schema 1 recorded no training seed), ``per_seed`` is empty, and ``statistics`` is null with
``statistics_note`` saying why (a schema-1 file does not say which agents were learned, so the rliable statistics
cannot be recomputed from it). Any other schema is refused with
a ValueError naming it and the schemas this code reads.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from wmr_bench.bench import SCHEMA

READABLE = (1, 2, 3, SCHEMA)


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
    """A results.json as a schema-3 document; ValueError for an unreadable file or a schema this code does not read."""
    path = Path(path)
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"results file {path} is unreadable ({error})") from None
    if not isinstance(document, dict) or "schema" not in document:
        raise ValueError(f"results file {path} has no 'schema' field: not a wmr bench results.json")
    try:
        return upgrade(document)
    except ValueError as error:
        raise ValueError(f"results file {path}: {error}") from None
