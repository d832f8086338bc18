"""Rover parameters: frozen dataclasses with SI units in every name, validated on construction.

The values of the DLR SCOUT rover live in ``data/scout.toml`` (each with its source); this module
only says what a parameter set is and what makes one invalid. Errors name the offending key
(``spoke_count``); :mod:`rimless.params.load` adds the file and the table it was read from.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from rimless.errors import ParameterError

__all__ = [
    "DriveChain",
    "Params",
    "RoverBody",
    "Weighing",
    "WheelGeometry",
    "WheelMasses",
    "WheelMount",
]


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ParameterError(f"{name}: must be a positive number, got {value!r}")


def _non_negative(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise ParameterError(f"{name}: must be a number >= 0, got {value!r}")


def _efficiency(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and 0 < value <= 1):
        raise ParameterError(f"{name}: must lie in (0, 1], got {value!r}")


@dataclass(frozen=True, slots=True)
class WheelGeometry:
    """Geometry of one rimless wheel (thesis table 3.1, fig. 3.2 and 3.4).

    Attributes:
        spoke_count: number of spokes n_S (>= 2).
        hub_inner_diameter_m: inner diameter d_H of the hexagonal hub (wheel mounting), m.
        spoke_length_m: spoke length l_S from the hub's inscribed circle to the foot centre, m.
        foot_height_m: foot height h_F, m; the foot is a half cylinder of this radius.
        width_m: wheel width b_c, m.
        hub_area_m2: cross-section area A_H of the hub used for its inertia, m^2. ``None``
            means the regular hexagon of inner diameter d_H (sqrt(3)/2 d_H^2). The SCOUT file
            sets the thesis's printed 2584.7 mm^2, from which every inertia of the thesis
            follows (ERRATA 3).
    """

    spoke_count: int
    hub_inner_diameter_m: float
    spoke_length_m: float
    foot_height_m: float
    width_m: float
    hub_area_m2: float | None = None

    def __post_init__(self) -> None:
        if isinstance(self.spoke_count, bool) or not isinstance(self.spoke_count, int):
            raise ParameterError(f"spoke_count: must be an integer, got {self.spoke_count!r}")
        if self.spoke_count < 2:
            raise ParameterError(f"spoke_count: must be >= 2, got {self.spoke_count}")
        _positive("hub_inner_diameter_m", self.hub_inner_diameter_m)
        _positive("spoke_length_m", self.spoke_length_m)
        _positive("foot_height_m", self.foot_height_m)
        _positive("width_m", self.width_m)
        if self.hub_area_m2 is not None:
            _positive("hub_area_m2", self.hub_area_m2)

    @property
    def spoke_separation_rad(self) -> float:
        """Angle between neighbouring spokes, v = 2 pi / n_S, rad (thesis sect. 3.3.2)."""
        return 2.0 * math.pi / self.spoke_count

    @property
    def leg_length_m(self) -> float:
        """Distance l from the axle to a foot's centre, d_H / 2 + l_S, m (thesis sect. 3.3.1)."""
        return self.hub_inner_diameter_m / 2.0 + self.spoke_length_m

    @property
    def foot_radius_m(self) -> float:
        """Radius r of the semicircular foot, m (= foot height h_F, thesis fig. 3.4)."""
        return self.foot_height_m

    @property
    def outer_radius_m(self) -> float:
        """Axle to the tip of a foot, l + r, m (r_c3 of eq. 3.3)."""
        return self.leg_length_m + self.foot_radius_m


@dataclass(frozen=True, slots=True)
class WheelMasses:
    """Masses of one wheel's parts (thesis table 3.2 and B.1, corrected by ERRATA 2).

    Attributes:
        hub_kg: the wheel mounting (hub), kg.
        spoke_kg: one spoke, kg.
        foot_kg: one foot, kg.
    """

    hub_kg: float
    spoke_kg: float
    foot_kg: float

    def __post_init__(self) -> None:
        _positive("hub_kg", self.hub_kg)
        _positive("spoke_kg", self.spoke_kg)
        _positive("foot_kg", self.foot_kg)


