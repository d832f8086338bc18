"""Detectors: known answers, one core for every form, chunked == whole, scale-free."""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rimless.detect import (
    CalculatedCore,
    OursCore,
    StaticCore,
    StreamInput,
    StreamOutput,
    ThesisBackEnd,
    ThesisFrontEnd,
    ThesisSettings,
    WheelCalibration,
    calibrate,
    detect,
    load_calibration,
    save_calibration,
    stream_input,
)
from rimless.detect.synthetic import synthetic_recording
from rimless.errors import OutputExistsError, RimlessError
from rimless.evaluate import evaluate
from rimless.params import load_params

PARAMS = load_params(None)
REC = synthetic_recording(gait="tripod", duration_s=4.0, seed=5, gain=0.1, noise_fraction=0.05)
BLOCK = stream_input(REC)
IDS = REC.motor_ids


def test_static_core_tube() -> None:
    core = StaticCore(np.array([-1.0]), np.array([1.0]))
    x = np.array([[-2.0], [-1.0], [0.0], [0.99], [1.0], [3.0]])
    np.testing.assert_array_equal(core.process(x, x, x)[:, 0], [1, 1, 0, 0, 1, 1])


def test_calculated_core_windowed_means() -> None:
    # eq. 3.32-3.33 by hand with h_t = 1: window sums of |r - f| vs |r - c|
    r = np.array([0.0, 0.0, 1.0, 1.0, 1.0, 0.0])[:, None]
    f = np.zeros_like(r)
    c = np.ones_like(r)
    core = CalculatedCore(1)
    rows = core.process(r, f, c)
    out = np.concatenate([rows[1:], core.flush(1)])[:, 0]
    # sample 1: window (0,0,1): |r-f| 1 vs |r-c| 2 -> 0; sample 2: (0,1,1): 2 vs 1 -> 1 ...
    np.testing.assert_array_equal(out, [0, 0, 1, 1, 1, 0])


def _concat(parts: list[StreamOutput]) -> StreamOutput:
    return StreamOutput(
        *(np.concatenate([getattr(p, f) for p in parts]) for f in StreamOutput.__slots__)
    )


def _ours() -> OursCore:
    return OursCore(PARAMS, IDS, delta_s=0.01)


def _thesis(method: str) -> tuple[ThesisFrontEnd, ThesisBackEnd]:
    wheels = [WheelCalibration(gain=0.1) for _ in IDS]
    front = ThesisFrontEnd(
        PARAMS,
        IDS,
        wheels,
        np.zeros(len(IDS)),
        settings=ThesisSettings(),
        variant="physical",
        delta_s=0.01,
    )
    lo = np.full(len(IDS), -0.05)
    back = ThesisBackEnd(method, ThesisSettings(), bounds=(lo, -lo))
    return front, back


@settings(max_examples=8, deadline=None)
@given(st.lists(st.integers(0, 400), max_size=5), st.sampled_from(["ours", "static", "calculated"]))
def test_streaming_chunked_equals_whole(cuts: list[int], method: str) -> None:
    cuts = sorted(cuts)
    bounds = [0, *cuts, len(BLOCK)]
    if method == "ours":
        core = _ours()
        whole = core.process(BLOCK)
        whole_layers = core.last_layers
        core = _ours()
        parts, layers = [], []
        for a, b in itertools.pairwise(bounds):
            parts.append(core.process(BLOCK.rows(a, b)))
            layers.append(core.last_layers)
        np.testing.assert_array_equal(np.concatenate(layers), whole_layers)
    else:
        front, back = _thesis(method)
        whole = back.process(*front.stream(BLOCK))
        front, back = _thesis(method)
        parts = [
            back.process(*front.stream(BLOCK.rows(a, b))) for a, b in itertools.pairwise(bounds)
        ]
    got = _concat(parts)
    np.testing.assert_array_equal(got.contact, whole.contact)
    np.testing.assert_array_equal(got.probability, whole.probability)


@pytest.mark.parametrize("method", ["static", "calculated"])
def test_online_is_offline_core_delayed(method: str) -> None:
    cal = calibrate([REC], params=PARAMS).calibration
    off = detect(REC, method=method, calibration=cal)
    on = detect(REC, method=method, calibration=cal, online=True)
    d = on.delay_samples
    assert d == 25 + (10 if method == "calculated" else 0) + 9
    # away from the ends (SG warm-up differs), online == offline shifted by the delay
    for mid in IDS:
        a = on.contact[mid][d + 80 : -80]
        b = off.contact[mid][80 : -80 - d]
        assert np.mean(a == b) > 0.99


