"""Where a result came from: the machine, the package versions and the source commit."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path

PACKAGES = ("wmr-gym", "numpy", "gymnasium", "stable-baselines3", "torch", "matplotlib")


def versions() -> dict[str, str | None]:
    """Python and the installed version of each of :data:`PACKAGES` (None if not installed), read from
    package metadata so that nothing heavy (torch) is imported."""
    found: dict[str, str | None] = {"python": platform.python_version()}
    found.update((package, package_version(package)) for package in PACKAGES)
    found["git_commit"] = git_commit()
    return found


def package_version(package: str) -> str | None:
    """The installed version of the distribution ``package``, from its metadata; None if not installed."""
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def machine() -> dict[str, str | int | None]:
    """Operating system, processor and logical CPU count."""
    return {
        "platform": platform.platform(),
        "processor": _cpu_model() or platform.processor() or None,
        "cpu_count": os.cpu_count(),
        "python_executable": sys.executable,
    }


def _cpu_model() -> str | None:
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text(errors="replace").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return None


def git_commit(source: str | os.PathLike | None = None) -> str | None:
    """HEAD of the checkout holding ``source`` (default: this package's), with ``+dirty`` if its
    tracked files have local changes; None outside git."""
    source = Path(__file__).resolve().parent.parent if source is None else source
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=source, capture_output=True, text=True, timeout=5, check=True)
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=source, capture_output=True,
                                text=True, timeout=5, check=True)  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("+dirty" if status.stdout.strip() else "")
