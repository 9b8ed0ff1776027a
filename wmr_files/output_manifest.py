"""What a command may write over: only what it can prove it wrote, one writer at a time.

Every output folder a ``wmr`` command writes holds a manifest, ``.wmr-manifest.json``::

    {"format": "wmr-output/1", "kind": "result-set" | "run", "command": "...", "files": {"results.json": "<sha256>", ...}}

- A **result set** (``wmr bench``, ``wmr paper``) is written whole into a new folder, then put in place of the
  output folder (:func:`wmr_files.atomic.replace_directory_atomically`); its manifest lists every file with its
  SHA-256. The folder may be replaced only if it is absent, empty, or holds exactly a previous set: the files
  its manifest lists, unchanged, and nothing else (:func:`check_replaceable`). A folder of the user's files,
  a set with a file added or edited, is refused naming that file.
- A **run folder** (``wmr train``, ``wmr tune``, ``wmr pareto``) grows while the run goes on (logs,
  checkpoints, studies), so its manifest only marks the folder as a run's (:func:`claim_run_folder`): the
  command writes into a folder that is absent, empty, or marked so; a folder of other files is refused.

:func:`exclusive` holds an advisory lock (``fcntl.flock``) on ``.<name>.lock`` beside the folder for the whole
run: a second command on the same folder is refused at once instead of racing the first.

No command writes inside the installed packages (:func:`check_outside_packages`): their files are the shipped data
(tuned gains, models, fronts) every later run reads, and a wheel's are not the user's to change.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator
from pathlib import Path

from wmr_files.data_files import read_strict_json, sha256

MANIFEST = ".wmr-manifest.json"
FORMAT = "wmr-output/1"
RESULT_SET, RUN = "result-set", "run"
PACKAGES = ("wmr_gym", "wmr_files", "wmr_baselines", "wmr_train", "wmr_bench", "wmr_cli")
"""The distribution's packages (pyproject's ``[tool.setuptools] packages``), whose folders no command writes into."""


class OutputFolderError(ValueError):
    """An output folder the command must not write to (the user's files, another run's, locked, a file)."""


def package_holding(path: Path) -> str | None:
    """The package of :data:`PACKAGES` whose folder holds ``path`` (symbolic links resolved), None for none."""
    import importlib.util

    resolved = Path(path).resolve()
    for name in PACKAGES:
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.origin is not None and resolved.is_relative_to(Path(spec.origin).resolve().parent):
            return name
    return None


NAME_ROOM = 32
"""Bytes a writer adds to an output's name for its temporaries and lock (``.<name>.<pid>.<8 characters>.tmp``)."""


def check_outside_packages(path: Path, option: str = "--out") -> Path:
    """``path`` unless it lies inside an installed package's folder (:func:`package_holding`) or a part of it is too long
    for the file system once a temporary's name is made from it (:data:`NAME_ROOM`); OutputFolderError then."""
    limit = os.pathconf(Path(path).parent if Path(path).parent.exists() else ".", "PC_NAME_MAX") if hasattr(os, "pathconf") else 255
    for part in Path(path).parts:
        if len(os.fsencode(part)) > limit - NAME_ROOM:
            raise OutputFolderError(f"{option} {path}: a name of {len(os.fsencode(part))} bytes; this file system takes {limit}, "
                                    f"and the output's temporaries need {NAME_ROOM} more: choose a shorter one")  # fmt: skip
    package = package_holding(path)
    if package is not None:
        raise OutputFolderError(f"{option} {path} is inside the installed package {package}, whose files are shipped data; "
                                "write elsewhere (e.g. under the working folder)")  # fmt: skip
    return Path(path)


def _entries(folder: Path) -> list[Path]:
    """Every file, folder and link under ``folder`` (links not followed), sorted."""
    found = []
    for root, directories, files in os.walk(folder):
        for name in (*directories, *files):
            found.append(Path(root) / name)
    return sorted(found)


def write_manifest(folder: Path, kind: str, command: str) -> Path:
    """Write ``folder``'s manifest: every file under it (a result set) or none (a run folder), with SHA-256."""
    files = {}
    if kind == RESULT_SET:
        for entry in _entries(folder):
            if entry.is_file() and not entry.is_symlink() and entry.name != MANIFEST:
                files[entry.relative_to(folder).as_posix()] = sha256(entry)
    document = {"format": FORMAT, "kind": kind, "command": command, "files": files}
    path = folder / MANIFEST
    path.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
    return path


def _manifest(folder: Path, option: str) -> dict | None:
    path = folder / MANIFEST
    if not path.is_file() or path.is_symlink():
        return None
    try:
        document = read_strict_json(path, "output manifest")
    except ValueError as error:
        raise OutputFolderError(f"{option} {folder}: {error}") from None
    if not (isinstance(document, dict) and document.get("format") == FORMAT and document.get("kind") in (RESULT_SET, RUN)
            and isinstance(document.get("files"), dict)):  # fmt: skip
        raise OutputFolderError(f"{option} {folder}: {path.name} is not a wmr output manifest; refused")
    return document


def _first_foreign(names: list[str]) -> str:
    return repr(names[0]) if len(names) == 1 else f"{names[0]!r} (and {len(names) - 1} more)"


