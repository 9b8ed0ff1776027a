"""The user documentation's rules: a one-page README, and history and machine timings kept out of the pages.

The README is the front door (what it is, install, one example, links) and is bounded in length; the spec lives on
the docs site (docs/, built by ``make docs``). Dates, load averages, issue numbers and before/after tables are
history or measurement logs: they belong in CHANGELOG.md and on the performance page (docs/performance.md), each
timing there with its command, machine and date, never in a user page.
"""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README_MAX_LINES = 200
HISTORY_ALLOWED = {ROOT / "CHANGELOG.md", ROOT / "docs" / "performance.md"}
GENERATED = ROOT / "docs" / "results"
USER_PAGES = [ROOT / "README.md",
              *sorted(p for p in (ROOT / "docs").rglob("*.md") if p not in HISTORY_ALLOWED and not p.is_relative_to(GENERATED))]
"""Every Markdown page a user reads but the changelog and the performance page. docs/results/ holds the generated
tables (numbers from result files, checked by tests/test_published.py) and the benchmark's own reports."""
MONTHS = "January|February|March|April|May|June|July|August|September|October|November|December"
HISTORY = {
    "a date": re.compile(rf"\b(19|20)\d\d-[01]\d-[0-3]\d\b|\b({MONTHS}) ([0-3]?\d, )?(19|20)\d\d\b"),
    "a load average": re.compile(r"\bload(s| average)?( of| about| around)? ?~?\d|\bload average", re.IGNORECASE),
    "an issue number": re.compile(r"\b(issue|PR|pull request)s? #?\d+|(?<![\w&/])#\d+\b", re.IGNORECASE),
    "a before/after table": re.compile(r"^\|\s*(before|after|now|old|new)\b[^|]*\|", re.IGNORECASE | re.MULTILINE),
}


def test_readme_is_one_page():
    lines = (ROOT / "README.md").read_text().count("\n")
    assert lines <= README_MAX_LINES, f"README.md has {lines} lines, at most {README_MAX_LINES}: move the spec to a page under docs/"


def history_in(text: str) -> list[tuple[str, int, str]]:
    """(what, line number, the line) of each piece of history or measurement log in ``text``."""
    found = []
    for what, pattern in HISTORY.items():
        for match in pattern.finditer(text):
            start = text.rfind("\n", 0, match.start()) + 1
            end = text.find("\n", match.end())
            found.append((what, text.count("\n", 0, match.start()) + 1, text[start : end if end != -1 else None]))
    return found


@pytest.mark.parametrize("text", [
    "measured 2026-12-15 on this machine", "on December 15, 2026 we", "load average 3-4", "with load about 7 on 2 cores",
    "as issue 17 found", "fixed in #12", "| before (0.2.0) | 65.4 |", "| now | 7.3 |",
])  # fmt: skip
def test_the_history_check_finds_each_kind(text):
    assert history_in(text), text


@pytest.mark.parametrize("text", [
    "seeds 100000-100099", "eq. 23", "[the agents](agents.md#fsmc)", "| # | agent |", "0.2.0", "v0: initial version",
    "the workload of the benchmark", "a 1000-step episode", "| fsmc | 0.17 | before the wheel limit |",
])  # fmt: skip
def test_the_history_check_passes_spec_text(text):
    assert not history_in(text), history_in(text)


@pytest.mark.parametrize("page", USER_PAGES, ids=[str(p.relative_to(ROOT)) for p in USER_PAGES])
def test_user_pages_hold_no_history(page):
    found = history_in(page.read_text())
    listed = "; ".join(f"{what} at line {line}: {text.strip()[:100]}" for what, line, text in found)
    assert not found, f"{page.relative_to(ROOT)}: history and measurement logs belong in CHANGELOG.md or docs/performance.md: {listed}"


def test_every_page_is_in_the_site_navigation():
    """mkdocs --strict refuses a page missing from the nav; this names it without building."""
    nav = (ROOT / "mkdocs.yml").read_text()
    pages = [p.name for p in (ROOT / "docs").glob("*.md")]
    missing = [name for name in pages if f" {name}" not in nav]
    assert not missing, f"pages missing from mkdocs.yml's nav: {missing}"


def test_the_sites_hook_renders_sphinx_roles_as_code():
    """mkdocstrings shows the docstrings' Sphinx roles literally; docs/hooks.py keeps the code and drops the role."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    html = "see :func:<code>wmr_bench.evaluate</code>, :class:<code>~wmr_gym.observation.Obs</code> and :py:meth:<code>a.b</code>"
    assert hooks.on_page_content(html) == "see <code>wmr_bench.evaluate</code>, <code>Obs</code> and <code>a.b</code>"


def test_the_python_the_pages_name_is_the_one_pyproject_requires():
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    required = re.fullmatch(r">=(3\.\d+)", project["project"]["requires-python"])
    assert required, project["project"]["requires-python"]
    assert project["tool"]["ruff"]["target-version"] == "py" + required[1].replace(".", "")
    for page in (ROOT / "README.md", ROOT / "docs" / "getting-started.md"):
        named = set(re.findall(r"Python (3\.\d+)\+", page.read_text()))
        assert named == {required[1]}, f"{page.name} names Python {named}, pyproject requires {required[1]}+"


def test_the_performance_pages_memory_table_is_the_committed_measurement():
    import json

    measured = json.loads((ROOT / "docs" / "results" / "performance" / "memory.json").read_text())
    page = (ROOT / "docs" / "performance.md").read_text()
    assert measured["benchmark"] == "benchmarks.bench_memory" and measured["machine"] and len(measured["runs"]) >= 4
    for run in measured["runs"]:
        assert f"| `{run['command']}` | {run['peak_rss_mb']:.0f} MB | {run['wall_s']:.1f} s |" in page, run


def test_the_performance_pages_learner_table_is_the_committed_measurement():
    import json

    measured = json.loads((ROOT / "docs" / "results" / "performance" / "learner_cost.json").read_text())
    page = (ROOT / "docs" / "performance.md").read_text()
    assert measured["command"] == "python -m benchmarks.learner_cost" and measured["machine"]
    networks = {f"train/{algo}.yml" for algo in ("sac", "td3", "tqc", "crossq")}
    assert {row["learner"] for row in measured["rows"]} == {"ppo", "tqc", *networks}  # the shipped agents, then each YAML's
    for row in measured["rows"]:
        assert f"| `{row['learner']}` | {row['us_per_step']:.1f} us | {row['mpc_us_per_step']:.1f} us | {row['ratio_to_mpc']:.4f} |" in page
    rows = {row["learner"]: row for row in measured["rows"]}  # the shipped tqc, 16 networks in one batched pass
    ratio = rows["tqc"]["us_per_step"] / rows["train/tqc.yml"]["us_per_step"]
    assert f"{ratio:.2f} times the cost of `train/tqc.yml`'s single\nnetwork" in page
    assert f"{rows['tqc']['ratio_to_mpc']:.3f} of the MPC's" in page and rows["tqc"]["ratio_to_mpc"] < 0.1
