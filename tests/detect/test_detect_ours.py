"""``ours``: ripple removed first; the warm-up at any rate and speed; the offline second look."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from rimless.detect import DetectionResult, OursCore, StreamInput, machine, phasemap
from rimless.detect.result import LAYER_MACHINE
from rimless.params import load_params
from rimless.recording import Recording


def test_ours_removes_the_ripple_at_the_rotor_frequency() -> None:
    params = load_params(None)
    gear = params.drive.gear_ratio
    rng = np.random.default_rng(0)
    t = np.arange(3000) / 100.0
    pos = 1.5 * t
    ripple = 0.045 * np.sin(gear * pos + 1.1)
    cur = 0.05 + ripple + rng.normal(0.0, 0.02, t.size)  # a wheel in the air
    block = StreamInput(
        cur[:, None], pos[:, None], np.full((t.size, 1), 1.5), np.ones((t.size, 1), bool)
    )
    out = OursCore(params, ["01"], delta_s=0.01).process(block)
    late = slice(1000, None)
    basis = np.column_stack((np.sin(gear * pos[late]), np.cos(gear * pos[late])))
    seen, *_ = np.linalg.lstsq(basis, out.filtered_current_a[late, 0] - 0.05, rcond=None)
    assert math.hypot(*seen) < 0.1 * 0.045


def test_ours_warm_up_windows_are_durations_not_sample_counts() -> None:
    """At 500 Hz a synchronous gait (always on the ground) is published in contact, as at
    100 Hz: with the warm-up's median over 256 rows (0.5 s, a quarter of a spoke period at
    1 rad/s) the provisional reference followed the contact curve, its flat bottom was taken
    as the air and up to a quarter of a wheel's samples were published air."""
    from rimless.detect import detect
    from rimless.sim import simulate
    from rimless.sim.config import Integration

    rate = Integration(control_period_s=0.002, timestep_s=0.001)
    for seed in (1, 2, 3):
        rec = simulate(
            "rover-sync",
            speed_rad_s=1.0,
            duration_s=8.0,
            seed=seed,
            current_gain=0.1,
            integration=rate,
        )
        assert rec.sample_rate_hz == 500.0
        res = detect(rec, method="ours", online=True)
        for m in rec.motor_ids:
            truth = rec.ground_truth_contact[m][rec.observable(m)]
            assert truth.mean() > 0.99  # the gait keeps every wheel on the ground
            published = res.contact[m][rec.observable(m)]
            assert published.mean() >= 0.95, (seed, m, published.mean())


def test_ours_machine_spans_are_durations_not_sample_counts() -> None:
    """The state machine's averaging cap and its run below the band (``MAX_MEAN_S``,
    ``NEGATIVE_S``) are times: 4 and 3 samples at 100 Hz, as the counts they replaced, and as
    long at other rates (each the samples in a row spanning it, at least 2)."""
    params = load_params(None)
    spans = {}
    for rate_hz in (25.0, 50.0, 100.0, 200.0):
        core = OursCore(params, ["01", "02"], delta_s=1.0 / rate_hz)
        spans[rate_hz] = (len(core.machine.buf[0]), core.machine.negative_samples)
    assert spans == {25.0: (2, 2), 50.0: (3, 2), 100.0: (4, 3), 200.0: (7, 5)}


def test_ours_tells_who_carries_the_load_while_a_wheel_is_at_its_lowest() -> None:
    """A tripod's other group carries the rover while a wheel is in the air (its lowest), so
    the wheel's flat bottom may be the air below zero; a synchronous gait's wheels all reach
    their stances' negative ends together, so it never is (at current gain 0.1, as at 1)."""
    from rimless.detect.api import stream_input
    from rimless.sim import simulate

    params = load_params(None)
    for case, seed in (("rover-tripod", 1), ("rover-sync", 2)):
        for gain in (0.1, 1.0):
            rec = simulate(case, speed_rad_s=2.0, duration_s=12.0, seed=seed, current_gain=gain)
            core = OursCore(params, rec.motor_ids, delta_s=0.01)
            core.process(stream_input(rec))
            flags = core.map.load_elsewhere
            if case == "rover-tripod":
                assert sum(flags) >= 5, (gain, flags)
            else:
                assert not any(flags), (gain, flags)


