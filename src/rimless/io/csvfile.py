"""CSV recordings and detections: one ``time`` column, then ``<id>_<signal>`` columns.

Columns (any order; motor ids as in the HDF5 layout):

- ``time``: seconds since recording start (required, first by convention);
- ``<id>_current`` (A), ``<id>_position`` (rad), ``<id>_velocity`` (rad/s): required per motor;
- optional ``<id>_enabled``, ``<id>_velocity_command`` (rad/s), ``<id>_contact``,
  ``<id>_contact_probability``, ``<id>_ground_truth_contact``, and ``valid``.

CSV has no attributes: the sample rate is estimated from the median time step (rounded to nine
significant digits) and ``attrs`` are not stored. Floats are written with 17 significant
digits, so every value survives a round trip exactly.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, Final, TextIO

import numpy as np

from rimless.errors import RecordingError
from rimless.io._common import (
    Contacts,
    check_binary,
    check_finite,
    check_time,
    estimate_rate_hz,
    guard,
    validate_contacts,
)
from rimless.io.atomic import atomic_write
from rimless.io.layout import check_motor_id
from rimless.recording import AttrValue, MotorTrace, Recording

__all__ = [
    "CSV_SUFFIXES",
    "iter_csv",
    "read_contacts_csv",
    "read_csv",
    "write_contacts_csv",
    "write_csv",
]

CSV_SUFFIXES: Final = (
    "ground_truth_contact",
    "contact_probability",
    "velocity_command",
    "current",
    "position",
    "velocity",
    "enabled",
    "contact",
)
"""Per-motor column suffixes, longest match first."""
_BINARY: Final = frozenset({"enabled", "contact", "ground_truth_contact"})
_TIME_NAMES: Final = ("time", "time_s")


def _parse_header(
    header: Sequence[str], *, source: str
) -> tuple[int, dict[tuple[str, str], int], int | None]:
    names = [h.strip() for h in header]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise RecordingError(f"{source}: header: duplicated column(s) {dup}")
    time_col = next((i for i, n in enumerate(names) if n in _TIME_NAMES), None)
    if time_col is None:
        raise RecordingError(f"{source}: header: no 'time' column (got {names[:8]})")
    columns: dict[tuple[str, str], int] = {}
    valid_col = None
    for i, name in enumerate(names):
        if i == time_col:
            continue
        if name == "valid":
            valid_col = i
            continue
        for suffix in CSV_SUFFIXES:
            if name.endswith("_" + suffix) and len(name) > len(suffix) + 1:
                motor_id = name[: -len(suffix) - 1]
                check_motor_id(motor_id, where=f"{source}: column {name!r}")
                columns[(motor_id, suffix)] = i
                break
        else:
            raise RecordingError(
                f"{source}: column {name!r}: not 'time', 'valid' or '<id>_<signal>' with "
                f"<signal> in {sorted(CSV_SUFFIXES)}"
            )
    motor_ids = {m for m, _ in columns}
    for motor_id in sorted(motor_ids):
        missing = [k for k in ("current", "position", "velocity") if (motor_id, k) not in columns]
        if missing:
            if len(missing) == 3:
                raise RecordingError(
                    f"{source}: columns for unknown motor id {motor_id!r} (no "
                    f"{motor_id}_current/_position/_velocity)"
                )
            raise RecordingError(
                f"{source}: column(s) {[f'{motor_id}_{k}' for k in missing]}: missing"
            )
    if not motor_ids:
        raise RecordingError(f"{source}: header: no motor columns ('<id>_current', ...)")
    return time_col, columns, valid_col


def _rows(
    reader: Iterator[list[str]], n_cols: int, count: int, *, source: str, line0: int
) -> np.ndarray:
    rows: list[list[float]] = []
    for row in reader:
        if not row or (len(row) == 1 and not row[0].strip()):
            continue
        if len(row) != n_cols:
            raise RecordingError(
                f"{source}: line {line0 + len(rows) + 1}: {len(row)} fields, header has {n_cols}"
            )
        try:
            rows.append([float(v) for v in row])
        except ValueError:
            bad = next(v for v in row if not _is_float(v))
            raise RecordingError(
                f"{source}: line {line0 + len(rows) + 1}: {bad!r} is not a number"
            ) from None
        if len(rows) >= count:
            break
    return np.asarray(rows, dtype=np.float64).reshape(len(rows), n_cols)


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


class _CsvChunks:
    def __init__(self, fh: TextIO, *, source: str) -> None:
        self.source = source
        self.reader = csv.reader(fh)
        try:
            header = next(self.reader)
        except StopIteration:
            raise RecordingError(f"{source}: empty file (no header)") from None
        self.n_cols = len(header)
        self.time_col, self.columns, self.valid_col = _parse_header(header, source=source)
        self.line = 1
        self.rate_hz: float | None = None
        self.last_t: float | None = None

    def next_block(self, count: int) -> np.ndarray:
        block = _rows(self.reader, self.n_cols, count, source=self.source, line0=self.line)
        self.line += block.shape[0]
        return block

    def to_recording(self, block: np.ndarray, *, offset: int) -> Recording:
        source = self.source
        t = block[:, self.time_col]
        check_time(t, source=source, key="column 'time'", offset=offset)
        if self.last_t is not None and t.size and not t[0] > self.last_t:
            raise RecordingError(
                f"{source}: column 'time': not strictly increasing at sample {offset}"
            )
        if t.size:
            self.last_t = float(t[-1])
        if self.rate_hz is None:
            self.rate_hz = estimate_rate_hz(t)
        values: dict[tuple[str, str], np.ndarray] = {}
        for (motor_id, kind), i in self.columns.items():
            col = block[:, i]
            key = f"column '{motor_id}_{kind}'"
            if kind in _BINARY:
                values[(motor_id, kind)] = check_binary(col, source=source, key=key)
            else:
                check_finite(col, source=source, key=key)
                values[(motor_id, kind)] = col.copy()
        motor_ids = sorted({m for m, _ in self.columns})
        motors = {}
        for m in motor_ids:
            enabled = values.get((m, "enabled"))
            motors[m] = MotorTrace(
                current_a=values[(m, "current")],
                position_rad=values[(m, "position")],
                velocity_rad_s=values[(m, "velocity")],
                enabled=None if enabled is None else enabled.astype(bool),
                velocity_command_rad_s=values.get((m, "velocity_command")),
            )
        valid = None
        if self.valid_col is not None:
            valid = check_binary(block[:, self.valid_col], source=source, key="column 'valid'")
        return Recording(
            time_s=t.copy(),
            sample_rate_hz=self.rate_hz,
            motors=motors,
            contact={m: v for (m, k), v in values.items() if k == "contact"},
            contact_probability={
                m: v for (m, k), v in values.items() if k == "contact_probability"
            },
            ground_truth_contact={
                m: v for (m, k), v in values.items() if k == "ground_truth_contact"
            },
            valid=None if valid is None else valid.astype(bool),
            source=source,
        )


def _open_text(path: str | os.PathLike[str]) -> TextIO:
    p = Path(path)
    if not p.is_file():
        raise RecordingError(f"{p}: does not exist or is not a file")
    try:
        return p.open("r", encoding="utf-8", newline="")
    except OSError as exc:
        raise RecordingError(f"{p}: cannot open: {exc}") from None


def read_csv(path: str | os.PathLike[str]) -> Recording:
    """Read a whole CSV recording."""
    source = str(path)
    with _open_text(path) as fh, guard(source):
        chunks = _CsvChunks(fh, source=source)
        block = chunks.next_block(2**62)
        if block.shape[0] == 0:
            raise RecordingError(f"{source}: no samples (header only)")
        return chunks.to_recording(block, offset=0)


def iter_csv(path: str | os.PathLike[str], *, chunk_samples: int) -> Iterator[Recording]:
    """Read a CSV recording ``chunk_samples`` rows at a time (streaming, line by line).

    The sample rate of every chunk is the one estimated from the first chunk.
    """
    if chunk_samples < 1:
        raise ValueError(f"chunk_samples must be at least 1, got {chunk_samples}")
    source = str(path)
    with _open_text(path) as fh:
        with guard(source):
            chunks = _CsvChunks(fh, source=source)
        offset = 0
        while True:
            with guard(source):
                block = chunks.next_block(chunk_samples)
                if block.shape[0] == 0:
                    if offset == 0:
                        raise RecordingError(f"{source}: no samples (header only)")
                    return
                rec = chunks.to_recording(block, offset=offset)
            offset += block.shape[0]
            yield rec


def _fmt(values: np.ndarray) -> list[str]:
    if values.dtype.kind in "biu":
        return [str(int(v)) for v in values]
    return [repr(float(v)) for v in values]


def _write_columns(
    path: str | os.PathLike[str], columns: Mapping[str, np.ndarray], *, force: bool
) -> None:
    names = list(columns)
    texts = [_fmt(np.asarray(columns[n])) for n in names]
    with atomic_write(path, force=force) as tmp, tmp.open("w", encoding="utf-8", newline="") as fh:
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(names)
        writer.writerows(zip(*texts, strict=True))
        fh.write(buf.getvalue())


def write_csv(path: str | os.PathLike[str], recording: Recording, *, force: bool = False) -> None:
    """Write a recording as CSV (columns above), atomically."""
    columns: dict[str, np.ndarray] = {"time": recording.time_s}
    for m in recording.motor_ids:
        tr = recording.motors[m]
        columns[f"{m}_current"] = tr.current_a
        columns[f"{m}_position"] = tr.position_rad
        columns[f"{m}_velocity"] = tr.velocity_rad_s
        if tr.enabled is not None:
            columns[f"{m}_enabled"] = tr.enabled.astype(np.uint8)
        if tr.velocity_command_rad_s is not None:
            columns[f"{m}_velocity_command"] = tr.velocity_command_rad_s
    for suffix, group in (
        ("contact", recording.contact),
        ("contact_probability", recording.contact_probability),
        ("ground_truth_contact", recording.ground_truth_contact),
    ):
        for m in sorted(group):
            values = np.asarray(group[m])
            columns[f"{m}_{suffix}"] = (
                values.astype(np.uint8) if suffix != "contact_probability" else values
            )
    if recording.valid is not None:
        columns["valid"] = recording.valid.astype(np.uint8)
    _write_columns(path, columns, force=force)


def write_contacts_csv(
    path: str | os.PathLike[str],
    *,
    time_s: Any,
    contact: Mapping[str, Any],
    probability: Mapping[str, Any] | None = None,
    attrs: Mapping[str, AttrValue] | None = None,
    force: bool = False,
) -> None:
    """Write detections as CSV: ``time``, ``<id>_contact``, ``<id>_contact_probability``.

    ``attrs`` cannot be stored in CSV and are ignored.
    """
    del attrs
    t, c, p = validate_contacts(
        time_s=time_s, contact=contact, probability=probability, source=str(path)
    )
    columns: dict[str, np.ndarray] = {"time": t}
    for m in sorted(c):
        columns[f"{m}_contact"] = c[m]
        if m in p:
            columns[f"{m}_contact_probability"] = p[m]
    _write_columns(path, columns, force=force)


def read_contacts_csv(path: str | os.PathLike[str]) -> Contacts:
    """Read detections written by :func:`write_contacts_csv`."""
    source = str(path)
    with _open_text(path) as fh, guard(source):
        reader = csv.reader(fh)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise RecordingError(f"{source}: empty file (no header)") from None
        if "time" not in header:
            raise RecordingError(f"{source}: header: no 'time' column")
        block = _rows(reader, len(header), 2**62, source=source, line0=1)
    contact, prob = {}, {}
    for i, name in enumerate(header):
        if name.endswith("_contact_probability"):
            prob[name[: -len("_contact_probability")]] = block[:, i]
        elif name.endswith("_contact"):
            contact[name[: -len("_contact")]] = block[:, i]
        elif name != "time":
            raise RecordingError(f"{source}: column {name!r}: not a contact column")
    t, c, p = validate_contacts(
        time_s=block[:, header.index("time")], contact=contact, probability=prob, source=source
    )
    return Contacts(time_s=t, contact=c, probability=p, source=source)
