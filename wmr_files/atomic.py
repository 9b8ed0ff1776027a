"""Files written whole or not at all: a temporary file in the target's folder, then os.replace.

An interrupted run (Ctrl-C, a crash, a full disk) leaves the previous file intact and no
half-written file behind; os.replace is atomic on POSIX and Windows within one filesystem. The
benchmark's results and the training's models and cards are all written through here.
"""

from __future__ import annotations

import ctypes
import errno
import os
import re
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any


def replace_atomically(path: str | os.PathLike, write: Callable[[Path], None]) -> Path:
    """Call ``write(temporary_path)`` for a temporary file next to ``path`` (its name ends in
    ``.tmp``), flush it to disk, then move it onto ``path``.

    If ``write`` raises (or the process is interrupted), the temporary file is removed and ``path``
    keeps its previous content. Returns ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    descriptor, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(descriptor)
    temporary = Path(name)
    try:
        os.chmod(temporary, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual permissions
        write(temporary)
        with open(temporary, "rb") as file:
            os.fsync(file.fileno())
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return path


def atomic_write(path: str | os.PathLike, write: Callable[[IO[Any]], None], *, binary: bool = False) -> Path:
    """Call ``write(file)`` on an open temporary file next to ``path``, then move it onto ``path``
    (:func:`replace_atomically`). Returns ``path``."""

    def to_file(temporary: Path) -> None:
        with open(temporary, "wb" if binary else "w", **({} if binary else {"encoding": "utf-8", "newline": ""})) as file:
            write(file)

    return replace_atomically(path, to_file)


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write(path, lambda file: file.write(text))


FIGURE_FORMATS = ("png", "pdf")
"""What :func:`save_figure` writes: the raster for screens and Markdown, and the vector file for papers (PDF, which
LaTeX includes as it is; SVG was left out: it would cost another 0.6 times the PNG's time per figure)."""
_REPRODUCIBLE = {"pdf": {"metadata": {"CreationDate": None}}}
"""No creation date in the PDF, so the same figure gives the same bytes."""


def save_figure(figure: Any, path: str | os.PathLike, **savefig_kwargs: Any) -> Path:
    """Save a matplotlib figure atomically as PNG to ``path`` and in the other :data:`FIGURE_FORMATS` beside it
    (the same name, suffix ``.pdf``; any suffix of ``path`` is replaced); returns the PNG's path. The figure's layout
    engine runs for the PNG only: its positions are kept for the others (a third less time per PDF), so the
    figure leaves without a layout engine."""
    path = Path(path)
    for kind in FIGURE_FORMATS:
        options = {**savefig_kwargs, **_REPRODUCIBLE.get(kind, {})}

        def write(file: IO[Any], kind: str = kind, options: dict[str, Any] = options) -> None:
            figure.savefig(file, format=kind, **options)

        atomic_write(path.with_suffix(f".{kind}"), write, binary=True)
        figure.set_layout_engine("none")
    return path.with_suffix(".png")


def replace_directory_atomically(path: str | os.PathLike, write: Callable[[Path], None],
                                 check: Callable[[], None] | None = None) -> Path:  # fmt: skip
    """Call ``write(temporary_directory)`` for an empty directory next to ``path``, flush its files
    to disk, then put it in place of ``path`` whole.

    On Linux the two directories are swapped by one ``renameat2(RENAME_EXCHANGE)``, so at every
    instant ``path`` holds either its previous content or the new one, complete; elsewhere (or on a
    filesystem without the exchange) the previous directory is renamed aside and the new one into
    place, and a process killed between those two renames leaves the previous content whole in the
    ``.<name>.<pid>.*.old`` sibling. If ``write`` raises or the process is interrupted before the
    swap, ``path`` is as it was and the temporary directory is removed. Temporaries are named after
    the writing process; a killed writer's (SIGKILL leaves them behind) are removed by the next
    call for the same ``path`` (:func:`remove_stale_temporaries`). ``check``, when given, is called
    after ``write`` and just before the swap (an output folder's contents checked again after a long
    write: what it raises leaves ``path`` as it was). Returns ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path)
    tag = temporary_prefix(path)
    temporary = Path(tempfile.mkdtemp(prefix=tag, suffix=".tmp", dir=path.parent))
    previous = None
    try:
        os.chmod(temporary, 0o777 & ~_umask())
        write(temporary)
        for file in temporary.rglob("*"):
            if file.is_file():
                with open(file, "rb") as handle:
                    os.fsync(handle.fileno())
        if check is not None:
            check()
        if path.exists() and _exchange(temporary, path):
            previous = temporary  # holds the previous content now
        else:
            if path.exists():
                previous = Path(tempfile.mkdtemp(prefix=tag, suffix=".old", dir=path.parent))
                os.replace(path, previous / path.name)
            os.replace(temporary, path)
        _fsync_directory(path.parent)
    except BaseException:
        if previous is not temporary:
            shutil.rmtree(temporary, ignore_errors=True)
        raise
    if previous is not None:
        shutil.rmtree(previous, ignore_errors=True)
    return path


def temporary_prefix(path: Path) -> str:
    """The start of this process's temporaries for ``path`` (``.<name>.<pid>.``; :data:`TEMPORARY_NAME`)."""
    return f".{path.name}.{os.getpid()}."


TEMPORARY_NAME = r"\.{name}\.(\d+)\.[a-z0-9_]{{8}}\.(tmp|old)"
"""The exact shape of :func:`replace_directory_atomically`'s temporaries: the process id, then ``tempfile.mkdtemp``'s
eight random characters. A user's ``.results.99999.backup.old`` beside the output does not have it."""


def remove_stale_temporaries(path: str | os.PathLike) -> list[Path]:
    """Remove the temporaries that writers of ``path`` killed before they finished left beside it
    (folders named ``.<name>.<pid>.<8 random characters>.tmp`` or ``.old``, :data:`TEMPORARY_NAME`, of processes no
    longer running; never a file or a link); returns them."""
    path = Path(path)
    pattern = re.compile(TEMPORARY_NAME.format(name=re.escape(path.name)))
    removed = []
    for entry in path.parent.iterdir() if path.parent.is_dir() else ():
        match = pattern.fullmatch(entry.name)
        if match and entry.is_dir() and not entry.is_symlink() and not _running(int(match.group(1))):
            shutil.rmtree(entry, ignore_errors=True)
            removed.append(entry)
    return removed


def _running(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one atomic step (Linux renameat2 RENAME_EXCHANGE); False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    renameat2 = getattr(ctypes.CDLL(None, use_errno=True), "renameat2", None)
    if renameat2 is None:
        return False
    at_cwd, rename_exchange = -100, 2
    if renameat2(at_cwd, os.fsencode(a), at_cwd, os.fsencode(b), rename_exchange) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(code, os.strerror(code), str(b))


def _fsync_directory(directory: Path) -> None:
    """Flush a directory's entries (the renames) to disk where the platform allows it."""
    try:
        descriptor = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(descriptor)
    except OSError:
        pass
    finally:
        os.close(descriptor)


def _umask() -> int:
    current = os.umask(0)
    os.umask(current)
    return current
