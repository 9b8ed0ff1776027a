"""The default ``wmr bench`` of this checkout against another revision's (by default ``main``), side by side.

Each run is a fresh interpreter running ``wmr bench`` with the default settings (``--no-progress``, into a
temporary folder). The reference is the revision's tree from ``git archive``, its ``baselines/`` and ``train/``
laid out as the installed ``wmr_baselines`` and ``wmr_train``, first on ``sys.path``; both run on this venv's
libraries. Runs alternate (reference, candidate, reference, ...) so a burst of load on a shared machine hits
both; the script prints each run's wall time, the candidate's own figure-writing time (the line the run prints),
the medians, their ratio, and the machine with its load average before and after.

    .venv/bin/python -m benchmarks.bench_speed                # main against this checkout, 2 rounds
    .venv/bin/python -m benchmarks.bench_speed --reference 27ab3a4 --rounds 3
"""

from __future__ import annotations

import argparse
import io
import os
import platform
import re
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUN = ("import sys; sys.path.insert(0, {tree!r})\ntry: from wmr_cli.wmr import main\nexcept ImportError: from wmr_bench.cli import main\n"
       "main(['bench', '--no-progress', '--out', {out!r}])")  # wmr_bench.cli: the command's module before wmr_cli
PACKAGES = ("wmr_gym", "wmr_files", "wmr_bench", "wmr_cli", "baselines", "train")
"""The package folders (wmr_files and wmr_cli exist since the layout of 0.3; an older revision has the others)."""
INSTALLED = {"baselines/": "wmr_baselines/", "train/": "wmr_train/"}
"""Source folder -> the name it is installed and imported under (pyproject's package-dir)."""


def archive(revision: str, into: Path) -> Path:
    """``revision``'s packages under ``into``, laid out as installed; returns ``into``."""
    present = subprocess.run(["git", "-C", str(ROOT), "ls-tree", "--name-only", revision], capture_output=True, text=True,
                             check=True).stdout.split()  # fmt: skip
    packages = [folder for folder in PACKAGES if folder in present]
    data = subprocess.run(["git", "-C", str(ROOT), "archive", revision, *packages], capture_output=True, check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        for member in tar.getmembers():
            for folder, name in INSTALLED.items():
                if member.name.startswith(folder):
                    member.name = name + member.name[len(folder) :]
            tar.extract(member, into, filter="data")
    return into


def run(tree: Path | None, scratch: Path) -> tuple[float, str]:
    """(wall time [s], the run's last line) of one default ``wmr bench``; ``tree`` None: this checkout."""
    out = tempfile.mkdtemp(dir=scratch)
    os.rmdir(out)  # wmr bench creates its output folder
    command = [sys.executable, "-c", RUN.format(tree=str(tree or ROOT), out=out)]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, cwd=scratch, env={**os.environ, "MPLBACKEND": "Agg"})
    wall = time.perf_counter() - start
    if done.returncode:
        raise SystemExit(f"wmr bench failed ({tree or 'this checkout'}):\n{done.stderr[-2000:]}")
    return wall, done.stdout.strip().splitlines()[-1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--reference", default="main", help="the git revision to compare with (default: %(default)s)")
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", args.reference], capture_output=True, text=True,
                            check=True).stdout.strip()  # fmt: skip
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}; "
          f"reference {args.reference} ({commit}); load average before: {os.getloadavg()[0]:.1f}", flush=True)  # fmt: skip
    times: dict[str, list[float]] = {"reference": [], "candidate": []}
    with tempfile.TemporaryDirectory() as scratch:
        tree = archive(args.reference, Path(scratch) / "reference")
        for _ in range(args.rounds):
            for label, source in (("reference", tree), ("candidate", None)):
                wall, last = run(source, Path(scratch))
                times[label].append(wall)
                print(f"  {label}: {wall:.1f} s  ({last})", flush=True)
    reference, candidate = statistics.median(times["reference"]), statistics.median(times["candidate"])
    figures = re.search(r"figures: .*", last)
    share = f"; the candidate's last run printed '{figures.group(0)}'" if figures else ""
    print(f"default wmr bench: {args.reference} {reference:.1f} s, this checkout {candidate:.1f} s, "
          f"{reference / candidate:.2f}x faster{share}; load average after: {os.getloadavg()[0]:.1f}")  # fmt: skip


if __name__ == "__main__":
    main()
