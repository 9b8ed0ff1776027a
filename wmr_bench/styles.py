"""One order and one look per agent, the same in every panel and every figure (bench, paper, pareto, curves).

An agent's style is a function of its name alone, so it is the same in every run whatever the other agents:

- a registered agent (``wmr_baselines.AGENTS``) takes the colour of its place in the registry from
  :data:`REGISTERED_PALETTE` (matplotlib's tab10), a filled marker, a solid line;
- a tuned variant (``fsmc-tuned``, ``fsmc-tuned-lam0.01``: ``wmr_baselines.tuned``) takes a shade of its
  agent's colour (darker for mean-IAE gains, lighter for a front point: :data:`SHADES`), so agent and
  twin are told apart in every panel, even where line styles blur (many crossing lines, small markers),
  a hollow marker and a dashed (mean-IAE gains) or dotted (a front point) line;
- any other name (``wmr bench --model NAME=DIR``, a ``wmr pareto`` weight, a learning-curve run)
  takes a colour of :data:`OTHER_PALETTE` chosen by the CRC-32 of its name, and a square marker.

:func:`agent_order` sorts any list of agents the same way everywhere: the registered agents in registry
order, each followed by its tuned variants, then every other name alphabetically. Nothing here imports
matplotlib: a style is plain data for its keyword arguments.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterable
from dataclasses import dataclass

REGISTERED_PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
"""matplotlib's tab10, one colour per registered agent in registry order (cycled beyond ten)."""
OTHER_PALETTE = ("#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173", "#3182bd", "#e6550d", "#31a354", "#756bb1", "#636363",
                 "#17becf", "#bcbd22")  # fmt: skip
"""Colours of agents that are not registered (tab20b/tab20c's dark shades), picked by the CRC-32 of the name."""


MAX_SMALL_MULTIPLES = 8
"""Most agents of a small-multiples figure (the control signals; ``wmr bench --plot-agents`` picks them)."""
SHADES = {"--": ("#000000", 0.45), ":": ("#ffffff", 0.45)}
"""A tuned variant's line style -> (the colour its agent's colour is mixed with, the weight of that colour)."""


def shade(colour: str, toward: str, weight: float) -> str:
    """``colour`` mixed with ``toward`` (both '#rrggbb'), ``weight`` of the latter."""
    mixed = [round((1 - weight) * int(colour[i : i + 2], 16) + weight * int(toward[i : i + 2], 16)) for i in (1, 3, 5)]
    return "#" + "".join(f"{channel:02x}" for channel in mixed)


@dataclass(frozen=True)
class Style:
    """How one agent is drawn: colour, line style, marker, and whether the marker is filled."""

    colour: str
    linestyle: str
    marker: str
    filled: bool

    @property
    def face(self) -> str:
        """The marker's face colour: the agent's colour, or white for a hollow marker."""
        return self.colour if self.filled else "white"


def _registered() -> tuple[str, ...]:
    import wmr_baselines

    return tuple(wmr_baselines.AGENTS)


def split_variant(name: str) -> tuple[str, str]:
    """(agent, variant) of a tuned name: ``("fsmc", "-tuned")`` for ``fsmc-tuned``, ``("fsmc", "-tuned-lam0.01")`` for a
    front point, ``(name, "")`` for anything else (a registered agent's base name, or an unregistered name)."""
    from wmr_baselines.tuned import SUFFIX

    agent, found, rest = name.partition(SUFFIX)
    if found and agent in _registered():
        return agent, SUFFIX + rest
    return name, ""


def agent_style(name: str) -> Style:
    """The style of agent ``name`` (module docstring)."""
    agent, variant = split_variant(name)
    registered = _registered()
    if agent in registered:
        colour = REGISTERED_PALETTE[registered.index(agent) % len(REGISTERED_PALETTE)]
        if not variant:
            return Style(colour, "-", "o", True)
        linestyle = "--" if variant.count("-") == 1 else ":"
        return Style(shade(colour, *SHADES[linestyle]), linestyle, "o", False)
    return Style(OTHER_PALETTE[zlib.crc32(name.encode()) % len(OTHER_PALETTE)], "-", "s", True)


def _order_key(name: str) -> tuple[int, int, str, str]:
    agent, variant = split_variant(name)
    registered = _registered()
    if agent in registered:
        return (0, registered.index(agent), variant, "")
    return (1, 0, "", name)


def agent_order(agents: Iterable[str]) -> list[str]:
    """``agents`` (duplicates dropped) in the one order of every figure (module docstring)."""
    return sorted(dict.fromkeys(agents), key=_order_key)


def agent_styles(agents: Iterable[str]) -> dict[str, Style]:
    """Agent -> style, in :func:`agent_order`."""
    return {name: agent_style(name) for name in agent_order(agents)}
