"""Reading and writing recordings and detections, by file suffix."""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any, Final, Literal

from rimless.errors import RecordingError, RimlessError
from rimless.io._common import Contacts
from rimless.io.csvfile import iter_csv, read_contacts_csv, read_csv, write_contacts_csv, write_csv
from rimless.io.hdf5 import (
    iter_hdf5,
    read_contacts_hdf5,
    read_hdf5,
    write_contacts_hdf5,
    write_hdf5,
)
from rimless.io.layout import DEFAULT_COMPRESSION
from rimless.io.mapping import RecordingMapping, SignalSpec, load_mapping
from rimless.io.regularize import slice_recording
from rimless.io.rosbag import (
    read_contacts_rosbag,
    read_rosbag,
    write_contacts_rosbag,
    write_rosbag,
)
from rimless.recording import AttrValue, MotorTrace, Recording

__all__ = [
    "FORMATS",
    "Format",
    "detect_format",
    "iter_chunks",
    "read_contacts",
    "read_recording",
    "write_contacts",
    "write_recording",
]

Format = Literal["hdf5", "csv", "rosbag2", "mcap", "sqlite3"]
FORMATS: Final = ("hdf5", "csv", "rosbag2", "mcap", "sqlite3")
"""Output formats: ``rosbag2`` is a bag directory (MCAP storage), ``mcap`` / ``sqlite3`` one
storage file (``.mcap`` / ``.db3``)."""
_SUFFIXES: Final[Mapping[str, Format]] = {
    ".h5": "hdf5",
    ".hdf5": "hdf5",
    ".he5": "hdf5",
    ".csv": "csv",
    ".mcap": "mcap",
    ".db3": "sqlite3",
}


def detect_format(path: str | os.PathLike[str], *, format: str | None = None) -> Format:
    """The format of ``path``: ``format`` if given, else by suffix (a directory is rosbag2)."""
    if format is not None:
        if format not in FORMATS:
            raise RimlessError(f"{path}: unknown format {format!r}; use one of {FORMATS}")
        return format  # type: ignore[return-value]
    p = Path(path)
    fmt = _SUFFIXES.get(p.suffix.lower())
    if fmt is not None:
        return fmt
    if p.is_dir():
        return "rosbag2"
    raise RimlessError(
        f"{p}: cannot tell the format from the suffix {p.suffix!r}; use .h5, .csv, .mcap, .db3 "
        "or a rosbag2 directory"
    )


def _mapping(mapping: RecordingMapping | str | os.PathLike[str] | None) -> RecordingMapping | None:
    if mapping is None or isinstance(mapping, RecordingMapping):
        return mapping
    return load_mapping(mapping)


def _rescale(recording: Recording, mapping: RecordingMapping) -> Recording:
    """Apply a mapping's ``[defaults]`` units to a rosbag recording."""
    factors = {}
    for kind in ("current", "position", "velocity", "velocity_command"):
        raw = dict(mapping.defaults.get(kind, {}))
        spec = SignalSpec(
            dataset="",
            kind=kind,
            unit=str(raw.get("unit", "")),
            scale=float(raw.get("scale", 1.0)),
            counts_per_rev=raw.get("counts_per_rev"),
            gear_ratio=raw.get("gear_ratio"),
            side=str(raw.get("side", "wheel")),
        )
        factors[kind] = spec.factor(where=f"{mapping.source}: defaults.{kind}")
    if all(f == 1.0 for f in factors.values()):
        return recording
    motors = {
        m: MotorTrace(
            current_a=tr.current_a * factors["current"],
            position_rad=tr.position_rad * factors["position"],
            velocity_rad_s=tr.velocity_rad_s * factors["velocity"],
            enabled=tr.enabled,
            velocity_command_rad_s=None
            if tr.velocity_command_rad_s is None
            else tr.velocity_command_rad_s * factors["velocity_command"],
        )
        for m, tr in recording.motors.items()
    }
    return replace(recording, motors=motors)


