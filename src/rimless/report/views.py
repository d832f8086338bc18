"""Plain data the report draws: arrays and labels, no detector or evaluation objects.

The figure builders in :mod:`rimless.report.figures` and :mod:`rimless.report.png` take these
views, so they can be tested with hand-made arrays and reused for any source of traces.
:mod:`rimless.analyze` fills them from :mod:`rimless.detect` and :mod:`rimless.evaluate`
results.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from rimless._typing import BoolArray, FloatArray

__all__ = [
    "DetectorView",
    "MetricTable",
    "ModelValidationView",
    "RecordingView",
    "WheelView",
]


@dataclass(frozen=True, slots=True)
class DetectorView:
    """One detector's output on one wheel.

    Attributes:
        label: the detector's name as shown, e.g. ``"ours (online)"``.
        contact: 0/1 decisions per sample.
        error: error timeline against the truth per sample: +1 false contact, -1 missed
            contact, 0 right, NaN where not observable; ``None`` without a truth.
        free_current_a: the detector's expected free-wheel current I_f, A, if it has one.
        contact_current_a: its expected contact current I_c, A, if it has one.
        filtered_current_a: the current it decided on (after its filter), A, if any.
        learning: where its decisions are a prior, not yet a measurement (ours: its warm-up,
            before it knows a wheel's air level), if it says.
    """

    label: str
    contact: FloatArray
    error: FloatArray | None = None
    free_current_a: FloatArray | None = None
    contact_current_a: FloatArray | None = None
    filtered_current_a: FloatArray | None = None
    learning: BoolArray | None = None


@dataclass(frozen=True, slots=True)
class WheelView:
    """Everything drawn for one wheel of one recording (thesis fig. 5.4, 5.6-5.12 in one view).

    Attributes:
        wheel_id: the motor id.
        time_s: sample times, s.
        current_a: the raw measured current, A.
        detectors: each detector's output, in display order.
        truth: true contact 0/1 per sample (ground truth or labels), if known.
        observable: where contact is observable (drive enabled), if the recording says.
    """

    wheel_id: str
    time_s: FloatArray
    current_a: FloatArray
    detectors: tuple[DetectorView, ...] = ()
    truth: FloatArray | None = None
    observable: BoolArray | None = None


@dataclass(frozen=True, slots=True)
class MetricTable:
    """A table of numbers and words: column names and rows of cells."""

    columns: tuple[str, ...]
    rows: tuple[tuple[str | int | float | None, ...], ...]


@dataclass(frozen=True, slots=True)
class RecordingView:
    """One recording's section of the report.

    Attributes:
        key: a short unique id (used in element ids and file names).
        title: what the section is called (the file name).
        source: the full path.
        wheels: per-wheel views.
        metrics: the recording's metrics table (per detector and wheel).
        notes: lines shown above the plots (truth source, warnings).
        attrs: the recording's attributes (case parameters), shown small.
    """

    key: str
    title: str
    source: str
    wheels: tuple[WheelView, ...]
    metrics: MetricTable | None = None
    notes: tuple[str, ...] = ()
    attrs: Mapping[str, str | int | float | bool] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "attrs", MappingProxyType(dict(self.attrs)))


@dataclass(frozen=True, slots=True)
class ModelValidationView:
    """The thesis's model-validation program (sect. 4.1.1) as arrays, for fig. 5.1-5.3.

    Attributes:
        variant: the model variant the currents come from.
        constant_time_s, constant_velocity_rad_s, constant_gravity_torque_nm: the
            constant-speed run (fig. 5.1a).
        constant_free_torque_nm, constant_contact_torque_nm, constant_free_current_a,
            constant_contact_current_a: its torques and currents (motor side).
        sine_time_s, sine_angle_rad, sine_velocity_rad_s, sine_acceleration_rad_s2: the
            sine-acceleration run (fig. 5.1b, lower plot).
        sine_free_torque_nm, sine_contact_torque_nm, sine_free_current_a,
            sine_contact_current_a: its torques (fig. 5.1b upper) and currents (fig. 5.2a).
        random_time_s, random_current_a: the semi-random motor current (fig. 5.2b).
        random_free_current_a, random_contact_current_a: I_f and I_c along it.
        random_detections: thesis detector name -> its 0/1 decisions on it (fig. 5.3).
        static_bounds_a: the Static-Detection tube (lower, upper), A, if known.
    """

    variant: str
    constant_time_s: FloatArray
    constant_velocity_rad_s: FloatArray
    constant_gravity_torque_nm: FloatArray
    constant_free_torque_nm: FloatArray
    constant_contact_torque_nm: FloatArray
    constant_free_current_a: FloatArray
    constant_contact_current_a: FloatArray
    sine_time_s: FloatArray
    sine_angle_rad: FloatArray
    sine_velocity_rad_s: FloatArray
    sine_acceleration_rad_s2: FloatArray
    sine_free_torque_nm: FloatArray
    sine_contact_torque_nm: FloatArray
    sine_free_current_a: FloatArray
    sine_contact_current_a: FloatArray
    random_time_s: FloatArray
    random_current_a: FloatArray
    random_free_current_a: FloatArray
    random_contact_current_a: FloatArray
    random_detections: Mapping[str, FloatArray] = field(default_factory=dict)
    static_bounds_a: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "random_detections", MappingProxyType(dict(self.random_detections))
        )
