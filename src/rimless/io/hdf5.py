"""HDF5 recordings: the canonical layout and any other layout through a mapping.

Inputs are opened read-only (h5py mode ``"r"``) and read in slices, so :func:`iter_hdf5` works
on files larger than memory. The canonical layout is itself expressed as a mapping
(:func:`canonical_mapping`), so one reader serves both.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from rimless._typing import FloatArray
from rimless.errors import RecordingError
from rimless.io._common import (
    Contacts,
    attr_value,
    check_binary,
    check_finite,
    check_time,
    estimate_rate_hz,
    guard,
    provenance,
    validate_contacts,
)
from rimless.io.atomic import atomic_write
from rimless.io.layout import (
    COMPRESSIONS,
    DEFAULT_COMPRESSION,
    FORMAT_NAME,
    FORMAT_VERSION,
    MOTOR_OPTIONAL,
    MOTOR_REQUIRED,
    UNITS,
    check_motor_id,
)
from rimless.io.mapping import TIME_UNITS, RecordingMapping, SignalSpec, TimeSpec
from rimless.recording import AttrValue, MotorTrace, Recording

__all__ = [
    "CONTACTS_FORMAT_NAME",
    "canonical_mapping",
    "dataset_options",
    "is_canonical",
    "iter_hdf5",
    "open_hdf5",
    "read_contacts_hdf5",
    "read_hdf5",
    "write_contacts_hdf5",
    "write_hdf5",
]

CONTACTS_FORMAT_NAME = "rimless-contacts"
_RESERVED_ATTRS = frozenset({"sample_rate_hz", "format", "format_version"})
_SHARED_KINDS = ("current", "position", "velocity")  # read into one array per kind
_SAMPLES_FOR_RATE = 10_001


def open_hdf5(path: str | os.PathLike[str]) -> h5py.File:
    """Open an HDF5 file read-only; a missing, empty, truncated or corrupt file is an error."""
    p = Path(path)
    if not p.exists():
        raise RecordingError(f"{p}: does not exist")
    if p.is_dir():
        raise RecordingError(f"{p}: is a directory, not an HDF5 file")
    if p.stat().st_size == 0:
        raise RecordingError(f"{p}: is empty (0 bytes), not an HDF5 file")
    try:
        return h5py.File(p, "r")
    except (OSError, ValueError) as exc:
        raise RecordingError(
            f"{p}: not a readable HDF5 file (truncated or corrupt?): {exc}"
        ) from None


def is_canonical(f: h5py.File) -> bool:
    """Whether the file has the canonical ``/time`` or ``/motors``."""
    return "time" in f or "motors" in f


def canonical_mapping(f: h5py.File, *, source: str) -> RecordingMapping:
    """The canonical layout of an open file as a mapping (raises for a missing dataset)."""
    if "time" not in f:
        raise RecordingError(f"{source}: /time: missing dataset")
    if "motors" not in f or not isinstance(f["motors"], h5py.Group):
        raise RecordingError(f"{source}: /motors: missing group")
    motors: dict[str, dict[str, SignalSpec]] = {}
    for motor_id, group in f["motors"].items():
        check_motor_id(motor_id, where=f"{source}: /motors")
        if not isinstance(group, h5py.Group):
            raise RecordingError(f"{source}: /motors/{motor_id}: expected a group")
        signals = {}
        for kind in (*MOTOR_REQUIRED, *MOTOR_OPTIONAL):
            path = f"/motors/{motor_id}/{kind}"
            if kind in group:
                signals[kind] = SignalSpec(dataset=path, kind=kind)
            elif kind in MOTOR_REQUIRED:
                raise RecordingError(f"{source}: {path}: missing dataset")
        motors[motor_id] = signals
    if not motors:
        raise RecordingError(f"{source}: /motors: no motors")
    groups: dict[str, dict[str, SignalSpec]] = {}
    for kind, h5group in (
        ("contact", "contact"),
        ("contact_probability", "contact_probability"),
        ("ground_truth_contact", "ground_truth/contact"),
    ):
        groups[kind] = {}
        if h5group not in f:
            continue
        node = f[h5group]
        if not isinstance(node, h5py.Group):
            raise RecordingError(f"{source}: /{h5group}: expected a group of per-motor datasets")
        for motor_id in node:
            check_motor_id(motor_id, where=f"{source}: /{h5group}")
            if motor_id not in motors:
                raise RecordingError(
                    f"{source}: /{h5group}/{motor_id}: unknown motor id (not in /motors: "
                    f"{sorted(motors)})"
                )
            groups[kind][motor_id] = SignalSpec(dataset=f"/{h5group}/{motor_id}", kind=kind)
    rate = f.attrs.get("sample_rate_hz")
    rate_hz = None
    if rate is not None:
        value = attr_value(rate)
        if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
            raise RecordingError(f"{source}: attribute sample_rate_hz: not a positive number")
        rate_hz = float(value)
    return RecordingMapping(
        time=TimeSpec(dataset="/time", relative=False),
        motors=motors,
        contact=groups["contact"],
        contact_probability=groups["contact_probability"],
        ground_truth_contact=groups["ground_truth_contact"],
        valid=SignalSpec(dataset="/valid", kind="valid") if "valid" in f else None,
        sample_rate_hz=rate_hz,
        source=source,
    )


@dataclass(frozen=True, slots=True)
class _Column:
    spec: SignalSpec | TimeSpec
    dataset: h5py.Dataset
    factor: float

    def read(self, start: int, stop: int) -> np.ndarray:
        spec = self.spec
        if spec.field is not None:
            return np.asarray(self.dataset.fields(spec.field)[start:stop])
        if spec.column is not None:
            return np.asarray(self.dataset[start:stop, spec.column])
        return np.asarray(self.dataset[start:stop])


def _resolve(f: h5py.File, spec: SignalSpec | TimeSpec, *, source: str) -> h5py.Dataset:
    where = spec.describe()
    if spec.dataset not in f:
        raise RecordingError(f"{source}: {where}: no such dataset (the mapping points nowhere)")
    ds = f[spec.dataset]
    if not isinstance(ds, h5py.Dataset):
        raise RecordingError(f"{source}: {where}: is a group, not a dataset")
    if spec.field is not None:
        names = ds.dtype.names or ()
        if spec.field not in names:
            raise RecordingError(
                f"{source}: {where}: no field {spec.field!r} (fields: {list(names)})"
            )
        if ds.ndim != 1:
            raise RecordingError(f"{source}: {where}: expected a 1-D table, got shape {ds.shape}")
        dtype = ds.dtype.fields[spec.field][0]
    elif spec.column is not None:
        if ds.ndim != 2:
            raise RecordingError(
                f"{source}: {where}: a column needs a 2-D dataset, got shape {ds.shape}"
            )
        if spec.column >= ds.shape[1]:
            raise RecordingError(f"{source}: {where}: has only {ds.shape[1]} columns")
        dtype = ds.dtype
    else:
        if ds.ndim != 1:
            hint = " (give column = ...)" if ds.ndim == 2 else ""
            raise RecordingError(
                f"{source}: {where}: expected a 1-D dataset, got shape {ds.shape}{hint}"
            )
        dtype = ds.dtype
    if dtype.kind not in "biuf" or dtype.shape != ():
        names = f" (fields: {list(dtype.names)}; give field = ...)" if dtype.names else ""
        raise RecordingError(f"{source}: {where}: dtype {dtype} is not numeric{names}")
    return ds


class _H5Reader:
    """Resolved columns of one open file; reads slices as Recordings."""

    def __init__(self, f: h5py.File, mapping: RecordingMapping, *, source: str) -> None:
        self.source = source
        self.mapping = mapping
        t = mapping.time
        assert t is not None
        self.time = _Column(t, _resolve(f, t, source=source), 1.0)
        self.n = int(self.time.dataset.shape[0])
        self.columns: dict[tuple[str, str], _Column] = {}
        for motor_id, signals in mapping.motors.items():
            for kind, spec in signals.items():
                self.columns[(motor_id, kind)] = self._column(f, spec)
        for group in ("contact", "contact_probability", "ground_truth_contact"):
            for motor_id, spec in getattr(mapping, group).items():
                self.columns[(motor_id, group)] = self._column(f, spec)
        self.valid = None if mapping.valid is None else self._column(f, mapping.valid)
        self.attrs: dict[str, AttrValue] = {}
        for key, value in f.attrs.items():
            v = attr_value(value)
            if v is not None and key not in _RESERVED_ATTRS:
                self.attrs[key] = v
        self.t0: Any = None
        if t.relative and self.n:
            self.t0 = self.time.read(0, 1)[0]
        head = self._time(0, min(self.n, _SAMPLES_FOR_RATE))
        self.rate_hz = mapping.sample_rate_hz or estimate_rate_hz(head)

    def _column(self, f: h5py.File, spec: SignalSpec) -> _Column:
        ds = _resolve(f, spec, source=self.source)
        n = int(self.time.dataset.shape[0])
        if ds.shape[0] != n:
            raise RecordingError(
                f"{self.source}: {spec.describe()}: has {ds.shape[0]} samples, the time "
                f"{self.time.spec.describe()} has {n}"
            )
        return _Column(spec, ds, spec.factor(where=f"{self.source}: {spec.describe()}"))

    def _time(self, start: int, stop: int) -> FloatArray:
        spec = self.time.spec
        assert isinstance(spec, TimeSpec)
        raw = self.time.read(start, stop)
        where = spec.describe()
        check_finite(raw, source=self.source, key=where)
        if spec.relative and self.t0 is not None:
            if raw.dtype.kind in "iu":
                raw = raw.astype(np.int64) - np.int64(self.t0)
            else:
                raw = raw.astype(np.float64) - float(self.t0)
        values = np.asarray(raw, dtype=np.float64)
        if spec.unit == "index":
            assert spec.rate_hz
            return values / spec.rate_hz
        factor = TIME_UNITS[spec.unit]
        return values if factor == 1.0 else values * factor  # x * 1.0 is x: no copy

    def _signal(self, col: _Column, start: int, stop: int) -> np.ndarray:
        raw = col.read(start, stop)
        spec = col.spec
        assert isinstance(spec, SignalSpec)
        where = spec.describe()
        if spec.kind in ("enabled", "contact", "ground_truth_contact", "valid"):
            return check_binary(raw, source=self.source, key=where)
        check_finite(raw, source=self.source, key=where)
        # asarray: no copy when the file already holds float64 (the canonical layout)
        values = np.asarray(raw, dtype=np.float64)
        if col.factor != 1.0:
            values = values * col.factor
        if (
            spec.kind == "contact_probability"
            and values.size
            and not (values.min() >= 0 and values.max() <= 1)
        ):
            raise RecordingError(f"{self.source}: {where}: probability outside [0, 1]")
        return values

    def _signal_into(self, col: _Column, start: int, stop: int, out: FloatArray) -> FloatArray:
        """:meth:`_signal` of a float signal, read into ``out`` (a contiguous row)."""
        spec = col.spec
        assert isinstance(spec, SignalSpec)
        ds = col.dataset
        if spec.field is None and spec.column is None and ds.dtype == np.float64 and stop > start:
            ds.read_direct(out, source_sel=np.s_[start:stop])  # no intermediate array
        else:
            out[...] = col.read(start, stop)
        check_finite(out, source=self.source, key=spec.describe())
        if col.factor != 1.0:
            out *= col.factor
        return out

    def _float_columns(self, start: int, stop: int) -> dict[tuple[str, str], FloatArray]:
        """current, position and velocity of every motor, each kind read into one
        ``(motors, samples)`` array whose rows are the motors' traces: consumers that want
        the motors side by side (:func:`rimless.detect.stream_input`) then view it, no copy."""
        out: dict[tuple[str, str], FloatArray] = {}
        motors = list(self.mapping.motors)
        for kind in _SHARED_KINDS:
            ids = [m for m in motors if kind in self.mapping.motors[m]]
            if not ids:
                continue
            buf = np.empty((len(ids), stop - start), dtype=np.float64)
            for j, motor_id in enumerate(ids):
                col = self.columns[(motor_id, kind)]
                out[(motor_id, kind)] = self._signal_into(col, start, stop, buf[j])
        return out

    def read(self, start: int, stop: int) -> Recording:
        t = self._time(start, stop)
        check_time(t, source=self.source, key=self.time.spec.describe(), offset=start)
        motors = {}
        shared = self._float_columns(start, stop)
        for motor_id, signals in self.mapping.motors.items():
            values = {
                k: shared[(motor_id, k)]
                if (motor_id, k) in shared
                else self._signal(self.columns[(motor_id, k)], start, stop)
                for k in signals
            }
            enabled = values.get("enabled")
            motors[motor_id] = MotorTrace(
                current_a=values["current"],
                position_rad=values["position"],
                velocity_rad_s=values["velocity"],
                enabled=None if enabled is None else _as_bool(enabled),
                velocity_command_rad_s=values.get("velocity_command"),
            )
        groups: dict[str, dict[str, np.ndarray]] = {}
        for group in ("contact", "contact_probability", "ground_truth_contact"):
            groups[group] = {
                m: self._signal(self.columns[(m, group)], start, stop)
                for m in getattr(self.mapping, group)
            }
        valid = None if self.valid is None else self._signal(self.valid, start, stop)
        return Recording(
            time_s=t,
            sample_rate_hz=self.rate_hz,
            motors=motors,
            contact=groups["contact"],
            contact_probability=groups["contact_probability"],
            ground_truth_contact=groups["ground_truth_contact"],
            valid=None if valid is None else _as_bool(valid),
            attrs=self.attrs,
            source=self.source,
        )


def _as_bool(values: np.ndarray) -> np.ndarray:
    """0/1 uint8 (checked by ``check_binary``) as bool: a view of the fresh read, no copy."""
    if values.dtype == np.uint8 and values.flags.c_contiguous:
        return values.view(np.bool_)
    return values.astype(bool)


def _reader(f: h5py.File, mapping: RecordingMapping | None, *, source: str) -> _H5Reader:
    if mapping is None:
        if not is_canonical(f):
            raise RecordingError(
                f"{source}: not in the canonical layout (no /time and /motors); describe its "
                f"layout in a mapping file: rimless inspect {source} --propose-mapping MAP.toml"
            )
        mapping = canonical_mapping(f, source=source)
    elif mapping.time is None or not mapping.motors:
        raise RecordingError(
            f"{source}: the mapping {mapping.source} has no [time] and [motors] tables (a "
            "rosbag-only mapping cannot describe an HDF5 file)"
        )
    return _H5Reader(f, mapping, source=source)


def read_hdf5(
    path: str | os.PathLike[str], *, mapping: RecordingMapping | None = None
) -> Recording:
    """Read a whole HDF5 recording (canonical, or any layout with a mapping)."""
    source = str(path)
    with open_hdf5(path) as f, guard(source):
        reader = _reader(f, mapping, source=source)
        return reader.read(0, reader.n)


def iter_hdf5(
    path: str | os.PathLike[str],
    *,
    chunk_samples: int,
    mapping: RecordingMapping | None = None,
) -> Iterator[Recording]:
    """Read an HDF5 recording ``chunk_samples`` samples at a time (HDF5 slices)."""
    if chunk_samples < 1:
        raise ValueError(f"chunk_samples must be at least 1, got {chunk_samples}")
    source = str(path)
    with open_hdf5(path) as f:
        with guard(source):
            reader = _reader(f, mapping, source=source)
        last: float | None = None
        for start in range(0, reader.n, chunk_samples):
            with guard(source):
                chunk = reader.read(start, min(start + chunk_samples, reader.n))
            if last is not None and not chunk.time_s[0] > last:
                raise RecordingError(
                    f"{source}: {reader.time.spec.describe()}: time stamps not strictly "
                    f"increasing at sample {start}"
                )
            last = float(chunk.time_s[-1])
            yield chunk


def dataset_options(compression: str, size: int) -> dict[str, Any]:
    """``create_dataset`` keywords of a dataset of ``size`` samples with ``compression``.

    ``"none"``: contiguous, uncompressed (HDF5 reads a slice straight into the numpy buffer);
    ``"lzf"``: chunked, shuffle + LZF; ``"gzip"``: chunked, shuffle + gzip level 4 (the smallest
    files, about 20 times slower to read). Empty datasets are never chunked.
    """
    if compression not in COMPRESSIONS:
        raise RecordingError(f"compression: must be one of {', '.join(COMPRESSIONS)}")
    if compression == "none" or size == 0:
        return {}
    if compression == "lzf":
        return {"compression": "lzf", "shuffle": True, "chunks": True}
    return {"compression": "gzip", "compression_opts": 4, "shuffle": True, "chunks": True}


def _dataset(
    group: h5py.Group,
    name: str,
    data: np.ndarray,
    *,
    units: str,
    compression: str = DEFAULT_COMPRESSION,
) -> None:
    kwargs = dataset_options(compression, data.size)
    ds = group.create_dataset(name, data=data, **kwargs)
    ds.attrs["units"] = units


def _root_attrs(f: h5py.File, attrs: Mapping[str, AttrValue]) -> None:
    for key, value in attrs.items():
        if key in _RESERVED_ATTRS:
            continue
        if attr_value(value) is None:
            raise RecordingError(f"attrs[{key!r}]: {value!r} is not a flat scalar")
        f.attrs[key] = value


def write_hdf5(
    path: str | os.PathLike[str],
    recording: Recording,
    *,
    force: bool = False,
    compression: str = DEFAULT_COMPRESSION,
) -> None:
    """Write a recording in the canonical layout, atomically.

    ``compression``: ``"none"`` (default: contiguous datasets, the fastest to read; noisy
    currents and encoder positions shrink by only about a third under gzip), ``"lzf"`` or
    ``"gzip"`` (see :func:`dataset_options`). Readers accept all three.
    """
    c = compression
    dataset_options(c, 0)  # check it before creating the file
    with atomic_write(path, force=force) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT_NAME
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["sample_rate_hz"] = float(recording.sample_rate_hz)
        _root_attrs(f, {**recording.attrs, **provenance(recording.source)})
        _dataset(
            f,
            "time",
            np.asarray(recording.time_s, dtype=np.float64),
            units=UNITS["time"],
            compression=c,
        )
        motors = f.create_group("motors")
        for motor_id in recording.motor_ids:
            trace = recording.motors[motor_id]
            g = motors.create_group(motor_id)
            _dataset(
                g,
                "current",
                trace.current_a.astype(np.float64),
                units=UNITS["current"],
                compression=c,
            )
            _dataset(
                g, "position", trace.position_rad.astype(np.float64), units="rad", compression=c
            )
            _dataset(
                g, "velocity", trace.velocity_rad_s.astype(np.float64), units="rad/s", compression=c
            )
            if trace.enabled is not None:
                _dataset(g, "enabled", trace.enabled.astype(np.uint8), units="1", compression=c)
            if trace.velocity_command_rad_s is not None:
                cmd = trace.velocity_command_rad_s.astype(np.float64)
                _dataset(g, "velocity_command", cmd, units="rad/s", compression=c)
        for name, values, dtype in (
            ("contact", recording.contact, np.uint8),
            ("contact_probability", recording.contact_probability, np.float32),
            ("ground_truth/contact", recording.ground_truth_contact, np.uint8),
        ):
            if values:
                g = f.require_group(name)
                for motor_id in sorted(values):
                    _dataset(
                        g,
                        motor_id,
                        np.asarray(values[motor_id]).astype(dtype),
                        units="1",
                        compression=c,
                    )
        if recording.valid is not None:
            _dataset(f, "valid", recording.valid.astype(np.uint8), units="1", compression=c)


def write_contacts_hdf5(
    path: str | os.PathLike[str],
    *,
    time_s: Any,
    contact: Mapping[str, Any],
    probability: Mapping[str, Any] | None = None,
    attrs: Mapping[str, AttrValue] | None = None,
    force: bool = False,
) -> None:
    """Write detections: ``/time``, ``/contact/<id>``, ``/contact_probability/<id>``."""
    t, c, p = validate_contacts(
        time_s=time_s, contact=contact, probability=probability, source=str(path)
    )
    with atomic_write(path, force=force) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = CONTACTS_FORMAT_NAME
        f.attrs["format_version"] = FORMAT_VERSION
        rate = (attrs or {}).get("sample_rate_hz")
        f.attrs["sample_rate_hz"] = (
            float(rate) if isinstance(rate, int | float) else estimate_rate_hz(t)
        )
        _root_attrs(f, {**(attrs or {}), "rimless_version": provenance("")["rimless_version"]})
        _dataset(f, "time", t, units="s")
        g = f.create_group("contact")
        for motor_id in sorted(c):
            _dataset(g, motor_id, c[motor_id], units="1")
        if p:
            g = f.create_group("contact_probability")
            for motor_id in sorted(p):
                _dataset(g, motor_id, p[motor_id].astype(np.float32), units="1")


def read_contacts_hdf5(path: str | os.PathLike[str]) -> Contacts:
    """Read a file written by :func:`write_contacts_hdf5` (or a recording's detections)."""
    source = str(path)
    with open_hdf5(path) as f, guard(source):
        if "time" not in f:
            raise RecordingError(f"{source}: /time: missing dataset")
        if "contact" not in f or not isinstance(f["contact"], h5py.Group):
            raise RecordingError(f"{source}: /contact: missing group")
        t = np.asarray(f["time"][()], dtype=np.float64)
        contact = {m: np.asarray(ds[()]) for m, ds in f["contact"].items()}
        prob = {}
        if "contact_probability" in f:
            prob = {m: np.asarray(ds[()]) for m, ds in f["contact_probability"].items()}
        attrs = {
            k: v
            for k, raw in f.attrs.items()
            if (v := attr_value(raw)) is not None and k not in ("format", "format_version")
        }
    t, c, p = validate_contacts(time_s=t, contact=contact, probability=prob, source=source)
    return Contacts(time_s=t, contact=c, probability=p, attrs=attrs, source=source)
