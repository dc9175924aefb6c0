"""One exception tree for the whole tool.

The CLI maps the two branches to exit codes (README, "Exit codes"):

* :class:`InputError` (exit 2): the user's input is wrong or unreadable: missing file,
  unknown format, corrupted or truncated log, missing channels, invalid configuration.
* :class:`AnalysisError` (exit 1): the input was read but the analysis could not be
  completed (a filter diverged, a simulation blew up, nothing to analyse).

Messages are written to be printed on one line and should name the file and the problem.
"""

from __future__ import annotations


class MaresError(Exception):
    """Base of every error this tool raises on purpose."""

    exit_code = 1


class InputError(MaresError):
    """Bad input: the user can fix it by giving other files or options."""

    exit_code = 2


class ConfigError(InputError):
    """A vehicle, analysis, mission or mapping file is invalid."""


class LogFormatError(InputError):
    """A log file cannot be decoded (unknown format, corrupted, truncated beyond use)."""


class FrameValidationError(InputError):
    """A frame does not satisfy the standard-frame declaration.

    ``problems`` lists every violation found, not only the first.
    """

    def __init__(self, message: str, problems: list[str] | None = None):
        super().__init__(message)
        self.problems = list(problems or [])


class OutputError(InputError):
    """An output cannot be written: it would overwrite an input, or the disk refused it."""


class MissingChannelError(InputError):
    """A stage needs frame columns the log does not provide."""


class AnalysisError(MaresError):
    """The input was valid but the analysis failed."""

    exit_code = 1
