"""Peak memory of ``wmr bench``: the default run (what ``make bench`` runs) and the streaming runs of one agent.

Each command runs in a fresh interpreter, alone; its peak is the largest resident set of that process or of any
process it started and waited for (``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss`` read in a process of its own
that runs only that command, as GNU ``time -v`` reports it): a forked worker counts when it is the largest, the sum
of the workers does not. The figures, the machine and the date go to ``docs/results/performance/memory.json``
(``--out``), the file the performance page cites.

    .venv/bin/python -m benchmarks.bench_memory
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from datetime import UTC, datetime
from pathlib import Path

from wmr_files import provenance
from wmr_files.atomic import write_text

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "results" / "performance" / "memory.json"
MEASURE = (
    "import json, resource, subprocess, sys, time; started = time.perf_counter(); "
    "done = subprocess.run(sys.argv[1:], capture_output=True, text=True); "
    "print(json.dumps({'status': done.returncode, 'wall_s': time.perf_counter() - started, "
    "'peak_kib': resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, 'stderr': done.stderr[-2000:]}))"
)
"""Runs the command given as arguments and prints its status, wall time and peak resident set [KiB] (Linux's unit)."""
WMR = "import sys; from wmr_cli.wmr import main; sys.exit(main(sys.argv[1:]))"
RUNS = {
    "default wmr bench": ["bench", "--no-progress"],
    **{f"wmr bench --agents fsmc, {n} episodes": ["bench", "--agents", "fsmc", "--scenarios", "random", "--episodes", str(n),
                                                   "--difficulties", "1", "--no-progress"] for n in (200, 800, 4000)},
}  # fmt: skip


def measure(arguments: list[str], scratch: Path) -> dict:
    out = Path(tempfile.mkdtemp(dir=scratch)) / "results"
    command = [sys.executable, "-c", WMR, *arguments, "--out", str(out)]
    done = subprocess.run([sys.executable, "-c", MEASURE, *command], capture_output=True, text=True, cwd=scratch,
                          env={**os.environ, "MPLBACKEND": "Agg"}, check=True)  # fmt: skip
    figures = json.loads(done.stdout)
    if figures["status"]:
        raise SystemExit(f"wmr {' '.join(arguments)} failed:\n{figures['stderr']}")
    return {"command": "wmr " + " ".join(arguments), "peak_rss_mb": round(figures["peak_kib"] / 1024, 1),
            "wall_s": round(figures["wall_s"], 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=OUT, help="the JSON to write (default: %(default)s)")
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as scratch:
        runs = []
        for name, arguments in RUNS.items():
            runs.append({"run": name, **measure(arguments, Path(scratch))})
            print(f"{name}: peak {runs[-1]['peak_rss_mb']} MB, {runs[-1]['wall_s']} s", flush=True)
    document = {"benchmark": "benchmarks.bench_memory", "runs": runs, "machine": provenance.machine(),
                "python": platform.python_version(), "versions": provenance.versions(),
                "load_average_before_after": [round(load_before, 1), round(os.getloadavg()[0], 1)],
                "created": datetime.now(UTC).isoformat(timespec="seconds")}  # fmt: skip
    write_text(args.out, json.dumps(document, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
