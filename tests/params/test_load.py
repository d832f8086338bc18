"""Parameter files: the embedded SCOUT set and every kind of bad file."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import pytest
import tomli_w

from rimless.errors import ParameterError
from rimless.params import EMBEDDED_SOURCE, load_params, params_from_mapping, params_to_mapping


def _scout() -> dict[str, Any]:
    text = resources.files("rimless.params").joinpath("data/scout.toml").read_text("utf-8")
    return tomllib.loads(text)


def test_embedded_scout_loads() -> None:
    params = load_params()
    assert params.source == EMBEDDED_SOURCE
    assert params.geometry.spoke_count == 3
    assert params.drive.gear_ratio == 66.0
    assert params.rover.wheel_ids == ("01", "02", "03", "04", "05", "06")
    # The six loads are the rover's mass rescaled by eq. B.5/B.6, so they add up to it.
    assert sum(params.rover.wheel_load_kg.values()) == pytest.approx(20.001)


def test_round_trip_through_toml(tmp_path: Path) -> None:
    path = tmp_path / "p.toml"
    path.write_text(tomli_w.dumps(params_to_mapping(load_params())), "utf-8")
    again = load_params(path)
    assert again.geometry == load_params().geometry
    assert again.drive == load_params().drive
    assert dict(again.rover.wheel_load_kg) == dict(load_params().rover.wheel_load_kg)


def _set(data: dict[str, Any], dotted: str, value: Any) -> None:
    *parents, last = dotted.split(".")
    for key in parents:
        data = data[key]
    if value is _DELETE:
        del data[last]
    else:
        data[last] = value


_DELETE = object()


@pytest.mark.parametrize(
    ("dotted", "value", "message"),
    [
        ("wheel.geometry.spoke_count", _DELETE, "wheel.geometry.spoke_count: missing key"),
        ("wheel.geometry.spokes", 3, "wheel.geometry.spokes: unknown key"),
        ("wheel.geometry.spoke_count", 1, "wheel.geometry.spoke_count: must be >= 2"),
        ("wheel.geometry.spoke_count", 3.0, "wheel.geometry.spoke_count: must be int"),
        ("wheel.geometry.width_m", "wide", "wheel.geometry.width_m: must be float"),
        ("wheel.masses.hub_kg", -0.2, "wheel.masses.hub_kg: must be a positive number"),
        ("drive.gearbox_efficiency", 1.2, "drive.gearbox_efficiency: must lie in (0, 1]"),
        ("drive.motor_efficiency", 0.0, "drive.motor_efficiency: must lie in (0, 1]"),
        ("drive.torque_constant_nm_per_a", True, "drive.torque_constant_nm_per_a: must be float"),
        ("rover.total_mass_kg", _DELETE, "rover.total_mass_kg: missing key"),
        ("rover.wheels.01.segment", "nose", "rover.wheels.01.segment: must be one of"),
        ("rover.weighing.measured_load_kg.04", -1.0, "measured_load_kg.04: must be a positive"),
        ("rover.weighing.mirror.03", "09", "rover.weighing.mirror.03: '09' is not a measured"),
        ("colour", "red", "colour: unknown table"),
    ],
)
def test_bad_parameters_name_file_and_key(
    tmp_path: Path, dotted: str, value: Any, message: str
) -> None:
    data = _scout()
    _set(data, dotted, value)
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(data), "utf-8")
    with pytest.raises(ParameterError) as info:
        load_params(path)
    assert str(info.value).startswith(f"{path}: ")
    assert message in str(info.value)


def test_unreadable_and_invalid_files(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match=r"missing\.toml: cannot read"):
        load_params(tmp_path / "missing.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("[wheel\n", "utf-8")
    with pytest.raises(ParameterError, match=r"broken\.toml: not valid TOML"):
        load_params(broken)


def test_mapping_source_is_named() -> None:
    with pytest.raises(ParameterError, match=r"^here: wheel: missing table"):
        params_from_mapping({}, source="here")
