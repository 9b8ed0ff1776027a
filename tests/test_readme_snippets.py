"""Snippet policy: every fenced ```python block of README.md and of the docs pages (docs/*.md) runs as written,
imports included.

Each block runs alone in a fresh interpreter in an empty folder (so it can rely on nothing of the
checkout's working directory and writes nothing into it), with ``examples/`` on the path: a block may
import an example (``from pd_controller import PD``) as a user imports their own file. A block that is not meant to run is
fenced with another language (``text``, ``shell``, ...); a fence without a language is refused, so
none is left unclassified by accident. The indented blocks (shell commands) are not run.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]
"""The README and every page of the documentation site (docs/results/ holds generated tables, no code)."""
FENCE = re.compile(r"^```(?P<language>[^\s`]*)[^\n]*\n(?P<body>.*?)^```[ \t]*$", re.MULTILINE | re.DOTALL)
NOT_RUN = ("text", "shell", "console", "bash", "yaml", "json", "toml", "bibtex")
"""Fence languages that are shown, not run."""
TIMEOUT_S = 180  # a snippet takes seconds; the margin is for a loaded 2-core machine


def fenced_blocks(page: Path) -> list[tuple[int, str, str]]:
    """(line number, language, code) of every fenced block of ``page``."""
    text = page.read_text()
    return [(text.count("\n", 0, m.start()) + 1, m["language"], m["body"]) for m in FENCE.finditer(text)]


def where(page: Path, line: int) -> str:
    return f"{page.relative_to(ROOT)}:{line}"


PYTHON_BLOCKS = [(where(page, line), code) for page in PAGES for line, language, code in fenced_blocks(page) if language == "python"]


def test_every_fence_names_a_language_and_the_pages_have_python_snippets():
    unnamed = [(where(page, line), language) for page in PAGES for line, language, _ in fenced_blocks(page)
               if language not in ("python", *NOT_RUN)]  # fmt: skip
    assert not unnamed, f"fences {unnamed}: use ```python (run by this test) or one of {NOT_RUN}"
    assert sum(1 for place, _ in PYTHON_BLOCKS if place.startswith("README.md")) >= 2
    assert sum(1 for place, _ in PYTHON_BLOCKS if place.startswith("docs")) >= 3


@pytest.mark.parametrize(("place", "code"), PYTHON_BLOCKS, ids=[place for place, _ in PYTHON_BLOCKS])
def test_python_snippet_runs_as_written(place, code, tmp_path):
    environment = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT / "examples")}  # the examples stand for a user's own files
    run = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=TIMEOUT_S, env=environment)
    assert run.returncode == 0, f"{place}: the snippet fails as written:\n{run.stderr[-3000:]}"
