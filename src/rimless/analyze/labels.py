"""Contact labels from a CSV file (e.g. written by a video labelling tool).

The format (``docs/report.md``, "Labels"): UTF-8 text, comma-separated; lines starting with
``#`` are comments; the first other line is the header; the first column is the time,
``time_s`` (seconds, non-decreasing; ``time`` is accepted too), every other column is one
wheel, named by its motor id, with values ``0`` (no contact) or ``1`` (contact)::

    # labels of run_03.h5 from video (60 fps)
    time_s,01,02,03,04,05,06
    0.000,0,0,1,1,0,0
    0.017,0,1,1,1,0,0

Labels are on their own time base (a 60 fps video); :func:`rimless.evaluate.align_labels`
brings them onto the recording's samples (sample and hold). A labels file belongs to the
recording with the same stem: ``run_03.labels.csv`` or ``run_03.csv`` for ``run_03.h5``.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from rimless._typing import ArrayLike, FloatArray, UInt8Array
from rimless.errors import OutputExistsError, RecordingError

__all__ = ["ContactLabels", "labels_for", "read_labels", "write_labels"]

_TIME_COLUMNS = ("time_s", "time")
LABEL_SUFFIXES = (".labels.csv", ".csv")


@dataclass(frozen=True, slots=True)
class ContactLabels:
    """Contact labels of one recording.

    Attributes:
        time_s: label times, s.
        contact: motor id -> 0/1 per label time.
        source: the file they came from.
    """

    time_s: FloatArray
    contact: Mapping[str, UInt8Array]
    source: str = "<memory>"

    def __post_init__(self) -> None:
        object.__setattr__(self, "contact", MappingProxyType(dict(self.contact)))


def read_labels(path: str | os.PathLike[str]) -> ContactLabels:
    """Read a labels CSV; a bad file raises :class:`RecordingError` naming file, line, column."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise RecordingError(f"{p}: cannot read labels: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise RecordingError(f"{p}: labels are not UTF-8 text") from exc
    rows = [
        (n, row)
        for n, row in enumerate(csv.reader(text.splitlines()), start=1)
        if row and not row[0].lstrip().startswith("#")
    ]
    if not rows:
        raise RecordingError(f"{p}: no header line (expected 'time_s,<motor id>,...')")
    header_line, header = rows[0]
    header = [h.strip() for h in header]
    if header[0] not in _TIME_COLUMNS:
        raise RecordingError(
            f"{p}: line {header_line}: first column must be 'time_s', got {header[0]!r}"
        )
    wheels = header[1:]
    if not wheels:
        raise RecordingError(f"{p}: line {header_line}: no wheel columns")
    if len(set(wheels)) != len(wheels) or any(not w for w in wheels):
        raise RecordingError(f"{p}: line {header_line}: wheel columns must be distinct ids")
    times: list[float] = []
    values: list[list[int]] = [[] for _ in wheels]
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise RecordingError(
                f"{p}: line {line}: {len(row)} fields, the header has {len(header)}"
            )
        try:
            t = float(row[0])
        except ValueError:
            raise RecordingError(f"{p}: line {line}: time_s: not a number: {row[0]!r}") from None
        if not math.isfinite(t):
            raise RecordingError(f"{p}: line {line}: time_s: not finite")
        if times and t < times[-1]:
            raise RecordingError(f"{p}: line {line}: time_s goes backwards ({t} < {times[-1]})")
        times.append(t)
        for k, (wheel, cell) in enumerate(zip(wheels, row[1:], strict=True)):
            cell = cell.strip()
            if cell not in ("0", "1"):
                raise RecordingError(
                    f"{p}: line {line}: column {wheel!r}: expected 0 or 1, got {cell!r}"
                )
            values[k].append(int(cell))
    if not times:
        raise RecordingError(f"{p}: no label rows")
    return ContactLabels(
        time_s=np.asarray(times, dtype=np.float64),
        contact={w: np.asarray(v, dtype=np.uint8) for w, v in zip(wheels, values, strict=True)},
        source=str(p),
    )


def write_labels(
    path: str | os.PathLike[str],
    *,
    time_s: ArrayLike,
    contact: Mapping[str, ArrayLike],
    comment: str | None = None,
    force: bool = False,
) -> Path:
    """Write labels in the format :func:`read_labels` reads (atomically)."""
    p = Path(path)
    if p.exists() and not force:
        raise OutputExistsError(f"{p}: exists (use --force to replace it)")
    t = np.asarray(time_s, dtype=np.float64)
    wheels = sorted(contact)
    cols = [np.asarray(contact[w]) for w in wheels]
    for w, c in zip(wheels, cols, strict=True):
        if c.shape != t.shape:
            raise RecordingError(f"{p}: wheel {w}: {c.shape[0]} labels for {t.shape[0]} times")
    tmp = p.with_name(f".{p.name}.tmp")
    with tmp.open("w", encoding="utf-8", newline="") as f:
        if comment:
            f.writelines(f"# {line}\n" for line in comment.splitlines())
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(["time_s", *wheels])
        for k in range(t.shape[0]):
            writer.writerow([f"{t[k]:.6f}", *(int(c[k] != 0) for c in cols)])
    os.replace(tmp, p)
    return p


def labels_for(recording: str | os.PathLike[str], candidates: Sequence[Path]) -> Path | None:
    """The labels file of ``recording`` among ``candidates`` (files or directories), by stem.

    ``run_03.h5`` matches ``run_03.labels.csv`` or ``run_03.csv`` (in that order); a directory
    is searched for those names. Returns ``None`` if there is none.
    """
    rec = Path(recording)
    stem = rec.name[: -len(rec.suffix)] if rec.suffix else rec.name
    names = [stem + s for s in LABEL_SUFFIXES]
    for cand in candidates:
        if cand.is_dir():
            for name in names:
                if (cand / name).is_file() and (cand / name).resolve() != rec.resolve():
                    return cand / name
        elif cand.name in names and cand.resolve() != rec.resolve():
            return cand
    return None
