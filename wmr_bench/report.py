"""The ranking as text: the terminal table, the per-episode CSV and the Markdown report."""

from __future__ import annotations

import csv
import io
import textwrap
from collections.abc import Callable, Collection, Sequence
from typing import Any

from wmr_bench.regret import RANKED_FRONTS
from wmr_gym import WMRConfig

COLUMNS = (
    ("iae", "IAE [m s]"),
    ("p_avg", "P_avg"),
    ("wheel_effort", "wheel [rad²/s²]"),
    ("chattering", "chatter [1/s]"),
    ("max_error", "max|e| [m]"),
    ("rms_error_last_half", "RMS½ [m]"),
)
"""Metrics shown in the ranking tables (all of them, with CIs, are in results.json)."""
ALL = tuple(metric for metric, _ in COLUMNS)
TERMINAL_INTERVALS = ("iae", "p_avg")
"""The terminal shows these metrics' CIs (the table stays readable); report.md shows every CI."""
TERMINAL_WIDTH = 120
"""Most characters per line of a printed table (:func:`text_table` splits a wider one)."""


"""The text files of a result set; its plots are figures of ``wmr_files.atomic.FIGURE_FORMATS``."""


def number(value: float) -> str:
    """Four significant digits, no exponent for everyday magnitudes."""
    return f"{value:.4g}"


def with_interval(entry: dict[str, Any], metric: str) -> str:
    """'mean [low, high]', or just the mean for a single (deterministic) episode."""
    mean = number(entry[f"{metric}_mean"])
    if entry["n"] == 1:
        return mean
    return f"{mean} [{number(entry[f'{metric}_ci_low'])}, {number(entry[f'{metric}_ci_high'])}]"


def cell(entry: dict[str, Any], metric: str, interval: bool) -> str:
    return with_interval(entry, metric) if interval else number(entry[f"{metric}_mean"])


def ranking_cells(entries: Sequence[dict[str, Any]], intervals: Collection[str] = ALL) -> tuple[list[str], list[list[str]]]:
    """Header and rows of one condition's ranking table; the metrics in ``intervals`` show their CI."""
    header = ["#", "agent", *(label for _, label in COLUMNS), "diverged", "µs/step", "Pareto"]
    rows = [
        [str(entry["rank"]) if entry.get("rank") is not None else "-", agent_label(entry),
         *(cell(entry, metric, metric in intervals) for metric, _ in COLUMNS),
         diverged(entry), f"{entry['compute_time_us_mean']:.1f}", "*" if entry["pareto"] else ""]
        for entry in entries
    ]  # fmt: skip
    if any("solve_time_median_us" in entry for entry in entries):  # an optimizing agent: per-solve times and fallbacks
        header += ["µs/solve (p99)", "fallbacks"]
        for entry, row in zip(entries, rows, strict=True):
            solved = "solve_time_median_us" in entry
            row += [f"{entry['solve_time_median_us']:.0f} ({entry['solve_time_p99_us']:.0f})" if solved else "",
                    str(entry["fallbacks"]) if solved else ""]  # fmt: skip
    for front in RANKED_FRONTS:
        if any(f"regret_{front}" in entry for entry in entries):
            header.append(f"regret ({front})")
            for entry, row in zip(entries, rows, strict=True):
                value = entry.get(f"regret_{front}")
                row.append("" if value is None else f"{value:.3g}")
    return header, rows


def agent_label(entry: dict[str, Any]) -> str:
    """An entry's agent name, marked when it was given privileged information (a bound, not a competitor)."""
    return f"{entry['agent']} (privileged)" if entry.get("privileged") else entry["agent"]