@pytest.mark.parametrize("gain", [0.1, 1.0])
def test_calibration_recovers_gain_and_angle(gain: float) -> None:
    rec = synthetic_recording(gait="sync", duration_s=6.0, seed=11, gain=gain, noise_fraction=0.05)
    cal = calibrate([rec], params=PARAMS).calibration
    for mid in rec.motor_ids:
        w = cal.wheels[mid]
        assert 0.4 * gain < w.gain < 2.5 * gain  # loads are randomised 0.5-1.5 x
        assert w.r_squared > 0.8
    # the angle reference: phi = position + ref, mod 2 pi / 3 (synthetic: phi - position)
    # is checked through detection quality below


@pytest.mark.parametrize("gain", [0.1, 1.0])
def test_all_methods_detect_scale_free(gain: float) -> None:
    rec = synthetic_recording(gait="sync", duration_s=5.0, seed=3, gain=gain, noise_fraction=0.05)
    # the synchronous gait; ours on tripod is in docs/detection.md
    for method in ("calculated", "ours"):
        res = detect(rec, method=method)
        ev = evaluate(rec.ground_truth_contact, res.contact, sample_rate_hz=100.0)
        assert ev.pooled.accuracy > 0.9, (method, ev.pooled)


def test_free_spin_is_no_contact() -> None:
    # a lifted, free-spinning wheel: no spoke-periodic structure, so once the phase map has
    # seen it (2.5 spoke periods turned) nothing is published as contact
    rec = synthetic_recording(gait="free", duration_s=5.0, seed=4, noise_fraction=0.05)
    res = detect(rec, online=True)
    for m in rec.motor_ids:
        p = rec.motors[m].position_rad
        seen = np.abs(p - p[0]) > 2.5 * 2.0 * math.pi / 3.0
        assert seen.sum() > 100
        assert res.contact[m][seen].mean() < 0.02, m
    # and the start-up is no blanket contact either
    frac = np.mean([res.contact[m][100:].mean() for m in rec.motor_ids])
    assert frac < 0.25


@pytest.mark.parametrize("method", ["ours", "calculated"])
def test_wrapped_encoder_angle_gives_the_same_decisions(method: str) -> None:
    # a controller that reports the wheel angle wrapped to [-pi, pi): the same decisions as
    # the cumulative angle (ours measures the angle turned modulo a revolution)

    rec = synthetic_recording(gait="sync", duration_s=6.0, seed=8, noise_fraction=0.05)
    motors = {
        m: dataclasses.replace(
            t, position_rad=np.mod(t.position_rad + math.pi, 2 * math.pi) - math.pi
        )
        for m, t in rec.motors.items()
    }
    assert any(np.abs(np.diff(t.position_rad)).max() > math.pi for t in motors.values())
    wrapped = dataclasses.replace(rec, motors=motors)
    a = detect(rec, method=method, online=True)
    b = detect(wrapped, method=method, online=True)
    for m in rec.motor_ids:
        np.testing.assert_array_equal(a.contact[m], b.contact[m])


def test_disabled_drive_holds_its_decision() -> None:
    en = BLOCK.enabled.copy()
    en[200:300] = False
    block = StreamInput(BLOCK.current_a, BLOCK.position_rad, BLOCK.velocity_rad_s, en)
    out = _ours().process(block)
    # unobservable: the decision of the last enabled sample is published unchanged
    np.testing.assert_array_equal(out.contact[200:300], np.repeat(out.contact[199:200], 100, 0))


def test_disabled_drive_before_its_first_sample_publishes_the_start_prior() -> None:
    # drives powered up late: before a wheel's first enabled sample nothing has been decided,
    # and what is published is the warm-up's start prior (contact), as at that first sample
    en = BLOCK.enabled.copy()
    en[:50] = False
    block = StreamInput(BLOCK.current_a, BLOCK.position_rad, BLOCK.velocity_rad_s, en)
    out = _ours().process(block)
    np.testing.assert_array_equal(out.contact[:51], 1)
    np.testing.assert_array_equal(out.probability[:50], np.repeat(out.probability[50:51], 50, 0))
    assert np.all(out.probability[:50] > 0.5)


