"""``wmr paper``: the seed paper's section IV reproduced, Table I beside the paper's own numbers.

FBTC (eq. 22), BSMC and FSMC with the boundary layer (eq. 37-38, the paper's "FMSMC") run on the
``paper`` scenario (eq. 39-40); FSMC with the pure sgn (eq. 37, ``fsmc-sign``) runs too, as the
reference of the chattering claim. Nothing is tuned to the paper's table: FBTC and FSMC run with
the paper's gains, and where our numbers differ the report says so.

The paper gives neither its BSMC's law nor its gains, so its Table I row is set beside each of our
two stand-ins (:data:`BSMC_LAWS`), and every claim about BSMC is checked against each of them,
its verdict naming the law it used.

Beside them run the same laws with their shipped tuned gains (``<agent>-tuned``: ``wmr tune``, mean
IAE on the random scenario's training robots, never on this scenario), and the claims are checked
again with those: the report says which verdicts change with tuning.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TextIO

from wmr_bench import report
from wmr_bench.choices import build_agents, check_result_set_folder, tuned_companions
from wmr_bench.episodes import Condition, Episode, run_condition
from wmr_bench.ranking import episode_row
from wmr_files import provenance
from wmr_files.atomic import replace_directory_atomically, write_text
from wmr_files.output_manifest import RESULT_SET, exclusive, write_manifest
from wmr_gym import ENV_ID, WMRConfig
from wmr_gym.metrics import average_power_terms

BSMC_LAWS = {
    "bsmc": "backstepping sliding mode on the flat outputs, measured ground velocity (J. Liu's basic BSMC; wmr_baselines.bsmc)",
    "bsmc-kinematic": "kinematic backstepping sliding mode in robot-frame errors, pose only "
    "(J. Liu's WMR law; wmr_baselines.bsmc_kinematic)",
}
"""Our stand-ins for the paper's BSMC, whose law is unknown: agent -> what it is."""
TABLE_I = {"fbtc": ("FBTC", 3.2127, 0.75), **{law: ("BSMC", 0.08, 1.1266) for law in BSMC_LAWS}, "fsmc": ("FMSMC", 0.0427, 0.035)}
"""The paper's Table I: agent -> (the paper's name, IAE, P_avg); its BSMC row beside each stand-in."""
BSMC_UNKNOWN = (
    "The paper's own BSMC is unknown: it gives neither the law nor the gains. Its row is compared with two stand-ins of ours: "
    + "; ".join(f"{law}, {what}" for law, what in BSMC_LAWS.items())
    + "."
)
SIGN_LAW = "fsmc-sign"


def assumptions(config: WMRConfig, v_min: float) -> list[str]:
    """Every choice made where section IV is silent or inconsistent."""
    return [
        f"Horizon: t_f = {config.max_episode_steps * config.dt:g} s ({config.max_episode_steps} periods); the paper gives no duration.",
        f"Control rate: {1 / config.dt:g} Hz, each command held over its period (zero-order hold) and eq. 23 integrated exactly; "
        "the paper states neither the rate nor the integrator.",
        "Start state: on the reference at (x, y, theta) = (1, 0, pi/2) with last applied (v, omega) = (1, 1), the circle's own "
        "velocities; the paper gives no initial condition.",
        "IAE: Table I's single IAE per controller is read as IAE_x + IAE_y (eq. 42 defines one per axis; both axes are listed "
        "below); the integral is the trapezoidal rule on the samples.",
        "P_avg: u = (u_r1, u_r2) = (v', omega), the inputs of the extended system (eq. 12), u^2 = u_1^2 + u_2^2, with v' the "
        "rate (finite difference) of the applied forward speed and omega the applied turn rate after the wheel limits, "
        "N = every control period; the paper writes only u^2(k).",
        f"The v = 0 guard: B_rob (eq. 14) is singular at v = 0 and the 3 m/s wind drives the commanded v through zero; the "
        f"flatness laws divide by sign(v) max(|v|, v_min) with v_min = {v_min:g} m/s (wmr_baselines.flatness).",
        "The double use of kappa_1: the slip ratio kappa_1 = 0.3 of eq. 24 (k_t = k_s = 0.3, v_t = k_t v, v_s = k_s v) and the "
        "switching gains kappa_1 = kappa_2 = 10 of eq. 35-37 are taken as distinct parameters; omega_s = 2 rad/s constant "
        "(eq. 39), not kappa_1 v as eq. 24 would give.",
        "The velocity error e' of eq. 22 and 26-27 is the measured ground velocity (slip and wind included) minus p_r'.",
        "Wheel limits: |omega_r|, |omega_l| <= 60 rad/s (so |v| <= 6 m/s, |omega| <= 40 rad/s); the paper has none.",
        "Sensing and actuation are perfect, as in section IV: no measurement noise, latency, actuator lag or model mismatch "
        "(the env's stressors, wmr_gym.stressors, stay off here; `wmr bench --stressors all` sweeps them).",
        BSMC_UNKNOWN,
        "FMSMC of Table I is FSMC with the boundary layer (eq. 37-38, a_s = 0.2), agent 'fsmc'; gains are the paper's "
        "(m = 1, eps_c = 2, beta = 5, kappa = 10).",
    ]


