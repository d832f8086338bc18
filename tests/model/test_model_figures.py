"""drive_figures: inertias, loads (eq. B.5, B.6), peak gravity torque and current."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from rimless.model import (
    VARIANTS,
    drive_figures,
    inertia_at_motor_kg_m2,
    inertia_at_wheel_kg_m2,
    wheel_inertia,
)
from rimless.params import load_distribution, load_params

PARAMS = load_params()


@pytest.mark.parametrize("variant", VARIANTS)
def test_figures_of_the_scout(variant: str) -> None:
    fig = drive_figures(PARAMS, variant=variant)
    assert fig.variant == variant
    assert fig.wheel_inertia_kg_m2 == (
        wheel_inertia(PARAMS.geometry, PARAMS.masses, variant=variant).wheel_inertia_kg_m2
    )
    assert fig.inertia_at_wheel_kg_m2 == inertia_at_wheel_kg_m2(PARAMS, variant=variant)
    assert fig.inertia_at_motor_kg_m2 == inertia_at_motor_kg_m2(PARAMS, variant=variant)
    assert PARAMS.rover.weighing is not None
    dist = load_distribution(PARAMS.rover.weighing)
    assert dict(fig.load_fraction) == dict(dist.load_fraction)
    assert dict(fig.wheel_load_kg) == dict(dist.wheel_load_kg)
    # Eq. B.5 (thesis appendix B), to the printed 4 decimals.
    for wheel, q in {"01": 7.2668, "04": 4.3708, "06": 7.4851}.items():
        assert fig.load_fraction[wheel] == pytest.approx(q, abs=0.5e-4)
    # The peak lies at the touchdown, psi = -pi/3, for both variants on the SCOUT.
    assert fig.peak_gravity_angle_rad == pytest.approx(-math.pi / 3.0)


def test_physical_peak_torque_and_current() -> None:
    fig = drive_figures(PARAMS, variant="physical")
    for wheel, load in fig.wheel_load_kg.items():
        torque = load * 9.81 * 0.1525 * math.sin(math.pi / 3.0)  # m g l sin(pi/n)
        assert fig.peak_gravity_torque_nm[wheel] == pytest.approx(torque, rel=1e-6)
        # Through 66:1 at 72 %, k_t = 60.3 mNm/A (ERRATA scale check).
        current = torque / (66.0 * 0.72 * 0.0603)
        assert fig.peak_gravity_current_a[wheel] == pytest.approx(current, rel=1e-6)
    # ERRATA: the middle wheels (4.58 kg) need about 5.9 Nm and 2 A.
    assert fig.peak_gravity_torque_nm["04"] == pytest.approx(5.9, abs=0.05)
    assert fig.peak_gravity_current_a["04"] == pytest.approx(2.0, abs=0.1)


def test_loads_without_a_weighing_and_other_spoke_counts() -> None:
    loads = {"01": 3.0, "02": 3.0, "03": 5.0, "04": 5.0, "05": 2.0, "06": 2.0}
    rover = replace(PARAMS.rover, weighing=None, wheel_load_kg=loads)
    params = replace(PARAMS, rover=rover, geometry=replace(PARAMS.geometry, spoke_count=5))
    fig = drive_figures(params)
    assert dict(fig.wheel_load_kg) == loads
    assert fig.load_fraction["03"] == pytest.approx(20.0 / 5.0)  # m_sum / m_i (eq. B.5)
    assert fig.peak_gravity_angle_rad == pytest.approx(-math.pi / 5.0)
    assert fig.peak_gravity_torque_nm["03"] == pytest.approx(
        5.0 * 9.81 * 0.1525 * math.sin(math.pi / 5.0), rel=1e-6
    )