def test_ours_state_machine_known_answer() -> None:
    # one wheel, n = 3, 1 rad/s, noise-free air level 0.1 A: one spoke period of warm-up over a
    # tripod-like pattern, then: air, touchdown step to +1, fall through 0 to -0.6, liftoff step
    # back to the air level (every change a clean step, so the decisions are known exactly)
    dt = 0.01
    period = 2.0 * math.pi / 3.0
    air, stance = 0.1, np.linspace(1.0, -0.6, 40) + 0.1
    one = np.concatenate([np.full(40, air), stance, np.full(40, air)])
    cur = np.concatenate([np.tile(one, 3)])
    rng = np.random.default_rng(0)
    cur = cur + rng.normal(0.0, 1e-3, cur.shape)
    t = np.arange(cur.size) * dt
    vel = np.full(cur.size, period / (len(one) * dt))
    pos = vel * t
    block = StreamInput(cur[:, None], pos[:, None], vel[:, None], np.ones((cur.size, 1), bool))
    out = OursCore(PARAMS, ["01"], delta_s=dt).process(block)
    z = out.contact[:, 0]
    k = 2 * len(one)  # third spoke period: warm-up done, level and amplitude learnt
    # (from here the phase map predicts the transitions; its bins quantise the angle, so each
    # transition is right within one sample)
    np.testing.assert_array_equal(z[k : k + 39], 0)
    assert z[k + 41] == 1  # touchdown published within a sample of the step
    assert np.all(z[k + 41 : k + 80] == 1)  # kept through the upright crossing
    np.testing.assert_array_equal(z[k + 82 :], 0)  # liftoff within a sample of the step


def test_ours_steep_fall_to_the_air_is_liftoff() -> None:
    # the load taken over by the other wheels: the current falls from the stance (the gravity
    # term turning, 1.1 -> 0.8 A over 1 rad) to the air level within a sample and stays there
    # (no negative end); the air phase (109 samples, 1.09 rad) is shorter than three model
    # crossings of the band (~1.3 rad), so only the steepness of the fall tells it from a
    # crossing with the foot upright
    dt = 0.01
    spc = 209  # samples per spoke period (2 pi / 3 rad) at 1 rad/s
    one = np.concatenate([np.linspace(1.1, 0.8, 100), np.full(spc - 100, 0.1)])
    cur = np.tile(one, 3) + np.random.default_rng(1).normal(0.0, 1e-3, 3 * spc)
    vel = np.full(cur.size, 1.0)
    pos = vel * (np.arange(cur.size, dtype=np.float64) * dt)
    block = StreamInput(cur[:, None], pos[:, None], vel[:, None], np.ones((cur.size, 1), bool))
    z = OursCore(PARAMS, ["01"], delta_s=dt).process(block).contact[:, 0]
    k = spc  # the second spoke period (warm-up done; the state machine decides)
    assert z[k + 5 : k + 100].all()
    np.testing.assert_array_equal(z[k + 110 : k + spc], 0)


def test_calibration_toml_roundtrip(tmp_path: Path) -> None:
    cal = calibrate([REC], params=PARAMS).calibration
    path = tmp_path / "cal.toml"
    save_calibration(path, cal, force=False)
    # readable by the others who use it, like every other output (not mkstemp's owner-only)
    assert path.stat().st_mode & 0o777 == 0o644
    with pytest.raises(OutputExistsError):
        save_calibration(path, cal, force=False)
    back = load_calibration(path)
    for mid in IDS:
        assert back.wheels[mid].gain == pytest.approx(cal.wheels[mid].gain)
        assert back.angle_reference(mid, REC.source) == pytest.approx(
            cal.angle_reference(mid, REC.source)
        )
    bad = tmp_path / "bad.toml"
    bad.write_text('[wheels.01]\ngain = "x"\n')
    with pytest.raises(RimlessError, match=r"bad.toml: wheels.01.gain"):
        load_calibration(bad)


def test_unknown_method() -> None:
    with pytest.raises(RimlessError, match="method"):
        detect(REC, method="nope")


def test_result_shapes() -> None:
    res = detect(REC, method="ours", online=True)
    assert res.delay_samples == 0
    for mid in IDS:
        assert res.contact[mid].dtype == np.uint8
        assert res.contact[mid].shape == (len(REC),)
        p = res.probability[mid]
        assert np.all((p >= 0) & (p <= 1))
        assert math.isfinite(float(res.traces[mid].filtered_current_a.sum()))


