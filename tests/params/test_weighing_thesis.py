"""Thesis appendix B (eq. B.3-B.6) reproduced from table B.1 by load_distribution."""

from __future__ import annotations

import pytest

from rimless.params import Weighing, load_distribution, load_params

# Table B.1 means: case 5 (whole rover), cases 6-8 (under motors 01, 04, 06).
MEASURED = {"01": 3.017, "04": 5.016, "06": 2.929}
MIRROR = {"02": "01", "03": "04", "05": "06"}
PRINTED_B6 = {"01": 2.7522, "04": 4.5758, "06": 2.6719}  # eq. B.6: m_f, m_m, m_r


def test_b3_b4_b5() -> None:
    weighing = load_params().rover.weighing
    assert weighing is not None
    dist = load_distribution(weighing)
    assert dist.measured_sum_kg == pytest.approx(21.924, abs=0.5e-3)  # eq. B.3
    assert dist.discrepancy_kg == pytest.approx(1.923, abs=0.5e-3)  # eq. B.4
    for wheel, q in {"01": 7.2668, "04": 4.3708, "06": 7.4851}.items():  # eq. B.5
        assert dist.load_fraction[wheel] == pytest.approx(q, abs=0.5e-4)
        assert dist.load_fraction[MIRROR_OF[wheel]] == dist.load_fraction[wheel]


MIRROR_OF = {source: target for target, source in MIRROR.items()}


def test_b6_with_the_measured_rover_mass() -> None:
    # With m_real = 20.001 kg (table B.1 case 5, the embedded file), B.6 agrees with the
    # printed values within the scales' 0.1 % tolerance (Protocol B) ...
    dist = load_distribution(load_params().rover.weighing)  # type: ignore[arg-type]
    for wheel, printed in PRINTED_B6.items():
        assert dist.wheel_load_kg[wheel] == pytest.approx(printed, rel=1e-3)
    # ... and the six loads add up to the rover again (the point of B.5/B.6).
    assert sum(dist.wheel_load_kg.values()) == pytest.approx(20.001)


def test_b6_as_printed_follows_from_20_000_kg() -> None:
    # The printed B.6 follows from m_real = 20.000 kg, not the 20.001 kg of case 5: with
    # 20.000 every printed value is within one unit of its last digit (m_r = 2.67196 is
    # printed truncated, 2.6719); with 20.001 every one is off by 1.7 to 2.4 units.
    at_20_000 = load_distribution(Weighing(20.000, MEASURED, MIRROR)).wheel_load_kg
    at_20_001 = load_distribution(Weighing(20.001, MEASURED, MIRROR)).wheel_load_kg
    for wheel, printed in PRINTED_B6.items():
        assert abs(at_20_000[wheel] - printed) < 1e-4
        assert abs(at_20_001[wheel] - printed) > 1.5e-4
