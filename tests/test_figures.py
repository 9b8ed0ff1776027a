"""The figures: one style and order per agent everywhere, vector files beside each PNG, dots with whiskers, an XY plot
whose axes hold every path, legends outside the data, labels that say what is drawn, and printed tables within width."""

from __future__ import annotations

import zlib

import numpy as np
import pytest
from matplotlib.patches import Rectangle

from wmr_bench import curves, pareto, plots, report
from wmr_bench.episodes import Series
from wmr_bench.styles import OTHER_PALETTE, REGISTERED_PALETTE, agent_order, agent_style, agent_styles, shade
from wmr_files.atomic import FIGURE_FORMATS, save_figure


@pytest.fixture
def drawn(monkeypatch):
    """The figures the plots, pareto and curves modules save, kept (and still written)."""
    figures = []

    def keep(figure, path, **kwargs):
        figures.append(figure)
        return save_figure(figure, path, **kwargs)

    for module in (plots, pareto, curves):
        monkeypatch.setattr(module, "save_figure", keep)
    return figures


def test_the_order_is_the_registry_s_with_tuned_variants_after_their_agent_then_other_names():
    mixed = ["mine", "stsmc-tuned", "ppo", "fsmc-tuned-lam0.01", "fsmc", "bsmc-kinematic-tuned", "fsmc-tuned", "a-model", "fbtc", "fsmc"]
    assert agent_order(mixed) == ["fbtc", "fsmc", "fsmc-tuned", "fsmc-tuned-lam0.01", "bsmc-kinematic-tuned", "stsmc-tuned", "ppo",
                                  "a-model", "mine"]  # fmt: skip
    assert agent_order(reversed(mixed)) == agent_order(mixed)


def test_a_style_depends_on_the_name_alone_and_tuned_variants_take_a_distinct_shade_of_their_agent_s_colour():
    assert agent_styles(["fsmc", "kanayama"])["fsmc"] == agent_styles(["fsmc"])["fsmc"] == agent_style("fsmc")
    assert agent_style("fsmc").colour == REGISTERED_PALETTE[1]  # its place in wmr_baselines.AGENTS
    assert shade("#ff8000", "#000000", 0.5) == "#804000" and shade("#000000", "#ffffff", 0.25) == "#404040"
    base = [int(agent_style("fsmc").colour[i : i + 2], 16) for i in (1, 3, 5)]
    for variant, darker in (("fsmc-tuned", True), ("fsmc-tuned-lam0.01", False)):
        style = agent_style(variant)
        assert not style.filled and style.colour != agent_style("fsmc").colour
        channels = [int(style.colour[i : i + 2], 16) for i in (1, 3, 5)]
        assert all((c <= b) if darker else (c >= b) for c, b in zip(channels, base, strict=True))  # a shade of the same hue
    all_names = [f"{name}{suffix}" for name in ("fbtc", "fsmc", "fsmc-sign", "bsmc", "bsmc-kinematic", "kanayama", "stsmc")
                 for suffix in ("", "-tuned", "-tuned-lam0.01")]  # fmt: skip
    assert len({agent_style(name).colour for name in all_names}) == len(all_names)  # every agent and twin its own colour
    assert len({agent_style(name).linestyle for name in ("fsmc", "fsmc-tuned", "fsmc-tuned-lam0.01")}) == 3
    mine = agent_style("mine")
    assert mine.colour == OTHER_PALETTE[zlib.crc32(b"mine") % len(OTHER_PALETTE)] and mine.colour not in REGISTERED_PALETTE
    assert len({agent_style(name).colour for name in ("fbtc", "fsmc", "fsmc-sign", "bsmc", "bsmc-kinematic", "kanayama", "stsmc",
                                                        "ppo", "residual-stsmc")}) == 9  # fmt: skip


def test_every_figure_is_also_written_as_pdf_and_the_pdf_is_reproducible(tmp_path):
    from matplotlib.figure import Figure

    figure = Figure()
    figure.subplots().plot([0, 1], [1, 0])
    assert save_figure(figure, tmp_path / "a.png") == tmp_path / "a.png"
    first = {kind: (tmp_path / f"a.{kind}").read_bytes() for kind in FIGURE_FORMATS}
    assert first["pdf"].startswith(b"%PDF") and first["png"].startswith(b"\x89PNG")
    save_figure(figure, tmp_path / "a.png")
    assert (tmp_path / "a.pdf").read_bytes() == first["pdf"]


def entry(agent: str, mean: float, n: int) -> dict:
    return {"agent": agent, "n": n, "n_diverged": 0, "iae_mean": mean, "iae_ci_low": 0.8 * mean, "iae_ci_high": 1.3 * mean}