def _one_wheel(cur: np.ndarray) -> np.ndarray:
    # one wheel, n = 3, 1 rad/s (209 samples per spoke period), drive enabled throughout
    dt = 0.01
    vel = np.full(cur.size, 1.0)
    pos = vel * (np.arange(cur.size, dtype=np.float64) * dt)
    block = StreamInput(cur[:, None], pos[:, None], vel[:, None], np.ones((cur.size, 1), bool))
    return OursCore(PARAMS, ["01"], delta_s=dt).process(block).contact[:, 0]


def test_ours_warmup_free_wheel_is_air_early() -> None:
    # a free-spinning wheel from power-up: white noise around its air level, nothing turning
    # with the angle; before the warm-up ends (one spoke period) the mean of a few samples
    # staying within its own noise is air, from half a period turned on (104 samples; the
    # first out-of-band mean of three afterwards is an excursion at 3 sigma)
    for seed in range(3):
        cur = 0.2 + np.random.default_rng(seed).normal(0.0, 0.05, 209)
        z = _one_wheel(cur)
        assert z[:100].all()  # power-up: a rover stands on its wheels
        np.testing.assert_array_equal(z[130:209], 0)


def _tripod_below_zero(wheels: int) -> tuple[np.ndarray, np.ndarray]:
    # five-spoke wheels at 2 rad/s, phases staggered: a contact bump over 70 % of the spoke
    # period, the air flat at -0.05 A (a sensor offset larger than the air current) on the
    # rest; the decisions and the truth over the last 10 s of 30
    params = dataclasses.replace(
        PARAMS, geometry=dataclasses.replace(PARAMS.geometry, spoke_count=5)
    )
    dt, speed, period = 0.01, 2.0, 2.0 * math.pi / 5
    k = np.arange(3000)
    pos = np.stack([speed * k * dt + j * period / 7 for j in range(wheels)], axis=1)
    frac = (pos % period) / period
    cur = np.where(frac < 0.7, -0.05 + 0.25 * np.sin(np.pi * frac / 0.7), -0.05)
    cur = cur + np.random.default_rng(0).normal(0.0, 0.01, cur.shape)
    vel = np.full(cur.shape, speed)
    ids = [f"{j + 1:02d}" for j in range(wheels)]
    out = OursCore(params, ids, delta_s=dt).process(
        StreamInput(cur, pos, vel, np.ones(cur.shape, bool))
    )
    return out.contact[2000:], frac[2000:] < 0.7


def test_ours_air_below_zero_by_consensus_of_the_wheels() -> None:
    # every wheel's warm-up ends with the air level on the bump; the flat bottom below zero
    # is not taken as the air by a wheel alone (it could be a stance's negative end), nor by
    # two, but when the flat bottoms of three or more wheels agree, it is
    for wheels in (1, 2):
        z, truth = _tripod_below_zero(wheels)
        assert (z[~truth] == 1).all()
    for wheels in (4, 6):
        z, truth = _tripod_below_zero(wheels)
        assert (z[~truth] == 0).all()
        assert (z == truth).mean() > 0.93


def test_ours_free_wheel_stopping_stays_air() -> None:
    # a free wheel turning at 1 rad/s (air current 0.2 A: friction) for two spoke periods,
    # then stopped with the drive enabled: its current falls to the sensor's offset (-0.1 A),
    # far below the air level learnt while it turned; at a standstill that is not the negative
    # end of a stance (it was, sample for sample, while the wheel turned)
    rng = np.random.default_rng(7)
    turning, stopped = 2 * 209, 300
    cur = np.concatenate([np.full(turning, 0.2), np.full(stopped, -0.1)])
    cur = cur + rng.normal(0.0, 0.01, cur.size)
    vel = np.concatenate([np.full(turning, 1.0), np.zeros(stopped)])
    pos = np.cumsum(vel) * 0.01
    en = np.ones((cur.size, 1), bool)
    out = OursCore(PARAMS, ["01"], delta_s=0.01).process(
        StreamInput(cur[:, None], pos[:, None], vel[:, None], en)
    )
    np.testing.assert_array_equal(out.contact[250:, 0], 0)
    # the same current drop while still turning is a stance's negative end
    z = _one_wheel(cur)
    assert z[turning + 10 :].all()


