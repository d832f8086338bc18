"""Bad input gives a RecordingError naming file and dataset; fuzzed files only RimlessError."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rimless.errors import OutputExistsError, RecordingError, RimlessError
from rimless.io import atomic_write, iter_chunks, read_recording, write_recording
from rimless.recording import Recording

MakeRecording = Callable[..., Recording]


def _canonical(path: Path, n: int = 20) -> None:
    with h5py.File(path, "w") as f:
        f.attrs["sample_rate_hz"] = 100.0
        f["time"] = np.arange(n) / 100.0
        for m in ("01", "02"):
            for k in ("current", "position", "velocity"):
                f[f"motors/{m}/{k}"] = np.zeros(n)


def _edit(path: Path, fn: Callable[[h5py.File], None]) -> None:
    with h5py.File(path, "a") as f:
        fn(f)


def _replace(name: str, data: object) -> Callable[[h5py.File], None]:
    def fn(f: h5py.File) -> None:
        del f[name]
        f[name] = data

    return fn


CASES: list[tuple[str, Callable[[h5py.File], None], str]] = [
    (
        "missing dataset",
        lambda f: f.__delitem__("motors/02/velocity"),
        "/motors/02/velocity: missing",
    ),
    ("missing time", lambda f: f.__delitem__("time"), "/time: missing"),
    (
        "wrong shape",
        _replace("motors/01/current", np.zeros((20, 2))),
        "/motors/01/current: expected a 1-D",
    ),
    ("wrong dtype", _replace("motors/01/current", np.array([b"x"] * 20)), "not numeric"),
    (
        "different length",
        _replace("motors/01/position", np.zeros(19)),
        "/motors/01/position: has 19 samples",
    ),
    (
        "nan",
        _replace("motors/02/current", np.r_[np.zeros(5), np.nan, np.zeros(14)]),
        "/motors/02/current: sample 5 is not finite",
    ),
    ("inf time", _replace("time", np.r_[np.arange(19) / 100.0, np.inf]), "/time: sample 19"),
    (
        "non-monotonic",
        _replace("time", np.r_[np.arange(10), 5, np.arange(11, 20)] / 100.0),
        "decreasing",
    ),
    (
        "duplicated",
        _replace("time", np.r_[np.arange(10), 9, np.arange(11, 20)] / 100.0),
        "duplicated",
    ),
    (
        "unknown motor id",
        lambda f: f.__setitem__("contact/07", np.zeros(20, np.uint8)),
        "/contact/07: unknown motor id",
    ),
    (
        "bad motor id",
        lambda f: f.__setitem__("motors/a_b/current", np.zeros(20)),
        "invalid motor id",
    ),
    ("not binary", lambda f: f.__setitem__("motors/01/enabled", np.full(20, 2)), "not 0 or 1"),
]


@pytest.mark.parametrize(("what", "edit", "message"), CASES, ids=[c[0] for c in CASES])
def test_bad_hdf5_names_file_and_dataset(
    tmp_path: Path, what: str, edit: Callable[[h5py.File], None], message: str
) -> None:
    path = tmp_path / "bad.h5"
    _canonical(path)
    _edit(path, edit)
    before = path.read_bytes()
    with pytest.raises(RecordingError, match=message) as info:
        read_recording(path)
    assert str(path) in str(info.value)
    with pytest.raises(RecordingError):
        list(iter_chunks(path, chunk_samples=6))
    assert path.read_bytes() == before  # opened read-only, never changed


def test_empty_truncated_corrupt_missing(tmp_path: Path) -> None:
    good = tmp_path / "good.h5"
    _canonical(good)
    data = good.read_bytes()
    (tmp_path / "empty.h5").write_bytes(b"")
    (tmp_path / "trunc.h5").write_bytes(data[: len(data) // 2])
    (tmp_path / "corrupt.h5").write_bytes(b"\x89HDF\r\n\x1a\n" + b"\x00" * 500)
    (tmp_path / "text.csv").write_text("")
    (tmp_path / "bad.mcap").write_bytes(b"not a bag at all")
    for name, message in (
        ("empty.h5", "empty"),
        ("trunc.h5", "HDF5"),
        ("corrupt.h5", "HDF5"),
        ("missing.h5", "does not exist"),
        ("text.csv", "empty"),
        ("bad.mcap", "rosbag2"),
        ("missing.db3", "does not exist"),
    ):
        with pytest.raises(RecordingError, match=message):
            read_recording(tmp_path / name)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("time,01_current,01_position\n0,1,2\n", r"\['01_velocity'\]: missing"),
        (
            "time,01_current,01_position,01_velocity,07_contact\n0,1,2,3,0\n",
            "unknown motor id '07'",
        ),
        ("time,01_current,01_position,01_velocity\n0,1,2,3\n0.01,x,2,3\n", "line 3: 'x'"),
        ("time,01_current,01_position,01_velocity\n0,1,2,3\n0,1,2,3\n", "duplicated"),
        ("time,01_current,01_position,01_velocity\n0,1,2\n", "3 fields"),
        ("time,01_current,01_position,01_velocity\n0,nan,2,3\n", "01_current.*not finite"),
        ("time,01_current,01_position,01_velocity,bogus\n0,1,2,3,4\n", "column 'bogus'"),
        ("time,01_current,01_position,01_velocity\n", "no samples"),
    ],
)
def test_bad_csv(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(RecordingError, match=message) as info:
        read_recording(path)
    assert "bad.csv" in str(info.value)


def test_refuse_to_overwrite(tmp_path: Path, make_recording: MakeRecording) -> None:
    rec = make_recording(10)
    for name in ("r.h5", "r.csv", "r.mcap", "r.db3"):
        path = tmp_path / name
        write_recording(path, rec)
        before = path.read_bytes()
        with pytest.raises(OutputExistsError, match=name):
            write_recording(path, rec)
        assert path.read_bytes() == before
        write_recording(path, make_recording(12, seed=1), force=True)
        assert len(read_recording(path)) == 12


def _fail_writing(target: Path, *, force: bool) -> None:
    with atomic_write(target, force=force) as tmp:
        tmp.write_bytes(b"partial")
        raise RuntimeError("disk full")


def test_failed_write_leaves_nothing(tmp_path: Path) -> None:
    target = tmp_path / "out.h5"
    with pytest.raises(RuntimeError):
        _fail_writing(target, force=False)
    assert os.listdir(tmp_path) == []
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        _fail_writing(target, force=True)
    assert sorted(os.listdir(tmp_path)) == ["out.h5"]
    assert target.read_bytes() == b"old"


def test_failed_recording_write_leaves_nothing(
    tmp_path: Path, make_recording: MakeRecording
) -> None:
    rec = make_recording(10)
    bad = Recording(
        time_s=rec.time_s,
        sample_rate_hz=100.0,
        motors=rec.motors,
        attrs={"fine": 1, "bad": [1, 2]},  # type: ignore[dict-item]
    )
    for name in ("r.h5", "r.mcap"):
        with pytest.raises(RimlessError):
            write_recording(tmp_path / name, bad if name.endswith(".h5") else _negative(rec))
    assert os.listdir(tmp_path) == []


def _negative(rec: Recording) -> Recording:
    # time before its own ROS time origin (the epoch): no stamp can hold it
    return Recording(
        time_s=rec.time_s - 1.0,
        sample_rate_hz=100.0,
        motors=rec.motors,
        attrs={"time_origin_ns": 0},
    )


_DTYPES = st.sampled_from(["f8", "f4", "i4", "u1", "S3", "c8", "?"])
_SHAPES = st.sampled_from([(0,), (1,), (5,), (6,), (5, 2), ()])


@st.composite
def _malformed(draw: st.DrawFn) -> list[tuple[str, str, tuple[int, ...], str]]:
    names = st.sampled_from(
        [
            "time",
            "motors/01/current",
            "motors/01/position",
            "motors/01/velocity",
            "motors/01/enabled",
            "motors/02/current",
            "contact/01",
            "contact_probability/01",
            "ground_truth/contact/03",
            "valid",
            "motors/x_y/current",
        ]
    )
    return draw(
        st.lists(
            st.tuples(names, _DTYPES, _SHAPES, st.sampled_from(["zeros", "ramp", "random", "nan"])),
            min_size=0,
            max_size=8,
            unique_by=lambda x: x[0],
        )
    )


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(items=_malformed(), rate=st.sampled_from([100.0, -1.0, None]), cut=st.integers(0, 3))
def test_malformed_files_raise_only_rimless_errors(
    tmp_path: Path, items: list[tuple[str, str, tuple[int, ...], str]], rate: float | None, cut: int
) -> None:
    path = tmp_path / f"fuzz-{abs(hash((tuple(items), rate, cut)))}.h5"
    rng = np.random.default_rng(0)
    with h5py.File(path, "w") as f:
        if rate is not None:
            f.attrs["sample_rate_hz"] = rate
        for name, dtype, shape, fill in items:
            size = int(np.prod(shape)) if shape else 1
            if dtype == "S3":
                data = np.full(shape, b"abc", dtype="S3")
            else:
                base = {
                    "zeros": np.zeros(size),
                    "ramp": np.arange(size) / 100.0,
                    "random": rng.normal(size=size),
                    "nan": np.full(size, np.nan),
                }[fill]
                data = np.asarray(base.reshape(shape) if shape else base[0])
                if dtype not in ("f8", "f4", "c8"):
                    data = np.nan_to_num(data).astype(dtype)
                else:
                    data = data.astype(dtype)
            f.create_dataset(name, data=data)
    if cut:
        raw = path.read_bytes()
        path.write_bytes(raw[: len(raw) * cut // 4])
    with contextlib.suppress(RimlessError):
        read_recording(path)
    with contextlib.suppress(RimlessError):
        list(iter_chunks(path, chunk_samples=2))


@pytest.mark.parametrize("suffix", [".mcap", ".db3", ".csv"])
def test_truncated_outputs_raise_only_rimless_errors(
    tmp_path: Path, suffix: str, make_recording: MakeRecording
) -> None:
    good = tmp_path / f"good{suffix}"
    write_recording(good, make_recording(15))
    raw = good.read_bytes()
    for frac in (0.1, 0.35, 0.6, 0.9):
        bad = tmp_path / f"cut{int(frac * 100)}{suffix}"
        bad.write_bytes(raw[: int(len(raw) * frac)])
        with contextlib.suppress(RimlessError):
            read_recording(bad)
