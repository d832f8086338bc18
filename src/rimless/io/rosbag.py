"""rosbag2 (MCAP and sqlite3) recordings and detections, through :mod:`rosbags`.

Reading takes the motor signals from a ``sensor_msgs/msg/JointState`` topic (position in rad,
velocity in rad/s, ``effort`` taken as the current; configurable in the ``[rosbag]`` table of a
mapping) or from a ``control_msgs/msg/DynamicJointState`` topic (interfaces ``position``,
``velocity`` and ``current``; the type is registered from its ``.msg`` definition since the
ROS 2 Humble typestore lacks it).

Writing (topics, all with the sample's time as log time; see ``docs/recording-format.md``):

- ``/joint_states`` ``sensor_msgs/msg/JointState``: name = motor ids, position, velocity,
  effort = current (A); header stamp = sample time;
- ``/velocity_command`` ``sensor_msgs/msg/JointState`` (velocity only), if recorded;
- ``/enabled``, ``/contact``, ``/ground_truth/contact``, ``/valid``:
  ``std_msgs/msg/UInt8MultiArray``; ``/contact_probability``: ``std_msgs/msg/Float32MultiArray``;
  the motor ids are the comma-separated label of the array's single dimension;
- ``/rimless/recording_info`` ``std_msgs/msg/String``: one JSON message with the sample rate,
  the time origin and the attributes.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path
from typing import Any, Final

import numpy as np

from rimless.errors import RecordingError, RimlessError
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
from rimless.io.layout import check_motor_id
from rimless.io.mapping import RosbagSpec
from rimless.recording import AttrValue, MotorTrace, Recording

__all__ = [
    "DYNAMIC_JOINT_STATE_MSG",
    "INFO_TOPIC",
    "INTERFACE_VALUE_MSG",
    "ROSBAG_STORAGES",
    "TOPICS",
    "read_contacts_rosbag",
    "read_rosbag",
    "rosbag_topics",
    "write_contacts_rosbag",
    "write_rosbag",
]

JOINT_STATE: Final = "sensor_msgs/msg/JointState"
DYNAMIC_JOINT_STATE: Final = "control_msgs/msg/DynamicJointState"
UINT8_ARRAY: Final = "std_msgs/msg/UInt8MultiArray"
FLOAT32_ARRAY: Final = "std_msgs/msg/Float32MultiArray"
STRING: Final = "std_msgs/msg/String"

INTERFACE_VALUE_MSG: Final = "string[] interface_names\nfloat64[] values\n"
"""``control_msgs/msg/InterfaceValue`` (control_msgs, ROS 2 Humble)."""
DYNAMIC_JOINT_STATE_MSG: Final = (
    "std_msgs/Header header\nstring[] joint_names\ncontrol_msgs/InterfaceValue[] interface_values\n"
)
"""``control_msgs/msg/DynamicJointState`` (control_msgs, ROS 2 Humble)."""

INFO_TOPIC: Final = "/rimless/recording_info"
TOPICS: Final[Mapping[str, str]] = {
    "/joint_states": JOINT_STATE,
    "/velocity_command": JOINT_STATE,
    "/enabled": UINT8_ARRAY,
    "/contact": UINT8_ARRAY,
    "/contact_probability": FLOAT32_ARRAY,
    "/ground_truth/contact": UINT8_ARRAY,
    "/valid": UINT8_ARRAY,
    INFO_TOPIC: STRING,
}
"""Topics rimless writes and their message types."""
ROSBAG_STORAGES: Final = ("mcap", "sqlite3")
_ARRAY_TOPICS: Final = {
    "/enabled": "enabled",
    "/contact": "contact",
    "/contact_probability": "contact_probability",
    "/ground_truth/contact": "ground_truth_contact",
    "/valid": "valid",
}


@contextmanager
def _bag_guard(source: str) -> Iterator[None]:
    """Any failure of rosbags on a bad bag (ReaderError, a deserialisation error, a struct or
    decompression error on a truncated file, ...) becomes a RecordingError naming the bag."""
    try:
        yield
    except RimlessError:
        raise
    except Exception as exc:  # rosbags raises many types on corrupt input
        detail = str(exc) or type(exc).__name__
        raise RecordingError(f"{source}: not a readable rosbag2 bag: {detail}") from exc


def _rosbags() -> Any:
    try:
        import rosbags.rosbag2
        import rosbags.typesys
    except ImportError:  # pragma: no cover - the ros extra is installed in development
        raise RimlessError(
            "reading and writing rosbag2 needs the 'ros' extra: pip install 'rimless[ros]'"
        ) from None
    return rosbags


@lru_cache(maxsize=1)
def _typestore() -> Any:
    rb = _rosbags()
    typesys = rb.typesys
    store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    types.update(typesys.get_types_from_msg(INTERFACE_VALUE_MSG, "control_msgs/msg/InterfaceValue"))
    types.update(typesys.get_types_from_msg(DYNAMIC_JOINT_STATE_MSG, DYNAMIC_JOINT_STATE))
    store.register(types)
    return store


def _check_input(path: Path) -> None:
    if not path.exists():
        raise RecordingError(f"{path}: does not exist")
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise RecordingError(f"{path}: a directory without metadata.yaml is not a rosbag2 bag")
    if path.is_file() and path.stat().st_size == 0:
        raise RecordingError(f"{path}: is empty (0 bytes)")


def _stamp_ns(msg: Any, log_ns: int) -> int:
    header = getattr(msg, "header", None)
    if header is not None:
        ns = int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
        if ns:
            return ns
    return int(log_ns)


def rosbag_topics(path: str | os.PathLike[str]) -> list[tuple[str, str, int]]:
    """(topic, message type, message count) of every connection, for ``rimless inspect``."""
    p = Path(path)
    _check_input(p)
    rb = _rosbags()
    with _bag_guard(str(p)), rb.rosbag2.Reader(p) as reader:
        return [(c.topic, c.msgtype, c.msgcount) for c in reader.connections]


def _read_messages(path: Path) -> tuple[dict[str, list[tuple[int, Any]]], dict[str, str]]:
    rb = _rosbags()
    store = _typestore()
    out: dict[str, list[tuple[int, Any]]] = {}
    types: dict[str, str] = {}
    wanted = {JOINT_STATE, DYNAMIC_JOINT_STATE, UINT8_ARRAY, FLOAT32_ARRAY, STRING}
    with rb.rosbag2.Reader(path) as reader:
        conns = [c for c in reader.connections if c.msgtype in wanted]
        for c in conns:
            types[c.topic] = c.msgtype
        for conn, log_ns, raw in reader.messages(connections=conns):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            out.setdefault(conn.topic, []).append((int(log_ns), msg))
    return out, types


def _pick_topic(
    types: Mapping[str, str], msgtype: str, wanted: str | None, default: str
) -> str | None:
    if wanted is not None:
        return wanted
    if types.get(default) == msgtype:
        return default
    candidates = sorted(t for t, m in types.items() if m == msgtype and t != "/velocity_command")
    return candidates[0] if candidates else None


def _joint_ids(
    names: Sequence[str], spec: RosbagSpec, *, source: str, topic: str
) -> dict[str, str]:
    """Joint name -> motor id, for the joints that are motors."""
    if spec.joints:
        missing = sorted(set(spec.joints) - set(names))
        if missing:
            raise RecordingError(
                f"{source}: {topic}: joint(s) {missing} from the mapping not in the bag "
                f"(joints: {sorted(names)})"
            )
        return {n: spec.joints[n] for n in names if n in spec.joints}
    for n in names:
        check_motor_id(
            n, where=f"{source}: {topic}: joint name (map names to ids in [rosbag] joints)"
        )
    return {n: n for n in names}


def _joint_samples(
    messages: list[tuple[int, Any]], spec: RosbagSpec, *, source: str, topic: str, dynamic: bool
) -> tuple[np.ndarray, dict[str, dict[str, np.ndarray]]]:
    """Stamps (ns) and motor id -> field -> values, from JointState or DynamicJointState."""
    if not messages:
        raise RecordingError(f"{source}: {topic}: no messages")
    first = messages[0][1]
    names = list(first.joint_names if dynamic else first.name)
    ids = _joint_ids(names, spec, source=source, topic=topic)
    n = len(messages)
    fields = ("position", "velocity", "current") if dynamic else ("position", "velocity", "effort")
    values = {m: {f: np.full(n, np.nan) for f in fields} for m in ids.values()}
    present = dict.fromkeys(fields, True)
    stamps = np.empty(n, dtype=np.int64)
    for k, (log_ns, msg) in enumerate(messages):
        stamps[k] = _stamp_ns(msg, log_ns)
        if dynamic:
            for name, iv in zip(msg.joint_names, msg.interface_values, strict=False):
                if name not in ids:
                    continue
                for iname, v in zip(iv.interface_names, iv.values, strict=False):
                    key = "current" if iname == spec.current_interface else iname
                    if key in values[ids[name]]:
                        values[ids[name]][key][k] = v
        else:
            msg_names = list(msg.name)
            for f in fields:
                arr = getattr(msg, f)
                if len(arr) != len(msg_names):
                    present[f] = False
                    continue
                for i, name in enumerate(msg_names):
                    if name in ids:
                        values[ids[name]][f][k] = arr[i]
    out: dict[str, dict[str, np.ndarray]] = {}
    for motor_id, sig in values.items():
        out[motor_id] = {}
        for f, arr in sig.items():
            if not present[f] or np.all(np.isnan(arr)):
                continue
            if np.any(np.isnan(arr)):
                bad = int(np.flatnonzero(np.isnan(arr))[0])
                raise RecordingError(
                    f"{source}: {topic}: message {bad} has no {f} for motor {motor_id}"
                )
            out[motor_id][f] = arr
    return stamps, out


def _array_samples(
    messages: list[tuple[int, Any]], stamps: np.ndarray, *, source: str, topic: str
) -> dict[str, np.ndarray]:
    index = {int(s): i for i, s in enumerate(stamps)}
    ids: list[str] | None = None
    data: dict[str, np.ndarray] = {}
    for log_ns, msg in messages:
        label = msg.layout.dim[0].label if msg.layout.dim else ""
        if ids is None:
            ids = [m for m in label.split(",") if m]
            data = {m: np.full(stamps.size, np.nan) for m in ids}
        k = index.get(int(log_ns))
        if k is None:
            raise RecordingError(f"{source}: {topic}: a message at {log_ns} ns matches no sample")
        if len(msg.data) != len(ids):
            raise RecordingError(f"{source}: {topic}: {len(msg.data)} values for {len(ids)} ids")
        for m, v in zip(ids, msg.data, strict=True):
            data[m][k] = v
    for m, arr in data.items():
        if np.any(np.isnan(arr)):
            raise RecordingError(f"{source}: {topic}/{m}: missing for some samples")
    return data


def read_rosbag(path: str | os.PathLike[str], *, spec: RosbagSpec | None = None) -> Recording:
    """Read a rosbag2 bag (directory, ``.mcap`` or ``.db3`` file) as a Recording."""
    p = Path(path)
    source = str(p)
    _check_input(p)
    spec = spec or RosbagSpec()
    with _bag_guard(source):
        messages, types = _read_messages(p)
    with guard(source):
        return _to_recording(messages, types, spec, source=source)


def _to_recording(
    messages: Mapping[str, list[tuple[int, Any]]],
    types: Mapping[str, str],
    spec: RosbagSpec,
    *,
    source: str,
) -> Recording:
    info: dict[str, Any] = {}
    if INFO_TOPIC in messages:
        try:
            info = json.loads(messages[INFO_TOPIC][0][1].data)
        except (json.JSONDecodeError, TypeError):
            raise RecordingError(f"{source}: {INFO_TOPIC}: not JSON") from None
    js_topic = _pick_topic(types, JOINT_STATE, spec.joint_state_topic, "/joint_states")
    djs_topic = _pick_topic(
        types, DYNAMIC_JOINT_STATE, spec.dynamic_joint_state_topic, "/dynamic_joint_states"
    )
    if js_topic is None and djs_topic is None:
        raise RecordingError(
            f"{source}: no {JOINT_STATE} or {DYNAMIC_JOINT_STATE} topic (topics: {dict(types)})"
        )
    if js_topic is not None and js_topic not in messages:
        raise RecordingError(f"{source}: {js_topic}: no such topic with {JOINT_STATE} messages")
    main_topic = js_topic if js_topic is not None else djs_topic
    assert main_topic is not None
    stamps, signals = _joint_samples(
        messages[main_topic], spec, source=source, topic=main_topic, dynamic=js_topic is None
    )
    if js_topic is not None:
        for sig in signals.values():
            if spec.current_field in sig:
                sig["current"] = sig[spec.current_field]
        if spec.dynamic_joint_state_topic is not None:
            djs_topic = spec.dynamic_joint_state_topic
            if djs_topic not in messages:
                raise RecordingError(f"{source}: {djs_topic}: no such topic")
            d_stamps, d_signals = _joint_samples(
                messages[djs_topic], spec, source=source, topic=djs_topic, dynamic=True
            )
            idx = np.clip(np.searchsorted(d_stamps, stamps, side="right") - 1, 0, d_stamps.size - 1)
            for motor_id, sig in d_signals.items():
                if motor_id in signals and "current" in sig:
                    signals[motor_id]["current"] = sig["current"][idx]
    origin = info.get("time_origin_ns")
    origin_ns = int(origin) if isinstance(origin, int) else int(stamps[0])
    time_s = (stamps - origin_ns).astype(np.float64) * 1e-9
    check_time(time_s, source=source, key=f"{main_topic} (header stamps)")
    motors = {}
    for motor_id, sig in sorted(signals.items()):
        for f in ("current", "position", "velocity"):
            if f not in sig:
                hint = "; set [rosbag] dynamic_joint_state_topic" if f == "current" else ""
                raise RecordingError(f"{source}: {main_topic}: no {f} for motor {motor_id}{hint}")
            check_finite(sig[f], source=source, key=f"{main_topic}: {motor_id} {f}")
        motors[motor_id] = {
            "current": sig["current"],
            "position": sig["position"],
            "velocity": sig["velocity"],
        }
    extra: dict[str, dict[str, np.ndarray]] = {}
    for topic, kind in _ARRAY_TOPICS.items():
        if topic in messages:
            extra[kind] = _array_samples(messages[topic], stamps, source=source, topic=topic)
    command: dict[str, np.ndarray] = {}
    if "/velocity_command" in messages and js_topic == "/joint_states":
        _, cmd = _joint_samples(
            messages["/velocity_command"],
            RosbagSpec(),
            source=source,
            topic="/velocity_command",
            dynamic=False,
        )
        command = {m: s["velocity"] for m, s in cmd.items() if "velocity" in s}
    for kind, group in extra.items():
        unknown = sorted(set(group) - set(motors)) if kind != "valid" else []
        if unknown:
            raise RecordingError(f"{source}: {kind}: unknown motor id(s) {unknown}")
    enabled = extra.get("enabled", {})
    traces = {
        m: MotorTrace(
            current_a=s["current"],
            position_rad=s["position"],
            velocity_rad_s=s["velocity"],
            enabled=None
            if m not in enabled
            else check_binary(enabled[m], source=source, key=f"/enabled/{m}").astype(bool),
            velocity_command_rad_s=command.get(m),
        )
        for m, s in motors.items()
    }
    valid_group = extra.get("valid", {})
    valid = None
    if valid_group:
        valid = check_binary(next(iter(valid_group.values())), source=source, key="/valid").astype(
            bool
        )
    rate = info.get("sample_rate_hz")
    attrs = {
        k: v for k, raw in dict(info.get("attrs", {})).items() if (v := attr_value(raw)) is not None
    }
    return Recording(
        time_s=time_s,
        sample_rate_hz=float(rate)
        if isinstance(rate, int | float) and rate > 0
        else estimate_rate_hz(time_s),
        motors=traces,
        contact={
            m: check_binary(v, source=source, key=f"/contact/{m}")
            for m, v in extra.get("contact", {}).items()
        },
        contact_probability=extra.get("contact_probability", {}),
        ground_truth_contact={
            m: check_binary(v, source=source, key=f"/ground_truth/contact/{m}")
            for m, v in extra.get("ground_truth_contact", {}).items()
        },
        valid=valid,
        attrs=attrs,
        source=source,
    )


class _BagWriter:
    """Messages into a rosbag2 bag at ``path`` (a directory, or one storage file)."""

    def __init__(self, tmp: Path, *, storage: str, single_file: bool) -> None:
        if storage not in ROSBAG_STORAGES:
            raise RimlessError(f"unknown rosbag2 storage {storage!r}; use one of {ROSBAG_STORAGES}")
        self.rb = _rosbags()
        self.store = _typestore()
        self.tmp = tmp
        self.single_file = single_file
        self.bag_dir = tmp.with_name(tmp.name + ".bag") if single_file else tmp
        plugin = (
            self.rb.rosbag2.StoragePlugin.MCAP
            if storage == "mcap"
            else self.rb.rosbag2.StoragePlugin.SQLITE3
        )
        self.writer = self.rb.rosbag2.Writer(self.bag_dir, version=9, storage_plugin=plugin)
        self.connections: dict[str, Any] = {}
        self.t = self.store.types

    def __enter__(self) -> _BagWriter:
        self.writer.open()
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            self.writer.close()
        finally:
            if self.single_file and self.bag_dir.exists():
                if exc[0] is None:
                    files = [f for f in self.bag_dir.iterdir() if f.suffix in (".mcap", ".db3")]
                    if len(files) != 1:
                        raise RimlessError(
                            f"{self.bag_dir}: expected one storage file, got {files}"
                        )
                    files[0].rename(self.tmp)
                shutil.rmtree(self.bag_dir, ignore_errors=True)

    def write(self, topic: str, log_ns: int, msg: Any) -> None:
        msgtype = TOPICS[topic]
        conn = self.connections.get(topic)
        if conn is None:
            conn = self.writer.add_connection(topic, msgtype, typestore=self.store)
            self.connections[topic] = conn
        self.writer.write(conn, log_ns, self.store.serialize_cdr(msg, msgtype))

    def header(self, ns: int) -> Any:
        t = self.t
        stamp = t["builtin_interfaces/msg/Time"](
            sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000
        )
        return t["std_msgs/msg/Header"](stamp=stamp, frame_id="")

    def array(self, topic: str, log_ns: int, ids: Sequence[str], values: np.ndarray) -> None:
        t = self.t
        dim = t["std_msgs/msg/MultiArrayDimension"](
            label=",".join(ids), size=len(ids), stride=len(ids)
        )
        layout = t["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0)
        cls = t[TOPICS[topic]]
        dtype = np.float32 if TOPICS[topic] == FLOAT32_ARRAY else np.uint8
        self.write(topic, log_ns, cls(layout=layout, data=np.asarray(values, dtype=dtype)))

    def info(
        self, log_ns: int, *, sample_rate_hz: float, origin_ns: int, attrs: Mapping[str, AttrValue]
    ) -> None:
        text = json.dumps(
            {"sample_rate_hz": sample_rate_hz, "time_origin_ns": origin_ns, "attrs": dict(attrs)}
        )
        self.write(INFO_TOPIC, log_ns, self.t[STRING](data=text))


def _stamps(
    time_s: np.ndarray, attrs: Mapping[str, AttrValue], *, where: str
) -> tuple[int, np.ndarray]:
    # the time origin of the stamps: the recording's own (``time_origin_ns``, a ROS time), else
    # 0, or as far after 0 as a first sample before 0 needs (a jittered first stamp, samples
    # before a trigger): stamps are unsigned, and the reader takes the origin back off
    raw = attrs.get("time_origin_ns")
    given = raw if isinstance(raw, int) and not isinstance(raw, bool) else None
    origin_ns = 0 if given is None else given
    stamps = origin_ns + np.round(np.asarray(time_s, dtype=np.float64) * 1e9).astype(np.int64)
    if stamps.size and stamps[0] < 0:
        if given is not None:
            raise RecordingError(
                f"{where}: time {float(time_s[0]):g} s from the recording's time origin "
                f"(attribute time_origin_ns = {given}) is before ROS time 0: it cannot be a "
                "ROS time stamp"
            )
        shift = -int(stamps[0])
        origin_ns += shift
        stamps = stamps + shift
    if stamps.size > 1 and not np.all(np.diff(stamps) > 0):
        raise RecordingError(f"{where}: samples closer than 1 ns cannot be told apart in rosbag2")
    return origin_ns, stamps


def _present(values: np.ndarray | None) -> np.ndarray:
    assert values is not None
    return values


def _storage_for(path: Path, storage: str | None) -> tuple[str, bool]:
    suffix = path.suffix.lower()
    if suffix == ".mcap":
        return "mcap", True
    if suffix == ".db3":
        return "sqlite3", True
    return storage or "mcap", False


def write_rosbag(
    path: str | os.PathLike[str],
    recording: Recording,
    *,
    force: bool = False,
    storage: str | None = None,
) -> None:
    """Write a recording as rosbag2: a ``.mcap`` or ``.db3`` file, else a bag directory."""
    p = Path(path)
    kind, single = _storage_for(p, storage)
    origin_ns, stamps = _stamps(recording.time_s, recording.attrs, where=str(p))
    ids = list(recording.motor_ids)
    tr = [recording.motors[m] for m in ids]
    cur = np.stack([t.current_a for t in tr], axis=1)
    pos = np.stack([t.position_rad for t in tr], axis=1)
    vel = np.stack([t.velocity_rad_s for t in tr], axis=1)
    cmd_ids = [m for m in ids if recording.motors[m].velocity_command_rad_s is not None]
    cmd = [_present(recording.motors[m].velocity_command_rad_s) for m in cmd_ids]
    cmd_arr = np.stack(cmd, axis=1) if cmd_ids else None
    arrays: list[tuple[str, list[str], np.ndarray]] = []
    en_ids = [m for m in ids if recording.motors[m].enabled is not None]
    if en_ids:
        enabled = [_present(recording.motors[m].enabled) for m in en_ids]
        arrays.append(("/enabled", en_ids, np.stack(enabled, axis=1)))
    for topic, group in (
        ("/contact", recording.contact),
        ("/contact_probability", recording.contact_probability),
        ("/ground_truth/contact", recording.ground_truth_contact),
    ):
        if group:
            g_ids = sorted(group)
            arrays.append((topic, g_ids, np.stack([np.asarray(group[m]) for m in g_ids], axis=1)))
    if recording.valid is not None:
        arrays.append(("/valid", ["valid"], recording.valid[:, None]))
    attrs = {**recording.attrs, **provenance(recording.source)}
    with (
        atomic_write(p, force=force) as tmp,
        _BagWriter(tmp, storage=kind, single_file=single) as bag,
    ):
        js = bag.t[JOINT_STATE]
        empty = np.empty(0, dtype=np.float64)
        for k, ns in enumerate(stamps.tolist()):
            if k == 0:
                bag.info(
                    ns, sample_rate_hz=recording.sample_rate_hz, origin_ns=origin_ns, attrs=attrs
                )
            bag.write(
                "/joint_states",
                ns,
                js(
                    header=bag.header(ns), name=ids, position=pos[k], velocity=vel[k], effort=cur[k]
                ),
            )
            if cmd_arr is not None:
                bag.write(
                    "/velocity_command",
                    ns,
                    js(
                        header=bag.header(ns),
                        name=cmd_ids,
                        position=empty,
                        velocity=cmd_arr[k],
                        effort=empty,
                    ),
                )
            for topic, a_ids, values in arrays:
                bag.array(topic, ns, a_ids, values[k])


def write_contacts_rosbag(
    path: str | os.PathLike[str],
    *,
    time_s: Any,
    contact: Mapping[str, Any],
    probability: Mapping[str, Any] | None = None,
    attrs: Mapping[str, AttrValue] | None = None,
    force: bool = False,
    storage: str | None = None,
) -> None:
    """Write detections as rosbag2: ``/contact`` (UInt8MultiArray), ``/contact_probability``."""
    p = Path(path)
    t, c, pr = validate_contacts(
        time_s=time_s, contact=contact, probability=probability, source=str(p)
    )
    kind, single = _storage_for(p, storage)
    attrs = dict(attrs or {})
    origin_ns, stamps = _stamps(t, attrs, where=str(p))
    c_ids = sorted(c)
    c_arr = np.stack([c[m] for m in c_ids], axis=1)
    p_ids = sorted(pr)
    p_arr = np.stack([pr[m] for m in p_ids], axis=1) if p_ids else None
    rate = attrs.get("sample_rate_hz")
    rate_hz = (
        float(rate)
        if isinstance(rate, int | float) and not isinstance(rate, bool)
        else estimate_rate_hz(t)
    )
    with (
        atomic_write(p, force=force) as tmp,
        _BagWriter(tmp, storage=kind, single_file=single) as bag,
    ):
        for k, ns in enumerate(stamps.tolist()):
            if k == 0:
                bag.info(ns, sample_rate_hz=rate_hz, origin_ns=origin_ns, attrs=attrs)
            bag.array("/contact", ns, c_ids, c_arr[k])
            if p_arr is not None:
                bag.array("/contact_probability", ns, p_ids, p_arr[k])


def read_contacts_rosbag(path: str | os.PathLike[str]) -> Contacts:
    """Read detections written by :func:`write_contacts_rosbag`."""
    p = Path(path)
    source = str(p)
    _check_input(p)
    with _bag_guard(source):
        messages, _ = _read_messages(p)
    with guard(source):
        if "/contact" not in messages:
            raise RecordingError(f"{source}: /contact: no such topic")
        stamps = np.asarray([ns for ns, _ in messages["/contact"]], dtype=np.int64)
        info = json.loads(messages[INFO_TOPIC][0][1].data) if INFO_TOPIC in messages else {}
        origin = info.get("time_origin_ns")
        origin_ns = int(origin) if isinstance(origin, int) else int(stamps[0]) if stamps.size else 0
        contact = _array_samples(messages["/contact"], stamps, source=source, topic="/contact")
        prob = {}
        if "/contact_probability" in messages:
            prob = _array_samples(
                messages["/contact_probability"],
                stamps,
                source=source,
                topic="/contact_probability",
            )
        t, c, pr = validate_contacts(
            time_s=(stamps - origin_ns) * 1e-9, contact=contact, probability=prob, source=source
        )
        attrs = {
            k: v
            for k, raw in dict(info.get("attrs", {})).items()
            if (v := attr_value(raw)) is not None
        }
    return Contacts(time_s=t, contact=c, probability=pr, attrs=attrs, source=source)
