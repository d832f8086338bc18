"""The development loop (``benchmarks/devloop.py``): its runs, its settings, its scores."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from rimless.errors import RimlessError
from rimless.params import Params, load_params
from rimless.recording import Recording
from rimless.sim import SimSpec
from tests.bench._scripts import load_script


@pytest.fixture(scope="module")
def devloop() -> ModuleType:
    return load_script("devloop")


def test_probe_is_drawn_the_same_for_a_seed_within_its_ranges(devloop: ModuleType) -> None:
    a, b = devloop.probe_specs(7, runs=12), devloop.probe_specs(7, runs=12)
    assert a == b
    assert devloop.probe_specs(8, runs=12) != a
    assert len(devloop.probe_specs()) == devloop.PROBE_RUNS
    assert [s.case for s in a[:4]] == ["rover-tripod", "rover-sync", "rover-rough", "rover-rough"]
    assert a[3].gait == "tripod"
    for s in a:
        assert 0.5 <= s.speed_rad_s <= 5.0
        assert 0.05 <= s.current_gain <= 3.0
        assert 0.7 <= s.load_scale <= 1.5
        assert s.spoke_count in (3, 4, 5)
        assert s.tuning is not None
        assert 4.0 <= s.tuning.velocity_bandwidth_hz <= 40.0
        assert s.compliance is not None
        assert 0.001 <= s.compliance.spoke_static_deflection_m <= 0.008
        assert 0.008 <= s.compliance.foot_timeconst_s <= 0.03
    assert len({devloop.run_key(s) for s in a}) == len(a)


def test_benchmark_runs_at_both_gains(devloop: ModuleType) -> None:
    from rimless.bench.quality import CURRENT_GAINS
    from rimless.sim import suite

    runs = devloop.suite_runs("benchmark")
    assert len(runs) == len(CURRENT_GAINS) * len(suite("benchmark"))
    assert {s.current_gain for s in runs} == set(CURRENT_GAINS)
    with pytest.raises(RimlessError, match="suite"):
        devloop.suite_runs("nope")


def test_slopes_run_both_gaits_up_and_down_at_both_gains(devloop: ModuleType) -> None:
    from rimless.bench.quality import CURRENT_GAINS

    runs = devloop.suite_runs("slopes")
    assert len(runs) == len(CURRENT_GAINS) * len(devloop.slope_specs())
    assert len({devloop.run_key(s) for s in runs}) == len(runs)
    for case in ("rover-tripod", "rover-sync"):
        slopes = {s.slope_rad for s in runs if s.case == case}
        assert slopes == set(devloop.SLOPES_RAD)
        assert min(slopes) < 0.0 < max(slopes)
    assert {devloop._gain_key("slopes", s) for s in runs} == {f"{g:g}" for g in CURRENT_GAINS}


def test_spokes_run_both_gaits_at_every_spoke_count_and_gain(devloop: ModuleType) -> None:
    runs = devloop.suite_runs("spokes")
    assert len(runs) == len(devloop.SPOKES_GAINS) * len(devloop.spoke_specs())
    assert len({devloop.run_key(s) for s in runs}) == len(runs)
    assert {s.spoke_count for s in runs} == set(devloop.SPOKE_COUNTS)
    assert {s.speed_rad_s for s in runs} == set(devloop.SPOKES_SPEEDS_RAD_S)
    assert {s.case for s in runs} == {"rover-tripod", "rover-sync"}
    assert all(s.terrain is None and s.slope_rad == 0.0 for s in runs)
    # the same physics at every gain: one seed per run, whatever its gain
    seeds = {(s.name, s.seed) for s in runs}
    assert len(seeds) == len(devloop.spoke_specs()) == len({name for name, _ in seeds})
    keys = {devloop._gain_key("spokes", s) for s in runs}
    assert "0.1, 5 spokes, tripod" in keys
    assert len(keys) == len(devloop.SPOKES_GAINS) * len(devloop.SPOKE_COUNTS) * 2


def test_operator_runs_every_case_driven_at_random_at_both_gains(devloop: ModuleType) -> None:
    from rimless.bench.quality import CURRENT_GAINS

    runs = devloop.suite_runs("operator")
    assert len(runs) == len(CURRENT_GAINS) * len(devloop.operator_specs())
    assert len({devloop.run_key(s) for s in runs}) == len(runs)
    assert {s.case for s in runs} == set(devloop.OPERATOR_CASES)
    assert {s.commands for s in runs} == {"operator"}
    assert {s.speed_rad_s for s in runs} == set(devloop.OPERATOR_SPEEDS_RAD_S)
    seeds = {(s.name, s.seed) for s in runs}
    assert len(seeds) == len(devloop.operator_specs()) == len({name for name, _ in seeds})
    keys = {devloop._gain_key("operator", s) for s in runs}
    assert "1, rover-lifted" in keys
    assert len(keys) == len(CURRENT_GAINS) * len(devloop.OPERATOR_CASES)


def test_a_cache_holds_runs_of_one_controller_rate(devloop: ModuleType, tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    devloop._claim_rate(cache, 100.0)
    devloop._claim_rate(cache, 100.0)  # (the same rate again: fine)
    with pytest.raises(RimlessError, match="100 Hz, not 200 Hz"):
        devloop._claim_rate(cache, 200.0)
    with pytest.raises(RimlessError, match="100 Hz, not 200 Hz"):
        devloop.simulate_suites(["benchmark"], cache=cache, jobs=1, probe_seed=1, rate_hz=200.0)
    with pytest.raises(RimlessError, match="sample_rate_hz"):
        devloop.simulate_suites(
            ["benchmark"], cache=tmp_path / "other", jobs=1, probe_seed=1, rate_hz=0.0
        )
    assert not (tmp_path / "other").exists()


def test_settings_are_literals_applied_to_existing_constants(
    devloop: ModuleType, monkeypatch: pytest.MonkeyPatch
) -> None:
    from rimless.detect import template

    assert devloop.parse_setting("rimless.detect.template.RAMP_HALF_FRACTION=0.5") == (
        "rimless.detect.template",
        "RAMP_HALF_FRACTION",
        0.5,
    )
    assert devloop.parse_setting("a.B=(1, 2)")[2] == (1, 2)
    for bad in ("nodot=1", "a.B", "a.B=open('x')", "=1"):
        with pytest.raises(RimlessError, match="--set"):
            devloop.parse_setting(bad)
    monkeypatch.setattr(template, "RAMP_HALF_FRACTION", template.RAMP_HALF_FRACTION)
    devloop.apply_settings([("rimless.detect.template", "RAMP_HALF_FRACTION", 0.125)])
    assert template.RAMP_HALF_FRACTION == 0.125
    with pytest.raises(RimlessError, match="has no"):
        devloop.apply_settings([("rimless.detect.template", "NOT_A_CONSTANT", 1)])


def test_differences_name_the_runs_that_changed(devloop: ModuleType) -> None:
    base = {"accuracy": 0.9, "touchdowns_matched": 3, "touchdowns_true": 4, "touchdowns_false": 1}
    before = {"a@1": base, "b@1": base}
    after = {"a@1": base, "b@1": {**base, "touchdowns_false": 2}}
    assert devloop.differences(before, before) == []
    (line,) = devloop.differences(before, after)
    assert line.startswith("b@1:")
    assert "false 1 -> 2" in line


def _tiny_runs(name: str, *, probe_seed: int = 0) -> list[SimSpec]:
    del probe_seed
    spec = SimSpec(name="t1_rover-tripod", case="rover-tripod", duration_s=2.0, seed=3)
    if name == "benchmark":
        lifted = SimSpec(name="t2_rover-lifted", case="rover-lifted", duration_s=2.0, seed=4)
        return [dataclasses.replace(s, current_gain=g) for s in (spec, lifted) for g in (1.0, 0.1)]
    return [dataclasses.replace(spec, current_gain=0.3)]


def _scored_alone(rec: Recording, *, params: Params | None = None) -> dict[str, Any]:
    # our detector online on one recording, scored by rimless.evaluate (the oracle the
    # development loop's pooling is checked against)
    from rimless.detect import detect
    from rimless.evaluate import evaluate

    res = detect(rec, method="ours", online=True, params=params)
    truth = dict(rec.ground_truth_contact)
    scored: dict[str, Any] = evaluate(
        truth,
        {m: res.contact[m] for m in truth},
        sample_rate_hz=rec.sample_rate_hz,
        observable={m: rec.observable(m) for m in truth},
    ).pooled.to_dict()
    return scored


def _tiny_benchmark(devloop: ModuleType, monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Any:
    # the tiny benchmark (_tiny_runs) simulated into tmp_path, and its scores
    monkeypatch.setattr(devloop, "suite_runs", _tiny_runs)
    assert devloop.main(["simulate", "benchmark", "--cache", str(tmp_path), "--jobs", "1"]) == 0
    return devloop.score_suite("benchmark", cache=tmp_path, jobs=1)


def _printed(
    devloop: ModuleType, capsys: pytest.CaptureFixture[str], command: str, cache: Path
) -> str:
    # what the counting `command` prints for the cached benchmark (it succeeds)
    assert devloop.main([command, "benchmark", "--cache", str(cache), "--jobs", "1"]) == 0
    return capsys.readouterr().out


def test_scores_pool_the_driving_runs_per_gain_like_evaluate(
    devloop: ModuleType,
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    from rimless.io import read_recording

    scores = _tiny_benchmark(devloop, monkeypatch, tmp_path)
    # the lifted rover is not a driving case: one run per gain, scored alone
    assert sorted(scores.pooled) == ["0.1", "1"]
    assert sorted(scores.per_run) == ["t1_rover-tripod@0.1", "t1_rover-tripod@1"]
    for gain in (1.0, 0.1):
        want = _scored_alone(
            read_recording(tmp_path / "benchmark" / f"t1_rover-tripod@{gain:g}.h5")
        )
        got = scores.pooled[f"{gain:g}"]
        for key in ("accuracy", "touchdowns_true", "touchdowns_matched", "touchdowns_false"):
            assert got[key] == want[key], key
    # end to end: per-run figures written, refused without --force, compared
    per_run = tmp_path / "base.json"
    args = ["score", "benchmark", "--cache", str(tmp_path), "--jobs", "1"]
    assert devloop.main([*args, "--per-run", str(per_run)]) == 0
    assert set(json.loads(per_run.read_text())) == set(scores.per_run)
    assert devloop.main([*args, "--per-run", str(per_run)]) == 2
    capsys.readouterr()
    # a band of 100 noise sigmas: every decision changes, and the runs that changed are named
    # (jobs 1 sets the constant in this process: monkeypatch puts it back)
    from rimless.detect import ours

    monkeypatch.setattr(ours, "K_SIGMA", ours.K_SIGMA)
    wide = "rimless.detect.ours.K_SIGMA=100.0"
    assert devloop.main([*args, "--set", wide, "--against", str(per_run)]) == 0
    out = capsys.readouterr().out
    assert "benchmark ours/online gain 1: accuracy" in out
    assert "t1_rover-tripod@" in out


def test_layer_errors_split_the_scored_samples_and_errors_of_the_scores(
    devloop: ModuleType,
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The errors per publishing layer add up to the pooled score's: the same samples (the
    driving runs, per gain), the same online decisions."""
    scores = _tiny_benchmark(devloop, monkeypatch, tmp_path)
    counts = devloop.layer_errors("benchmark", cache=tmp_path, jobs=1)
    assert sorted(counts) == sorted(scores.pooled) == ["0.1", "1"]
    layers = len(devloop.LAYER_NAMES)
    for gain_key, got in counts.items():
        want = scores.pooled[gain_key]
        samples, wrong, early, missed = (int(v) for v in got[:layers].sum(axis=0))
        assert samples == want["n_samples"]
        assert wrong == early + missed
        assert wrong == round((1.0 - want["accuracy"]) * samples)
        assert got[-1, 0] <= samples  # reversed motion: some of the scored samples
        assert (got[:, 1] <= got[:, 0]).all()
    out = _printed(devloop, capsys, "layers", tmp_path)
    assert "benchmark ours/online gain 1:" in out
    for name in (*devloop.LAYER_NAMES, "reversed motion"):
        assert f"  {name} " in out
    assert devloop.main(["layers", "probe", "--cache", str(tmp_path / "none")]) == 2