def printable(text: Any) -> str:
    """``text`` as a string with every control character (ESC, newline, carriage return, ...) and every other
    non-printable one written as its escape (``\\x1b``, ``\\n``): a name or string read from a file or given through the
    API can neither drive the terminal nor forge a line of a report."""
    text = str(text)
    return text if text.isprintable() else "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def text_table(header: Sequence[str], rows: Sequence[Sequence[str]], keep: int = 1, width: int = TERMINAL_WIDTH) -> str:
    """Left-aligned columns separated by two spaces, a rule under the header. A table wider than ``width`` is
    split into consecutive tables of as many columns as fit, each repeating the first ``keep`` columns (the
    agent's name), separated by a blank line; only a single column wider than ``width`` (or the kept ones) can exceed
    it. Cells are shown :func:`printable`."""
    header, rows = [printable(cell) for cell in header], [[printable(cell) for cell in row] for row in rows]
    widths = [max(len(cell) for cell in column) for column in zip(header, *rows, strict=True)]

    def split(limit: int) -> list[list[int]]:  # greedy: as many columns per table as fit in ``limit``
        groups: list[list[int]] = []
        for column in range(keep, len(header)):
            if groups and sum(widths[c] + 2 for c in groups[-1]) + widths[column] <= limit:
                groups[-1].append(column)
            else:
                groups.append([*range(keep), column])
        return groups or [list(range(len(header)))]

    def span(group: list[int]) -> int:
        return sum(widths[c] for c in group) + 2 * (len(group) - 1)

    groups = split(width)
    while len(groups) > 1:  # narrow the widest table while the count stays the fewest: tables as even as possible
        tighter = split(max(map(span, groups)) - 1)
        if len(tighter) != len(groups) or tighter == groups:  # the same tables: the kept columns alone fill the limit
            break
        groups = tighter
    blocks = []
    for group in groups:
        lines = ["  ".join(str(line[c]).ljust(widths[c]) for c in group).rstrip() for line in (header, *rows)]
        lines.insert(1, "  ".join("-" * widths[c] for c in group))
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks)


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub Markdown table; a '|' inside a cell is escaped."""
    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(printable(cell).replace("|", "\\|") for cell in cells) + " |"

    return "\n".join([line(header), "|" + "|".join("---" for _ in header) + "|", *(line(row) for row in rows)])


def condition_title(condition: str, entries: Sequence[dict[str, Any]]) -> str:
    n, condition = entries[0]["n"], printable(condition)
    if n == 1:
        return f"{condition}: one deterministic episode per agent, sorted by IAE"
    return f"{condition}: {n} episodes per agent, sorted by mean IAE, 95% BCa bootstrap CI"


def terminal_ranking(ranking: dict[str, list[dict[str, Any]]], conditions: Sequence[str]) -> str:
    """The ranking tables of ``conditions``, for the terminal."""
    blocks = []
    for condition in conditions:
        header, rows = ranking_cells(ranking[condition], TERMINAL_INTERVALS)
        blocks.append(f"== {condition_title(condition, ranking[condition])}\n{text_table(header, rows, keep=2)}")
    legend = "Pareto *: no other agent has both a lower mean IAE and a lower mean P_avg (IAE-effort front)."
    if any(f"regret_{front}" in entry for entries in ranking.values() for entry in entries for front in RANKED_FRONTS):
        legend += "\n" + textwrap.fill("regret: mean IAE / a front's IAE at the agent's P_avg (wmr front; bound: each episode's "
                                       "whole-horizon optimal control knowing all of it, which no agent can beat; realistic: "
                                       "the MPC from the observation, which an agent may beat, below 1); blank: P_avg below "
                                       "the front's.", TERMINAL_WIDTH)  # fmt: skip
    return "\n\n".join(blocks) + "\n" + legend


def diverged(entry: dict[str, Any]) -> str:
    """'k/n': an entry's diverged episodes out of its episodes."""
    return f"{entry['n_diverged']}/{entry['n']}"


def sweep_cells(ranking: dict[str, list[dict[str, Any]]], sweep: dict[float, str], knob: str = "d", metric: str = "iae",
                cell: Callable[[dict[str, Any]], str] | None = None) -> tuple[list[str], list[list[str]]]:  # fmt: skip
    """One cell per agent (rows) and level of the ``knob`` (columns): ``cell(entry)``, by default ``metric``'s
    mean [CI] (divergences)."""
    header = ["agent", *(f"{knob} = {level:g}" for level in sweep)]
    by_condition = {condition: {entry["agent"]: entry for entry in ranking[condition]} for condition in sweep.values()}
    order = sweep.get(1.0, next(iter(sweep.values())))  # agents in the order of the default difficulty's ranking
    agents = [entry["agent"] for entry in ranking[order] if all(entry["agent"] in by_condition[c] for c in sweep.values())]
    rows = []
    for agent in agents:
        cells = []
        for condition in sweep.values():
            entry = by_condition[condition][agent]
            cells.append(cell(entry) if cell else f"{with_interval(entry, metric)} ({entry['n_diverged']} div.)")
        rows.append([agent, *cells])
    return header, rows


