"""Exceptions that carry a one-line, user-facing message.

The CLI turns :class:`UsageError` (and its subclasses) into a single line on standard
error and exit status 2; nothing else should reach the user as a traceback.
"""

from __future__ import annotations


class CmommtError(Exception):
    """Base class for all errors raised on purpose by cmommt."""


class UsageError(CmommtError):
    """Bad input from the user: a config value, a flag, a file.  Exit status 2."""


class ConfigError(UsageError, ValueError):
    """A configuration field has a value outside its allowed range.

    Parameters
    ----------
    field:
        Dotted name of the offending field, as the user wrote it (``scenario.n_robots``).
    message:
        What is allowed, e.g. ``"must be an integer >= 1, got -3"``.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")

