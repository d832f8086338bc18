"""``ResidualMachine``: our detector's state machine on the residual, one wheel fed by hand."""

from __future__ import annotations

import math

import pytest

from rimless.detect import PhaseMap, ResidualMachine
from rimless.detect.machine import LIFTOFF_CONFIRM_S, NEGATIVE_S, run_samples

_DT = 0.01
_SPEED = 2.0  # rad/s
_SIGMA = 0.01  # A: the band is BAND_FRACTION of the amplitude, one sample averaged


def _machine(*, in_contact: bool) -> tuple[ResidualMachine, PhaseMap]:
    machine = ResidualMachine(
        1, spoke_count=3, delta_s=_DT, k_sigma=3.0, band_fraction=0.25, amplitude_quantile=0.9
    )
    machine.b[0] = 0.0
    machine.amp[0] = 1.0  # band half-width 0.25 A
    machine.z[0] = 1 if in_contact else 0
    return machine, PhaseMap(1, 3, crossing_margin=3.0)


def _states(
    machine: ResidualMachine,
    phase_map: PhaseMap,
    currents: list[float],
    *,
    speeds: list[float] | None = None,
) -> list[int]:
    out = []
    for k, current in enumerate(currents):
        speed = _SPEED if speeds is None else speeds[k]
        machine.step(
            [current],
            [speed],
            [True],
            [_SIGMA],
            [speed * _DT],
            warm=[False],
            z_warm=[0],
            phase_map=phase_map,
        )
        out.append(machine.z[0])
    return out


def test_run_samples_spans_a_duration_and_is_at_least_two() -> None:
    assert run_samples(0.03, 0.01) == 4
    assert run_samples(0.02, 0.01) == 3
    assert run_samples(0.001, 0.01) == 2


def test_a_touchdown_is_the_first_sample_above_the_band() -> None:
    machine, phase_map = _machine(in_contact=False)
    states = _states(machine, phase_map, [0.0, 0.1, -0.1, 0.24, 0.3, 0.5])
    assert states == [0, 0, 0, 0, 1, 1]
    assert machine.zone[0] == 1.0
    # (the air level followed the first samples a little, the amplitude the stance's first)
    assert machine.y[0] == pytest.approx(0.5, abs=0.01)
    assert machine.th[0] == pytest.approx(0.25, abs=0.01)


def test_a_liftoff_from_below_waits_the_confirmation_time_in_the_band() -> None:
    machine, phase_map = _machine(in_contact=True)
    confirm = run_samples(LIFTOFF_CONFIRM_S, _DT)
    states = _states(machine, phase_map, [0.5, 0.0, -0.5, -0.5] + [0.0] * (confirm + 2))
    # in contact through the stance's negative end and the first confirm - 1 samples back in
    # the band, air from the confirm-th
    assert states[: 4 + confirm - 1] == [1] * (4 + confirm - 1)
    assert states[4 + confirm - 1 :] == [0] * 3


def test_below_the_band_is_a_touchdown_while_turning_not_while_braking_or_standing() -> None:
    run = run_samples(NEGATIVE_S, _DT)
    below = [-0.5] * (run + 2)

    machine, phase_map = _machine(in_contact=False)
    assert _states(machine, phase_map, below)[run - 1 :] == [1] * 3

    # braking: the speed well below its recent mean (the speed loop's current, no load)
    machine, phase_map = _machine(in_contact=False)
    _states(machine, phase_map, [0.0] * 100)  # the recent mean speed learnt
    slow = [0.2 * _SPEED] * len(below)
    assert _states(machine, phase_map, below, speeds=slow) == [0] * len(below)

    # standing: a free wheel's current falls to the sensor's offset at zero speed
    machine, phase_map = _machine(in_contact=False)
    assert _states(machine, phase_map, below, speeds=[0.0] * len(below)) == [0] * len(below)


def test_the_air_level_follows_the_air_over_a_spoke_period_turned() -> None:
    machine, phase_map = _machine(in_contact=False)
    step_rad = _SPEED * _DT
    _states(machine, phase_map, [0.1])
    # one sample turns step_rad of the 2 pi / 3 period: b moves that fraction of the way
    assert machine.b[0] == pytest.approx(0.1 * step_rad / (2.0 * math.pi / 3.0))
    assert machine.followed[0]
    assert machine.free[0] == machine.b[0]
    # in contact it does not move: the amplitude does
    machine, phase_map = _machine(in_contact=True)
    _states(machine, phase_map, [1.5])
    assert machine.b[0] == 0.0
    assert machine.amp[0] > 1.0
    assert not machine.followed[0]
