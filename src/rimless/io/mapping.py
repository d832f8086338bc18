"""Mapping files: where each canonical signal lives in a foreign HDF5 layout, and its units.

A mapping is TOML (see ``docs/recording-format.md``)::

    sample_rate_hz = 100.0            # optional; default: from the median time step

    [time]
    dataset = "/log/samples"          # an HDF5 dataset path
    field = "stamp"                   # a field of a compound (table) dataset, or
    # column = 0                      # a column of a 2-D dataset
    unit = "ns"                       # s | ms | us | ns | index (then rate_hz = ...)

    [defaults.position]               # merged into every motor's position spec
    unit = "counts"
    counts_per_rev = 4096             # encoder counts per revolution
    gear_ratio = 66.0                 # motor revolutions per wheel revolution
    side = "motor"                    # the encoder is on the motor shaft

    [motors."01".current]
    dataset = "/log/samples"
    field = "current_1"
    unit = "mA"

A value in SI is ``raw * scale * unit_factor`` (``/ gear_ratio`` for ``side = "motor"``).
The ``[rosbag]`` table configures rosbag2 input (topic names, joint name -> motor id).
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final

import tomli_w

from rimless.errors import RecordingError
from rimless.io.layout import MOTOR_OPTIONAL, MOTOR_REQUIRED, check_motor_id

__all__ = [
    "ANGLE_UNITS",
    "BINARY_KINDS",
    "CURRENT_UNITS",
    "SIGNAL_KINDS",
    "TIME_UNITS",
    "VELOCITY_UNITS",
    "RecordingMapping",
    "RosbagSpec",
    "SignalSpec",
    "TimeSpec",
    "load_mapping",
    "mapping_from_dict",
    "mapping_to_dict",
    "mapping_to_toml",
]

TIME_UNITS: Final[Mapping[str, float]] = MappingProxyType(
    {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
)
"""Time unit -> seconds; ``"index"`` (a sample counter) needs ``rate_hz``."""
CURRENT_UNITS: Final[Mapping[str, float]] = MappingProxyType({"A": 1.0, "mA": 1e-3})
ANGLE_UNITS: Final[Mapping[str, float]] = MappingProxyType(
    {"rad": 1.0, "deg": math.pi / 180.0, "rev": 2.0 * math.pi}
)
"""Angle unit -> rad; ``"counts"`` needs ``counts_per_rev``."""
VELOCITY_UNITS: Final[Mapping[str, float]] = MappingProxyType(
    {"rad/s": 1.0, "deg/s": math.pi / 180.0, "rev/s": 2.0 * math.pi, "rpm": 2.0 * math.pi / 60.0}
)
"""Angular-velocity unit -> rad/s; ``"counts/s"`` needs ``counts_per_rev``."""

SIGNAL_KINDS: Final = (*MOTOR_REQUIRED, *MOTOR_OPTIONAL)
BINARY_KINDS: Final = ("enabled", "contact", "ground_truth_contact", "valid")
_UNIT_TABLE: Final[Mapping[str, Mapping[str, float]]] = MappingProxyType(
    {
        "current": CURRENT_UNITS,
        "position": ANGLE_UNITS,
        "velocity": VELOCITY_UNITS,
        "velocity_command": VELOCITY_UNITS,
    }
)
_DEFAULT_UNIT: Final[Mapping[str, str]] = MappingProxyType(
    {"current": "A", "position": "rad", "velocity": "rad/s", "velocity_command": "rad/s"}
)


@dataclass(frozen=True, slots=True)
class SignalSpec:
    """Where one signal lives and how to convert it to SI.

    Attributes:
        dataset: HDF5 dataset path.
        field: field name in a compound (table) dataset, or None.
        column: column of a 2-D dataset, or None.
        kind: ``current``, ``position``, ``velocity``, ``velocity_command``, ``enabled``,
            ``contact``, ``contact_probability``, ``ground_truth_contact`` or ``valid``.
        unit: the raw unit (see the unit tables); binary and probability signals: ``"1"``.
        scale: multiplies the raw value first (e.g. -1 for a mirrored encoder).
        counts_per_rev: encoder counts per revolution, for ``counts`` and ``counts/s``.
        gear_ratio: motor revolutions per wheel revolution, for ``side = "motor"``.
        side: ``"wheel"`` (after the gearbox) or ``"motor"`` (before it: divide by the ratio).
    """

    dataset: str
    kind: str
    field: str | None = None
    column: int | None = None
    unit: str = ""
    scale: float = 1.0
    counts_per_rev: float | None = None
    gear_ratio: float | None = None
    side: str = "wheel"

    def describe(self) -> str:
        """The location, for error messages: ``/a/b``, ``/a/b[:, 3]`` or ``/a/b["f"]``."""
        if self.field is not None:
            return f'{self.dataset}["{self.field}"]'
        if self.column is not None:
            return f"{self.dataset}[:, {self.column}]"
        return self.dataset

    def factor(self, *, where: str) -> float:
        """The SI factor applied after ``scale`` (raises for an inconsistent spec)."""
        if self.kind in BINARY_KINDS or self.kind == "contact_probability":
            if self.unit not in ("", "1"):
                raise RecordingError(f"{where}: {self.kind} has no unit, got {self.unit!r}")
            return 1.0
        table = _UNIT_TABLE[self.kind]
        unit = self.unit or _DEFAULT_UNIT[self.kind]
        if unit in table:
            f = table[unit]
        elif unit in ("counts", "counts/s") and self.kind != "current":
            if unit == "counts" and self.kind != "position":
                raise RecordingError(f"{where}: {self.kind} in counts: use 'counts/s'")
            if unit == "counts/s" and self.kind == "position":
                raise RecordingError(f"{where}: position in counts/s: use 'counts'")
            if not (self.counts_per_rev and self.counts_per_rev > 0):
                raise RecordingError(f"{where}: unit {unit!r} needs counts_per_rev > 0")
            f = 2.0 * math.pi / self.counts_per_rev
        else:
            known = sorted([*table, *(() if self.kind == "current" else ("counts", "counts/s"))])
            raise RecordingError(f"{where}: unknown unit {unit!r} for {self.kind} ({known})")
        if self.side == "motor":
            if self.kind == "current":
                raise RecordingError(f"{where}: side = 'motor' applies to angles only")
            if not (self.gear_ratio and self.gear_ratio > 0):
                raise RecordingError(f"{where}: side = 'motor' needs gear_ratio > 0")
            f /= self.gear_ratio
        elif self.side != "wheel":
            raise RecordingError(f"{where}: side must be 'wheel' or 'motor', got {self.side!r}")
        return f * self.scale


@dataclass(frozen=True, slots=True)
class TimeSpec:
    """Where the time stamps live.

    Attributes:
        dataset, field, column: as in :class:`SignalSpec`.
        unit: ``s``, ``ms``, ``us``, ``ns`` or ``index`` (a sample counter, with ``rate_hz``).
        rate_hz: the rate of an ``index`` time base.
        relative: subtract the first stamp (seconds since recording start); the canonical
            layout stores relative time already (``relative = False``).
    """

    dataset: str
    field: str | None = None
    column: int | None = None
    unit: str = "s"
    rate_hz: float | None = None
    relative: bool = True

    def describe(self) -> str:
        """The location, for error messages."""
        return SignalSpec(self.dataset, "time", self.field, self.column).describe()


@dataclass(frozen=True, slots=True)
class RosbagSpec:
    """How to read a rosbag2 bag.

    Attributes:
        joint_state_topic: a ``sensor_msgs/msg/JointState`` topic (None: the first one found).
        current_field: the JointState field taken as the motor current (``effort``).
        dynamic_joint_state_topic: a ``control_msgs/msg/DynamicJointState`` topic to take the
            current from instead (interface ``current_interface``), or None.
        current_interface: the interface name holding the current.
        joints: joint name -> motor id; empty: the joint names are the ids.
    """

    joint_state_topic: str | None = None
    current_field: str = "effort"
    dynamic_joint_state_topic: str | None = None
    current_interface: str = "current"
    joints: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class RecordingMapping:
    """A whole mapping: time, per-motor signals, optional per-motor groups, units."""

    time: TimeSpec | None
    motors: Mapping[str, Mapping[str, SignalSpec]]
    contact: Mapping[str, SignalSpec] = field(default_factory=dict)
    contact_probability: Mapping[str, SignalSpec] = field(default_factory=dict)
    ground_truth_contact: Mapping[str, SignalSpec] = field(default_factory=dict)
    valid: SignalSpec | None = None
    sample_rate_hz: float | None = None
    defaults: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    rosbag: RosbagSpec = field(default_factory=RosbagSpec)
    source: str = "<mapping>"


_SPEC_KEYS: Final = frozenset(
    {"dataset", "field", "column", "unit", "scale", "counts_per_rev", "gear_ratio", "side"}
)
_TIME_KEYS: Final = frozenset({"dataset", "field", "column", "unit", "rate_hz"})
_TOP_KEYS: Final = frozenset(
    {
        "sample_rate_hz",
        "time",
        "motors",
        "contact",
        "contact_probability",
        "ground_truth_contact",
        "valid",
        "defaults",
        "rosbag",
        "format",
        "format_version",
    }
)


def _fail(source: str, key: str, what: str) -> RecordingError:
    return RecordingError(f"{source}: {key}: {what}")


def _table(value: object, *, source: str, key: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise _fail(source, key, f"expected a table, got {type(value).__name__}")
    return value


def _check_keys(
    table: Mapping[str, Any], allowed: frozenset[str], *, source: str, key: str
) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise _fail(source, key, f"unknown key(s) {unknown}; allowed: {sorted(allowed)}")


def _opt_str(table: Mapping[str, Any], name: str, *, source: str, key: str) -> str | None:
    value = table.get(name)
    if value is not None and not isinstance(value, str):
        raise _fail(source, f"{key}.{name}", f"expected a string, got {value!r}")
    return value


def _opt_num(table: Mapping[str, Any], name: str, *, source: str, key: str) -> float | None:
    value = table.get(name)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise _fail(source, f"{key}.{name}", f"expected a finite number, got {value!r}")
    return float(value)


def _location(
    table: Mapping[str, Any], *, source: str, key: str
) -> tuple[str, str | None, int | None]:
    dataset = table.get("dataset")
    if not isinstance(dataset, str) or not dataset:
        raise _fail(source, f"{key}.dataset", "missing (an HDF5 dataset path)")
    fld = _opt_str(table, "field", source=source, key=key)
    col = table.get("column")
    if col is not None and (isinstance(col, bool) or not isinstance(col, int) or col < 0):
        raise _fail(source, f"{key}.column", f"expected an integer >= 0, got {col!r}")
    if fld is not None and col is not None:
        raise _fail(source, key, "give either field or column, not both")
    return dataset, fld, col


def _spec(
    table: object, kind: str, defaults: Mapping[str, Mapping[str, Any]], *, source: str, key: str
) -> SignalSpec:
    raw = dict(defaults.get(kind, {}))
    raw.update(_table(table, source=source, key=key))
    _check_keys(raw, _SPEC_KEYS, source=source, key=key)
    dataset, fld, col = _location(raw, source=source, key=key)
    scale = _opt_num(raw, "scale", source=source, key=key)
    side = _opt_str(raw, "side", source=source, key=key) or "wheel"
    spec = SignalSpec(
        dataset=dataset,
        kind=kind,
        field=fld,
        column=col,
        unit=_opt_str(raw, "unit", source=source, key=key) or "",
        scale=1.0 if scale is None else scale,
        counts_per_rev=_opt_num(raw, "counts_per_rev", source=source, key=key),
        gear_ratio=_opt_num(raw, "gear_ratio", source=source, key=key),
        side=side,
    )
    spec.factor(where=f"{source}: {key}")  # validate units now, not at read time
    return spec


def _per_motor(
    value: object, kind: str, defaults: Mapping[str, Mapping[str, Any]], *, source: str, key: str
) -> dict[str, SignalSpec]:
    table = _table(value, source=source, key=key)
    out = {}
    for motor_id, spec in table.items():
        check_motor_id(motor_id, where=f"{source}: {key}")
        out[motor_id] = _spec(spec, kind, defaults, source=source, key=f"{key}.{motor_id}")
    return out


def mapping_from_dict(data: Mapping[str, Any], *, source: str = "<mapping>") -> RecordingMapping:
    """Build and validate a mapping from parsed TOML."""
    _check_keys(data, _TOP_KEYS, source=source, key="(top level)")
    defaults_raw = _table(data.get("defaults", {}), source=source, key="defaults")
    defaults: dict[str, Mapping[str, Any]] = {}
    for kind, table in defaults_raw.items():
        if kind not in (*SIGNAL_KINDS, "contact", "contact_probability", "ground_truth_contact"):
            raise _fail(source, f"defaults.{kind}", "not a signal kind")
        defaults[kind] = _table(table, source=source, key=f"defaults.{kind}")
    rosbag_only = "rosbag" in data and "time" not in data and "motors" not in data
    if rosbag_only:
        return RecordingMapping(
            time=None,
            motors={},
            defaults=defaults,
            rosbag=_rosbag_spec(data["rosbag"], source=source),
            source=source,
        )
    if "time" not in data:
        raise _fail(source, "time", "missing (where the time stamps live)")
    time_raw = _table(data["time"], source=source, key="time")
    _check_keys(time_raw, _TIME_KEYS, source=source, key="time")
    dataset, fld, col = _location(time_raw, source=source, key="time")
    unit = _opt_str(time_raw, "unit", source=source, key="time") or "s"
    rate = _opt_num(time_raw, "rate_hz", source=source, key="time")
    if unit == "index":
        if not (rate and rate > 0):
            raise _fail(source, "time.rate_hz", "unit = 'index' needs rate_hz > 0")
    elif unit not in TIME_UNITS:
        raise _fail(source, "time.unit", f"unknown {unit!r}; use one of {[*TIME_UNITS, 'index']}")
    time = TimeSpec(dataset=dataset, field=fld, column=col, unit=unit, rate_hz=rate)
    motors_raw = _table(data.get("motors", {}), source=source, key="motors")
    motors: dict[str, dict[str, SignalSpec]] = {}
    for motor_id, signals in motors_raw.items():
        check_motor_id(motor_id, where=f"{source}: motors")
        key = f"motors.{motor_id}"
        table = _table(signals, source=source, key=key)
        _check_keys(table, frozenset(SIGNAL_KINDS), source=source, key=key)
        for kind in MOTOR_REQUIRED:
            if kind not in table:
                raise _fail(source, f"{key}.{kind}", "missing")
        motors[motor_id] = {
            kind: _spec(spec, kind, defaults, source=source, key=f"{key}.{kind}")
            for kind, spec in table.items()
        }
    if not motors:
        raise _fail(source, "motors", "no motors mapped")
    groups: dict[str, dict[str, SignalSpec]] = {}
    for kind in ("contact", "contact_probability", "ground_truth_contact"):
        groups[kind] = _per_motor(data.get(kind, {}), kind, defaults, source=source, key=kind)
        unknown = sorted(set(groups[kind]) - set(motors))
        if unknown:
            raise _fail(source, kind, f"unknown motor id(s) {unknown}; motors: {sorted(motors)}")
    valid = None
    if "valid" in data:
        valid = _spec(data["valid"], "valid", defaults, source=source, key="valid")
    rate_hz = _opt_num(data, "sample_rate_hz", source=source, key="(top level)")
    if rate_hz is not None and rate_hz <= 0:
        raise _fail(source, "sample_rate_hz", f"must be positive, got {rate_hz}")
    return RecordingMapping(
        time=time,
        motors=motors,
        contact=groups["contact"],
        contact_probability=groups["contact_probability"],
        ground_truth_contact=groups["ground_truth_contact"],
        valid=valid,
        sample_rate_hz=rate_hz,
        defaults=defaults,
        rosbag=_rosbag_spec(data.get("rosbag", {}), source=source),
        source=source,
    )


def _rosbag_spec(value: object, *, source: str) -> RosbagSpec:
    table = _table(value, source=source, key="rosbag")
    allowed = frozenset(
        {
            "joint_state_topic",
            "current_field",
            "dynamic_joint_state_topic",
            "current_interface",
            "joints",
        }
    )
    _check_keys(table, allowed, source=source, key="rosbag")
    joints = dict(_table(table.get("joints", {}), source=source, key="rosbag.joints"))
    for name, motor_id in joints.items():
        if not isinstance(motor_id, str):
            raise _fail(
                source, f"rosbag.joints.{name}", f"expected a motor id string, got {motor_id!r}"
            )
        check_motor_id(motor_id, where=f"{source}: rosbag.joints.{name}")
    current_field = _opt_str(table, "current_field", source=source, key="rosbag") or "effort"
    if current_field not in ("effort", "position", "velocity"):
        raise _fail(source, "rosbag.current_field", f"not a JointState field: {current_field!r}")
    return RosbagSpec(
        joint_state_topic=_opt_str(table, "joint_state_topic", source=source, key="rosbag"),
        current_field=current_field,
        dynamic_joint_state_topic=_opt_str(
            table, "dynamic_joint_state_topic", source=source, key="rosbag"
        ),
        current_interface=_opt_str(table, "current_interface", source=source, key="rosbag")
        or "current",
        joints=joints,
    )


def load_mapping(path: str | os.PathLike[str]) -> RecordingMapping:
    """Read a mapping TOML file (raises RecordingError naming the file and key)."""
    p = Path(path)
    try:
        text = p.read_text("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordingError(f"{p}: cannot read the mapping: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RecordingError(f"{p}: not valid TOML: {exc}") from None
    return mapping_from_dict(data, source=str(p))


def _spec_dict(spec: SignalSpec, *, skip: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {"dataset": spec.dataset}
    if spec.field is not None:
        out["field"] = spec.field
    if spec.column is not None:
        out["column"] = spec.column
    for key, value, default in (
        ("unit", spec.unit, ""),
        ("scale", spec.scale, 1.0),
        ("counts_per_rev", spec.counts_per_rev, None),
        ("gear_ratio", spec.gear_ratio, None),
        ("side", spec.side, "wheel"),
    ):
        if value != default and skip.get(key) != value:
            out[key] = value
    return out


def mapping_to_dict(mapping: RecordingMapping) -> dict[str, Any]:
    """The mapping as plain TOML-able data (inverse of :func:`mapping_from_dict`)."""
    data: dict[str, Any] = {}
    if mapping.sample_rate_hz is not None:
        data["sample_rate_hz"] = mapping.sample_rate_hz
    t = mapping.time
    if t is not None:
        time: dict[str, Any] = {"dataset": t.dataset, "unit": t.unit}
        if t.field is not None:
            time["field"] = t.field
        if t.column is not None:
            time["column"] = t.column
        if t.rate_hz is not None:
            time["rate_hz"] = t.rate_hz
        data["time"] = time
    if mapping.defaults:
        data["defaults"] = {k: dict(v) for k, v in mapping.defaults.items()}
    if mapping.motors:
        data["motors"] = {
            motor_id: {
                kind: _spec_dict(spec, skip=mapping.defaults.get(kind, {}))
                for kind, spec in signals.items()
            }
            for motor_id, signals in mapping.motors.items()
        }
    for kind in ("contact", "contact_probability", "ground_truth_contact"):
        group: Mapping[str, SignalSpec] = getattr(mapping, kind)
        if group:
            data[kind] = {m: _spec_dict(s, skip={}) for m, s in group.items()}
    if mapping.valid is not None:
        data["valid"] = _spec_dict(mapping.valid, skip={})
    rb = mapping.rosbag
    if rb != RosbagSpec():
        rosbag: dict[str, Any] = {
            "current_field": rb.current_field,
            "current_interface": rb.current_interface,
        }
        if rb.joint_state_topic:
            rosbag["joint_state_topic"] = rb.joint_state_topic
        if rb.dynamic_joint_state_topic:
            rosbag["dynamic_joint_state_topic"] = rb.dynamic_joint_state_topic
        if rb.joints:
            rosbag["joints"] = dict(rb.joints)
        data["rosbag"] = rosbag
    return data


def mapping_to_toml(mapping: RecordingMapping, *, header: str = "") -> str:
    """The mapping as TOML text, with ``header`` as leading comment lines."""
    comment = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    return comment + tomli_w.dumps(mapping_to_dict(mapping))
