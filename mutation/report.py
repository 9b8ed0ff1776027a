"""``make mutate``'s report: mutmut's verdicts on every mutant, per module, with the survivors explained.

Reads mutmut's result files (``mutants/**/*.py.meta``, written by ``mutmut run``) and writes
``mutation/report.md``: per module the mutants killed (a test failed), timed out (counted as killed:
the mutant made a test hang), survived (every test that ran the mutated function passed) and left
untested (no test of the selection ran the function); the score, detected / (all - equivalent); and
each survivor with its change and, where it is equivalent (no test could ever tell it from the
original), the reason from ``mutation/equivalent.toml``. An equivalent entry names the mutant and the
changed line it expects, so an entry that no longer describes its mutant (the code moved) is reported
as stale instead of excusing another mutant.

    .venv/bin/python -m mutation.report        # after mutmut run (make mutate runs both)
"""

from __future__ import annotations

import importlib.metadata
import json
import platform
import subprocess
import sys
import time
import tomllib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from wmr_files.atomic import write_text

ROOT = Path(__file__).resolve().parent.parent
MUTANTS = ROOT / "mutants"
EQUIVALENT = ROOT / "mutation" / "equivalent.toml"
REPORT = ROOT / "mutation" / "report.md"
STARTED = MUTANTS / "started"
"""Written by ``make mutate`` before the run: its start time (seconds since the epoch)."""

VERDICTS = {1: "killed", 3: "killed", 0: "survived", 5: "no tests", 33: "no tests", 36: "timeout", -24: "timeout", 24: "timeout",
            152: "timeout", 255: "timeout", None: "not checked"}  # fmt: skip
"""mutmut's exit codes (mutmut.stats.status_by_exit_code) as the verdicts counted here; any other is "suspicious"."""
DETECTED = ("killed", "timeout")


@dataclass(frozen=True)
class Mutant:
    name: str
    module: str
    verdict: str


def verdict(exit_code: int | None) -> str:
    return VERDICTS.get(exit_code, "suspicious")


def read_mutants(mutants: Path = MUTANTS) -> list[Mutant]:
    """Every mutant of the last run, from mutmut's per-file result files."""
    found = []
    for meta in sorted(mutants.rglob("*.py.meta")):
        module = str(meta.relative_to(mutants))[: -len(".py.meta")].replace("/", ".")
        for name, exit_code in json.loads(meta.read_text())["exit_code_by_key"].items():
            found.append(Mutant(name, module, verdict(exit_code)))
    return found


def read_equivalent(path: Path = EQUIVALENT) -> dict[str, dict[str, str]]:
    """mutant name -> {"change": the mutated line expected, "reason": why no test can detect it}."""
    if not path.exists():
        return {}
    return {entry["mutant"]: entry for entry in tomllib.loads(path.read_text())["equivalent"]}


def change_of(name: str) -> str:
    """The mutated line(s) of a mutant, from ``mutmut show`` (the diff's + lines, stripped)."""
    shown = subprocess.run([str(Path(sys.executable).parent / "mutmut"), "show", name], cwd=ROOT, capture_output=True, text=True)
    added = [line[1:].strip() for line in shown.stdout.splitlines() if line.startswith("+") and not line.startswith("+++")]
    return " / ".join(added) or "(no change shown)"


def score(mutants: list[Mutant], equivalent: set[str]) -> tuple[int, int, float]:
    """(detected, counted, detected / counted) with counted = the mutants checked but the equivalent survivors
    (a run stopped early leaves some "not checked": they count neither way, and the report says how many)."""
    counted = [m for m in mutants if m.verdict != "not checked" and not (m.verdict == "survived" and m.name in equivalent)]
    detected = sum(m.verdict in DETECTED for m in counted)
    return detected, len(counted), detected / len(counted) if counted else float("nan")


def valid_equivalents(equivalent: dict[str, dict[str, str]], changes: dict[str, str]) -> set[str]:
    """The equivalent entries that still hold: their mutant survives with the change they were written for."""
    return {name for name, entry in equivalent.items() if changes.get(name) == entry["change"]}


def render(mutants: list[Mutant], equivalent: dict[str, dict[str, str]], changes: dict[str, str], elapsed: float | None,
           tool: str = "mutmut") -> str:
    """The report's Markdown."""
    valid = valid_equivalents(equivalent, changes)
    lines = ["# Mutation testing report", "",
             f"{tool} results in mutants/ (`make mutate`, or runs resumed on it), "
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
             f"{platform.machine()}, Python {platform.python_version()}"
             + ("" if elapsed is None else f"; {elapsed / 60:.0f} min since the first run started") + ".",
             "Modules, test selection and settings: `[tool.mutmut]` in pyproject.toml.",
             "Score = (killed + timeout) / (mutants checked - equivalent ones); survivors not listed as equivalent count against it.",
             "", "| module | mutants | not checked | killed | timeout | survived | no tests | equivalent | score |",
             "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    modules = sorted({m.module for m in mutants})
    for module in [*modules, None]:
        chosen = [m for m in mutants if module is None or m.module == module]
        counts = Counter(m.verdict for m in chosen)
        detected, counted, ratio = score(chosen, valid)
        n_equivalent = sum(m.name in valid and m.verdict == "survived" for m in chosen)
        label = f"`{module}`" if module else "**all**"
        lines.append(f"| {label} | {len(chosen)} | {counts['not checked']} | {counts['killed']} | {counts['timeout']} | "
                     f"{counts['survived']} | "
                     f"{counts['no tests']} | {n_equivalent} | {100 * ratio:.1f} % |")  # fmt: skip
    other = Counter(m.verdict for m in mutants if m.verdict not in ("killed", "timeout", "survived", "no tests", "not checked"))
    if other:
        lines += ["", "Other verdicts: " + ", ".join(f"{n} {v}" for v, n in sorted(other.items()))]
    left = [m for m in mutants if m.verdict in ("survived", "no tests") and m.name not in valid]
    lines += ["", f"## Equivalent mutants ({len(valid)})", "", "No test could tell these from the original code:", ""]
    lines += [f"- `{name}`: `{changes[name]}`: {equivalent[name]['reason']}" for name in sorted(valid)]
    stale = sorted(set(equivalent) - valid)
    if stale:
        lines += ["", f"Stale entries of mutation/equivalent.toml (mutant gone, killed or changed): {len(stale)}", ""]
        lines += [f"- `{name}`" for name in stale]
    lines += ["", f"## Survivors left ({len(left)})", ""]
    lines += [f"- `{m.name}` ({m.verdict}): `{changes.get(m.name, '')}`" for m in left]
    return "\n".join(lines) + "\n"


def main() -> int:
    mutants = read_mutants()
    if not mutants:
        print("no mutmut results under mutants/: run `make mutate`", file=sys.stderr)
        return 1
    equivalent = read_equivalent()
    changes = {m.name: change_of(m.name) for m in mutants if m.verdict in ("survived", "no tests")}
    elapsed = time.time() - float(STARTED.read_text()) if STARTED.exists() else None
    write_text(REPORT, render(mutants, equivalent, changes, elapsed, f"mutmut {importlib.metadata.version('mutmut')}"))
    detected, counted, ratio = score(mutants, valid_equivalents(equivalent, changes))
    print(f"mutation score {100 * ratio:.1f} % ({detected} of {counted} detected); report: {REPORT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