def test_always_contact_scores_the_truths_contact_share(
    devloop: ModuleType, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """The trivial baseline (``--method always-contact``): its accuracy is the share of the
    scored samples in contact, and it finds no touchdown."""

    from rimless.io import read_recording

    monkeypatch.setattr(devloop, "suite_runs", _tiny_runs)
    assert devloop.main(["simulate", "benchmark", "--cache", str(tmp_path), "--jobs", "1"]) == 0
    scores = devloop.score_suite("benchmark", cache=tmp_path, method="always-contact", jobs=1)
    rec = read_recording(tmp_path / "benchmark" / "t1_rover-tripod@1.h5")
    share = np.mean(
        np.concatenate(
            [rec.ground_truth_contact[m][rec.observable(m)] for m in rec.ground_truth_contact]
        )
    )
    got = scores.pooled["1"]
    assert got["accuracy"] == pytest.approx(share)
    assert got["touchdowns_matched"] == 0
    assert got["touchdowns_false"] == 0


def test_scoring_an_uncached_suite_says_how_to_simulate_it(
    devloop: ModuleType, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert devloop.main(["score", "probe", "--cache", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "not simulated" in err
    assert "devloop.py simulate probe" in err


def test_perturbed_runs_are_detected_and_scored_perturbed(
    devloop: ModuleType, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """``--perturb 50Hz`` halves every run's samples: the detector and the scoring both see the
    perturbed recording (as the benchmark's robustness section does), drawn from the run's own
    seed."""
    from rimless.bench.robustness import PERTURBATIONS
    from rimless.io import read_recording

    monkeypatch.setattr(devloop, "suite_runs", _tiny_runs)
    simulate = ["simulate", "generalization", "--cache", str(tmp_path), "--jobs", "1"]
    assert devloop.main(simulate) == 0
    scores = devloop.score_suite("generalization", cache=tmp_path, jobs=1, perturbation="50Hz")
    (spec,) = _tiny_runs("generalization")
    pert = next(p for p in PERTURBATIONS if p.name == "50Hz")
    rec = pert.apply(
        read_recording(tmp_path / "generalization" / f"{devloop.run_key(spec)}.h5"),
        spec.current_gain,
        spec.seed,
    )
    want = _scored_alone(rec, params=spec.params(load_params(None)))
    assert scores.pooled["own"]["n_samples"] == want["n_samples"]
    assert scores.pooled["own"]["accuracy"] == want["accuracy"]
    with pytest.raises(RimlessError, match="--perturb: must be one of"):
        devloop.score_suite("generalization", cache=tmp_path, jobs=1, perturbation="hail")


def test_truth_map_errors_count_the_scored_samples_of_the_scores(
    devloop: ModuleType,
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Ours' right decisions over the scored samples are the pooled accuracy; the truth's map
    is at least as right as always saying the majority state; the map's share is a part."""
    scores = _tiny_benchmark(devloop, monkeypatch, tmp_path)
    counts = devloop.truth_map_errors("benchmark", cache=tmp_path, jobs=1)
    assert sorted(counts) == sorted(scores.pooled) == ["0.1", "1"]
    for gain_key, got in counts.items():
        n, mapped, ours_m, truth_m, ours, truth = (int(v) for v in got)
        want = scores.pooled[gain_key]
        assert n == want["n_samples"]
        assert ours == round(want["accuracy"] * n)
        assert 0 <= ours_m <= mapped <= n
        assert truth_m <= mapped
        assert truth >= 0.5 * n
    out = _printed(devloop, capsys, "truthmap", tmp_path)
    assert "benchmark ours/online gain 1: " in out
    assert "the truth's map" in out


def test_error_kinds_add_up_to_the_scores_errors(
    devloop: ModuleType,
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The wrong decisions by kind are the pooled score's: the same scored samples."""
    scores = _tiny_benchmark(devloop, monkeypatch, tmp_path)
    counts = devloop.error_kinds("benchmark", cache=tmp_path, jobs=1)
    assert sorted(counts) == sorted(scores.pooled)
    for gain_key, got in counts.items():
        want = scores.pooled[gain_key]
        samples = int(got[-1, 0])
        assert samples == want["n_samples"]
        assert int(got[:-1].sum()) == round((1.0 - want["accuracy"]) * samples)
    out = _printed(devloop, capsys, "errors", tmp_path)
    assert "benchmark ours/online gain 1: " in out
    for kind in devloop.ERROR_KINDS:
        assert f"  {kind} " in out


def test_inertia_oracle_removes_the_drive_chains_inertia_current(devloop: ModuleType) -> None:
    """``--perturb inertia-oracle``: each wheel's current less ``g k dw/dt`` (backward
    difference, the wheel's true gain ``g`` from the simulator's attrs), nothing else changed;
    a recording without the true gain is refused by name."""

    from rimless.model.drive import inertia_at_motor_kg_m2
    from rimless.recording import MotorTrace

    (spec,) = _tiny_runs("generalization")
    t = np.arange(6, dtype=np.float64) * 0.01
    w = np.array([1.0, 1.0, 1.5, 1.25, 1.25, 2.0])
    current = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    trace = MotorTrace(current, np.cumsum(w) * 0.01, w)
    rec = Recording(
        t, 100.0, {"01": trace}, attrs={"ground_truth_current_gain_01": 0.5}, source="r.h5"
    )
    params = spec.params(load_params(None))
    k = inertia_at_motor_kg_m2(params) * params.drive.gear_ratio
    k /= params.drive.torque_constant_nm_per_a
    out = devloop.inertia_oracle(rec, spec)
    want = current - 0.5 * k * np.array([0.0, 0.0, 50.0, -25.0, 0.0, 75.0])
    np.testing.assert_allclose(out.motors["01"].current_a, want, rtol=1e-12)
    np.testing.assert_array_equal(out.motors["01"].velocity_rad_s, w)
    with pytest.raises(RimlessError, match=r"r\.h5: no ground_truth_current_gain_01"):
        devloop.inertia_oracle(dataclasses.replace(rec, attrs={}), spec)


def test_calibration_errors_compare_each_wheel_with_the_simulators_truth(
    devloop: ModuleType,
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """A row per wheel of the scored runs, per gain; a fitted gain near the true one."""
    scores = _tiny_benchmark(devloop, monkeypatch, tmp_path)
    rows = devloop.calibration_errors("benchmark", cache=tmp_path, jobs=1)
    assert sorted(rows) == sorted(scores.pooled)
    for got in rows.values():
        assert got.shape[1] == len(devloop.CALIBRATION_COLUMNS)
        assert got.shape[0] % 6 == 0  # (six wheels a rover run)
        ratio = got[:, 0][np.isfinite(got[:, 0])]
        assert ratio.size > 0
        assert np.all(ratio > 0.0)
        assert 0.3 < float(np.median(ratio)) < 3.0
        angle = got[:, 2]
        assert np.all((angle >= 0.0) & (angle <= np.pi / 3.0 + 1e-12))  # half a period, n = 3
    out = _printed(devloop, capsys, "calibration", tmp_path)
    assert "benchmark calibrate gain 1: " in out
    assert "offset error per unit gain" in out
