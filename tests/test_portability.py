"""The regression references hold on another CPU: every test marked ``regression`` (a comparison with a
stored reference) passes again with numpy's, torch's and MKL's SIMD dispatch held to the baseline and
torch on one thread, so a machine with AVX-512 checks what an AVX2 machine computes (tests/cross_cpu.py)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from cross_cpu import baseline_dispatch_environment, features_beyond_baseline

ROOT = Path(__file__).resolve().parents[1]
PROBE = ("import json, torch; from numpy._core import _multiarray_umath as u; "
         "print(json.dumps([[k for k in u.__cpu_dispatch__ if u.__cpu_features__[k]], torch.backends.cpu.get_cpu_capability()]))")
"""Prints the dispatch targets in use and torch's CPU capability."""


def test_the_baseline_dispatch_switches_every_wider_path_off():
    probe = subprocess.run([sys.executable, "-c", PROBE], env=baseline_dispatch_environment(), capture_output=True, text=True, check=True)
    assert json.loads(probe.stdout) == [[], "DEFAULT"]
    assert json.loads(subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True).stdout)[0] == \
        features_beyond_baseline()  # fmt: skip


def test_the_regression_references_hold_under_the_baseline_dispatch():
    selected = subprocess.run([sys.executable, "-m", "pytest", "-q", "-m", "regression", "--collect-only", "-p", "no:cacheprovider"],
                              cwd=ROOT, capture_output=True, text=True)  # fmt: skip
    count = sum(1 for line in selected.stdout.splitlines() if "::" in line)
    assert count >= 4, selected.stdout
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-m", "regression", "-p", "no:cacheprovider"], cwd=ROOT,
                         env=baseline_dispatch_environment(), capture_output=True, text=True, timeout=900)  # fmt: skip
    assert run.returncode == 0, run.stdout[-3000:]
    assert f"{count} passed" in run.stdout, run.stdout[-500:]