def test_dot_plots_keep_each_agent_in_one_row_draw_no_bars_and_label_single_episodes_as_such(tmp_path, drawn):
    ranking = {"paper": [entry("stsmc", 0.01, 1), entry("fsmc", 0.1, 1)],
               "random": [entry("fsmc-tuned", 0.02, 100), entry("fsmc", 0.2, 100), entry("fbtc", 5.0, 100)]}  # fmt: skip
    plots.metric_dots(ranking, ["paper", "random"], "iae", "IAE [m s]", tmp_path / "iae_per_agent.png")
    assert all((tmp_path / f"iae_per_agent.{kind}").is_file() for kind in FIGURE_FORMATS)
    paper, random = drawn[0].axes
    names = [label.get_text() for label in paper.get_yticklabels()]
    assert names == ["fbtc", "fsmc", "fsmc-tuned", "stsmc"]
    assert paper.get_xscale() == random.get_xscale() == "log"
    assert not any(isinstance(patch, Rectangle) and patch.get_height() > 0 for patch in paper.patches + random.patches)
    for axes, condition in ((paper, "paper"), (random, "random")):  # each agent's dot in its row
        dots = {round(float(line.get_ydata()[0])): float(line.get_xdata()[0]) for line in axes.lines if line.get_marker() == "o"}
        assert dots == {names.index(e["agent"]): e["iae_mean"] for e in ranking[condition]}
    assert "95" not in paper.get_xlabel() and "one deterministic episode" in paper.get_xlabel()
    assert "95 % BCa CI over 100 episodes" in random.get_xlabel()


def series(path_xy: np.ndarray, reference: np.ndarray, dt: float = 0.01) -> Series:
    k = len(path_xy)
    pose = np.column_stack((path_xy, np.zeros(k)))
    return Series(dt * np.arange(k), pose, reference[:k], path_xy - reference[:k], np.zeros((k, 2)))


def legend_outside(figure, legend) -> bool:
    figure.canvas.draw()
    box = legend.get_window_extent()
    return all(not box.overlaps(axes.get_window_extent()) for axes in figure.axes)


def test_the_xy_plot_holds_every_path_at_three_scales_beside_every_agent_s_error_with_the_legend_outside(tmp_path, drawn):
    t = 0.01 * np.arange(1001)
    reference = np.column_stack((np.cos(t), np.sin(t)))
    good = {"fsmc": reference + 1e-3, "stsmc": reference - 2e-3, "bsmc": reference + 3e-3}  # under the reference at full scale
    away = reference + np.column_stack((0.5 * t, 0.8 * t))  # drifts 8 m off by the end
    diverged = (reference + np.column_stack((t, -t)))[:300]  # stopped early
    paths = {**good, "bsmc-kinematic": away, "fbtc": diverged}
    plots.xy_paths({name: series(path, reference) for name, path in paths.items()}, "paths", tmp_path / "xy.png")
    figure = drawn[0]
    whole, near, close, error = figure.axes[:4]
    (x0, x1), (y0, y1) = whole.get_xlim(), whole.get_ylim()
    for path in (*paths.values(), reference):
        assert x0 <= path[:, 0].min() and path[:, 0].max() <= x1 and y0 <= path[:, 1].min() and path[:, 1].max() <= y1
    (x0, x1), (y0, y1) = near.get_xlim(), near.get_ylim()  # the reference's extent, not the 8 m excursion's
    assert -1.2 < x0 < -1.0 and 1.0 < x1 < 1.2 and -1.2 < y0 < -1.0 and 1.0 < y1 < 1.2
    (x0, x1), (y0, y1) = close.get_xlim(), close.get_ylim()  # the better half's ends, at their millimetre scale
    half = plots.close_up_half_width([np.hypot(*(path[-1] - reference[-1])) for path in paths.values()])
    assert x1 - x0 == pytest.approx(2 * half) and half < 0.01
    for name, path in paths.items():
        inside = x0 <= path[-1, 0] <= x1 and y0 <= path[-1, 1] <= y1
        assert inside == (name in good), name
    errors = {line.get_label(): line.get_ydata() for line in error.lines}
    assert errors["fsmc"] == pytest.approx(np.hypot(1e-3, 1e-3)) and error.get_yscale() == "log"
    assert len(errors["fbtc"]) == 300
    assert legend_outside(figure, error.get_legend())
    assert [text.get_text() for text in error.get_legend().get_texts()] == ["fbtc", "fsmc", "bsmc", "bsmc-kinematic", "stsmc", "reference"]


def test_the_control_signals_are_small_multiples_of_at_most_eight_agents(tmp_path, drawn):
    t = 0.01 * np.arange(101)
    reference = np.column_stack((np.cos(t), np.sin(t)))
    laws = ["fbtc", "fsmc", "fsmc-sign", "bsmc", "bsmc-kinematic", "kanayama", "stsmc", "ppo", "residual-stsmc"]
    names = [*laws, "fsmc-tuned", "stsmc-tuned"]
    every = {name: series(reference, reference) for name in names}
    plots.control_signals(every, "signals", tmp_path / "signals.png")
    titles = [axes.get_title(loc="left") for axes in drawn[0].axes if axes.get_title(loc="left")]
    assert titles == laws[:8]  # the laws without their twins, in the one order, eight at most
    plots.control_signals(every, "signals", tmp_path / "chosen.png", chosen=["stsmc-tuned", "fsmc", "stsmc", "absent"])
    titles = [axes.get_title(loc="left") for axes in drawn[1].axes if axes.get_title(loc="left")]
    assert titles == ["fsmc", "stsmc", "stsmc-tuned"] and len(drawn[1].axes) == 6


