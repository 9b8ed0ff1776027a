"""Files a user hands us, read as data and nothing else: strict JSON, and the files of a directory.

:func:`strict_json` is ``json.loads`` without its lenient corners: a key given twice, the non-JSON
constants ``NaN``, ``Infinity`` and ``-Infinity``, and nesting deeper than :data:`MAX_DEPTH` are
refused with a ValueError naming the file, where ``json`` would keep the last key, return a NaN, or
raise a RecursionError. :func:`plain_files` lists a directory's entries and refuses symlinks and
sub-folders, so nothing outside the directory is ever read through it. Model cards
(:mod:`wmr_train.model_store`), their statistics, tuned gains (:mod:`wmr_baselines.tuned`) and output
manifests (:mod:`wmr_files.output_manifest`) are read through here.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

MAX_DEPTH = 32
"""Deepest nesting of objects and arrays a data file may have (a model card needs 5)."""
MAX_BYTES = 16 << 20
"""Largest JSON data file read (16 MiB; a model card is ~5 kB)."""


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    keys = [key for key, _ in pairs]
    if len(set(keys)) != len(keys):
        repeated = next(key for key in keys if keys.count(key) > 1)
        raise ValueError(f"key {repeated!r} appears twice in one object")
    return dict(pairs)


class _Constant:
    """Where ``NaN`` or ``Infinity`` stood, in a second parse that finds its place for the message."""

    def __init__(self, name: str) -> None:
        self.name = name


def _refuse_constant(name: str) -> Any:
    raise _NotJSON(name)


class _NotJSON(ValueError):
    pass


def _constant_path(document: Any, prefix: str = "") -> tuple[str, str] | None:
    """(field path, constant) of the first NaN/Infinity of a document parsed with :class:`_Constant` placeholders."""
    if isinstance(document, _Constant):
        return prefix or "(top level)", document.name
    items = document.items() if isinstance(document, dict) else enumerate(document) if isinstance(document, list) else ()
    for key, value in items:
        found = _constant_path(value, f"{prefix}[{key}]" if isinstance(key, int) else f"{prefix}.{key}" if prefix else str(key))
        if found is not None:
            return found
    return None


def _depth(text: str) -> int:
    """The deepest nesting of ``[`` and ``{`` outside strings (a scan, no recursion)."""
    depth = deepest = 0
    in_string = escaped = False
    for character in text:
        if in_string:
            if escaped:
                escaped = False
            elif character == "\\":
                escaped = True
            elif character == '"':
                in_string = False
        elif character == '"':
            in_string = True
        elif character in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif character in "]}":
            depth -= 1
    return deepest


def strict_json(text: str, what: str, max_bytes: int = MAX_BYTES) -> Any:
    """``text`` parsed as JSON; ValueError starting with ``what`` for a repeated key, NaN or Infinity,
    nesting deeper than :data:`MAX_DEPTH`, text longer than ``max_bytes``, or text that is not JSON."""
    if len(text) > max_bytes:
        raise ValueError(f"{what} is larger than {max_bytes >> 20} MiB")
    if _depth(text) > MAX_DEPTH:
        raise ValueError(f"{what} is nested deeper than {MAX_DEPTH} levels")
    try:
        return json.loads(text, object_pairs_hook=_unique_keys, parse_constant=_refuse_constant)
    except json.JSONDecodeError as error:
        raise ValueError(f"{what} is not JSON ({error})") from None
    except _NotJSON as error:
        path, name = _constant_path(json.loads(text, object_pairs_hook=_unique_keys, parse_constant=_Constant)) or ("?", str(error))
        raise ValueError(f"{what}: field {path!r} is {name}, which is not a JSON number (nor a finite one)") from None
    except ValueError as error:
        raise ValueError(f"{what}: {error}") from None


def read_strict_json(path: str | Path, what: str, max_bytes: int = MAX_BYTES) -> Any:
    """The JSON file ``path`` (UTF-8, a regular file of at most ``max_bytes``), parsed by :func:`strict_json`; ValueError
    naming it otherwise (never more than ``max_bytes`` read)."""
    path = Path(path)
    if path.is_symlink():
        raise ValueError(f"{what} {path} is a symbolic link; refused (copy the file itself)")
    if path.exists() and not path.is_file():
        raise ValueError(f"{what} {path} is not a regular file (a folder, a pipe or a device); refused")
    if path.is_file() and path.stat().st_size > max_bytes:
        raise ValueError(f"{what} {path} is larger than {max_bytes >> 20} MiB; refused unread")
    try:
        with open(path, "rb") as file:
            data = file.read(max_bytes + 1)
        text = data.decode("utf-8")
    except FileNotFoundError:
        raise
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"{what} {path} is unreadable ({error})") from None
    return strict_json(text, f"{what} {path}", max_bytes)


def sha256(path: str | Path) -> str:
    """The SHA-256 of a file's bytes, hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for block in iter(lambda: file.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def plain_files(directory: Path, what: str) -> list[str]:
    """The names of ``directory``'s entries, sorted; ValueError naming the first symlink or sub-folder."""
    names = []
    for entry in sorted(directory.iterdir()):
        if entry.is_symlink():
            raise ValueError(f"{what} {directory}: {entry.name} is a symbolic link; refused (a link may point outside the folder)")
        if not entry.is_file():
            raise ValueError(f"{what} {directory}: {entry.name} is not a plain file; refused")
        names.append(entry.name)
    return names