@dataclass(frozen=True, slots=True)
class DriveChain:
    """Motor, gearbox and motion controller of one wheel (thesis sect. 2.1.1, 3.2.1).

    Attributes:
        gear_ratio: gearbox reduction iota (motor turns per wheel turn), > 0.
        gearbox_efficiency: eta_GB in (0, 1], applied in the direction of power flow.
        gearbox_inertia_kg_m2: gearbox inertia referred to its input (motor) shaft, kg m^2.
        motor_inertia_kg_m2: rotor inertia, kg m^2.
        terminal_resistance_ohm: winding terminal resistance R_M, ohm.
        torque_constant_nm_per_a: k_t, N m / A.
        no_load_current_a: datasheet no-load current I_0, A (motor-side friction).
        supply_voltage_v: supply (battery) voltage V_B, V.
        motor_efficiency: eta_M in (0, 1] (thesis eq. 3.20; the physical model does not use it).
        viscous_friction_nm_s_per_rad: motor-side viscous friction, N m s / rad.
        current_limit_a: largest winding current the controller commands, A.
        overcurrent_trip_a: winding current at which the drive's protection switches it off, A.
    """

    gear_ratio: float
    gearbox_efficiency: float
    gearbox_inertia_kg_m2: float
    motor_inertia_kg_m2: float
    terminal_resistance_ohm: float
    torque_constant_nm_per_a: float
    no_load_current_a: float
    supply_voltage_v: float
    motor_efficiency: float
    viscous_friction_nm_s_per_rad: float = 0.0
    current_limit_a: float = 10.0
    overcurrent_trip_a: float = 3.0

    def __post_init__(self) -> None:
        _positive("gear_ratio", self.gear_ratio)
        _efficiency("gearbox_efficiency", self.gearbox_efficiency)
        _non_negative("gearbox_inertia_kg_m2", self.gearbox_inertia_kg_m2)
        _positive("motor_inertia_kg_m2", self.motor_inertia_kg_m2)
        _positive("terminal_resistance_ohm", self.terminal_resistance_ohm)
        _positive("torque_constant_nm_per_a", self.torque_constant_nm_per_a)
        _non_negative("no_load_current_a", self.no_load_current_a)
        _positive("supply_voltage_v", self.supply_voltage_v)
        _efficiency("motor_efficiency", self.motor_efficiency)
        _non_negative("viscous_friction_nm_s_per_rad", self.viscous_friction_nm_s_per_rad)
        _positive("current_limit_a", self.current_limit_a)
        _positive("overcurrent_trip_a", self.overcurrent_trip_a)

    @property
    def coulomb_friction_nm(self) -> float:
        """Motor-side Coulomb friction k_t I_0, N m (the no-load current taken as Coulomb)."""
        return self.torque_constant_nm_per_a * self.no_load_current_a


_SEGMENTS = ("front", "middle", "rear")
_SIDES = ("left", "right")


@dataclass(frozen=True, slots=True)
class WheelMount:
    """Where a wheel sits on the rover.

    Attributes:
        wheel_id: the motor id, a string ("01".."06" on SCOUT).
        segment: "front", "middle" or "rear".
        side: "left" or "right".
        position_m: axle position (x forward, y left) relative to the rover's centre, m.
    """

    wheel_id: str
    segment: str
    side: str
    position_m: tuple[float, float]

    def __post_init__(self) -> None:
        if not self.wheel_id:
            raise ParameterError("wheel id: must be a non-empty string")
        if self.segment not in _SEGMENTS:
            raise ParameterError(f"segment: must be one of {_SEGMENTS}, got {self.segment!r}")
        if self.side not in _SIDES:
            raise ParameterError(f"side: must be one of {_SIDES}, got {self.side!r}")
        if len(self.position_m) != 2 or not all(
            isinstance(v, int | float) and math.isfinite(v) for v in self.position_m
        ):
            raise ParameterError(f"position_m: must be two finite numbers, got {self.position_m!r}")