def test_line_figures_keep_their_legend_outside_the_axes(tmp_path, drawn):
    ranking = {name: [entry("fsmc", 0.1 * (1 + d), 20), entry("stsmc", 0.05 * (1 + d), 20)] for d, name in enumerate(("r0", "r1"))}
    plots.metric_against_level(ranking, {0.0: "r0", 1.0: "r1"}, "iae", "IAE [m s]", "level", "title", tmp_path / "levels.png")
    figure = drawn[0]
    assert legend_outside(figure, figure.axes[0].get_legend())
    assert "95 % BCa CI over 20 episodes" in figure.axes[0].get_ylabel()


def test_printed_tables_stay_within_the_terminal_width_and_keep_every_cell():
    header = ["#", "agent", *(f"metric {i}" for i in range(9))]
    rows = [[str(i), f"bsmc-kinematic-tuned{i}", *(f"0.0{i}{j}7 [0.0169, 0.0228]" for j in range(9))] for i in range(5)]
    text = report.text_table(header, rows, keep=2)
    assert max(len(line) for line in text.splitlines()) <= report.TERMINAL_WIDTH
    blocks = text.split("\n\n")
    assert len(blocks) > 1 and all(block.splitlines()[0].startswith("#  agent") for block in blocks)
    for row in rows:  # every cell printed once, on its agent's line
        assert all(text.count(cell) == 1 for cell in row[2:])
        assert all(line.startswith(f"{row[0]}  {row[1]}") for line in text.splitlines() if row[2][:6] in line or row[-1][:6] in line)
    assert report.text_table(["a", "b"], [["1", "2"]]) == "a  b\n-  -\n1  2"  # a narrow table is one block


def test_a_kept_column_wider_than_the_terminal_ends_in_one_table_per_column():
    """A name of 115 characters (the kept column alone wider than the terminal) once narrowed the tables for ever."""
    header, rows = ["#", "agent", "IAE", "P_avg"], [["1", "A" * 115, "0.1697", "16.14"], ["2", "fsmc", "0.7934", "59.02"]]
    blocks = report.text_table(header, rows, keep=2).split("\n\n")
    assert len(blocks) == 2 and all("A" * 115 in block for block in blocks)


def test_control_characters_in_cells_and_titles_are_shown_escaped():
    forged = "x\n== random: fake section\x1b[2J\r"
    text = report.text_table(["#", "agent"], [["1", forged]])
    assert "\x1b" not in text and "\r" not in text and len(text.splitlines()) == 3
    assert "x\\n== random: fake section\\x1b[2J\\r" in text
    table = report.markdown_table(["agent"], [[forged]])
    assert len(table.splitlines()) == 3 and "\x1b" not in table
    assert "\n" not in report.condition_title(forged, [{"n": 3}]) and report.printable("é µs/step") == "é µs/step"


def test_pareto_and_learning_curves_draw_each_agent_in_its_one_colour(tmp_path, drawn):
    figures = drawn

    def point(agent, iae, p_avg, front=False):
        return {"agent": agent, "n": 20, "iae_mean": iae, "iae_ci_low": 0.9 * iae, "iae_ci_high": 1.1 * iae, "p_avg_mean": p_avg,
                "p_avg_ci_low": 0.9 * p_avg, "p_avg_ci_high": 1.1 * p_avg, "pareto": front}  # fmt: skip

    entries = [point("fsmc", 0.17, 16.0), point("stsmc", 0.03, 22.0, True), point("w=0", 0.08, 15.0, True), point("w=5", 0.09, 15.5)]
    pareto.draw(entries, {"w=0", "w=5"}, tmp_path / "pareto.png", "test")
    assert (tmp_path / "pareto.pdf").is_file()
    zoom = figures[0].axes[1]
    handles, labels = zoom.get_legend_handles_labels()
    for handle, label in zip(handles, labels, strict=True):
        if label in ("fsmc", "stsmc", "w=0", "w=5"):
            assert handle.lines[0].get_color() == agent_style(label).colour, label
    assert legend_outside(figures[0], zoom.get_legend())
    runs = {str(tmp_path / "seed0"): {"points": [point("x", 0.1, 16.0) | {"steps": s, "wall_s": s / 100} for s in (100, 200)]}}
    curves.draw({"references": {"fsmc": point("fsmc", 0.17, 16.0)}, "runs": runs}, tmp_path / "curves.png", "test")
    lines = {line.get_label(): line.get_color() for line in figures[1].axes[0].lines}
    assert lines == {"seed0": agent_style("seed0").colour, "fsmc": agent_style("fsmc").colour}
    assert (tmp_path / "curves.pdf").is_file()
