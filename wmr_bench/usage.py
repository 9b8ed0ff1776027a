"""A user's bad choice: :class:`UsageError`, and the one-line wording its messages share.

The command line (:mod:`wmr_cli`) prints a UsageError's message and exits with status 2.
"""

from __future__ import annotations

import difflib
from typing import Any


class UsageError(ValueError):
    """A bad command-line choice; its message is one line naming the valid choices."""


def did_you_mean(name: str, choices: Any) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``choices`` (difflib), else ``''``."""
    close = difflib.get_close_matches(str(name), [str(choice) for choice in choices], n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def one_line(error: BaseException) -> str:
    """An error's message on one line (its whitespace runs collapsed)."""
    return " ".join(str(error).split())