@dataclass(frozen=True, slots=True)
class Weighing:
    """A weighing protocol as in thesis appendix B: some wheels weighed, the rest mirrored.

    Attributes:
        rover_mass_kg: the whole rover on one scale, m_real, kg (table B.1 case 5).
        measured_load_kg: wheel id -> load measured under that wheel, kg (table B.1 cases 6-8).
        mirror: wheel id -> the measured wheel it is assumed equal to (symmetry, appendix B).
    """

    rover_mass_kg: float
    measured_load_kg: Mapping[str, float]
    mirror: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _positive("rover_mass_kg", self.rover_mass_kg)
        object.__setattr__(self, "measured_load_kg", MappingProxyType(dict(self.measured_load_kg)))
        object.__setattr__(self, "mirror", MappingProxyType(dict(self.mirror)))
        if not self.measured_load_kg:
            raise ParameterError("measured_load_kg: needs at least one wheel")
        for wheel_id, load in self.measured_load_kg.items():
            _positive(f"measured_load_kg.{wheel_id}", load)
        for wheel_id, source in self.mirror.items():
            if source not in self.measured_load_kg:
                raise ParameterError(f"mirror.{wheel_id}: {source!r} is not a measured wheel")
            if wheel_id in self.measured_load_kg:
                raise ParameterError(f"mirror.{wheel_id}: wheel is measured and mirrored")

    def loads_kg(self) -> dict[str, float]:
        """Every wheel's measured (or mirrored) load, kg."""
        loads = dict(self.measured_load_kg)
        loads.update({w: self.measured_load_kg[s] for w, s in self.mirror.items()})
        return loads


@dataclass(frozen=True, slots=True)
class RoverBody:
    """The rover as a whole.

    Attributes:
        total_mass_kg: rover mass, kg.
        wheels: the wheels, in id order.
        wheel_load_kg: wheel id -> mass carried by that wheel standing still on flat ground, kg.
        gravity_m_s2: gravitational acceleration g, m/s^2.
        weighing: the protocol the loads came from, if they came from one.
    """

    total_mass_kg: float
    wheels: tuple[WheelMount, ...]
    wheel_load_kg: Mapping[str, float]
    gravity_m_s2: float = 9.81
    weighing: Weighing | None = None

    def __post_init__(self) -> None:
        _positive("total_mass_kg", self.total_mass_kg)
        _positive("gravity_m_s2", self.gravity_m_s2)
        object.__setattr__(self, "wheel_load_kg", MappingProxyType(dict(self.wheel_load_kg)))
        ids = [w.wheel_id for w in self.wheels]
        if not ids:
            raise ParameterError("wheels: needs at least one wheel")
        if len(set(ids)) != len(ids):
            raise ParameterError(f"wheels: duplicate wheel id in {ids}")
        if set(self.wheel_load_kg) != set(ids):
            missing = sorted(set(ids) - set(self.wheel_load_kg))
            extra = sorted(set(self.wheel_load_kg) - set(ids))
            raise ParameterError(
                f"wheel_load_kg: must name every wheel exactly (missing {missing}, unknown {extra})"
            )
        for wheel_id, load in self.wheel_load_kg.items():
            _positive(f"wheel_load_kg.{wheel_id}", load)

    @property
    def wheel_ids(self) -> tuple[str, ...]:
        """The wheel ids in file order."""
        return tuple(w.wheel_id for w in self.wheels)

    def wheel(self, wheel_id: str) -> WheelMount:
        """The mount of one wheel; a :class:`ParameterError` names an unknown id."""
        for mount in self.wheels:
            if mount.wheel_id == wheel_id:
                return mount
        raise ParameterError(f"unknown wheel id {wheel_id!r} (known: {list(self.wheel_ids)})")


@dataclass(frozen=True, slots=True)
class Params:
    """A complete parameter set: every wheel alike, plus the rover it is mounted on.

    Attributes:
        geometry: the wheel's geometry.
        masses: the wheel's part masses.
        drive: the drive chain of each wheel.
        rover: the rover body, wheel mounts and loads.
        source: where the set was read from (a path or ``"<embedded scout.toml>"``).
    """

    geometry: WheelGeometry
    masses: WheelMasses
    drive: DriveChain
    rover: RoverBody
    source: str = "<memory>"
