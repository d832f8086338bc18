"""The in-memory form of a recording: what a motion controller logged, per motor, at ~100 Hz.

This is the one data type that every layer passes around: :mod:`rimless.io` reads and writes it,
:mod:`rimless.sim` produces it, :mod:`rimless.detect` and :mod:`rimless.evaluate` consume it.
It depends only on numpy. The on-disk canonical layout is documented in
``docs/recording-format.md``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from rimless._typing import BoolArray, FloatArray, UInt8Array
from rimless.errors import RecordingError

__all__ = ["AttrValue", "MotorTrace", "Recording"]

AttrValue = str | int | float | bool


def _frozen(mapping: Mapping[str, object] | None) -> Mapping[str, object]:
    return MappingProxyType(dict(mapping or {}))


@dataclass(frozen=True, slots=True)
class MotorTrace:
    """The signals of one motor, all of the recording's length.

    Attributes:
        current_a: winding current the controller reports, A (after any unit conversion, but
            with whatever gain and offset the sensor has: not calibrated).
        position_rad: wheel angle after the gearbox, rad, continuous (not wrapped), counted
            from wherever the incremental encoder was at power-up.
        velocity_rad_s: wheel angular velocity, rad/s.
        enabled: whether the drive was powered (contact is observable only then); ``None`` if
            the recording does not say.
        velocity_command_rad_s: the commanded wheel velocity, rad/s, if recorded.
    """

    current_a: FloatArray
    position_rad: FloatArray
    velocity_rad_s: FloatArray
    enabled: BoolArray | None = None
    velocity_command_rad_s: FloatArray | None = None

    def __len__(self) -> int:
        return int(self.current_a.shape[0])


@dataclass(frozen=True, slots=True)
class Recording:
    """A whole recording (or one chunk or segment of one).

    Attributes:
        time_s: seconds since recording start, float64, strictly increasing.
        sample_rate_hz: the nominal sample rate, Hz.
        motors: motor id (a string, SCOUT: "01".."06") -> its signals.
        contact: motor id -> 0/1 detections, if the recording carries any.
        contact_probability: motor id -> contact probability in [0, 1], if any.
        ground_truth_contact: motor id -> 0/1 true contact (simulator or labels), if known.
        valid: per sample, False where the sample was filled in by resampling (a dropped
            sample); ``None`` means every sample is real.
        attrs: provenance and case parameters (flat, scalar values).
        source: where it came from (a path, or a description), used in error messages.
    """

    time_s: FloatArray
    sample_rate_hz: float
    motors: Mapping[str, MotorTrace]
    contact: Mapping[str, UInt8Array] = field(default_factory=dict)
    contact_probability: Mapping[str, FloatArray] = field(default_factory=dict)
    ground_truth_contact: Mapping[str, UInt8Array] = field(default_factory=dict)
    valid: BoolArray | None = None
    attrs: Mapping[str, AttrValue] = field(default_factory=dict)
    source: str = "<memory>"

    def __post_init__(self) -> None:
        object.__setattr__(self, "motors", _frozen(self.motors))
        object.__setattr__(self, "contact", _frozen(self.contact))
        object.__setattr__(self, "contact_probability", _frozen(self.contact_probability))
        object.__setattr__(self, "ground_truth_contact", _frozen(self.ground_truth_contact))
        object.__setattr__(self, "attrs", _frozen(self.attrs))
        self._validate()

    def __len__(self) -> int:
        return int(self.time_s.shape[0])

    @property
    def motor_ids(self) -> tuple[str, ...]:
        """The motor ids, sorted."""
        return tuple(sorted(self.motors))

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample, s."""
        return float(self.time_s[-1] - self.time_s[0]) if len(self) else 0.0

    def _fail(self, key: str, what: str) -> RecordingError:
        return RecordingError(f"{self.source}: {key}: {what}")

    def _check_1d(self, key: str, values: np.ndarray, *, finite: bool = True) -> None:
        n = len(self)
        if values.ndim != 1:
            raise self._fail(key, f"expected a 1-D array, got shape {values.shape}")
        if values.shape[0] != n:
            raise self._fail(key, f"has {values.shape[0]} samples, /time has {n}")
        if finite and values.dtype.kind == "f" and not np.all(np.isfinite(values)):
            bad = int(np.flatnonzero(~np.isfinite(values))[0])
            raise self._fail(key, f"sample {bad} is not finite ({values[bad]})")

    def _validate(self) -> None:
        t = self.time_s
        if t.ndim != 1:
            raise self._fail("/time", f"expected a 1-D array, got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            raise self._fail("/time", "contains NaN or inf")
        if t.shape[0] > 1:
            steps = np.diff(t)
            if not np.all(steps > 0):
                bad = int(np.flatnonzero(steps <= 0)[0])
                raise self._fail(
                    "/time",
                    f"not strictly increasing at sample {bad + 1} ({t[bad]!r} -> {t[bad + 1]!r})",
                )
        if not (np.isfinite(self.sample_rate_hz) and self.sample_rate_hz > 0):
            raise self._fail(
                "sample_rate_hz", f"must be a positive number, got {self.sample_rate_hz}"
            )
        if not self.motors:
            raise self._fail("/motors", "no motors")
        for motor_id, trace in self.motors.items():
            base = f"/motors/{motor_id}"
            self._check_1d(f"{base}/current", trace.current_a)
            self._check_1d(f"{base}/position", trace.position_rad)
            self._check_1d(f"{base}/velocity", trace.velocity_rad_s)
            if trace.enabled is not None:
                self._check_1d(f"{base}/enabled", trace.enabled)
            if trace.velocity_command_rad_s is not None:
                self._check_1d(f"{base}/velocity_command", trace.velocity_command_rad_s)
        for group, mapping in (
            ("/contact", self.contact),
            ("/contact_probability", self.contact_probability),
            ("/ground_truth/contact", self.ground_truth_contact),
        ):
            for motor_id, values in mapping.items():
                self._check_1d(f"{group}/{motor_id}", np.asarray(values))
        if self.valid is not None:
            self._check_1d("valid", self.valid)

    def observable(self, motor_id: str) -> BoolArray:
        """Samples where contact is observable from the current: the drive is enabled."""
        trace = self.motors[motor_id]
        if trace.enabled is None:
            return np.ones(len(self), dtype=bool)
        return np.asarray(trace.enabled, dtype=bool)
