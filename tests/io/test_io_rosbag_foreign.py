"""Foreign rosbag2 input: JointState with other joint names, DynamicJointState currents."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rimless.errors import RecordingError
from rimless.io import read_recording
from rimless.io.rosbag import _typestore

N = 12
JOINTS = ["wheel_front_left", "wheel_front_right"]


def _write_bag(path: Path, *, dynamic: bool) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer

    store: Any = _typestore()
    types = store.types
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        js = writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        djs = None
        if dynamic:
            djs = writer.add_connection(
                "/dynamic_joint_states", "control_msgs/msg/DynamicJointState", typestore=store
            )
        for k in range(N):
            ns = 5_000_000_000 + k * 10_000_000
            stamp = types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
            header = types["std_msgs/msg/Header"](stamp=stamp, frame_id="")
            msg = types["sensor_msgs/msg/JointState"](
                header=header,
                name=list(reversed(JOINTS)),  # another order than the mapping
                position=np.array([2.0 * k, 1.0 * k]),
                velocity=np.array([20.0, 10.0]),
                effort=np.array([0.0, 0.0]) if dynamic else np.array([200.0, 100.0]),
            )
            writer.write(js, ns, store.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
            if djs is not None:
                iv = types["control_msgs/msg/InterfaceValue"]
                values = [
                    iv(interface_names=["position", "current"], values=np.array([0.0, 300.0 + k]))
                    for _ in JOINTS
                ]
                m = types["control_msgs/msg/DynamicJointState"](
                    header=header, joint_names=JOINTS, interface_values=values
                )
                writer.write(djs, ns, store.serialize_cdr(m, "control_msgs/msg/DynamicJointState"))


MAPPING = """
[rosbag]
joints = { wheel_front_left = "01", wheel_front_right = "02" }

[defaults.current]
unit = "mA"
"""


def test_joint_state_with_joint_mapping(tmp_path: Path) -> None:
    _write_bag(tmp_path / "bag", dynamic=False)
    (tmp_path / "m.toml").write_text(MAPPING)
    rec = read_recording(tmp_path / "bag", mapping=tmp_path / "m.toml")
    assert rec.motor_ids == ("01", "02")
    np.testing.assert_allclose(rec.time_s, np.arange(N) / 100.0, atol=1e-12)
    np.testing.assert_allclose(rec.motors["01"].current_a, 0.1)
    np.testing.assert_allclose(rec.motors["02"].current_a, 0.2)
    np.testing.assert_allclose(rec.motors["02"].position_rad, 2.0 * np.arange(N))
    assert rec.sample_rate_hz == pytest.approx(100.0)


def test_current_from_dynamic_joint_state(tmp_path: Path) -> None:
    _write_bag(tmp_path / "bag", dynamic=True)
    text = MAPPING.replace(
        "[rosbag]", '[rosbag]\ndynamic_joint_state_topic = "/dynamic_joint_states"'
    )
    (tmp_path / "m.toml").write_text(text)
    rec = read_recording(tmp_path / "bag", mapping=tmp_path / "m.toml")
    np.testing.assert_allclose(rec.motors["01"].current_a, (300.0 + np.arange(N)) / 1000.0)
    np.testing.assert_allclose(rec.motors["01"].velocity_rad_s, 10.0)


def test_joint_names_need_a_mapping(tmp_path: Path) -> None:
    _write_bag(tmp_path / "bag", dynamic=False)
    with pytest.raises(RecordingError, match="invalid motor id 'wheel_front_right'"):
        read_recording(tmp_path / "bag")
    (tmp_path / "m.toml").write_text('[rosbag]\njoints = { nowhere = "01" }\n')
    with pytest.raises(RecordingError, match="joint\\(s\\) \\['nowhere'\\]"):
        read_recording(tmp_path / "bag", mapping=tmp_path / "m.toml")