def test_ours_warmup_liftoff_from_below() -> None:
    # power-up in a stance: the gravity term falls from +1 through 0 to -0.6 A over 80 samples,
    # then the liftoff step back to the air level 0.1 A; within the warm-up the return into
    # the band from below is the liftoff (published once the running median of the warm-up
    # has left the stance for the air level, ten samples)
    stance = np.linspace(1.0, -0.6, 80) + 0.1
    cur = np.concatenate([stance, np.full(129, 0.1)])
    cur = cur + np.random.default_rng(0).normal(0.0, 1e-3, cur.size)
    z = _one_wheel(cur)
    assert z[:40].all()  # contact while the stance is out of the band
    np.testing.assert_array_equal(z[92:209], 0)


def test_ours_air_level_unlocks_from_a_contact_warmup() -> None:
    # n = 3 at 1 rad/s (209 samples per spoke period); the contact current is a positive bump
    # only (the load moves to the other wheels before the foot is upright) on 60 % of the
    # period, the air 0.05 A on the rest; power-up in a stance that lasts the whole first spoke
    # period, so the warm-up median puts the air level on the bump, where the air phases look
    # "below the band" (contact) and the level never follows them. The template's flat bottom,
    # 40 % of the period long and well below that level, moves the level there.
    spc = 209
    frac = np.arange(spc) / spc
    bump = np.where(frac < 0.6, 0.05 + np.sin(np.pi * frac / 0.6), 0.05)
    truth = np.tile(frac < 0.6, 14)
    cur = np.concatenate([0.05 + 0.8 + 0.2 * np.sin(2 * np.pi * frac), np.tile(bump, 13)])
    cur = cur + np.random.default_rng(2).normal(0.0, 0.01, cur.size)
    z = _one_wheel(cur)
    late = slice(10 * spc, None)
    inner = np.tile((np.abs(frac - 0.3) < 0.25) | (np.abs(frac - 0.8) < 0.15), 14)[late]
    np.testing.assert_array_equal(z[late][inner], truth[late][inner])


def test_ours_warmup_flat_air_after_a_positive_stance() -> None:
    # power-up in a stance whose current is a positive bump only (the load moves to the other
    # wheels before the foot is upright, no negative end), then the air 0.1 A: the running
    # median of the warm-up sits between the two, so neither the band around it nor a return
    # from below tells the air; a quarter period turned (52 samples) of flat current, against
    # the bump's structure, does, before the warm-up's spoke period (209 samples) has turned
    k = np.arange(90)
    cur = np.concatenate([0.1 + 2.0 * np.sin(np.pi * k / 90), np.full(119, 0.1)])
    cur = cur + np.random.default_rng(3).normal(0.0, 0.01, cur.size)
    z = _one_wheel(cur)
    assert z[5:80].all()
    np.testing.assert_array_equal(z[150:209], 0)


def test_ours_warmup_flat_air_against_the_other_wheels() -> None:
    # a wheel lifted off early after a shallow stance (-0.15 A for 40 samples), then flat air
    # with a ripple (0.08 A, 11 samples) that its own noise estimate does not explain: alone,
    # it is held in contact for the whole warm-up (its own structure is too small to call
    # anything flat); on a rover whose other wheel shows a contact curve of amplitude 2 A, the
    # same stretch is flat against that, and it is air before the warm-up's spoke period ends
    dt = 0.01
    k = np.arange(209)
    rng = np.random.default_rng(5)
    peer = np.where(k < 90, 0.1 + 2.0 * np.sin(np.pi * np.minimum(k, 90) / 90), 0.1)
    lone = np.where(k < 40, -0.15, 0.1 + 0.08 * np.sin(2 * np.pi * k / 11))
    cur = np.stack([peer, lone], axis=1) + rng.normal(0.0, 0.01, (k.size, 2))
    vel = np.full(cur.shape, 1.0)
    pos = vel * (k[:, None] * dt)
    en = np.ones(cur.shape, dtype=bool)
    both = OursCore(PARAMS, ["01", "02"], delta_s=dt).process(StreamInput(cur, pos, vel, en))
    alone = OursCore(PARAMS, ["02"], delta_s=dt).process(
        StreamInput(cur[:, 1:], pos[:, 1:], vel[:, 1:], en[:, 1:])
    )
    assert alone.contact[40:, 0].all()
    np.testing.assert_array_equal(both.contact[110:, 1], 0)