def terminal_sweep(ranking: dict[str, list[dict[str, Any]]], sweep: dict[float, str], knob: str, title: str) -> str:
    """For the terminal: mean IAE [CI] per agent and level, then, when any episode diverged, the diverged
    episodes per agent and level (report.md has both in one wider table)."""
    header, rows = sweep_cells(ranking, sweep, knob, cell=lambda entry: with_interval(entry, "iae"))
    text = f"== {title}\n{text_table(header, rows)}"
    if any(entry["n_diverged"] for condition in sweep.values() for entry in ranking[condition]):
        header, rows = sweep_cells(ranking, sweep, knob, cell=diverged)
        text += f"\n\n== Diverged episodes, {title}\n{text_table(header, rows)}"
    return text


def tuned_cells(entries: Sequence[dict[str, Any]], tuned: Collection[str]) -> tuple[list[str], list[list[str]]]:
    """Each classical agent with a tuned variant in ``entries`` (one condition's ranking): IAE and P_avg with the
    default (paper) gains and with the tuned gains, the IAE ratio tuned / default, and both ranks."""
    from wmr_baselines.tuned import tuned_name

    by_agent = {entry["agent"]: entry for entry in entries}
    header = ["agent", "IAE default gains", "IAE tuned", "tuned/default", "P_avg default", "P_avg tuned", "rank default", "rank tuned"]
    rows = []
    for entry in entries:
        variant = by_agent.get(tuned_name(entry["agent"]))
        if variant is None or variant["agent"] not in tuned:
            continue
        ratio = f"{variant['iae_mean'] / entry['iae_mean']:.3g}"
        rows.append([entry["agent"], with_interval(entry, "iae"), with_interval(variant, "iae"), ratio, number(entry["p_avg_mean"]),
                     number(variant["p_avg_mean"]), str(entry["rank"]), str(variant["rank"])])  # fmt: skip
    return header, rows


def tuned_tables(results: dict[str, Any], main: Sequence[str]) -> list[tuple[str, list[str], list[list[str]]]]:
    """(condition, header, rows) of :func:`tuned_cells` for each of the ``main`` conditions where a tuned agent ranks."""
    tuned = results["settings"].get("tuned", [])
    return [(condition, *tuned_cells(results["ranking"][condition], tuned)) for condition in main
            if tuned and any(entry["agent"] in tuned for entry in results["ranking"][condition])]  # fmt: skip


def learned_statistics(results: dict[str, Any]) -> list[dict[str, Any]]:
    """The conditions' rliable statistics that have a learned agent (the ones :func:`statistics_cells` has rows for)."""
    return [statistics for statistics in results.get("statistics", {}).values() if any(e["learned"] for e in statistics["agents"].values())]


def interval_text(estimate: dict[str, Any]) -> str:
    """'value [low, high]' of a statistics estimate, or the value alone when it has no interval."""
    if estimate.get("ci_low") is None:
        return number(estimate["value"])
    return f"{number(estimate['value'])} [{number(estimate['ci_low'])}, {number(estimate['ci_high'])}]"


def statistics_title(statistics: dict[str, Any]) -> str:
    return (f"Across training seeds, {statistics['condition']} (rliable): IQM and mean IAE with 95% stratified-bootstrap "
            f"CIs, probability of improvement P(IAE lower) over {statistics['reference']} and the best classical agent "
            f"({statistics['best_classical']})")  # fmt: skip


