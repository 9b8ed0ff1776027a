"""The docs' ```console transcripts of wmr commands are what the commands print today, so none goes stale.

A transcript is run when it can be: every line starting with ``$ wmr`` is a command, every file it names
exists in the checkout (``examples/...``) or was written by an earlier command of the block, and the block
elides nothing (no ``...`` line). The block's commands run in turn in an empty folder holding a copy of
``examples/``; each one's standard output is compared with the lines below it in the block, but for a
command followed at once by the next (its output not shown). Measured values are not compared: the
``µs/step`` column and a run's own seconds (``in 2.7 s``), which the pages show as ``…``. Numbers compare
to a relative 1e-3 (the machines' CPUs round differently in the last bits), everything else exactly, word
by word, but for an output that follows a discrete branch, which is compared by what it means
(:data:`BY_MEANING`): ``wmr tune``'s best trial.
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
WMR = "import sys; from wmr_cli.wmr import main; sys.exit(main(sys.argv[1:]))"
"""The ``wmr`` command, run by this interpreter."""
TUNED = re.compile(r"best (?P<best>\S+) \(tuning IAE (?P<iae>\S+), P_avg (?P<p_avg>\S+)\) vs defaults (?P<defaults>[^;\s]+);")
BY_MEANING = {TUNED: lambda found: float(found["best"]) <= float(found["defaults"])}
"""Outputs compared by what they mean, each pattern -> what its match must satisfy; its named figures are then left out
of the word-by-word comparison (but ``defaults``). ``wmr tune``'s best trial follows the sampler's path, and the path
follows the objective's values: a law saturating at the wheel limits (the example PD at high gains) amplifies the
last bits of round-off, so the same gains score IAEs up to a third apart on two CPUs, a later trial is sampled
elsewhere, and the best is another trial (tests/test_console_transcripts.py's baseline-dispatch test). What it means:
a trial no worse than the defaults, of the same run (its trial count, steps and file word by word)."""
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


def by_meaning(lines: list[str]) -> tuple[list[str], list[str]]:
    """(``lines`` with the figures of a :data:`BY_MEANING` match shown as …, the matches whose meaning fails)."""
    kept, failed = [], []
    for line in lines:
        for pattern, holds in BY_MEANING.items():
            found = pattern.search(line)
            if found:
                if not holds(found):
                    failed.append(line)
                for name in sorted((n for n in pattern.groupindex if n != "defaults"), key=found.start, reverse=True):
                    line = line[: found.start(name)] + "…" + line[found.end(name) :]
        kept.append(line)
    return kept, failed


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
    tuned = "pd-tuned: best {} (tuning IAE {}, P_avg {}) vs defaults 0.6128; 30 trials, 120000 env steps -> runs/tune/pd/pd-tuned.json"
    shown, printed = by_meaning([tuned.format(0.10633, 0.1063, 5119)]), by_meaning([tuned.format(0.089134, 0.08913, 551.7)])
    assert shown == printed and not shown[1]
    assert by_meaning([tuned.format(0.7, 0.7, 20)])[1]  # a best above the defaults means nothing
    assert by_meaning([tuned.format(0.1, 0.1, 20).replace("30 trials", "31 trials")])[0] != shown[0]


def test_the_tuning_transcript_holds_where_round_off_turns_the_samplers_path(tmp_path):
    """The tuning transcript run under this CPU's dispatch and under the baseline one (numpy, torch and MKL held to
    it, :mod:`cross_cpu`): where the two runs print different best trials (a branch of the sampler's path, as
    between an AVX-512 and an AVX2 machine), the rule still accepts both as the page's transcript."""
    from cross_cpu import baseline_dispatch_environment

    place, body = next((place, body) for place, body in TRANSCRIPTS if "$ wmr tune" in body)
    command, expected = commands_and_outputs(body)[0]
    printed = []
    for environment in (os.environ, baseline_dispatch_environment()):
        folder = tmp_path / str(len(printed))
        shutil.copytree(ROOT / "examples", folder / "examples", ignore=shutil.ignore_patterns("__pycache__"))
        run = subprocess.run([sys.executable, "-c", WMR, *shlex.split(command)[1:]], cwd=folder, capture_output=True, text=True,
                             timeout=TIMEOUT_S, env={**environment, "PYTHONDONTWRITEBYTECODE": "1"})  # fmt: skip
        assert run.returncode == 0, run.stderr[-2000:]
        printed.append(run.stdout.rstrip("\n").splitlines())
    for output in printed:
        (shown, failed), (measured, failed_too) = by_meaning(expected), by_meaning(output)
        assert not failed and not failed_too and same_words("\n".join(shown), "\n".join(measured)), (place, output)


def test_the_docs_have_transcripts_that_run():
    places = [place for place, _ in TRANSCRIPTS]
    assert sum(place.startswith("docs/your-agent.md") for place in places) >= 3, places


@pytest.mark.regression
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
        (shown, _), (measured, failed) = by_meaning(without_measured_values(expected)), by_meaning(without_measured_values(printed))
        assert not failed, f"{place}: `{command}` printed {failed[0]!r}, which does not mean what it should ({BY_MEANING})"
        assert same_words("\n".join(shown), "\n".join(measured)), \
            f"{place}: `{command}` now prints (paste it, measured values as …):\n{run.stdout}"  # fmt: skip
