"""Describe any HDF5 file (tree, shapes, dtypes, attributes, first values) and propose a mapping.

Used by ``rimless inspect``. The proposal is a guess from names (``current``, ``cur``, ``pos``,
``enc``, ``vel``, ``rpm``, ``time``, ``stamp``, ...), ``units`` attributes and the motor number
in the name or the column; it is meant to be checked and edited, then passed to
``rimless convert --mapping``.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Final

import h5py
import numpy as np

from rimless.io._common import attr_value, guard
from rimless.io.hdf5 import open_hdf5

__all__ = ["H5Node", "describe_hdf5", "format_tree", "propose_mapping"]

_FIRST: Final = 3


@dataclass(frozen=True, slots=True)
class H5Node:
    """One group or dataset of an HDF5 file.

    Attributes:
        path: absolute path (``/`` for the root).
        kind: ``"group"`` or ``"dataset"``.
        shape: dataset shape (``()`` for groups).
        dtype: dataset dtype as text (``""`` for groups).
        attrs: attributes (flat scalars as values, anything else as text).
        first: the first values, as text (datasets only).
        fields: field names of a compound (table) dataset.
    """

    path: str
    kind: str
    shape: tuple[int, ...] = ()
    dtype: str = ""
    attrs: Mapping[str, Any] = field(default_factory=dict)
    first: str = ""
    fields: tuple[str, ...] = ()


def _attrs(obj: h5py.HLObject) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, raw in obj.attrs.items():
        value = attr_value(raw)
        out[key] = value if value is not None else np.array2string(np.asarray(raw), threshold=6)
    return out


def _first(ds: h5py.Dataset) -> str:
    try:
        if ds.shape == ():
            return repr(ds[()])
        if ds.shape[0] == 0:
            return "(empty)"
        values = ds[: min(_FIRST, ds.shape[0])]
    except (OSError, ValueError, TypeError) as exc:
        return f"(unreadable: {exc})"
    if ds.dtype.names:
        return "; ".join(
            ", ".join(f"{n}={np.asarray(row[n]).tolist()!r}" for n in ds.dtype.names[:8])
            for row in values[:2]
        )
    return np.array2string(np.asarray(values), threshold=12, precision=6)


def describe_hdf5(path: str | os.PathLike[str]) -> list[H5Node]:
    """Every group and dataset of an HDF5 file, in order (opened read-only)."""
    source = str(path)
    nodes: list[H5Node] = []
    with open_hdf5(path) as f, guard(source):
        nodes.append(H5Node(path="/", kind="group", attrs=_attrs(f)))

        def visit(name: str, obj: h5py.HLObject) -> None:
            p = "/" + name
            if isinstance(obj, h5py.Dataset):
                nodes.append(
                    H5Node(
                        path=p,
                        kind="dataset",
                        shape=tuple(int(s) for s in obj.shape),
                        dtype=str(obj.dtype),
                        attrs=_attrs(obj),
                        first=_first(obj),
                        fields=tuple(obj.dtype.names or ()),
                    )
                )
            elif isinstance(obj, h5py.Group):
                nodes.append(H5Node(path=p, kind="group", attrs=_attrs(obj)))

        f.visititems(visit)
    return nodes


def format_tree(nodes: list[H5Node]) -> str:
    """The nodes as an indented tree, one line per node (plus attributes and first values)."""
    lines = []
    for node in nodes:
        depth = 0 if node.path == "/" else node.path.count("/")
        pad = "  " * depth
        name = node.path if node.path == "/" else node.path.rsplit("/", 1)[1]
        if node.path == "/":
            lines.append("/")
        elif node.kind == "group":
            lines.append(f"{pad}{name}/")
        else:
            lines.append(f"{pad}{name}  {node.shape} {node.dtype}")
            if node.first:
                lines.append(f"{pad}    first: {node.first}")
        for key, value in node.attrs.items():
            lines.append(f"{pad}    @{key} = {value!r}")
    return "\n".join(lines)


_TOKEN = re.compile(r"[a-z]+|\d+")
_KIND_WORDS: Final = {
    "time": {"time", "times", "timestamp", "timestamps", "stamp", "stamps", "t"},
    "current": {"current", "currents", "cur", "curr", "amp", "amps", "effort", "ia", "iq"},
    "position": {
        "position",
        "positions",
        "pos",
        "angle",
        "angles",
        "enc",
        "encoder",
        "ticks",
        "counts",
        "phi",
    },
    "velocity": {"velocity", "velocities", "vel", "speed", "speeds", "rpm", "omega"},
    "enabled": {"enabled", "enable", "powered"},
}
_COMMAND_WORDS: Final = {"cmd", "command", "commanded", "setpoint", "target", "demand"}


def _tokens(name: str) -> list[str]:
    name = re.sub(r"([a-z])([A-Z])", r"\1_\2", name)
    return _TOKEN.findall(name.lower())


def _classify(name: str) -> str | None:
    tokens = set(_tokens(name))
    found = [k for k, words in _KIND_WORDS.items() if tokens & words]
    if len(found) != 1:
        return None
    kind = found[0]
    if kind == "velocity" and tokens & _COMMAND_WORDS:
        return "velocity_command"
    return kind


def _motor_number(name: str) -> str | None:
    numbers = re.findall(r"\d+", name)
    return numbers[-1].zfill(2) if numbers else None


def _unit(kind: str, name: str, units_attr: object, dtype: np.dtype[Any]) -> str | None:
    tokens = set(_tokens(name))
    text = str(units_attr).strip() if units_attr is not None else ""
    if kind == "current":
        return "mA" if text == "mA" or "ma" in tokens or "milliamp" in tokens else "A"
    if kind == "position":
        if tokens & {"enc", "encoder", "ticks", "counts", "inc"} or dtype.kind in "iu":
            return "counts"
        return "deg" if text.startswith("deg") or "deg" in tokens else "rad"
    if kind in ("velocity", "velocity_command"):
        if text == "rpm" or "rpm" in tokens:
            return "rpm"
        return "deg/s" if text.startswith("deg") or "deg" in tokens else "rad/s"
    return None


def _time_unit(name: str, units_attr: object, values: np.ndarray) -> tuple[str, float | None]:
    text = str(units_attr).strip() if units_attr is not None else ""
    tokens = set(_tokens(name))
    for unit in ("ns", "us", "ms", "s"):
        if text == unit or unit in tokens:
            return unit, None
    steps = np.diff(values.astype(np.float64)) if values.size > 1 else np.array([])
    step = float(np.median(steps)) if steps.size else 0.0
    if values.dtype.kind in "iu" and step == 1.0:
        return "index", 100.0
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9)):
        if 1e-4 <= step * scale <= 1.0:
            return unit, None
    return "s", None


def propose_mapping(path: str | os.PathLike[str]) -> tuple[dict[str, Any], list[str]]:
    """A mapping guessed from names, as TOML-able data, and notes on what to check.

    The proposal is not validated: encoder counts, for instance, get ``counts_per_rev`` and
    ``gear_ratio`` set to 0, which :func:`~rimless.io.load_mapping` refuses until they are
    filled in.
    """
    source = str(path)
    notes: list[str] = []
    candidates: list[tuple[str, dict[str, Any], str, int, Any, np.dtype[Any]]] = []
    with open_hdf5(path) as f, guard(source):

        def visit(name: str, obj: h5py.HLObject) -> None:
            if not isinstance(obj, h5py.Dataset) or obj.shape == ():
                return
            p = "/" + name
            units = obj.attrs.get("units")
            if obj.dtype.names and obj.ndim == 1:
                for fname in obj.dtype.names:
                    ftype = obj.dtype.fields[fname][0]
                    if ftype.kind in "biuf" and ftype.shape == ():
                        loc = {"dataset": p, "field": fname}
                        candidates.append((f"{p}/{fname}", loc, fname, obj.shape[0], None, ftype))
            elif obj.ndim == 1 and obj.dtype.kind in "biuf":
                candidates.append(
                    (p, {"dataset": p}, name.rsplit("/", 1)[-1], obj.shape[0], units, obj.dtype)
                )
            elif obj.ndim == 2 and obj.dtype.kind in "biuf" and obj.shape[1] <= 64:
                for col in range(obj.shape[1]):
                    loc = {"dataset": p, "column": col}
                    candidates.append(
                        (f"{p}[{col + 1}]", loc, name, obj.shape[0], units, obj.dtype)
                    )

        f.visititems(visit)
        time_c = [c for c in candidates if _classify(c[0]) == "time" or _classify(c[2]) == "time"]
        mapping: dict[str, Any] = {}
        if time_c:
            full, loc, leaf, n, units, dtype = max(time_c, key=lambda c: c[3])
            ds = f[loc["dataset"]]
            head = (
                ds.fields(loc["field"])[:100]
                if "field" in loc
                else (ds[:100, loc["column"]] if "column" in loc else ds[:100])
            )
            unit, rate = _time_unit(leaf, units, np.asarray(head))
            mapping["time"] = {**loc, "unit": unit}
            if rate is not None:
                mapping["time"]["rate_hz"] = rate
                notes.append("time looks like a sample index: check time.rate_hz")
            n_time = n
        else:
            notes.append("no time stamps found: set [time] by hand")
            n_time = -1
        motors: dict[str, dict[str, Any]] = {}
        for full, loc, leaf, n, units, dtype in candidates:
            kind = _classify(leaf) or _classify(full)
            if kind in (None, "time") or (n_time >= 0 and n != n_time):
                continue
            assert kind is not None
            number = _motor_number(full)
            motor = str(loc["column"] + 1).zfill(2) if "column" in loc else number or "01"
            spec: dict[str, Any] = {**loc}
            sig_unit = _unit(kind, leaf, units, dtype)
            if sig_unit is not None:
                spec["unit"] = sig_unit
            if sig_unit in ("counts", "counts/s"):
                spec.update({"counts_per_rev": 0, "gear_ratio": 0, "side": "motor"})
                notes.append(
                    f"motor {motor} {kind} looks like encoder counts: set "
                    "counts_per_rev, gear_ratio and side"
                )
            if kind in motors.get(motor, {}):
                notes.append(f"motor {motor}: several candidates for {kind}; kept {full}")
                continue
            motors.setdefault(motor, {})[kind] = spec
        for motor, signals in sorted(motors.items()):
            missing = [k for k in ("current", "position", "velocity") if k not in signals]
            if missing:
                notes.append(f"motor {motor}: nothing found for {missing}")
        if motors:
            mapping["motors"] = dict(sorted(motors.items()))
        else:
            notes.append("no current/position/velocity signals recognised")
    return mapping, notes
