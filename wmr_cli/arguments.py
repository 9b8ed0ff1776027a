"""The parser helpers every ``wmr`` subcommand shares: one argparse flavour (:class:`Parser`: a bad option is one line
and status 2, no abbreviations), the exit statuses, and the option types and groups used by more than one command.
"""

from __future__ import annotations

import argparse
import math

ENVIRONMENT_ERROR = 1
USAGE_ERROR = 2
AGENT_FAILED = 3
INTERRUPTED = 130


class Parser(argparse.ArgumentParser):
    """argparse, but a bad option gives one line on stderr (no usage block) and status 2, and an option is never
    read as a longer one it abbreviates (``--agent`` is not ``--agents``)."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        self.exit(USAGE_ERROR, f"{self.prog}: error: {message}\n")


def environment_failure(error: OSError) -> str:
    """One line for an OSError: its cause (``No space left on device``) and the file."""
    where = f" ({error.filename})" if error.filename else ""
    return f"{error.strerror or type(error).__name__}{where}"


def non_negative_numbers(text: str) -> list[float]:
    """A comma-separated option value of finite non-negative numbers (``wmr pareto --weights``, ``--difficulties``)."""
    try:
        levels = [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not levels or any(not 0.0 <= level < math.inf for level in levels):
        raise argparse.ArgumentTypeError(f"expected finite non-negative numbers, got {text!r}")
    return levels


def lambdas(text: str) -> list[float]:
    levels = non_negative_numbers(text)
    if len(set(levels)) != len(levels):
        raise argparse.ArgumentTypeError(f"expected distinct numbers, got {text!r}")
    return levels


def add_engine_arguments(command: argparse.ArgumentParser) -> None:
    """--ray, --ray-address, --num-cpus, --serial: where the work runs (:mod:`wmr_bench.engine`)."""
    command.add_argument("--ray", action="store_true", help="run on a local Ray instance (default: a pool of local processes)")
    command.add_argument("--ray-address", help="run on an existing Ray cluster, HOST:PORT or 'auto'")
    command.add_argument("--num-cpus", type=int, help="local worker processes, or CPUs of a local Ray instance (default: every CPU)")
    command.add_argument("--serial", action="store_true", help="run in this process")