def test_ours_warm_up_reference_spans_the_period_turned_at_a_slow_wheel() -> None:
    """A synchronous gait at 0.25 rad/s (a spoke period takes 8 s) and current gain 0.1 is
    published in contact: the warm-up's median over its last 2.56 s alone (a third of the
    period) followed the contact curve, and up to a fifth of a wheel's samples were air."""
    from rimless.detect import detect
    from rimless.sim import simulate

    for seed in (11, 13):
        rec = simulate("rover-sync", speed_rad_s=0.25, duration_s=25.0, seed=seed, current_gain=0.1)
        res = detect(rec, method="ours", online=True)
        for m in rec.motor_ids:
            seen = rec.observable(m)
            assert rec.ground_truth_contact[m][seen].mean() > 0.99
            assert res.contact[m][seen].mean() >= 0.96, (seed, m, res.contact[m][seen].mean())


def _lift_by_offset(rec: Recording, gain: float) -> Recording:
    from rimless.bench.robustness import offset_current

    return offset_current(rec, offset_a=0.3)


def _lift_by_friction(rec: Recording, gain: float) -> Recording:
    from rimless.bench.robustness import FRICTION_A, add_friction

    return add_friction(rec, friction_a=FRICTION_A * gain)


@pytest.mark.parametrize(
    ("suite_name", "run", "lift"),
    [
        ("benchmark", "bench18_rover-sync", _lift_by_offset),
        ("generalization", "gen06_rover-sync_base_0.5", _lift_by_friction),
    ],
    ids=["offset", "friction"],
)
def test_ours_warm_up_does_not_end_at_a_common_stance_end_lifted_above_zero(
    suite_name: str, run: str, lift: Any
) -> None:
    """Synchronous gaits (always in contact) whose stances' flat negative ends are lifted to
    zero or above, so that the warm-up's zero rule no longer refuses them as the air; every
    other wheel being below its warm-up median meanwhile does (``WARM_LOAD_SPREADS``).

    - offset: five spokes, the current sensor reading 0.3 A high. Without the rule two wheels
      published air gaps and the run's accuracy was 0.957.
    - friction: 0.5 rad/s at current gain 3 with 0.84 A more drive friction (the ``friction``
      perturbation). The rear wheels' stance ends are flat at about zero; the front four are
      0.33-0.73 of their spread below their medians then, the other rear wheel 0.17-0.19. With
      ``WARM_LOAD_SPREADS`` at 0.25 spreads the rear wheels were published air for a third of
      the run (0.656 in contact).
    """
    from rimless.detect import detect
    from rimless.sim import suite

    spec = next(s for s in suite(suite_name) if s.name == run)
    rec = lift(spec.run(params=load_params(None)), spec.current_gain)
    res = detect(rec, method="ours", online=True, params=spec.params(load_params(None)))
    for m in rec.motor_ids:
        seen = rec.observable(m)
        assert rec.ground_truth_contact[m][seen].mean() > 0.99
        assert res.contact[m][seen].mean() >= 0.99, (m, res.contact[m][seen].mean())


def _forwards_backwards_forwards(friction_a: float, seed: int) -> tuple[np.ndarray, StreamInput]:
    # a free wheel at 100 Hz, offset -0.05 A, noise 0.02 A, driven at 2 rad/s forwards,
    # backwards and forwards again, 6 s each: its speed and the core's input
    rate, seg = 100.0, 600
    speed = np.concatenate(
        [
            np.linspace(0.0, 2.0, 50),
            np.full(seg, 2.0),
            np.linspace(2.0, -2.0, 80),
            np.full(seg, -2.0),
            np.linspace(-2.0, 2.0, 80),
            np.full(seg, 2.0),
        ]
    )
    n = speed.size
    pos = np.cumsum(speed) / rate
    noise = np.random.default_rng(seed).normal(0.0, 0.02, n)
    cur = -0.05 + friction_a * np.tanh(speed / 0.02) + noise
    return speed, StreamInput(cur[:, None], pos[:, None], speed[:, None], np.ones((n, 1), bool))


@pytest.mark.parametrize("friction_a", [0.069, 0.3])
def test_ours_finds_a_free_wheels_air_after_its_first_reversal(friction_a: float) -> None:
    """A free wheel's first reversal: no air level of the new direction to recall, and the air
    there is twice the friction current above the level carried over (SCOUT's own no-load
    current, 0.069 A, is 3.5 noise sigmas). It was published in contact for the whole backward
    run (every seed, at both frictions); the flat stretch above the carried level
    (:mod:`rimless.detect.reversal`) sets the level within half a spoke period turned."""
    params = load_params(None)
    for seed in (0, 1, 2):
        speed, block = _forwards_backwards_forwards(friction_a, seed)
        contact = OursCore(params, ["01"], delta_s=0.01).process(block).contact[:, 0]
        backward = speed <= -2.0
        assert contact[backward].mean() < 0.15, (seed, contact[backward].mean())
        assert not contact[backward][-400:].any()
        assert not contact[-400:].any()


