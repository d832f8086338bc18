"""What the motion controller reports: a model of its current, encoder and logging.

Defaults come from the observations of thesis appendix A (Protocol A, case 1): the reported
current oscillates around an offset of about -40 mA with an amplitude of about 45 mA, noise
reaches about 200 mA, switching the drive on and off gives a spike, and in standby the current
is near zero. The encoder is a 1024 CPT quadrature encoder on the motor (thesis sect. 2.1.1),
4096 counts per motor turn, counting from power-up. :meth:`SensorModel.randomised` draws the
sensor's own figures per seed within plausible ranges, so nothing downstream can be tuned to
one noise figure; :meth:`SensorModel.ideal` switches every artefact off (gain 1 comparisons).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from rimless._typing import BoolArray, FloatArray

__all__ = ["MeasuredSignals", "SensorModel", "measure"]


@dataclass(frozen=True, slots=True, kw_only=True)
class SensorModel:
    """The controller's current sensor, encoder and logger.

    Attributes:
        offset_a: current offset while powered, A (Protocol A: about -40 mA).
        ripple_a: amplitude of a ripple at the motor's rotation frequency, A (about 45 mA),
            aliased by the 100 Hz sampling.
        noise_std_a: white noise on the reported current while powered, A (peaks of 3-4
            standard deviations: up to 200 mA).
        standby_noise_std_a: noise in standby (drive off), A; the offset is absent there.
        gain_spread: relative spread of each motor's gain around the requested current gain.
        init_spike_a: amplitude of the spike when a drive is switched on, A.
        release_spike_a: amplitude of the spike when a drive is switched off, A.
        jitter_s: standard deviation of the timestamp jitter, s.
        drop_probability: probability that the logger misses a sample.
        encoder_counts_per_motor_rev: encoder resolution on the motor shaft (0: exact angles).
        velocity_window_s: the controller's velocity is the count difference over this
            window (0: exact velocity).
    """

    offset_a: float = -0.040
    ripple_a: float = 0.045
    noise_std_a: float = 0.05
    standby_noise_std_a: float = 0.003
    gain_spread: float = 0.05
    init_spike_a: float = 0.6
    release_spike_a: float = 0.3
    jitter_s: float = 0.0003
    drop_probability: float = 0.002
    encoder_counts_per_motor_rev: int = 4096
    velocity_window_s: float = 0.001

    @classmethod
    def ideal(cls) -> SensorModel:
        """No offset, ripple, noise, spikes, jitter, drops or quantisation."""
        return cls(
            offset_a=0.0,
            ripple_a=0.0,
            noise_std_a=0.0,
            standby_noise_std_a=0.0,
            gain_spread=0.0,
            init_spike_a=0.0,
            release_spike_a=0.0,
            jitter_s=0.0,
            drop_probability=0.0,
            encoder_counts_per_motor_rev=0,
            velocity_window_s=0.0,
        )

    @classmethod
    def randomised(cls, rng: np.random.Generator) -> SensorModel:
        """Figures drawn uniformly within plausible ranges around Protocol A's observations."""
        return cls(
            offset_a=float(rng.uniform(-0.070, -0.010)),
            ripple_a=float(rng.uniform(0.020, 0.070)),
            noise_std_a=float(rng.uniform(0.015, 0.065)),
            standby_noise_std_a=float(rng.uniform(0.0, 0.006)),
            gain_spread=float(rng.uniform(0.0, 0.08)),
            init_spike_a=float(rng.uniform(0.2, 1.0)),
            release_spike_a=float(rng.uniform(0.1, 0.5)),
            jitter_s=float(rng.uniform(0.0, 0.0008)),
            drop_probability=float(rng.uniform(0.0, 0.005)),
        )

    def to_attrs(self, prefix: str = "sensor_") -> dict[str, float | int]:
        """The figures as flat attrs."""
        return {f"{prefix}{k}": v for k, v in asdict(self).items()}


@dataclass(frozen=True, slots=True)
class MeasuredSignals:
    """The signals as logged (rows ``keep`` of the true series survive).

    Attributes:
        time_s: logged timestamps, s (jittered, strictly increasing).
        keep: indices of the true samples that were logged (not dropped).
        current_a: (kept, wheels) reported current, A.
        position_rad: (kept, wheels) encoder angle since power-up, rad.
        velocity_rad_s: (kept, wheels) reported velocity, rad/s.
        gain: (wheels,) each motor's actual current gain.
        offset_a: (wheels,) each motor's actual current offset while powered, A.
        angle_reference_rad: (wheels,) true ``phi`` at power-up: ``phi = position + reference``.
    """

    time_s: FloatArray
    keep: np.ndarray
    current_a: FloatArray
    position_rad: FloatArray
    velocity_rad_s: FloatArray
    gain: FloatArray
    offset_a: FloatArray
    angle_reference_rad: FloatArray