def read_recording(
    path: str | os.PathLike[str],
    *,
    mapping: RecordingMapping | str | os.PathLike[str] | None = None,
) -> Recording:
    """Read a recording: HDF5 (``.h5``, ``.hdf5``), CSV, rosbag2 (``.mcap``, ``.db3``, a bag
    directory).

    Args:
        path: the file (or bag directory); opened read-only, never changed.
        mapping: for a non-canonical HDF5 layout (or rosbag2 topics and joint names): a
            :class:`RecordingMapping` or the path of a mapping TOML file.

    Returns:
        the recording as recorded (time stamps may be jittered or have gaps: see
        :func:`~rimless.io.regularize`).

    Raises:
        RecordingError: a missing or malformed file, dataset or mapping, naming file and
            dataset.
    """
    m = _mapping(mapping)
    fmt = detect_format(path)
    if fmt == "hdf5":
        return read_hdf5(path, mapping=m)
    if fmt == "csv":
        if m is not None:
            raise RecordingError(f"{path}: a mapping applies to HDF5 and rosbag2 input, not CSV")
        return read_csv(path)
    rec = read_rosbag(path, spec=None if m is None else m.rosbag)
    return rec if m is None else _rescale(rec, m)


def iter_chunks(
    path: str | os.PathLike[str],
    *,
    chunk_samples: int,
    mapping: RecordingMapping | str | os.PathLike[str] | None = None,
) -> Iterator[Recording]:
    """The recording in consecutive chunks of ``chunk_samples`` samples (the last may be
    shorter); concatenated they equal :func:`read_recording`.

    HDF5 is read in slices and CSV line by line, so files larger than memory can be processed;
    rosbag2 is read whole and then cut (its messages interleave several topics).
    """
    if chunk_samples < 1:
        raise ValueError(f"chunk_samples must be at least 1, got {chunk_samples}")
    m = _mapping(mapping)
    fmt = detect_format(path)
    if fmt == "hdf5":
        yield from iter_hdf5(path, chunk_samples=chunk_samples, mapping=m)
        return
    if fmt == "csv":
        yield from iter_csv(path, chunk_samples=chunk_samples)
        return
    rec = read_recording(path, mapping=m)
    for start in range(0, len(rec), chunk_samples):
        yield slice_recording(rec, start, start + chunk_samples)


def write_recording(
    path: str | os.PathLike[str],
    recording: Recording,
    *,
    force: bool = False,
    format: str | None = None,
    compression: str = DEFAULT_COMPRESSION,
) -> None:
    """Write a recording atomically: canonical HDF5, CSV or rosbag2 (by suffix or ``format``).

    ``compression`` (HDF5 only): ``"none"`` (default, contiguous: fastest to read), ``"lzf"``
    or ``"gzip"`` (level 4 + shuffle: smallest); see :func:`rimless.io.hdf5.dataset_options`.

    Raises:
        OutputExistsError: ``path`` exists and ``force`` is False.
    """
    fmt = detect_format(path, format=format)
    if fmt == "hdf5":
        write_hdf5(path, recording, force=force, compression=compression)
    elif fmt == "csv":
        write_csv(path, recording, force=force)
    else:
        write_rosbag(path, recording, force=force, storage=_storage(fmt))


def _storage(fmt: Format) -> str:
    return "sqlite3" if fmt == "sqlite3" else "mcap"


def write_contacts(
    path: str | os.PathLike[str],
    *,
    time_s: Any,
    contact: Mapping[str, Any],
    probability: Mapping[str, Any] | None = None,
    attrs: Mapping[str, AttrValue] | None = None,
    force: bool = False,
) -> None:
    """Write detections (``rimless detect`` output): ``.h5``, ``.csv`` or rosbag2 (``.mcap``).

    Args:
        time_s: sample times, s, strictly increasing.
        contact: motor id -> 0/1 per sample.
        probability: motor id -> contact probability in [0, 1] per sample (optional).
        attrs: provenance (flat scalars), stored in HDF5 and rosbag2 (not CSV).
        force: overwrite an existing output.
    """
    fmt = detect_format(path)
    kwargs: dict[str, Any] = {
        "time_s": time_s,
        "contact": contact,
        "probability": probability,
        "attrs": attrs,
        "force": force,
    }
    if fmt == "hdf5":
        write_contacts_hdf5(path, **kwargs)
    elif fmt == "csv":
        write_contacts_csv(path, **kwargs)
    else:
        write_contacts_rosbag(path, storage=_storage(fmt), **kwargs)


def read_contacts(path: str | os.PathLike[str]) -> Contacts:
    """Read detections written by :func:`write_contacts`."""
    fmt = detect_format(path)
    if fmt == "hdf5":
        return read_contacts_hdf5(path)
    if fmt == "csv":
        return read_contacts_csv(path)
    return read_contacts_rosbag(path)