@pytest.mark.parametrize("gain", [1.0, 0.1])
def test_ours_keeps_a_lifted_rover_driven_by_an_operator_in_the_air(gain: float) -> None:
    """Protocol A's case 1 driven from a gamepad (MuJoCo, every wheel in the air; the
    operator's speed changes, stops and reversals): after each wheel's warm-up ours publishes
    air on at least 0.88 of its samples and 0.8 of every wheel's. It published contact on 0.18
    and 0.30 of them at gain 1 (seeds 9900 and 3) and 0.17 at gain 0.1 (seed 3): the warm-up's
    air level taken over the standstill before the first motion (the offset, not the air), the
    speed loop's braking current at a stop taken for a load driving the wheel and held through
    the stop, a noise excursion held for the crossing angle of a stance it never showed, and
    after the first reversal the old direction's level (``docs/detection-log.md``, 2026-12-25,
    08:18 UTC)."""
    from rimless.detect.api import stream_input
    from rimless.detect.result import LAYER_WARM_UP
    from rimless.sim import simulate

    params = load_params(None)
    for seed in (9900, 3):
        rec = simulate(
            "rover-lifted",
            commands="operator",
            speed_rad_s=1.0,
            duration_s=30.0,
            seed=seed,
            current_gain=gain,
        )
        core = OursCore(params, rec.motor_ids, delta_s=0.01)
        contact = core.process(stream_input(rec)).contact
        shares = []
        for j, m in enumerate(rec.motor_ids):
            assert not rec.ground_truth_contact[m].any()
            after = rec.observable(m) & (core.last_layers[:, j] != LAYER_WARM_UP)
            shares.append(float(contact[after, j].mean()))
        assert float(np.mean(shares)) <= 0.12, (seed, shares)
        assert max(shares) <= 0.2, (seed, shares)


def test_ours_recalls_each_directions_air_level_at_a_reversal() -> None:
    """The machine's air level is kept per direction of rotation: the friction current turns
    with the wheel, so the level followed while turning backwards is off by twice it going
    forwards. A free wheel driven forwards, backwards and forwards again (0.3 A of friction,
    offset -0.05 A): at the second reversal the level it held going forwards is back. (Its
    backward level is set by hand here; at the first reversal there is none to recall, the
    test above.)"""
    params = load_params(None)
    rate = 100.0
    speed, block = _forwards_backwards_forwards(0.3, 0)
    deadband = 0.05  # (rad/s: the direction is taken outside it)
    back = int(np.flatnonzero((speed[:-1] > -deadband) & (speed[1:] < -deadband))[0]) + 1
    ahead = int(np.flatnonzero((speed[:-1] < deadband) & (speed[1:] > deadband))[-1]) + 1
    core = OursCore(params, ["01"], delta_s=1.0 / rate)
    core.process(block.rows(0, back))
    assert not core.warm[0]
    forwards = core.machine.b[0]
    core.process(block.rows(back, back + 1))
    assert core.machine.direction[0] == -1.0
    assert core.machine.b_turning[0] == [forwards, None]
    core.machine.b[0] = -0.05 - 0.3  # (as if followed in the backward air)
    core.process(block.rows(back + 1, ahead + 1))
    assert core.machine.direction[0] == 1.0
    held = core.machine.b_turning[0][1]
    assert held is not None
    assert abs(held + 0.35) < 0.01
    assert abs(core.machine.b[0] - forwards) < 0.01