@dataclass
class Claim:
    text: str
    holds: bool | None  # None: could not be checked
    evidence: str

    @property
    def verdict(self) -> str:
        return "not checked" if self.holds is None else ("holds" if self.holds else "does not hold")


def claims(metrics: dict[str, dict[str, Any]]) -> list[Claim]:
    """The paper's qualitative claims, checked on our paper-scenario episodes; those about BSMC once per
    law of BSMC_LAWS, the law named in the claim."""
    found = []
    for law in BSMC_LAWS:
        trio = ("fsmc", law, "fbtc")
        iae = {agent: metrics[agent]["iae"] for agent in trio}
        p_avg = {agent: metrics[agent]["p_avg"] for agent in trio}
        found += [
            Claim(f"IAE ranking FSMC < BSMC < FBTC (Table I), BSMC = {law}", iae["fsmc"] < iae[law] < iae["fbtc"],
                  ", ".join(f"{TABLE_I[a][0]} ({a}) {iae[a]:.4g}" for a in sorted(iae, key=iae.get))),
            Claim(f"FSMC needs the least effort: lowest P_avg of the three (Table I), BSMC = {law}", min(p_avg, key=p_avg.get) == "fsmc",
                  ", ".join(f"{TABLE_I[a][0]} ({a}) {p_avg[a]:.4g}" for a in sorted(p_avg, key=p_avg.get))),
        ]  # fmt: skip
    if SIGN_LAW in metrics:
        layer, sign = metrics["fsmc"]["chattering"], metrics[SIGN_LAW]["chattering"]
        found.append(Claim("The boundary layer reduces chattering: FSMC (Sat, eq. 38) chatters less than with sgn (eq. 37)",
                           layer < sign, f"chattering index {layer:.4g} with Sat vs {sign:.4g} with sgn [1/s]"))  # fmt: skip
    else:
        found.append(Claim("The boundary layer reduces chattering", None, f"agent {SIGN_LAW!r} is not registered"))
    return found


def tuned_metrics(metrics: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]] | None:
    """The metrics of the tuned variants under their agents' names (``fsmc`` -> ``fsmc-tuned``'s), or None
    unless every agent of Table I (and the sgn law) has one."""
    from wmr_baselines.tuned import tuned_name

    agents = [*TABLE_I, SIGN_LAW]
    if not all(tuned_name(agent) in metrics for agent in agents):
        return None
    return {agent: metrics[tuned_name(agent)] for agent in agents}


def claim_changes(paper_gains: Sequence[Claim], tuned_gains: Sequence[Claim]) -> list[dict[str, Any]]:
    """Each claim's verdict with the paper's (default) gains and with the tuned gains, and whether tuning changes it."""
    return [{"claim": a.text, "verdict_paper_gains": a.verdict, "verdict_tuned_gains": b.verdict,
             "changes_with_tuning": a.verdict != b.verdict, "evidence_tuned_gains": b.evidence}
            for a, b in zip(paper_gains, tuned_gains, strict=True)]  # fmt: skip


