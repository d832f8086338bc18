"""The simulation's tunable figures (``rimless.sim.config``)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rimless.errors import ParameterError
from rimless.sim import Integration


def test_integration_at_rate_of_the_thesis_controller_is_the_default() -> None:
    assert Integration.at_rate(100.0) == Integration()
    fifty = Integration.at_rate(50.0)
    assert fifty.control_period_s == pytest.approx(0.02)
    assert fifty.substeps == 10
    assert fifty.timestep_s == pytest.approx(0.002)
    fast = Integration.at_rate(200.0)
    assert fast.control_period_s == pytest.approx(0.005)
    assert fast.substeps == 3
    assert fast.timestep_s == pytest.approx(0.005 / 3)


@given(st.floats(min_value=1.0, max_value=5000.0), st.floats(min_value=1e-4, max_value=0.01))
def test_integration_at_rate_takes_the_longest_step_that_divides_the_period(
    rate_hz: float, max_timestep_s: float
) -> None:
    got = Integration.at_rate(rate_hz, max_timestep_s=max_timestep_s)
    assert got.control_period_s == pytest.approx(1.0 / rate_hz)
    assert got.timestep_s <= max_timestep_s * (1.0 + 1e-9)
    assert got.substeps * got.timestep_s == pytest.approx(got.control_period_s)
    if got.substeps > 1:  # one step fewer would be too long
        assert got.control_period_s / (got.substeps - 1) > max_timestep_s * (1.0 - 1e-9)


@pytest.mark.parametrize("rate_hz", [0.0, -100.0, math.nan, math.inf])
def test_integration_at_rate_refuses_a_rate_that_is_not_one(rate_hz: float) -> None:
    with pytest.raises(ParameterError, match="sample_rate_hz"):
        Integration.at_rate(rate_hz)
    with pytest.raises(ParameterError, match="max_timestep_s"):
        Integration.at_rate(100.0, max_timestep_s=0.0)