def check_replaceable(folder: Path, option: str = "--out") -> Path:
    """``folder`` if a new result set may replace it whole: absent, empty, or exactly a previous result set
    (its manifest's files, unchanged, and nothing else); OutputFolderError naming the first other file."""
    folder = check_outside_packages(folder, option)
    if folder.is_symlink():
        raise OutputFolderError(f"{option} {folder} is a symbolic link; give the folder itself")
    if not folder.exists():
        return folder
    if not folder.is_dir():
        raise OutputFolderError(f"{option} {folder} is a file, not a folder")
    entries = _entries(folder)
    if not entries:
        return folder
    document = _manifest(folder, option)
    if document is not None and document["kind"] == RUN:
        raise OutputFolderError(f"{option} {folder} is the run folder of `{str(document.get('command'))[:80]}`, not a result set; "
                                "choose an empty or new folder")  # fmt: skip
    if document is None:
        names = [entry.relative_to(folder).as_posix() for entry in entries]
        raise OutputFolderError(f"{option} {folder} holds {_first_foreign(names)}, which no result set of wmr wrote "
                                f"(no {MANIFEST} lists it); the set replaces the folder whole, so choose an empty or new "
                                "folder")  # fmt: skip
    listed = document["files"]
    for entry in entries:
        name = entry.relative_to(folder).as_posix()
        if entry.is_dir() and not entry.is_symlink():
            if not any(other.startswith(name + "/") for other in listed):
                raise OutputFolderError(f"{option} {folder} holds the folder {name!r}, which its result set did not write; refused")
            continue
        if name == MANIFEST:
            continue
        if name not in listed or entry.is_symlink():
            raise OutputFolderError(f"{option} {folder} holds {name!r}, which its result set's {MANIFEST} does not list; the set "
                                    "replaces the folder whole, so move the file or choose another folder")  # fmt: skip
        if sha256(entry) != listed[name]:
            raise OutputFolderError(f"{option} {folder}: {name!r} was changed since its result set was written (its SHA-256 "
                                    f"differs from {MANIFEST}); the set replaces the folder whole, so move the file or choose "
                                    "another folder")  # fmt: skip
    return folder


def claim_run_folder(folder: Path, command: str, option: str = "--out") -> Path:
    """``folder``, created if absent and marked as a run's, if it is absent, empty or already a run's;
    OutputFolderError naming the first other file otherwise."""
    folder = check_outside_packages(folder, option)
    if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
        raise OutputFolderError(f"{option} {folder} is a {'symbolic link' if folder.is_symlink() else 'file'}, not a folder")
    if folder.is_dir():
        document = _manifest(folder, option)
        if document is not None and document["kind"] == RUN:
            return folder
        entries = _entries(folder)
        if entries:
            names = [entry.relative_to(folder).as_posix() for entry in entries]
            raise OutputFolderError(f"{option} {folder} holds {_first_foreign(names)} and is not a wmr run folder (no "
                                    f"{MANIFEST}); choose an empty or new folder")  # fmt: skip
    folder.mkdir(parents=True, exist_ok=True)
    write_manifest(folder, RUN, command)
    return folder


_HELD: set[int] = set()
"""The lock descriptors :func:`exclusive` holds in this process."""


def _close_held_locks() -> None:
    """In a child just forked: close its copies of the parent's lock descriptors. The lock stays the parent's (an
    ``flock`` lasts while any descriptor of it is open, so a worker outliving a killed parent would hold it), and
    closing a copy does not release it."""
    for descriptor in _HELD:
        with contextlib.suppress(OSError):
            os.close(descriptor)
    _HELD.clear()


if hasattr(os, "register_at_fork"):  # POSIX
    os.register_at_fork(after_in_child=_close_held_locks)


@contextlib.contextmanager
def exclusive(folder: Path, option: str = "--out") -> Iterator[None]:
    """Hold the lock of ``folder`` (``.<name>.lock`` beside it, removed on release) while the block runs;
    OutputFolderError at once if another process holds it. A process forked inside the block (a worker) does not
    hold it (:func:`_close_held_locks`). Where ``fcntl`` does not exist (Windows) the block runs unlocked."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    folder = check_outside_packages(folder, option)
    lock = folder.parent / f".{folder.name}.lock"
    while True:
        try:
            folder.parent.mkdir(parents=True, exist_ok=True)
            descriptor = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as error:
            raise OutputFolderError(f"{option} {folder}: cannot create its lock file {lock} ({error.strerror})") from None
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(descriptor)
            raise OutputFolderError(f"{option} {folder} is being written by another wmr command right now (lock {lock}); "
                                    "wait for it or choose another folder") from None  # fmt: skip
        try:
            if os.fstat(descriptor).st_ino == os.stat(lock).st_ino:
                break  # the file locked is the one at the path (a releasing holder may have removed it meanwhile)
        except FileNotFoundError:
            pass
        os.close(descriptor)
    _HELD.add(descriptor)
    try:
        yield
    finally:
        _HELD.discard(descriptor)
        lock.unlink(missing_ok=True)
        os.close(descriptor)