def table_rows(metrics: dict[str, dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    header = ["controller", "IAE paper", "IAE ours", "ratio ours/paper", "P_avg paper", "P_avg ours", "ratio ours/paper",
              "IAE_x ours", "IAE_y ours", "mean v'² ours", "mean ω² ours"]  # fmt: skip
    rows = []
    for agent, (label, iae, p_avg) in TABLE_I.items():
        m = metrics[agent]
        rows.append([f"{label} ({agent})", f"{iae:g}", report.number(m["iae"]), f"{m['iae'] / iae:.3g}", f"{p_avg:g}",
                     report.number(m["p_avg"]), f"{m['p_avg'] / p_avg:.3g}", report.number(m["iae_x"]), report.number(m["iae_y"]),
                     report.number(m["v_rate_squared"]), report.number(m["omega_squared"])])  # fmt: skip
    return header, rows


def differences(metrics: dict[str, dict[str, Any]]) -> list[str]:
    """Plain statements of where our numbers differ from Table I (by more than a factor 1.5)."""
    lines = []
    for agent, (label, iae, p_avg) in TABLE_I.items():
        for name, ours, theirs in (("IAE", metrics[agent]["iae"], iae), ("P_avg", metrics[agent]["p_avg"], p_avg)):
            ratio = ours / theirs
            if not 1 / 1.5 <= ratio <= 1.5:
                lines.append(f"{label} ({agent}) {name}: ours {ours:.4g} vs the paper's {theirs:g} ({ratio:.3g}x).")
    turn = min(metrics[agent]["omega_squared"] for agent in TABLE_I)
    below = [f"{label}'s {p_avg:g}" for label, _, p_avg in dict.fromkeys(TABLE_I.values()) if p_avg < turn]
    if below:
        lines.append(f"Every controller here applies mean omega^2 >= {turn:.3g} (on the circle the heading turns at 1 rad/s against "
                     f"omega_s = 2 rad/s, so omega is about -1 rad/s at best); a P_avg below that ({', '.join(below)}) cannot be "
                     "1/N sum (v'^2 + omega^2) of the applied commands here; the paper does not say which u it used.")  # fmt: skip
    return lines


def run_paper(out: Path, plots: bool = True, stream: TextIO | None = None, command: str = "wmr paper") -> dict[str, Any]:
    """Run, write paper.md, paper.json (and the plots) under ``out`` as one result set (absent, empty or a previous
    set's folder, replaced whole: :mod:`wmr_files.output_manifest`), print the table and the claims."""
    out = Path(out)
    with exclusive(out):
        check_result_set_folder(out)
        return _run_paper(out, plots, stream or sys.stdout, command)


def _run_paper(out: Path, plots: bool, stream: TextIO, command: str) -> dict[str, Any]:
    import wmr_baselines.flatness

    config = WMRConfig()
    names = [*TABLE_I, SIGN_LAW]
    agents, _ = build_agents([*names, *tuned_companions(names)], dt=config.dt)
    episodes = run_condition(agents, Condition("paper"), [None])
    metrics = {e.agent: {**episode_row(e), **dict(zip(("v_rate_squared", "omega_squared"),
               average_power_terms(e.series.applied, config.dt), strict=True))} for e in episodes}  # fmt: skip
    header, rows = table_rows(metrics)
    checked = claims(metrics)
    tuned = tuned_metrics(metrics)
    tuned_rows = table_rows(tuned)[1] if tuned is not None else []
    changes = claim_changes(checked, claims(tuned)) if tuned is not None else []
    listed = assumptions(config, wmr_baselines.flatness.V_MIN)
    notes = differences(metrics)
    document = {
        "schema": 1,
        "env_id": ENV_ID,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "versions": provenance.versions(),
        "machine": provenance.machine(),
        "table_i": {agent: {"paper_name": label, "iae_paper": iae, "p_avg_paper": p_avg, **metrics[agent]}
                    for agent, (label, iae, p_avg) in TABLE_I.items()},  # fmt: skip
        "episodes": list(metrics.values()),
        "bsmc_laws": BSMC_LAWS,
        "claims": [{"claim": c.text, "verdict": c.verdict, "evidence": c.evidence} for c in checked],
        "table_i_tuned_gains": None if tuned is None else {agent: tuned[agent] for agent in TABLE_I},
        "claims_with_tuned_gains": changes,
        "differences": notes,
        "assumptions": listed,
    }
    figures: list[tuple[str, str]] = []

    def write_set(folder: Path) -> None:
        figures.extend(write_figures(folder, episodes) if plots else [])
        write_text(folder / "paper.md", paper_markdown(header, rows, checked, notes, listed, figures, document, tuned_rows, changes))
        write_text(folder / "paper.json", json.dumps(document, indent=1, allow_nan=False) + "\n")
        write_manifest(folder, RESULT_SET, command)

    replace_directory_atomically(out, write_set, check=lambda: check_result_set_folder(out))  # a file added while it ran: refused
    print("Table I (paper section IV) beside our reproduction, paper scenario, one deterministic episode:", file=stream)
    print(report.text_table(header, rows), file=stream)
    print("\nWhere we differ:", file=stream)
    print("\n".join(f"- {line}" for line in notes), file=stream)
    print(f"\nThe paper's claims in our reproduction. {BSMC_UNKNOWN}", file=stream)
    print("\n".join(f"- {c.text}: {c.verdict.upper()} ({c.evidence})" for c in checked), file=stream)
    if changes:
        print("\nThe same laws with their tuned gains (wmr tune: mean IAE on training robots of the random scenario):", file=stream)
        print(report.text_table(header, tuned_rows), file=stream)
        print("\nThe claims with tuned gains:", file=stream)
        print("\n".join(f"- {c['claim']}: {c['verdict_tuned_gains'].upper()}"
                         f"{' (CHANGES with tuning)' if c['changes_with_tuning'] else ' (unchanged)'} ({c['evidence_tuned_gains']})"
                         for c in changes), file=stream)  # fmt: skip
    print("\nAssumptions (where the paper is silent or inconsistent):", file=stream)
    print("\n".join(f"{i}. {line}" for i, line in enumerate(listed, start=1)), file=stream)
    print(f"\nwrote {out}/paper.md, paper.json{' and the plots' if figures else ''}", file=stream)
    return document


def write_figures(out: Path, episodes: Sequence[Episode]) -> list[tuple[str, str]]:
    from wmr_bench import plots

    series = {e.agent: e.series for e in episodes}
    plots.xy_paths(series, "Paper scenario: XY paths (cf. the paper's Fig. 2)", out / "fig2_xy_paths.png")
    plots.control_signals(series, "Paper scenario: applied v and ω (cf. the paper's Fig. 3)", out / "fig3_control_signals.png")
    return [("fig2_xy_paths.png", "XY paths and position error (Fig. 2 style)"),
            ("fig3_control_signals.png", "Control signals (Fig. 3 style)")]


def paper_markdown(header, rows, checked: Sequence[Claim], notes: Sequence[str], listed: Sequence[str],
                   figures: Sequence[tuple[str, str]], document: dict[str, Any], tuned_rows: Sequence[Sequence[str]] = (),
                   changes: Sequence[dict[str, Any]] = ()) -> str:  # fmt: skip
    lines = [
        "# The paper's section IV reproduced (`wmr paper`)",
        "",
        f"Created {document['created']}; source {document['versions']['git_commit']}. Paper scenario (eq. 39-40), one "
        "deterministic episode per controller, the paper's gains; nothing fitted to Table I.",
        "",
        "## Table I beside ours",
        "",
        report.markdown_table(header, rows),
        "",
        "## Where we differ",
        "",
        *(f"- {line}" for line in notes),
        "",
        "## The paper's claims",
        "",
        BSMC_UNKNOWN,
        "",
        report.markdown_table(["claim", "verdict", "evidence"], [[c.text, f"**{c.verdict}**", c.evidence] for c in checked]),
        "",
    ]
    if changes:
        lines += [
            "## With tuned gains",
            "",
            "The same laws with their shipped tuned gains (`wmr tune`: Optuna TPE, mean IAE on the random scenario's training "
            "robots seeded from 1000, equal budgets; cards in `baselines/tuned/`); nothing was tuned on this scenario.",
            "",
            report.markdown_table(header, tuned_rows),
            "",
            report.markdown_table(["claim", "paper gains", "tuned gains", "changes with tuning", "evidence (tuned gains)"],
                                  [[c["claim"], c["verdict_paper_gains"], f"**{c['verdict_tuned_gains']}**",
                                    "**yes**" if c["changes_with_tuning"] else "no", c["evidence_tuned_gains"]] for c in changes]),
            "",
        ]  # fmt: skip
    lines += [
        "## Assumptions",
        "",
        *(f"{i}. {line}" for i, line in enumerate(listed, start=1)),
        "",
    ]
    for name, caption in figures:
        lines += [f"![{caption}]({name})", "", f"*{caption}*", ""]
    return "\n".join(lines)
