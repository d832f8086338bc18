"""Reading and writing parameter sets as TOML.

``load_params()`` with no path gives the embedded SCOUT set (``data/scout.toml``). Every error
names the file and the dotted key: ``my.toml: drive.gearbox_efficiency: must lie in (0, 1]``.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import MISSING, fields
from importlib import resources
from pathlib import Path
from typing import Any

from rimless.errors import ParameterError
from rimless.params.types import (
    DriveChain,
    Params,
    RoverBody,
    Weighing,
    WheelGeometry,
    WheelMasses,
    WheelMount,
)
from rimless.params.weighing import load_distribution

__all__ = ["EMBEDDED_SOURCE", "load_params", "params_from_mapping", "params_to_mapping"]

EMBEDDED_SOURCE = "<embedded scout.toml>"

_TYPES: dict[str, tuple[type, ...]] = {
    "float": (int, float),
    "int": (int,),
    "str": (str,),
}


def _table(data: Mapping[str, Any], key: str, where: str) -> Mapping[str, Any]:
    if key not in data:
        raise ParameterError(f"{where}{key}: missing table")
    value = data[key]
    if not isinstance(value, Mapping):
        raise ParameterError(f"{where}{key}: must be a table, got {type(value).__name__}")
    return value


def _scalar_fields(
    cls: type, table: Mapping[str, Any], where: str, *, only: set[str] | None = None
) -> dict[str, Any]:
    """Read the scalar fields of a dataclass from a table, checking names and types."""
    known = {f.name: f for f in fields(cls) if only is None or f.name in only}
    unknown = sorted(set(table) - set(known))
    if unknown:
        raise ParameterError(f"{where}{unknown[0]}: unknown key (known: {sorted(known)})")
    out: dict[str, Any] = {}
    for name, spec in known.items():
        type_name = str(spec.type).replace(" | None", "")
        has_default = spec.default is not MISSING or spec.default_factory is not MISSING
        if name not in table:
            if has_default:
                continue
            raise ParameterError(f"{where}{name}: missing key")
        value = table[name]
        allowed = _TYPES.get(type_name)
        if allowed is None:
            raise ParameterError(f"{where}{name}: cannot be set here")
        if isinstance(value, bool) or not isinstance(value, allowed):
            raise ParameterError(
                f"{where}{name}: must be {type_name}, got {type(value).__name__} {value!r}"
            )
        out[name] = float(value) if type_name == "float" else value  # type: ignore[arg-type]
    return out


def _build(cls: type, table: Mapping[str, Any], where: str, **extra: Any) -> Any:
    kwargs = _scalar_fields(cls, {k: v for k, v in table.items() if k not in extra}, where)
    try:
        return cls(**kwargs, **extra)
    except ParameterError as exc:
        raise ParameterError(f"{where}{exc}") from None
    except TypeError as exc:  # a required field left out
        raise ParameterError(f"{where.rstrip('.')}: {exc}") from None


def _float_map(value: Any, where: str) -> dict[str, float]:
    if not isinstance(value, Mapping):
        raise ParameterError(f"{where}: must be a table of numbers")
    out: dict[str, float] = {}
    for key, item in value.items():
        if isinstance(item, bool) or not isinstance(item, int | float):
            raise ParameterError(f"{where}.{key}: must be a number, got {item!r}")
        out[str(key)] = float(item)
    return out


def _rover(table: Mapping[str, Any]) -> RoverBody:
    known = {"total_mass_kg", "gravity_m_s2", "wheels", "weighing", "wheel_load_kg"}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ParameterError(f"rover.{unknown[0]}: unknown key (known: {sorted(known)})")
    wheels_table = _table(table, "wheels", "rover.")
    wheels: list[WheelMount] = []
    for wheel_id, spec in wheels_table.items():
        where = f"rover.wheels.{wheel_id}."
        if not isinstance(spec, Mapping):
            raise ParameterError(f"{where.rstrip('.')}: must be a table")
        allowed = {"segment", "side", "position_m"}
        bad = sorted(set(spec) - allowed)
        if bad:
            raise ParameterError(f"{where}{bad[0]}: unknown key (known: {sorted(allowed)})")
        for key in sorted(allowed):
            if key not in spec:
                raise ParameterError(f"{where}{key}: missing key")
        for key in ("segment", "side"):
            if not isinstance(spec[key], str):
                raise ParameterError(f"{where}{key}: must be str, got {spec[key]!r}")
        position = spec["position_m"]
        if not isinstance(position, list) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in position
        ):
            raise ParameterError(f"{where}position_m: must be a list of two numbers")
        try:
            wheels.append(
                WheelMount(
                    wheel_id=str(wheel_id),
                    segment=str(spec["segment"]),
                    side=str(spec["side"]),
                    position_m=tuple(float(v) for v in position),  # type: ignore[arg-type]
                )
            )
        except ParameterError as exc:
            raise ParameterError(f"{where}{exc}") from None

    weighing: Weighing | None = None
    if "weighing" in table:
        w = _table(table, "weighing", "rover.")
        allowed = {"rover_mass_kg", "measured_load_kg", "mirror"}
        bad = sorted(set(w) - allowed)
        if bad:
            raise ParameterError(f"rover.weighing.{bad[0]}: unknown key (known: {sorted(allowed)})")
        for key in ("rover_mass_kg", "measured_load_kg"):
            if key not in w:
                raise ParameterError(f"rover.weighing.{key}: missing key")
        mirror = w.get("mirror", {})
        if not isinstance(mirror, Mapping) or not all(isinstance(v, str) for v in mirror.values()):
            raise ParameterError("rover.weighing.mirror: must be a table of wheel ids")
        mass = w["rover_mass_kg"]
        if isinstance(mass, bool) or not isinstance(mass, int | float):
            raise ParameterError(f"rover.weighing.rover_mass_kg: must be a number, got {mass!r}")
        measured = _float_map(w["measured_load_kg"], "rover.weighing.measured_load_kg")
        try:
            weighing = Weighing(
                rover_mass_kg=float(mass),
                measured_load_kg=measured,
                mirror={str(k): v for k, v in mirror.items()},
            )
        except ParameterError as exc:
            raise ParameterError(f"rover.weighing.{exc}") from None

    if "wheel_load_kg" in table:
        wheel_load = _float_map(table["wheel_load_kg"], "rover.wheel_load_kg")
    elif weighing is not None:
        wheel_load = dict(load_distribution(weighing).wheel_load_kg)
    else:
        raise ParameterError("rover.wheel_load_kg: missing (give it, or a [rover.weighing] table)")

    scalar_names = {"total_mass_kg", "gravity_m_s2"}
    scalars = _scalar_fields(
        RoverBody,
        {k: v for k, v in table.items() if k in scalar_names},
        "rover.",
        only=scalar_names,
    )
    try:
        return RoverBody(
            **scalars, wheels=tuple(wheels), wheel_load_kg=wheel_load, weighing=weighing
        )
    except ParameterError as exc:
        raise ParameterError(f"rover.{exc}") from None


def params_from_mapping(data: Mapping[str, Any], *, source: str = "<memory>") -> Params:
    """Build a :class:`Params` from parsed TOML; errors name ``source`` and the key."""
    try:
        known = {"wheel", "drive", "rover"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ParameterError(f"{unknown[0]}: unknown table (known: {sorted(known)})")
        wheel = _table(data, "wheel", "")
        bad = sorted(set(wheel) - {"geometry", "masses"})
        if bad:
            raise ParameterError(f"wheel.{bad[0]}: unknown key (known: ['geometry', 'masses'])")
        geometry = _build(WheelGeometry, _table(wheel, "geometry", "wheel."), "wheel.geometry.")
        masses = _build(WheelMasses, _table(wheel, "masses", "wheel."), "wheel.masses.")
        drive = _build(DriveChain, _table(data, "drive", ""), "drive.")
        rover = _rover(_table(data, "rover", ""))
    except ParameterError as exc:
        raise ParameterError(f"{source}: {exc}") from None
    return Params(geometry=geometry, masses=masses, drive=drive, rover=rover, source=source)


def load_params(path: str | Path | None = None) -> Params:
    """Read a parameter file; ``None`` gives the embedded SCOUT parameters."""
    if path is None:
        text = resources.files("rimless.params").joinpath("data/scout.toml").read_text("utf-8")
        source = EMBEDDED_SOURCE
    else:
        source = str(path)
        try:
            text = Path(path).read_text("utf-8")
        except OSError as exc:
            raise ParameterError(f"{source}: cannot read: {exc.strerror or exc}") from None
        except UnicodeDecodeError:
            raise ParameterError(f"{source}: not a UTF-8 text file") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{source}: not valid TOML: {exc}") from None
    return params_from_mapping(data, source=source)


def params_to_mapping(params: Params) -> dict[str, Any]:
    """The parameter set as plain data (TOML- and JSON-ready), loads included."""

    def scalars(obj: Any) -> dict[str, Any]:
        return {
            f.name: getattr(obj, f.name) for f in fields(obj) if getattr(obj, f.name) is not None
        }

    rover = params.rover
    out_rover: dict[str, Any] = {
        "total_mass_kg": rover.total_mass_kg,
        "gravity_m_s2": rover.gravity_m_s2,
        "wheels": {
            w.wheel_id: {"segment": w.segment, "side": w.side, "position_m": list(w.position_m)}
            for w in rover.wheels
        },
        "wheel_load_kg": dict(rover.wheel_load_kg),
    }
    if rover.weighing is not None:
        out_rover["weighing"] = {
            "rover_mass_kg": rover.weighing.rover_mass_kg,
            "measured_load_kg": dict(rover.weighing.measured_load_kg),
            "mirror": dict(rover.weighing.mirror),
        }
    return {
        "wheel": {"geometry": scalars(params.geometry), "masses": scalars(params.masses)},
        "drive": scalars(params.drive),
        "rover": out_rover,
    }