def _spikes(
    enabled: BoolArray, amplitude: float, rng: np.random.Generator, *, on: bool
) -> FloatArray:
    """A decaying spike on the first samples after each switch-on (or switch-off)."""
    en = enabled.astype(np.int8)
    change = np.zeros_like(en)
    change[1:] = np.diff(en, axis=0)
    if on:
        change[0] = en[0]
    edges = change == (1 if on else -1)
    n_rows = int(enabled.shape[0])
    out = np.zeros(enabled.shape)
    if amplitude <= 0 or not edges.any():
        return out
    rows, cols = np.nonzero(edges)
    shape = (1.0, 0.45, 0.15)
    for r, c in zip(rows, cols, strict=True):
        a = amplitude * rng.uniform(0.5, 1.0) * rng.choice((-1.0, 1.0))
        for j, f in enumerate(shape):
            if r + j < n_rows:
                out[r + j, c] += a * f
    return out


def measure(
    *,
    time_s: FloatArray,
    current_a: FloatArray,
    angle_rad: FloatArray,
    velocity_rad_s: FloatArray,
    enabled: BoolArray,
    gear_ratio: float,
    sensor: SensorModel,
    current_gain: float,
    rng: np.random.Generator,
) -> MeasuredSignals:
    """Apply the sensor model to the true signals ((samples, wheels) arrays)."""
    n, nw = int(current_a.shape[0]), int(current_a.shape[1])
    dt = float(time_s[1] - time_s[0]) if n > 1 else 0.01
    gain = current_gain * (1.0 + sensor.gain_spread * rng.uniform(-1.0, 1.0, nw))
    offset = sensor.offset_a * rng.uniform(0.8, 1.2, nw) if sensor.offset_a else np.zeros(nw)
    motor_angle = gear_ratio * angle_rad
    phase = rng.uniform(0.0, 2.0 * math.pi, nw)
    powered = gain * current_a + offset + sensor.ripple_a * np.sin(motor_angle + phase)
    if sensor.noise_std_a > 0:
        powered = powered + rng.normal(0.0, sensor.noise_std_a, (n, nw))
    standby = (
        rng.normal(0.0, sensor.standby_noise_std_a, (n, nw))
        if sensor.standby_noise_std_a > 0
        else np.zeros((n, nw))
    )
    current = np.where(enabled, powered, standby)
    current = current + _spikes(enabled, sensor.init_spike_a, rng, on=True)
    current = current + _spikes(enabled, sensor.release_spike_a, rng, on=False)

    reference = angle_rad[0].copy()
    position = angle_rad - reference
    velocity = velocity_rad_s.copy()
    if sensor.encoder_counts_per_motor_rev > 0:
        res = 2.0 * math.pi / (sensor.encoder_counts_per_motor_rev * gear_ratio)
        position = np.round(position / res) * res
        if sensor.velocity_window_s > 0:
            v_res = res / sensor.velocity_window_s
            velocity = np.round(velocity / v_res) * v_res

    times = time_s - time_s[0]
    if sensor.jitter_s > 0:
        times = times + np.clip(rng.normal(0.0, sensor.jitter_s, n), -0.4 * dt, 0.4 * dt)
    keep = np.arange(n)
    if sensor.drop_probability > 0 and n > 2:
        dropped = np.asarray(rng.random(n) < sensor.drop_probability, dtype=bool)
        dropped[0] = dropped[-1] = False
        keep = np.flatnonzero(~dropped)
    return MeasuredSignals(
        time_s=np.asarray(times[keep], dtype=np.float64),
        keep=keep,
        current_a=np.asarray(current[keep], dtype=np.float64),
        position_rad=np.asarray(position[keep], dtype=np.float64),
        velocity_rad_s=np.asarray(velocity[keep], dtype=np.float64),
        gain=np.asarray(gain, dtype=np.float64),
        offset_a=np.asarray(offset, dtype=np.float64),
        angle_reference_rad=reference,
    )
