"""Helpers shared by the readers and writers (private to :mod:`rimless.io`)."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rimless import __version__
from rimless._typing import FloatArray, UInt8Array
from rimless.errors import RecordingError, RimlessError
from rimless.recording import AttrValue

__all__ = [
    "Contacts",
    "attr_value",
    "check_binary",
    "check_finite",
    "check_time",
    "estimate_rate_hz",
    "guard",
    "provenance",
    "validate_contacts",
]


@dataclass(frozen=True, slots=True)
class Contacts:
    """Detections as :func:`~rimless.io.write_contacts` stores them.

    Attributes:
        time_s: seconds since recording start, strictly increasing.
        contact: motor id -> 0/1 per sample (uint8).
        probability: motor id -> contact probability in [0, 1] per sample, if stored.
        attrs: provenance (method, parameters, source recording, ...).
        source: the file it was read from.
    """

    time_s: FloatArray
    contact: Mapping[str, UInt8Array]
    probability: Mapping[str, FloatArray] = field(default_factory=dict)
    attrs: Mapping[str, AttrValue] = field(default_factory=dict)
    source: str = "<memory>"


@contextmanager
def guard(source: str, what: str = "cannot read") -> Iterator[None]:
    """Turn a library error (h5py, rosbags, csv, numpy) into a RecordingError naming ``source``."""
    try:
        yield
    except RimlessError:
        raise
    except (OSError, KeyError, ValueError, TypeError, IndexError, RuntimeError, EOFError) as exc:
        detail = str(exc) or type(exc).__name__
        raise RecordingError(f"{source}: {what}: {detail}") from exc


def attr_value(value: Any) -> AttrValue | None:
    """An HDF5 / JSON attribute as a flat scalar, or None if it is not one."""
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    if isinstance(value, np.ndarray):
        if value.shape == () or value.size == 1:
            value = value.reshape(()).item()
        else:
            return None
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    if isinstance(value, bool | int | float | str):
        return value
    return None


def provenance(source: str) -> dict[str, AttrValue]:
    """The attributes rimless adds to every file it writes."""
    return {"rimless_version": __version__, "rimless_source": source}


def check_finite(values: np.ndarray, *, source: str, key: str) -> None:
    """Raise a RecordingError naming the first NaN or inf sample."""
    if values.dtype.kind == "f" and not np.all(np.isfinite(values)):
        bad = int(np.flatnonzero(~np.isfinite(values))[0])
        raise RecordingError(f"{source}: {key}: sample {bad} is not finite ({values[bad]})")


def check_binary(values: np.ndarray, *, source: str, key: str) -> UInt8Array:
    """0/1 values as uint8; anything else is a RecordingError naming the sample."""
    check_finite(values, source=source, key=key)
    ok = (values == 0) | (values == 1)
    if not np.all(ok):
        bad = int(np.flatnonzero(~ok)[0])
        raise RecordingError(f"{source}: {key}: sample {bad} is {values[bad]!r}, not 0 or 1")
    return np.asarray(values, dtype=np.uint8)


def check_time(time_s: np.ndarray, *, source: str, key: str, offset: int = 0) -> None:
    """Finite and strictly increasing, or a RecordingError naming the sample."""
    check_finite(time_s, source=source, key=key)
    steps = np.diff(time_s)
    if steps.size and not np.all(steps > 0):
        i = int(np.flatnonzero(~(steps > 0))[0])
        kind = "duplicated" if steps[i] == 0 else "decreasing"
        raise RecordingError(
            f"{source}: {key}: time stamps not strictly increasing ({kind}) at sample "
            f"{offset + i + 1} ({time_s[i]!r} -> {time_s[i + 1]!r})"
        )


def estimate_rate_hz(time_s: np.ndarray) -> float:
    """The nominal rate from the median time step, rounded to 9 significant digits."""
    if time_s.size < 2:
        return 1.0
    step = float(np.median(np.diff(time_s)))
    if not step > 0:
        return 1.0
    return float(f"{1.0 / step:.9g}")


def validate_contacts(
    *,
    time_s: Any,
    contact: Mapping[str, Any],
    probability: Mapping[str, Any] | None,
    source: str,
) -> tuple[FloatArray, dict[str, UInt8Array], dict[str, FloatArray]]:
    """Check detections before writing them; returns them as arrays."""
    from rimless.io.layout import check_motor_id

    t = np.asarray(time_s, dtype=np.float64)
    if t.ndim != 1:
        raise RecordingError(f"{source}: time: expected a 1-D array, got shape {t.shape}")
    check_time(t, source=source, key="time")
    if not contact:
        raise RecordingError(f"{source}: contact: no motors")
    out_c: dict[str, UInt8Array] = {}
    for motor_id, values in contact.items():
        check_motor_id(motor_id, where=f"{source}: contact")
        v = np.asarray(values)
        if v.shape != t.shape:
            raise RecordingError(
                f"{source}: contact/{motor_id}: has shape {v.shape}, time has {t.shape}"
            )
        out_c[motor_id] = check_binary(v, source=source, key=f"contact/{motor_id}")
    out_p: dict[str, FloatArray] = {}
    for motor_id, values in (probability or {}).items():
        if motor_id not in out_c:
            raise RecordingError(
                f"{source}: contact_probability/{motor_id}: unknown motor id (not in contact)"
            )
        p = np.asarray(values, dtype=np.float64)
        if p.shape != t.shape:
            raise RecordingError(
                f"{source}: contact_probability/{motor_id}: has shape {p.shape}, time has {t.shape}"
            )
        check_finite(p, source=source, key=f"contact_probability/{motor_id}")
        if p.size and (p.min() < 0 or p.max() > 1):
            raise RecordingError(f"{source}: contact_probability/{motor_id}: outside [0, 1]")
        out_p[motor_id] = p
    return t, out_c, out_p
