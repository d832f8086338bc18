"""The named suites and writing a suite's files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rimless.errors import OutputExistsError, ParameterError
from rimless.io import read_recording, write_recording
from rimless.sim import SensorModel, simulate, suite
from rimless.sim.suites import SimSpec


def test_protocol_a_is_table_a1_plus_the_wheel_cases() -> None:
    specs = suite("protocol-a")
    assert len(specs) == 20
    rover = [s for s in specs if s.case.startswith("rover-")]
    assert len(rover) == 15
    durations = {s.name: s.duration_s for s in rover}
    assert durations["case1-3_rover-lifted"] == 62.0
    assert durations["case2-1_rover-bench"] == 3.0
    assert durations["case5-3_rover-rough"] == 65.0
    assert {s.case for s in specs if s.case.startswith("wheel-")} == {
        "wheel-free-spin",
        "wheel-flat",
        "wheel-fixed-height",
        "wheel-crevice",
        "wheel-rough",
    }
    assert len({s.name for s in specs}) == len(specs)


def test_benchmark_is_varied_and_moderate() -> None:
    specs = suite("benchmark")
    assert 20 <= len(specs) <= 30
    assert sum(s.duration_s for s in specs) <= 600.0
    assert min(s.speed_rad_s for s in specs) == 0.5
    assert max(s.speed_rad_s for s in specs) == 5.0
    assert {s.current_gain for s in specs} == {0.1, 1.0}
    assert {s.spoke_count for s in specs} == {3, 5}
    assert len({s.load_scale for s in specs}) > 1
    assert any(s.terrain == "rough" or s.case.endswith("rough") for s in specs)
    with pytest.raises(ParameterError, match="suite"):
        suite("nope")


def test_generalization_holds_physics_the_benchmark_lacks() -> None:
    specs = suite("generalization")
    bench = suite("benchmark")
    assert len({s.name for s in specs}) == len(specs)
    # speeds, current gains and spoke counts outside the benchmark suite's
    speeds = {s.speed_rad_s for s in bench}
    assert {0.25, 8.0} <= {s.speed_rad_s for s in specs} - speeds
    assert {s.current_gain for s in specs} == {0.3, 3.0}
    assert 4 in {s.spoke_count for s in specs}
    assert max(s.load_scale for s in specs) > max(s.load_scale for s in bench)
    # other controller tunings and compliance than the simulator's default
    assert {s.tuning.velocity_bandwidth_hz for s in specs if s.tuning} == {5.0, 40.0}
    assert any(s.compliance is not None for s in specs)
    assert all(s.tuning is None and s.compliance is None for s in bench)


def test_spec_tuning_reaches_the_simulation_and_serialises() -> None:
    import dataclasses
    import json

    spec = next(s for s in suite("generalization") if s.tuning is not None)
    assert spec.tuning is not None
    short = dataclasses.replace(spec, duration_s=1.0)
    tuned = short.run()
    default = dataclasses.replace(short, tuning=None).run()
    np.testing.assert_array_equal(tuned.time_s, default.time_s)
    assert not np.allclose(tuned.motors["01"].current_a, default.motors["01"].current_a)
    data = json.loads(json.dumps(short.to_dict()))
    assert data["tuning"]["velocity_bandwidth_hz"] == spec.tuning.velocity_bandwidth_hz


def test_spec_runs_at_another_controller_rate() -> None:
    from rimless.sim import Integration

    spec = SimSpec(name="x", case="wheel-flat", duration_s=0.5, seed=3)
    fast = spec.run(integration=Integration.at_rate(200.0))
    assert fast.sample_rate_hz == pytest.approx(200.0)
    assert len(fast) == 2 * len(spec.run())
    assert fast.attrs["suite_run"] == "x"


def test_spec_runs_and_file_round_trip(tmp_path: Path) -> None:
    spec = SimSpec(name="x", case="wheel-fixed-height", duration_s=1.5, seed=3, spoke_count=5)
    rec = spec.run()
    assert rec.attrs["suite_run"] == "x"
    assert rec.attrs["spoke_count"] == 5
    path = tmp_path / "x.h5"
    write_recording(path, rec)
    back = read_recording(path)
    np.testing.assert_allclose(back.time_s, rec.time_s)
    np.testing.assert_allclose(back.motors["01"].current_a, rec.motors["01"].current_a)
    np.testing.assert_array_equal(back.ground_truth_contact["01"], rec.ground_truth_contact["01"])
    assert back.attrs["ground_truth_angle_reference_rad_01"] == pytest.approx(
        rec.attrs["ground_truth_angle_reference_rad_01"]
    )
    with pytest.raises(OutputExistsError):
        write_recording(
            path, simulate("wheel-free-spin", duration_s=0.5, sensor=SensorModel.ideal())
        )
