"""The wheel works outside the repository, as a user installs it: built by ``python -m build`` from a copy of this
checkout's files, installed into a fresh venv in a temporary folder, its commands run from another folder
(``wmr bench`` with the MPC, ``wmr paper``, ``wmr distill --help``, ``wmr front`` and a bench reading that front),
and no file under the installed packages changes.

The venv holds only the wheel (``pip install --no-deps``); the dependencies are this interpreter's, made visible by
a ``.pth`` line naming its site-packages, whose own ``.pth`` files (the editable install's finder among them) are not
run: ``import wmr_gym`` there can only find the wheel's copy, which the test checks first."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from wmr_files.output_manifest import PACKAGES

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT_S = 900


def checkout_copy(into: Path) -> Path:
    """The files git tracks, and the untracked ones it does not ignore, copied to ``into`` (no stale build folder)."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT, capture_output=True,
                            check=True).stdout.decode().split("\0")  # fmt: skip
    for name in filter(None, listed):
        source = ROOT / name
        if source.is_file():
            (into / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, into / name)
    return into


def installed_files(site: Path) -> dict[str, str]:
    """Every file under the installed packages' folders -> its SHA-256."""
    return {str(path.relative_to(site)): hashlib.sha256(path.read_bytes()).hexdigest()
            for package in PACKAGES for path in sorted((site / package).rglob("*")) if path.is_file()}  # fmt: skip


@pytest.fixture(scope="module")
def wheel_venv(tmp_path_factory):
    """(the venv's python, its site-packages) with the wheel of this checkout installed."""
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs a git checkout to copy")
    scratch = tmp_path_factory.mktemp("wheel")
    source = checkout_copy(scratch / "source")
    subprocess.run([sys.executable, "-m", "build", "--wheel", "--outdir", str(scratch / "dist"), str(source)], check=True,
                   capture_output=True, timeout=TIMEOUT_S)  # fmt: skip
    wheel = next((scratch / "dist").glob("wmr_gym-*.whl"))
    venv = scratch / "venv"
    subprocess.run([getattr(sys, "_base_executable", sys.executable), "-m", "venv", str(venv)], check=True, timeout=TIMEOUT_S)
    python = venv / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], check=True,
                               capture_output=True, text=True).stdout.strip())  # fmt: skip
    (site / "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([str(python), "-m", "pip", "install", "--quiet", "--no-deps", "--no-index", str(wheel)], check=True,
                   capture_output=True, timeout=TIMEOUT_S)  # fmt: skip
    return python, site


def run(python: Path, arguments: list[str], cwd: Path) -> subprocess.CompletedProcess:
    environment = {key: value for key, value in os.environ.items() if key not in ("PYTHONPATH", "VIRTUAL_ENV")}
    environment["MPLBACKEND"] = "Agg"
    return subprocess.run([str(python.parent / "wmr"), *arguments], cwd=cwd, capture_output=True, text=True, timeout=TIMEOUT_S,
                          env=environment)  # fmt: skip


def test_the_wheels_commands_run_outside_the_repository_and_change_nothing_they_installed(wheel_venv, tmp_path):
    python, site = wheel_venv
    found = subprocess.run([str(python), "-c", "import wmr_gym, wmr_bench; print(wmr_gym.__file__, wmr_bench.__file__)"],
                           cwd=tmp_path, capture_output=True, text=True, check=True).stdout.split()  # fmt: skip
    assert all(Path(path).is_relative_to(site) for path in found), found
    before = installed_files(site)
    assert "wmr_bench/front.json" in before and "wmr_train/distill.yml" in before and "wmr_train/models/ppo/card.json" in before
    work = tmp_path / "work"
    work.mkdir()
    small = ["--scenarios", "random", "--episodes", "2", "--difficulties", "1", "--no-progress", "--no-plots"]
    bench = run(python, ["bench", "--agents", "fsmc,ppo,mpc", *small], work)
    assert bench.returncode == 0, bench.stderr[-3000:]
    results = json.loads((work / "results" / "results.json").read_text())
    assert results["settings"]["solvers"]["mpc"].startswith("compiled C") and results["front"]["file"].endswith("wmr_bench/front.json")
    assert run(python, ["paper", "--no-plots"], work).returncode == 0
    helped = run(python, ["distill", "--help"], work)
    recipe = site / "wmr_train" / "distill.yml"
    assert helped.returncode == 0 and f"(default:{recipe})" in "".join(helped.stdout.split())  # argparse wraps the path
    front = run(python, ["front", "--episodes", "1", "--lambdas", "1e-5,1e-3", "--fronts", "oracle", "--serial"], work)
    assert front.returncode == 0, front.stderr[-3000:]
    assert (work / "runs" / "front" / "front.json").is_file()
    refused = [run(python, ["front", "--episodes", "1", "--lambdas", "1e-5,1e-3", "--serial", *extra], work)
               for extra in (["--replace-shipped"], ["--out", str(site / "wmr_bench" / "front.json")])]  # fmt: skip
    assert [r.returncode for r in refused] == [2, 2] and all(len(r.stderr.strip().splitlines()) == 1 for r in refused)
    again = run(python, ["bench", "--agents", "fsmc", "--front", "runs/front/front.json", *small, "--out", "with-front"], work)
    assert again.returncode == 0, again.stderr[-3000:]
    assert installed_files(site) == before
