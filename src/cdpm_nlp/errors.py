"""One small error hierarchy: every failure the tool reports to a user is one of these."""
from __future__ import annotations


class CdpmError(Exception):
    """Base class of all errors raised by cdpm_nlp."""


class ScenarioError(CdpmError, ValueError):
    """A robot, scenario or setting is malformed or inconsistent.

    ``field`` names the offending entry (``cable 2.EA``), ``reason`` says why, ``file`` (when the
    scenario came from one) the file: the message then starts with its name.
    """

    def __init__(self, field: str, reason: str, file: str | None = None) -> None:
        self.field = field
        self.reason = reason
        self.file = file
        text = f"{field}: {reason}" if field else reason
        super().__init__(f"{file}: {text}" if file and file != field else text)


class UsageError(CdpmError, ValueError):
    """A command-line flag or API argument is invalid."""


class OutputError(CdpmError, OSError):
    """A result file could not be written."""
