"""The project's error types.

Every failure the user can cause (a bad parameter file, a malformed recording, a mapping that
points nowhere, an output that already exists) raises a subclass of :class:`RimlessError` whose
message names the file and the key or dataset. The command line turns these into one line on
stderr and a non-zero exit, never a traceback.
"""

from __future__ import annotations

__all__ = [
    "OutputExistsError",
    "ParameterError",
    "RecordingError",
    "RimlessError",
]


class RimlessError(Exception):
    """Base class of every error rimless raises on bad input."""


class ParameterError(RimlessError, ValueError):
    """A parameter file or value is invalid (missing or unknown key, wrong type, bad range)."""


class RecordingError(RimlessError, ValueError):
    """A recording is malformed (missing dataset, wrong shape, NaN, bad timestamps, ...)."""


class OutputExistsError(RimlessError, FileExistsError):
    """An output file exists and ``force`` was not given."""