def test_ours_holds_a_stance_whose_current_comes_back_into_the_band_briefly() -> None:
    """The state machine's liftoff from below waits ``LIFTOFF_CONFIRM_S``: a stance whose
    current is back at the air level for 30 ms between two stretches of its negative end (the
    load moving between wheels on rough ground) stays contact. With the liftoff on the second
    sample in the band it was published air there, and the stance went on with a false
    touchdown (noise seeds 0-11, every one). The real liftoff is taken within 60 ms."""
    params = load_params(None)
    rate, speed, air = 100.0, 1.0, 0.05
    segments = [
        np.full(300, air),  # the warm-up, in the air
        np.linspace(air + 0.6, air - 0.3, 150),  # touchdown; the gravity curve falls past upright
        np.full(20, air - 0.3),  # the stance's negative end
        np.full(3, air),  # back at the air level for 30 ms
        np.full(20, air - 0.3),  # below again: the same stance
        np.full(100, air),  # liftoff
    ]
    ends = np.cumsum([s.size for s in segments])
    cur = np.concatenate(segments) + np.random.default_rng(3).normal(0.0, 0.005, ends[-1])
    n = cur.size
    pos = speed * np.arange(n) / rate
    block = StreamInput(cur[:, None], pos[:, None], np.full((n, 1), speed), np.ones((n, 1), bool))
    core = OursCore(params, ["01"], delta_s=1.0 / rate)
    contact = core.process(block.rows(0, ends[4])).contact[:, 0]
    assert (core.last_layers[ends[0] :, 0] == LAYER_MACHINE).all()  # the machine publishes
    assert contact[ends[0] :].all()
    # the machine's own state (what it publishes after the liftoff is the gait-phase
    # template's business, which has seen this one stance only)
    states = []
    for k in range(ends[4], ends[4] + 10):
        core.process(block.rows(k, k + 1))
        states.append(core.machine.z[0])
    assert 0 < states.index(0) <= 6
    assert not any(states[states.index(0) :])


_SPC = 100  # samples per spoke period of the synthetic gaits below (10 ms each)


