"""Round trips canonical HDF5 <-> rosbag2 (MCAP, sqlite3, directory) <-> CSV keep every sample."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np
import pytest

from rimless.io import iter_chunks, read_contacts, read_recording, write_contacts, write_recording
from rimless.recording import Recording

MakeRecording = Callable[..., Recording]
SameRecording = Callable[..., None]

FORMATS = [
    ("rec.h5", None),
    ("rec.csv", None),
    ("rec.mcap", None),
    ("rec.db3", None),
    ("bag", "rosbag2"),
]


@pytest.mark.parametrize(("name", "fmt"), FORMATS)
def test_round_trip_keeps_every_sample(
    tmp_path: Path,
    name: str,
    fmt: str | None,
    make_recording: MakeRecording,
    same_recording: SameRecording,
) -> None:
    rec = make_recording(80, t0=1.5)
    path = tmp_path / name
    write_recording(path, rec, format=fmt)
    back = read_recording(path)
    ns = name.endswith((".mcap", ".db3")) or fmt == "rosbag2"
    same_recording(rec, back, time_atol=1e-9 if ns else 0.0)
    assert back.sample_rate_hz == 100.0
    if not name.endswith(".csv"):
        for key, value in rec.attrs.items():
            assert back.attrs[key] == value


def test_chain_hdf5_rosbag_csv_hdf5(
    tmp_path: Path, make_recording: MakeRecording, same_recording: SameRecording
) -> None:
    rec = make_recording(50, seed=3)
    write_recording(tmp_path / "a.h5", rec)
    write_recording(tmp_path / "b.mcap", read_recording(tmp_path / "a.h5"))
    write_recording(tmp_path / "c.csv", read_recording(tmp_path / "b.mcap"))
    write_recording(tmp_path / "d.db3", read_recording(tmp_path / "c.csv"))
    write_recording(tmp_path / "e.h5", read_recording(tmp_path / "d.db3"))
    same_recording(rec, read_recording(tmp_path / "e.h5"), time_atol=1e-9)


def test_canonical_layout_on_disk(tmp_path: Path, make_recording: MakeRecording) -> None:
    rec = make_recording(20)
    write_recording(tmp_path / "r.h5", rec)
    with h5py.File(tmp_path / "r.h5", "r") as f:
        assert f["time"].dtype == np.float64
        assert f.attrs["sample_rate_hz"] == 100.0
        assert f["motors/01/current"].attrs["units"] == "A"
        assert f["motors/03/enabled"].dtype == np.uint8
        assert f["contact/02"].dtype == np.uint8
        assert f["contact_probability/02"].dtype == np.float32
        assert f["ground_truth/contact/06"].dtype == np.uint8
        assert f.attrs["rimless_version"]


@pytest.mark.parametrize("name", ["r.h5", "r.csv", "r.mcap"])
@pytest.mark.parametrize("chunk", [1, 7, 64, 1000])
def test_chunked_reading_equals_whole(
    tmp_path: Path, name: str, chunk: int, make_recording: MakeRecording
) -> None:
    rec = make_recording(64, seed=5)
    write_recording(tmp_path / name, rec)
    whole = read_recording(tmp_path / name)
    chunks = list(iter_chunks(tmp_path / name, chunk_samples=chunk))
    assert [len(c) for c in chunks[:-1]] == [chunk] * (len(chunks) - 1)
    for m in whole.motor_ids:
        joined = np.concatenate([c.motors[m].current_a for c in chunks])
        np.testing.assert_array_equal(joined, whole.motors[m].current_a)
        joined_gt = np.concatenate([c.ground_truth_contact[m] for c in chunks])
        np.testing.assert_array_equal(joined_gt, whole.ground_truth_contact[m])
    np.testing.assert_array_equal(np.concatenate([c.time_s for c in chunks]), whole.time_s)


def test_hdf5_chunks_read_slices_not_the_whole_file(
    tmp_path: Path, make_recording: MakeRecording
) -> None:
    rec = make_recording(300, full=False)
    write_recording(tmp_path / "r.h5", rec)
    it = iter_chunks(tmp_path / "r.h5", chunk_samples=100)
    first = next(it)
    assert len(first) == 100
    np.testing.assert_array_equal(first.time_s, rec.time_s[:100])


@pytest.mark.parametrize("name", ["d.h5", "d.csv", "d.mcap"])
def test_contacts_round_trip(tmp_path: Path, name: str) -> None:
    rng = np.random.default_rng(9)
    t = np.arange(40) / 100.0
    contact = {m: (rng.random(40) > 0.5).astype(np.uint8) for m in ("01", "02")}
    prob = {m: rng.random(40).astype(np.float32).astype(np.float64) for m in ("01", "02")}
    write_contacts(
        tmp_path / name,
        time_s=t,
        contact=contact,
        probability=prob,
        attrs={"method": "ours", "online": True},
    )
    back = read_contacts(tmp_path / name)
    np.testing.assert_allclose(back.time_s, t, atol=1e-9, rtol=0)
    for m in contact:
        np.testing.assert_array_equal(back.contact[m], contact[m])
        np.testing.assert_array_equal(back.probability[m], prob[m])
    if not name.endswith(".csv"):
        assert back.attrs["method"] == "ours"


def test_contacts_mcap_topics(tmp_path: Path) -> None:
    from rimless.io.rosbag import rosbag_topics

    t = np.arange(5) / 100.0
    write_contacts(
        tmp_path / "d.mcap",
        time_s=t,
        contact={"01": np.zeros(5, np.uint8)},
        probability={"01": np.zeros(5)},
    )
    topics = {
        topic: (msgtype, count) for topic, msgtype, count in rosbag_topics(tmp_path / "d.mcap")
    }
    assert topics["/contact"] == ("std_msgs/msg/UInt8MultiArray", 5)
    assert topics["/contact_probability"] == ("std_msgs/msg/Float32MultiArray", 5)


@pytest.mark.parametrize("name", ["neg.mcap", "neg.db3"])
def test_rosbag_keeps_time_before_zero(
    tmp_path: Path, name: str, make_recording: MakeRecording, same_recording: SameRecording
) -> None:
    # a simulator's jittered first stamp (-1.1 ms), or samples logged before a trigger at 0:
    # the stamps are shifted by a time origin that the reader takes back off
    rec = make_recording(40, t0=-0.2011)
    write_recording(tmp_path / name, rec)
    back = read_recording(tmp_path / name)
    same_recording(rec, back, time_atol=1e-9)
    assert back.time_s[0] < 0.0
    write_contacts(
        tmp_path / f"c{name}",
        time_s=rec.time_s,
        contact=dict(rec.contact),
        probability=dict(rec.contact_probability),
    )
    np.testing.assert_allclose(read_contacts(tmp_path / f"c{name}").time_s, rec.time_s, atol=1e-9)


def test_rosbag_refuses_time_before_a_given_origin(
    tmp_path: Path, make_recording: MakeRecording
) -> None:
    import dataclasses

    from rimless.errors import RecordingError

    rec = make_recording(20, t0=-2.0)
    rec = dataclasses.replace(rec, attrs={**rec.attrs, "time_origin_ns": 1_000_000_000})
    with pytest.raises(RecordingError, match="time_origin_ns"):
        write_recording(tmp_path / "r.mcap", rec)
    assert not (tmp_path / "r.mcap").exists()
