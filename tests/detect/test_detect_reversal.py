"""``rimless.detect.reversal``: the air level of a direction not yet seen (a first reversal)."""

from __future__ import annotations

import math

import numpy as np

from rimless.detect.reversal import REVERSAL_FLAT_FRACTION, REVERSAL_SPOKES, ReversalLevels

SPOKES = 3
PERIOD = 2.0 * math.pi / SPOKES
STEP = 0.02  # rad turned per sample (2 rad/s at 100 Hz)
SIGMA = 0.02


def _watch(values: np.ndarray, *, held: bool = True, level: float = 0.0) -> float | None:
    watch = ReversalLevels(1, spoke_count=SPOKES, k_sigma=3.0)
    watch.start(0)
    for value in values:
        got = watch.step(
            0,
            STEP,
            float(value),
            held=held,
            level=level,
            band=3.0 * SIGMA,
            sigma=SIGMA,
            structure=0.5,
        )
        if got is not None:
            assert not watch.watching[0]
            return got
    return None


def _samples(fraction: float) -> int:
    return math.ceil(fraction * PERIOD / STEP)


def test_a_flat_stretch_above_the_carried_level_is_the_new_directions_air() -> None:
    """A free wheel after its first reversal: its current 2 x 0.069 A of friction above the
    level carried from the other direction, held in contact; after half a spoke period turned
    the stretch's mean is the level, within its noise."""
    rng = np.random.default_rng(0)
    values = 0.138 + rng.normal(0.0, SIGMA, _samples(2.0))
    got = _watch(values)
    assert got is not None
    assert abs(got - 0.138) < 3.0 * SIGMA / math.sqrt(_samples(REVERSAL_FLAT_FRACTION))


def test_a_stance_and_the_air_at_the_level_leave_the_level_alone() -> None:
    rng = np.random.default_rng(1)
    n = _samples(REVERSAL_SPOKES)
    psi = np.linspace(-math.pi / SPOKES, math.pi / SPOKES, n) % (2 * math.pi / SPOKES)
    stance = 0.5 * -np.sin(psi - math.pi / SPOKES) / math.sin(math.pi / SPOKES)
    assert _watch(0.1 + stance + rng.normal(0.0, SIGMA, n)) is None  # the gravity curve turns
    assert _watch(rng.normal(0.0, SIGMA, n)) is None  # the air where the level is
    assert _watch(-0.3 + rng.normal(0.0, SIGMA, n)) is None  # below: a stance's negative end
    # flat and above, but the machine published air meanwhile: its level follows the air
    assert _watch(0.138 + rng.normal(0.0, SIGMA, n), held=False) is None


def test_a_flat_stretch_louder_than_the_sensor_is_no_air() -> None:
    """As flat as the air over half a period, but its spread about the fit three times the
    sensor's noise (a stance's load varying on rough ground; the fit is of the running median of
    three samples, which takes a third of white noise's spread away)."""
    rng = np.random.default_rng(2)
    n = _samples(REVERSAL_SPOKES)
    assert _watch(0.2 + rng.normal(0.0, 3.0 * SIGMA, n)) is None


def test_the_watch_ends_after_its_spoke_periods() -> None:
    rng = np.random.default_rng(3)
    n = _samples(REVERSAL_SPOKES)
    late = np.concatenate([0.5 + 0.4 * np.sin(np.arange(n) * 0.2), np.full(n, 0.138)])
    assert _watch(late + rng.normal(0.0, SIGMA, late.size)) is None
