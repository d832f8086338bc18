"""The streaming framework every detector is built on.

A detector's core is an object with explicit state, a fixed ``delay_samples``, and
``process(block) -> StreamOutput`` taking the next samples of every motor at once (arrays of
shape ``(samples, motors)``) and returning one row per input row: row ``k`` is the decision
published when input sample ``k`` arrived, about sample ``k - delay_samples`` (rows before the
first decision are 0). ``flush()`` returns the decisions about the last ``delay_samples``
samples once the data ends. The offline form of a detector is the same core run over the
whole recording, its rows shifted back by the delay and the flush appended
(:func:`run_offline`), so offline, online, chunked and whole all share one computation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from rimless._typing import BoolArray, FloatArray, UInt8Array

__all__ = ["DelayLine", "StreamInput", "StreamOutput", "StreamingDetector", "concat_outputs"]


@dataclass(frozen=True, slots=True)
class StreamInput:
    """The next samples of every motor, shape ``(samples, motors)`` each."""

    current_a: FloatArray
    position_rad: FloatArray
    velocity_rad_s: FloatArray
    enabled: BoolArray

    def __len__(self) -> int:
        return int(self.current_a.shape[0])

    def rows(self, start: int, stop: int) -> StreamInput:
        """Samples ``start:stop``."""
        return StreamInput(
            self.current_a[start:stop],
            self.position_rad[start:stop],
            self.velocity_rad_s[start:stop],
            self.enabled[start:stop],
        )


@dataclass(frozen=True, slots=True)
class StreamOutput:
    """Decisions and plot traces, one row per published sample, shape ``(rows, motors)``."""

    contact: UInt8Array
    probability: FloatArray
    filtered_current_a: FloatArray
    free_current_a: FloatArray
    contact_current_a: FloatArray

    def __len__(self) -> int:
        return int(self.contact.shape[0])

    def rows(self, start: int, stop: int | None = None) -> StreamOutput:
        """Rows ``start:stop``."""
        sl = slice(start, stop)
        return StreamOutput(
            self.contact[sl],
            self.probability[sl],
            self.filtered_current_a[sl],
            self.free_current_a[sl],
            self.contact_current_a[sl],
        )


def concat_outputs(parts: list[StreamOutput], motors: int) -> StreamOutput:
    """Concatenate outputs along time."""
    if not parts:
        z = np.zeros((0, motors))
        return StreamOutput(z.astype(np.uint8), z, z, z, z)
    return StreamOutput(
        np.concatenate([p.contact for p in parts]),
        np.concatenate([p.probability for p in parts]),
        np.concatenate([p.filtered_current_a for p in parts]),
        np.concatenate([p.free_current_a for p in parts]),
        np.concatenate([p.contact_current_a for p in parts]),
    )


class StreamingDetector(Protocol):
    """What every detector core provides (see the module docstring)."""

    @property
    def delay_samples(self) -> int: ...

    def process(self, block: StreamInput) -> StreamOutput: ...

    def flush(self) -> StreamOutput: ...


class DelayLine:
    """Delays the rows of a stream by ``delay`` samples; before the first, the first repeats.

    ``flush()`` returns the last ``delay`` input rows (the rows not yet emitted).
    """

    def __init__(self, delay: int) -> None:
        if delay < 0:
            raise ValueError(f"delay must be >= 0, got {delay}")
        self.delay = delay
        self._buf: np.ndarray | None = None

    def process(self, chunk: np.ndarray) -> np.ndarray:
        """Next rows in, the rows ``delay`` samples older out."""
        x = np.asarray(chunk)
        if self._buf is None:
            if x.shape[0] == 0:
                return x.copy()
            self._buf = np.repeat(x[:1], self.delay, axis=0)
        m, d = x.shape[0], self.delay
        if m < d:
            ext = np.concatenate([self._buf, x], axis=0)
            self._buf = ext[m:]
            return ext[:m].copy()
        # the held rows, then the chunk less its last d rows (which are held next): what
        # concatenating and cutting gives, without the concatenated copy
        out = np.empty((m, *x.shape[1:]), dtype=np.result_type(self._buf, x))
        out[:d] = self._buf
        out[d:] = x[: m - d]
        self._buf = x[m - d :].copy()
        return out

    def flush(self) -> np.ndarray:
        """The rows still held."""
        if self._buf is None:
            return np.zeros((0,))
        return self._buf.copy()