def statistics_cells(statistics: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """One row per learned agent of a condition's rliable statistics, then one per training seed."""
    reference, best = statistics["reference"], statistics["best_classical"]
    header = ["agent", "training seeds", "IQM IAE", "mean IAE", f"P(better than {reference})", f"P(better than {best})",
              "per seed (mean IAE)"]
    rows = []
    for agent, entry in statistics["agents"].items():
        if not entry["learned"]:
            continue
        improvement = entry["probability_of_improvement"]
        seeds = ", ".join(f"{seed['training_seed']}: {number(seed['iae_mean'])}" for seed in entry["per_seed"])
        rows.append([agent, str(len(entry["training_seeds"])), interval_text(entry["iqm"]), interval_text(entry["mean"]),
                     interval_text(improvement[reference]) if reference in improvement else "",
                     interval_text(improvement[best]) if best in improvement else "", seeds])  # fmt: skip
    return header, rows


def episodes_csv(rows: Sequence[dict[str, Any]]) -> str:
    """One line per episode, the columns of the results.json episode rows."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({key: "" if value is None else value for key, value in row.items()})
    return buffer.getvalue()


def markdown_report(results: dict[str, Any], main: Sequence[str], sweep: dict[float, str], figures: Sequence[tuple[str, str]],
                    stressor_sweeps: dict[str, dict[float, str]] | None = None) -> str:  # fmt: skip
    """report.md: settings, the ranking tables, the sweeps (difficulty, stressors), the figures, machine and versions."""
    settings = results["settings"]
    lines = [
        f"# {results['env_id']} benchmark",
        "",
        f"Created {results['created']} by `{settings['command']}` in {results['elapsed_s']:.0f} s.",
        f"Agents: {', '.join(settings['agents'])}. Held-out seeds of the random scenario: {settings['seeds'][0]} to "
        f"{settings['seeds'][-1]} ({len(settings['seeds'])} episodes); paper and nominal are deterministic (one episode).",
        "",
        "Metrics (definitions and formulas: `wmr_gym/metrics.py`): IAE = IAE_x + IAE_y (eq. 42, trapezoidal), "
        "P_avg = mean of v'^2 + omega^2 (eq. 42, u = (v', omega) of eq. 12), wheel = mean squared wheel speed, "
        "chatter = mean absolute change of the applied (v, omega) per second, max|e|, RMS½ = RMS position error over "
        f"the last half; a diverged episode (|e| > {WMRConfig().max_position_error:g} m) holds its last error to the horizon.",
        "",
    ]
    for note in results.get("skipped", []):
        lines += [f"Skipped: {note}.", ""]
    for condition in main:
        header, rows = ranking_cells(results["ranking"][condition])
        lines += [f"## {condition_title(condition, results['ranking'][condition])}", "", markdown_table(header, rows), ""]
    for condition, header, rows in tuned_tables(results, main):
        lines += [f"## Default (paper) gains beside tuned gains, {condition}", "",
                  "Tuned gains: `wmr tune` (Optuna TPE, mean IAE on training robots seeded from 1000, equal budgets; "
                  "their cards are in `baselines/tuned/`).", "", markdown_table(header, rows), ""]  # fmt: skip
    for statistics in learned_statistics(results):
        header, rows = statistics_cells(statistics)
        lines += [f"## {statistics_title(statistics)}", "", f"Method: {statistics['method']}.", "", markdown_table(header, rows), ""]
    if len(sweep) > 1:
        header, rows = sweep_cells(results["ranking"], sweep)
        lines += ["## IAE against disturbance level (random scenario, `difficulty` knob)", "", markdown_table(header, rows), ""]
    for stressor, levels in (stressor_sweeps or {}).items():
        for metric, label in (("iae", "IAE"), ("p_avg", "P_avg")):
            header, rows = sweep_cells(results["ranking"], levels, stressor, metric)
            lines += [f"## {label} against {stressor} alone (random scenario; each episode draws it in [0, level])", "",
                      markdown_table(header, rows), ""]  # fmt: skip
    if figures:
        lines += ["## Figures", ""]
        lines += [f"![{caption}]({name})\n\n*{caption}*\n" for name, caption in figures]
    lines += ["## Machine and versions", "", "| | |", "|---|---|"]
    lines += [f"| {key} | {value} |" for key, value in {**results["machine"], **results["versions"]}.items()]
    return "\n".join(lines) + "\n"
