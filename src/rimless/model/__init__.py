"""The drive-chain model: wheel inertia, contact geometry, expected free and contact currents.

Thesis chapter 3 (eq. 3.1-3.31) in two variants: ``"physical"`` (default; ERRATA 5-8 applied)
and ``"thesis"`` (as printed, for reproducing its figures). See ``docs/model.md``.
"""

from rimless.model.drive import (
    DEFAULT_PHI_MIN_RAD,
    DEFAULT_VELOCITY_SCALE_RAD_S,
    ExpectedCurrents,
    expected_currents,
    inertia_at_motor_kg_m2,
    inertia_at_wheel_kg_m2,
)
from rimless.model.figures import REFERENCE_VELOCITY_RAD_S, DriveFigures, drive_figures
from rimless.model.gravity import STANDARD_GRAVITY_M_S2, gravity_torque_nm
from rimless.model.inertia import WheelInertia, regular_hexagon_area_m2, wheel_inertia
from rimless.model.kinematics import (
    axle_height_m,
    contact_distance_m,
    contact_vector_m,
    standing_spoke_angle_rad,
    standing_spoke_deviation_rad,
)
from rimless.model.variants import DEFAULT_VARIANT, VARIANTS, Variant, check_variant

__all__ = [
    "DEFAULT_PHI_MIN_RAD",
    "DEFAULT_VARIANT",
    "DEFAULT_VELOCITY_SCALE_RAD_S",
    "REFERENCE_VELOCITY_RAD_S",
    "STANDARD_GRAVITY_M_S2",
    "VARIANTS",
    "DriveFigures",
    "ExpectedCurrents",
    "Variant",
    "WheelInertia",
    "axle_height_m",
    "check_variant",
    "contact_distance_m",
    "contact_vector_m",
    "drive_figures",
    "expected_currents",
    "gravity_torque_nm",
    "inertia_at_motor_kg_m2",
    "inertia_at_wheel_kg_m2",
    "regular_hexagon_area_m2",
    "standing_spoke_angle_rad",
    "standing_spoke_deviation_rad",
    "wheel_inertia",
]
