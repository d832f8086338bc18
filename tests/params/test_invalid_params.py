"""More invalid parameter files: every error names the file and the dotted key."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import pytest
import tomli_w

from rimless.errors import ParameterError
from rimless.params import load_params

_DELETE = object()


def _scout() -> dict[str, Any]:
    text = resources.files("rimless.params").joinpath("data/scout.toml").read_text("utf-8")
    return tomllib.loads(text)


def _set(data: dict[str, Any], dotted: str, value: Any) -> None:
    *parents, last = dotted.split(".")
    for key in parents:
        data = data[key]
    if value is _DELETE:
        del data[last]
    else:
        data[last] = value


@pytest.mark.parametrize(
    ("dotted", "value", "message"),
    [
        # missing tables and keys
        ("wheel.masses", _DELETE, "wheel.masses: missing table"),
        ("drive.gear_ratio", _DELETE, "drive.gear_ratio: missing key"),
        ("wheel.masses.foot_kg", _DELETE, "wheel.masses.foot_kg: missing key"),
        ("rover.wheels.01.segment", _DELETE, "rover.wheels.01.segment: missing key"),
        ("rover.weighing.rover_mass_kg", _DELETE, "rover.weighing.rover_mass_kg: missing key"),
        ("rover.weighing", _DELETE, "rover.wheel_load_kg: missing"),
        # unknown keys
        ("drive.colour", 1, "drive.colour: unknown key"),
        ("wheel.masses.bolts_kg", 0.05, "wheel.masses.bolts_kg: unknown key"),
        ("rover.wheels.01.colour", "red", "rover.wheels.01.colour: unknown key"),
        ("rover.weighing.date", "2024", "rover.weighing.date: unknown key"),
        # wrong types
        ("drive", 3, "drive: must be a table, got int"),
        ("wheel.geometry.hub_area_m2", "big", "wheel.geometry.hub_area_m2: must be float"),
        ("drive.gear_ratio", "66", "drive.gear_ratio: must be float"),
        ("rover.wheels.01.side", 3, "rover.wheels.01.side: must be str"),
        ("rover.wheels.01.position_m", "here", "rover.wheels.01.position_m: must be a list"),
        ("rover.weighing.measured_load_kg", 3, "rover.weighing.measured_load_kg: must be a table"),
        ("rover.wheel_load_kg", {"01": "heavy"}, "rover.wheel_load_kg.01: must be a number"),
        # negative or zero masses
        ("wheel.masses.spoke_kg", -0.0676, "wheel.masses.spoke_kg: must be a positive number"),
        ("wheel.masses.foot_kg", 0.0, "wheel.masses.foot_kg: must be a positive number"),
        ("rover.total_mass_kg", -20.0, "rover.total_mass_kg: must be a positive number"),
        ("rover.weighing.rover_mass_kg", -1.0, "rover.weighing.rover_mass_kg: must be a positive"),
        # spoke count
        ("wheel.geometry.spoke_count", 0, "wheel.geometry.spoke_count: must be >= 2"),
        ("wheel.geometry.spoke_count", -3, "wheel.geometry.spoke_count: must be >= 2"),
        # efficiencies outside (0, 1]
        ("drive.gearbox_efficiency", -0.1, "drive.gearbox_efficiency: must lie in (0, 1]"),
        ("drive.gearbox_efficiency", 0.0, "drive.gearbox_efficiency: must lie in (0, 1]"),
        ("drive.gearbox_efficiency", float("nan"), "drive.gearbox_efficiency: must lie in (0, 1]"),
        ("drive.motor_efficiency", 1.0001, "drive.motor_efficiency: must lie in (0, 1]"),
        # other ranges
        ("drive.gear_ratio", -66.0, "drive.gear_ratio: must be a positive number"),
        (
            "drive.viscous_friction_nm_s_per_rad",
            -1e-4,
            "drive.viscous_friction_nm_s_per_rad: must be",
        ),
        ("rover.gravity_m_s2", float("inf"), "rover.gravity_m_s2: must be a positive number"),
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
    text = str(info.value)
    # The file, then the full dotted key (once: no doubled table prefix), then the problem.
    assert text.startswith(f"{path}: {message}")
    assert "\n" not in text


def test_wheel_loads_must_cover_every_wheel(tmp_path: Path) -> None:
    data = _scout()
    data["rover"]["wheel_load_kg"] = {"01": 3.0}
    path = tmp_path / "loads.toml"
    path.write_text(tomli_w.dumps(data), "utf-8")
    with pytest.raises(ParameterError, match=r"loads\.toml: rover\.wheel_load_kg: must name"):
        load_params(path)