def _periodic_wheel(cycles: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One wheel turning steadily for ``cycles`` spoke periods of ``_SPC`` samples: its encoder
    angle, the fraction of the spoke period, the period's index and the speed of each sample."""
    period = 2.0 * math.pi / load_params(None).geometry.spoke_count
    k = np.arange(cycles * _SPC)
    pos = (k + 0.5) * period / _SPC
    speed = np.full(k.size, period / _SPC / 0.01)
    return pos, np.mod(pos, period) / period, k // _SPC, speed


def _one_wheel(cur: np.ndarray, pos: np.ndarray, speed: np.ndarray) -> StreamInput:
    return StreamInput(cur[:, None], pos[:, None], speed[:, None], np.ones((cur.size, 1), bool))


def test_ours_publishes_the_templates_stance_where_the_machine_says_air() -> None:
    """A stance whose load the other wheels take after its peak: the current falls back to a
    plateau inside the machine's band but outside the map's. After an obstacle in the air has
    made the map's fit test alarm, the state machine publishes, and its band, held past its
    crossing timeout, says air in the plateau; the known template, which predicts that current
    there, labels it contact, and contact is published through the whole stance."""
    pos, frac, _, speed = _periodic_wheel(14)
    stance = (frac >= 0.3) & (frac < 0.8)
    curve = np.where(stance, np.maximum(1.0 - 0.85 * (frac - 0.3) / 0.15, 0.15), 0.0)
    cur = 0.1 + curve + np.random.default_rng(1).normal(0.0, 0.02, pos.size)
    c0 = 10 * _SPC
    cur[c0 + 5 : c0 + 15] += 1.0  # an obstacle in the air: the map's fit test alarms
    core = OursCore(load_params(None), ["01"], delta_s=0.01)
    contact = core.process(_one_wheel(cur, pos, speed)).contact[:, 0]
    after = slice(c0 + 30, c0 + 80)  # the next stance
    assert stance[after].all()
    assert (core.last_layers[after, 0] == LAYER_MACHINE).all()
    assert contact[after].all()


def _stances_with_jittered_liftoffs(seed: int) -> tuple[StreamInput, np.ndarray]:
    """20 spoke periods of a wheel whose stance (a plateau, the load shared with other wheels)
    starts at the same angle every period but lifts off anywhere in a fifth of the period."""
    cycles = 20
    pos, frac, cycle, speed = _periodic_wheel(cycles)
    rng = np.random.default_rng(seed)
    liftoff = rng.uniform(0.5, 0.7, cycles)[cycle]
    stance = (frac >= 0.3) & (frac < liftoff)
    cur = 0.1 + np.where(stance, 0.8, 0.0) + rng.normal(0.0, 0.02, pos.size)
    return _one_wheel(cur, pos, speed), stance


def test_ours_publishes_a_stance_the_current_shows_where_the_map_says_air(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Stances whose liftoff angle varies from period to period: where a stance lasts past the
    angle the gait-phase template learnt as the liftoff, the current stays far above the air
    level, and after ``STANCE_CONFIRM_S`` the map's air is not published. From the ninth period
    on, no stance sample is published air (noise seeds 0-3); without the rule, 6-18 are. Since
    2026-12-25 the template's own classification takes part of them too: the bins where the
    liftoff varies vary from visit to visit, and are contact
    (:func:`rimless.detect.template.grow_into_loud_air`); with that alone, 0-3 are."""
    params = load_params(None)

    def air_in_stance(seed: int, *, stance_rule: bool, grow_rule: bool) -> int:
        block, stance = _stances_with_jittered_liftoffs(seed)
        with monkeypatch.context() as patch:
            if not stance_rule:
                patch.setattr(machine, "STANCE_BANDS", math.inf)
            if not grow_rule:
                patch.setattr(phasemap, "grow_into_loud_air", _no_growth)
            core = OursCore(params, ["01"], delta_s=0.01)
            contact = core.process(block).contact[:, 0].astype(bool)
        return int((stance & ~contact)[800:].sum())

    for seed in range(4):
        assert air_in_stance(seed, stance_rule=True, grow_rule=True) == 0, seed
        assert air_in_stance(seed, stance_rule=True, grow_rule=False) == 0, seed
        neither = air_in_stance(seed, stance_rule=False, grow_rule=False)
        assert neither > 0, seed
        assert air_in_stance(seed, stance_rule=False, grow_rule=True) < neither, seed


def _no_growth(labels: np.ndarray, spread: np.ndarray, *, noise: float, min_bins: float) -> Any:
    return np.array(labels, dtype=np.uint8)


def test_ours_does_not_publish_a_steep_touchdown_early_in_noise() -> None:
    """A stance that rises steeply at touchdown (``0.05 sqrt(sin(pi u))`` A over 45 % of the
    spoke period) in 0.05 A of sensor noise, the current gain 0.1 of the benchmark: the
    gait-phase template is smoothed over many bins there, which spreads the step back over
    half its window. Its touchdowns are published within a sample of the true ones or later
    (median over the periods from the twentieth on, seeds 0-3: -1 to 0 samples), never
    earlier: a touchdown edge moved back to where the smoothed template starts to rise
    published them 3 to 5 samples early (``docs/detection-log.md``, 2026-12-25, 03:33-05:00
    UTC)."""
    params = load_params(None)
    for seed in range(4):
        pos, frac, _, speed = _periodic_wheel(40)
        rng = np.random.default_rng(seed)
        stance = (frac >= 0.3) & (frac < 0.75)
        u = np.clip((frac - 0.3) / 0.45, 0.0, 1.0)
        cur = 0.05 * np.where(stance, np.sqrt(np.sin(np.pi * u)), 0.0)
        cur = cur + rng.normal(0.0, 0.05, pos.size)
        z = OursCore(params, ["01"], delta_s=0.01).process(_one_wheel(cur, pos, speed))
        got = z.contact[:, 0].astype(bool)
        true_on = np.flatnonzero(stance[1:] & ~stance[:-1]) + 1
        our_on = np.flatnonzero(got[1:] & ~got[:-1]) + 1
        lags = []
        for t0 in true_on[true_on > 20 * _SPC]:
            near = our_on[(our_on >= t0 - 10) & (our_on <= t0 + 30)]
            assert near.size, (seed, t0)  # every touchdown is found
            lags.append(int(near[0] - t0))
        assert np.median(lags) >= -1, (seed, lags)


def test_ours_lets_a_wheel_lifted_after_driving_go_off_its_gait() -> None:
    """A tripod driven for 8 s whose wheels then spin in the air (the current replaced by its
    air level): from 2 s after the lift no wheel is published in contact (seeds 5-7: none from
    1 s after it). Before the off-gait rule (``QUIET_PEAK_BANDS``) the stale template was
    published at the old stance angles, half of every wheel's samples, to the end of the run."""
    import dataclasses

    from rimless.detect import detect
    from rimless.sim import simulate

    rec = simulate("rover-tripod", speed_rad_s=4.0, duration_s=16.0, seed=5, current_gain=1.0)
    lift = int(np.searchsorted(rec.time_s, 8.0))
    rng = np.random.default_rng(0)
    motors = {}
    for m, trace in rec.motors.items():
        air = ~rec.ground_truth_contact[m][:lift] & rec.observable(m)[:lift]
        current = trace.current_a.copy()
        current[lift:] = np.median(current[:lift][air]) + rng.normal(0.0, 0.03, current.size - lift)
        motors[m] = dataclasses.replace(trace, current_a=current)
    res = detect(dataclasses.replace(rec, motors=motors), method="ours", online=True)
    late = rec.time_s >= 10.0
    for m in rec.motor_ids:
        assert not res.contact[m][late].any(), (m, res.contact[m][late].mean())


def _accuracy(rec: Recording, res: DetectionResult) -> float:
    return float(
        np.mean(
            [
                np.mean((res.contact[m] == rec.ground_truth_contact[m])[rec.observable(m)])
                for m in rec.motor_ids
            ]
        )
    )


def test_ours_offline_decides_again_only_what_the_map_did_not_publish() -> None:
    """Offline, the rows the gait-phase map did not publish online (the warm-up, before a wheel
    has turned one spoke period, 4.2 s at 0.5 rad/s, and the state machine's) are decided
    again by the core rewound after the whole recording, where its map is usable: accuracy
    rises, every row the map published online is the online decision there, and the edge
    refinement after it moves rows only within its window of an edge."""
    from rimless.detect import decide_again, decide_offline, detect, stream_input
    from rimless.detect.edges import EDGE_WINDOW_S
    from rimless.detect.result import LAYER_MAP
    from rimless.sim import simulate

    params = load_params(None)
    for seed in (1, 2, 3):
        rec = simulate("rover-tripod", speed_rad_s=0.5, duration_s=10.0, seed=seed)
        block = stream_input(rec)
        core = OursCore(params, rec.motor_ids, delta_s=1.0 / rec.sample_rate_hz)
        online = core.process(block)
        by_map = core.last_layers == LAYER_MAP
        again = decide_again(OursCore(params, rec.motor_ids, delta_s=core.dt), block)
        assert by_map.any()
        assert np.array_equal(again.contact[by_map], online.contact[by_map])
        offline = decide_offline(OursCore(params, rec.motor_ids, delta_s=core.dt), block)
        window = round(EDGE_WINDOW_S * rec.sample_rate_hz)
        for i in range(len(rec.motor_ids)):
            edges = np.flatnonzero(np.diff(again.contact[:, i].astype(int))) + 1
            moved = np.flatnonzero(offline.contact[:, i] != again.contact[:, i])
            if moved.size:
                assert edges.size
                near = np.abs(moved[:, None] - edges[None, :]).min(axis=1)
                assert near.max() <= window
            p = offline.probability[moved, i]
            assert np.all(np.where(offline.contact[moved, i] == 1, p >= 0.5, p <= 0.5))
        assert _accuracy(rec, detect(rec, online=False)) >= (
            _accuracy(rec, detect(rec, online=True)) + 0.02
        )


def test_ours_result_names_the_layer_that_published_each_decision() -> None:
    """``DetectionTraces.layer``: online, the streaming core's own record of what published each
    row; offline, the gait-phase map where the rewound core's map decided a row again and the
    edge refinement where it moved one; None for the thesis detectors."""
    from rimless.detect import decide_again, detect, stream_input
    from rimless.detect.result import LAYER_EDGES, LAYER_HELD, LAYER_MAP, LAYER_NAMES
    from rimless.sim import simulate

    params = load_params(None)
    rec = simulate("rover-tripod", speed_rad_s=0.5, duration_s=10.0, seed=1)
    block = stream_input(rec)
    core = OursCore(params, rec.motor_ids, delta_s=1.0 / rec.sample_rate_hz)
    online = core.process(block)
    first = core.last_layers
    core = OursCore(params, rec.motor_ids, delta_s=1.0 / rec.sample_rate_hz)
    again = decide_again(core, block)
    retaken = core.last_layers != first
    assert retaken.any()
    assert (core.last_layers[retaken] == LAYER_MAP).all()
    on = detect(rec, online=True)
    off = detect(rec, online=False)
    assert LAYER_NAMES[LAYER_EDGES] == "edges"
    for i, m in enumerate(rec.motor_ids):
        layer = on.traces[m].layer
        assert layer is not None
        np.testing.assert_array_equal(layer, first[:, i])
        np.testing.assert_array_equal(on.contact[m], online.contact[:, i])
        assert layer.max() <= LAYER_HELD
        layer = off.traces[m].layer
        assert layer is not None
        moved = off.contact[m] != again.contact[:, i]
        np.testing.assert_array_equal(layer == LAYER_EDGES, moved)
        np.testing.assert_array_equal(layer[~moved], core.last_layers[~moved, i])
    assert any(np.any(t.layer == LAYER_EDGES) for t in off.traces.values())
    assert all(t.layer is None for t in detect(rec, method="static").traces.values())
