"""Names of the canonical recording layout (``docs/recording-format.md``) and motor ids."""

from __future__ import annotations

import re
from collections.abc import Mapping
from types import MappingProxyType
from typing import Final

from rimless.errors import RecordingError

__all__ = [
    "COMPRESSIONS",
    "DEFAULT_COMPRESSION",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "MOTOR_ID_PATTERN",
    "MOTOR_OPTIONAL",
    "MOTOR_REQUIRED",
    "PER_MOTOR_GROUPS",
    "SCOUT_MOTOR_IDS",
    "SCOUT_MOTOR_POSITIONS",
    "UNITS",
    "check_motor_id",
]

FORMAT_NAME: Final = "rimless-recording"
FORMAT_VERSION: Final = 1

COMPRESSIONS: Final = ("none", "lzf", "gzip")
"""Dataset compressions :func:`rimless.io.write_recording` offers for HDF5 (readers take any)."""
DEFAULT_COMPRESSION: Final = "none"
"""Contiguous, uncompressed datasets: a slice is read straight into memory, over 20 times
faster than gzip, which shrinks noisy currents and encoder positions by only about a third."""

MOTOR_REQUIRED: Final = ("current", "position", "velocity")
"""Datasets every ``/motors/<id>`` group has."""
MOTOR_OPTIONAL: Final = ("enabled", "velocity_command")
"""Datasets a ``/motors/<id>`` group may have."""
PER_MOTOR_GROUPS: Final = ("contact", "contact_probability", "ground_truth/contact")
"""Groups holding one dataset per motor id, beside ``/motors``."""

UNITS: Final[Mapping[str, str]] = MappingProxyType(
    {
        "time": "s",
        "current": "A",
        "position": "rad",
        "velocity": "rad/s",
        "velocity_command": "rad/s",
        "enabled": "1",
        "contact": "1",
        "contact_probability": "1",
        "ground_truth/contact": "1",
        "valid": "1",
    }
)
"""The ``units`` attribute rimless writes on each canonical dataset."""

SCOUT_MOTOR_IDS: Final = ("01", "02", "03", "04", "05", "06")
SCOUT_MOTOR_POSITIONS: Final[Mapping[str, tuple[str, str]]] = MappingProxyType(
    {
        "01": ("front", "left"),
        "02": ("front", "right"),
        "03": ("middle", "left"),
        "04": ("middle", "right"),
        "05": ("rear", "left"),
        "06": ("rear", "right"),
    }
)
"""SCOUT motor id -> (axle, side): odd ids on the left."""

MOTOR_ID_PATTERN: Final = re.compile(r"^[A-Za-z0-9][A-Za-z0-9-]*$")
"""A motor id: letters, digits and '-' (no '/' or '_', so HDF5 paths and CSV names parse)."""


def check_motor_id(motor_id: str, *, where: str) -> str:
    """Return ``motor_id`` if it is a valid id, else raise a RecordingError naming ``where``."""
    if not isinstance(motor_id, str) or not MOTOR_ID_PATTERN.match(motor_id):
        raise RecordingError(
            f"{where}: invalid motor id {motor_id!r} (letters, digits and '-' only)"
        )
    return motor_id
