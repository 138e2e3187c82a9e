"""One small error hierarchy: every failure the tool reports to a user is one of these."""
from __future__ import annotations


class CdpmError(Exception):
    """Base class of all errors raised by cdpm_nlp."""


class ScenarioError(CdpmError, ValueError):
    """A robot, scenario or setting is malformed or inconsistent.

    ``field`` names the offending entry (``cables[1].EA``), ``reason`` says why.
    """

    def __init__(self, field: str, reason: str) -> None:
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}" if field else reason)


class UsageError(CdpmError, ValueError):
    """A command-line flag or API argument is invalid."""


class OutputError(CdpmError, OSError):
    """A result file could not be written."""
