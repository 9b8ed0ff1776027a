"""The docs' ```console transcripts of wmr commands are what the commands print today, so none goes stale.

A transcript is run when it can be: every line starting with ``$ wmr`` is a command, every file it names
exists in the checkout (``examples/...``) or was written by an earlier command of the block, and the block
elides nothing (no ``...`` line). The block's commands run in turn in an empty folder holding a copy of
``examples/``; each one's standard output is compared with the lines below it in the block, but for a
command followed at once by the next (its output not shown). Measured values are not compared: the
``µs/step`` column and a run's own seconds (``in 2.7 s``), which the pages show as ``…``. Numbers compare
to a relative 1e-3 (the machines' CPUs round differently in the last bits), everything else exactly, word
by word.
"""

import math
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from test_readme_snippets import PAGES, fenced_blocks, where

ROOT = Path(__file__).resolve().parents[1]
MEASURED_COLUMNS = ("µs/step",)
"""Table columns whose cells are measured times, not compared."""
RUN_SECONDS = re.compile(r" in [0-9.…]+ s$")
ROW = re.compile(r"^(?:[0-9]+|-)  ")
"""A table row: its rank (``-`` for an unranked agent), then the columns."""
NUMBER = re.compile(r"^[\[(]?(-?[0-9]+(?:\.[0-9]+)?(?:e[-+]?[0-9]+)?)[\]),;]*$")
NAMED_FILE = re.compile(r"(?:^|[=\s])([\w./-]+\.(?:py|zip|json))")
WMR = "import sys; from wmr_bench.cli import main; sys.exit(main(sys.argv[1:]))"
"""The ``wmr`` command, run by this interpreter."""
TIMEOUT_S = 300  # each command takes seconds; the margin is for a loaded 2-core machine


def commands_and_outputs(body: str) -> list[tuple[str, list[str]]]:
    """The block's (command, the lines printed below it) pairs."""
    pairs: list[tuple[str, list[str]]] = []
    for line in body.splitlines():
        if line.startswith("$ "):
            pairs.append((line[2:], []))
        elif pairs:
            pairs[-1][1].append(line)
    return pairs


def runnable(body: str) -> bool:
    pairs = commands_and_outputs(body)
    if not pairs or any(not command.startswith("wmr ") for command, _ in pairs):
        return False
    if any(line.strip() == "..." for _, output in pairs for line in output):
        return False
    words = [shlex.split(command) for command, _ in pairs]
    written = {word.rstrip("/") for each in words for flag, word in zip(each, each[1:], strict=False) if flag == "--out"}
    named = {name for command, _ in pairs for name in NAMED_FILE.findall(command)}
    return all((ROOT / name).exists() or name.split("/")[0] in written for name in named)


TRANSCRIPTS = [(where(page, line), body) for page in PAGES for line, language, body in fenced_blocks(page)
               if language == "console" and runnable(body)]  # fmt: skip


def without_measured_values(lines: list[str]) -> list[str]:
    """``lines`` with the measured cells blanked: the MEASURED_COLUMNS of each table and a run's seconds."""
    kept, spans = [], []
    for index, line in enumerate(lines):
        if index > 0 and re.fullmatch(r"[- ]+", line) and "-" in line and lines[index - 1].startswith("#"):
            header = lines[index - 1]
            spans = [(match.start(), match.end()) for match in re.finditer(r"-+", line)
                     if header[match.start():match.end()].strip() in MEASURED_COLUMNS]  # fmt: skip
        elif not ROW.match(line):
            spans = []  # the table has ended
        elif spans and not line.startswith("#"):
            for start, end in spans:
                line = line[:start] + " " * (end - start) + line[end:]
        kept.append(RUN_SECONDS.sub(" in … s", line))
    return kept


def same_words(expected: str, printed: str) -> bool:
    words, other = expected.split(), printed.split()
    if len(words) != len(other):
        return False
    for word, their in zip(words, other, strict=True):
        number, theirs = NUMBER.match(word), NUMBER.match(their)
        if number and theirs:
            close = math.isclose(float(number[1]), float(theirs[1]), rel_tol=1e-3)
            if not close or word.replace(number[1], "") != their.replace(theirs[1], ""):
                return False
        elif word != their:
            return False
    return True


def test_the_rule_blanks_the_measured_cells_and_compares_numbers_to_a_tolerance():
    table = ["#  agent  diverged  µs/step  Pareto", "-  -----  --------  -------  ------", "1  fsmc   0/100     3.7      *",
             "", "wrote 3 files to results/ in 6.4 s"]  # fmt: skip
    shown = ["#  agent  diverged  µs/step  Pareto", "-  -----  --------  -------  ------", "1  fsmc   0/100     …        *",
             "", "wrote 3 files to results/ in … s"]  # fmt: skip
    assert without_measured_values(table) == without_measured_values(shown)
    assert same_words("0.1697 [0.157, 0.1829]", "0.16971 [0.15701, 0.1829]")
    assert not same_words("0.1697 [0.157, 0.1829]", "0.1712 [0.157, 0.1829]")
    assert not same_words("0/100 diverged", "1/100 diverged")
    assert not same_words("fsmc 0.1697", "fsmc 0.1697 0.2")


def test_the_docs_have_transcripts_that_run():
    places = [place for place, _ in TRANSCRIPTS]
    assert sum(place.startswith("docs/your-agent.md") for place in places) >= 3, places


@pytest.mark.parametrize(("place", "body"), TRANSCRIPTS, ids=[place for place, _ in TRANSCRIPTS])
def test_a_console_transcript_is_what_its_commands_print(place, body, tmp_path):
    shutil.copytree(ROOT / "examples", tmp_path / "examples", ignore=shutil.ignore_patterns("__pycache__"))
    environment = {**os.environ, "MPLBACKEND": "Agg", "PYTHONDONTWRITEBYTECODE": "1"}
    pairs = commands_and_outputs(body)
    for index, (command, expected) in enumerate(pairs):
        arguments = [sys.executable, "-c", WMR, *shlex.split(command)[1:]]
        run = subprocess.run(arguments, cwd=tmp_path, capture_output=True, text=True, timeout=TIMEOUT_S, env=environment)
        assert run.returncode == 0, f"{place}: `{command}` failed:\n{run.stderr[-3000:]}"
        if not expected and index < len(pairs) - 1:
            continue  # its output is not shown
        printed = run.stdout.rstrip("\n").splitlines()
        shown, measured = "\n".join(without_measured_values(expected)), "\n".join(without_measured_values(printed))
        assert same_words(shown, measured), f"{place}: `{command}` now prints (paste it, measured values as …):\n{run.stdout}"
