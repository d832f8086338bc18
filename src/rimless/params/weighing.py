"""Load per wheel from a weighing protocol (thesis appendix B, eq. B.3-B.6).

The thesis weighed the whole rover (m_real) and the load under wheels 01, 04 and 06, took their
mirror images as equal, and found that the six loads add up to more than the rover weighs
(B.3, B.4). It corrects this with a quotient Q_i = m_sum / m_i per wheel (B.5) and takes
m_real / Q_i as the load of wheel i (B.6): the measured shares, rescaled to the true mass.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from rimless.params.types import Weighing

__all__ = ["LoadDistribution", "load_distribution"]


@dataclass(frozen=True, slots=True)
class LoadDistribution:
    """The result of :func:`load_distribution`.

    Attributes:
        measured_sum_kg: m_sum, the measured loads of every wheel added up, kg (eq. B.3).
        discrepancy_kg: m_sum - m_real, kg (eq. B.4).
        load_fraction: wheel id -> Q_i = m_sum / m_i, dimensionless (eq. B.5).
        wheel_load_kg: wheel id -> m_real / Q_i, kg (eq. B.6).
    """

    measured_sum_kg: float
    discrepancy_kg: float
    load_fraction: Mapping[str, float]
    wheel_load_kg: Mapping[str, float]


def load_distribution(weighing: Weighing) -> LoadDistribution:
    """Load fractions and per-wheel loads from a weighing protocol (eq. B.3-B.6)."""
    loads = weighing.loads_kg()
    measured_sum = sum(loads.values())  # (B.3)
    fraction = {w: measured_sum / m for w, m in sorted(loads.items())}  # (B.5)
    wheel_load = {w: weighing.rover_mass_kg / q for w, q in fraction.items()}  # (B.6)
    return LoadDistribution(
        measured_sum_kg=measured_sum,
        discrepancy_kg=measured_sum - weighing.rover_mass_kg,  # (B.4)
        load_fraction=fraction,
        wheel_load_kg=wheel_load,
    )
