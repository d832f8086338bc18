"""Our detector's measurement layer: each wheel's state machine on the gravity residual.

Per wheel, every sample (:meth:`ResidualMachine.step`, all wheels of one tick at once), on the
direction-normalised residual ``y = sgn(w) (I - b)`` of :mod:`rimless.detect.ours` (its module
docstring has the physics):

- zones: ``y > th`` above, ``y < -th`` below, else the band;
- free -> contact when ``y`` is above (touchdown), or below for ``NEGATIVE_S`` (the samples in
  a row spanning it: 3 at 100 Hz) while the wheel turns (a load that drives the wheel, e.g.
  downhill or at start-up; at a standstill a free wheel's current falls from the air level to
  the sensor's offset) and does not brake (its speed ``BRAKE_FRACTION`` below its recent mean:
  the speed loop's current braking the rotor at an operator's stop, in the air as on the
  ground);
- contact -> free, only while the wheel turns (a standing wheel's holding current settles
  into the band as the speed loop's integrator unwinds), when ``y`` enters the band from below
  and stays in it for ``LIFTOFF_CONFIRM_S`` (liftoff; a spoke transfer passes through the band
  within a sample and goes on above: the wheel stays in contact; on rough ground a stance's
  current comes back into the band for a few samples as the load moves between wheels, and a
  gap published there ends in a false touchdown), or stays in the band, entered from
  above, for longer than ``CROSSING_MARGIN`` (``PRIOR_AIR_MARGIN`` where the gait-phase
  template says air at the angle) times the angle the band needs to be crossed (the
  foot upright: the state is kept while the two hypotheses coincide): the smaller of the
  contact curve's crossing ``2 th / slope`` and twice the angle of the descent that led into the
  band (from ``2 th`` to ``th``, or from the touchdown if the residual has not reached ``2 th``
  since, where the gait-phase map is not usable): a current that falls faster than the gravity
  curve and stays is the load taken over by the other wheels, not the foot passing upright, and
  an excursion that never showed a stance's curve (noise, the speed loop accelerating a free
  wheel's rotor) is left after a few times its own length;
- thresholds scale-free: ``th = max(k_sigma sigma_y, band_fraction A)`` with ``sigma`` the noise
  (the core's running median of ``|dI|`` times 1.4826/sqrt 2, a robust standard deviation) and
  ``A`` the contact amplitude (a running ``amplitude_quantile`` quantile of ``|y|`` in
  contact); ``y`` is the mean of the last ``L`` samples, ``L`` the smallest, from 1 up to
  the samples spanning ``MAX_MEAN_S`` (4 at 100 Hz), that brings ``k_sigma sigma / sqrt(L)``
  within ``band_fraction A`` (only noisy recordings pay latency);
- the air level ``b`` follows the current in the air, with a memory of ``BASELINE_SPOKES``
  spoke periods turned (it starts where the warm-up, :mod:`rimless.detect.warmup`, ends it);
  one level per direction of rotation (the friction current turns with the wheel), recalled at
  a reversal, and after a wheel's first reversal, with none to recall, set from a flat stretch
  above the carried level (:mod:`rimless.detect.reversal`).

While a wheel warms up its state is the warm-up's provisional decision. The band constants
(``k_sigma``, ``band_fraction``, ``amplitude_quantile``) are the core's
(:data:`rimless.detect.ours.K_SIGMA`, :data:`~rimless.detect.ours.BAND_FRACTION`,
:data:`~rimless.detect.ours.AMPLITUDE_QUANTILE`), given at construction, as the warm-up's are.
The per-sample loop is scalar Python over the wheels (for a handful of motors several times
faster than numpy calls on arrays of that size).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from rimless.detect.phasemap import PhaseMap
from rimless.detect.reversal import ReversalLevels

__all__ = [
    "BASELINE_SPOKES",
    "BRAKE_FRACTION",
    "CROSSING_MARGIN",
    "DEEP_FACTOR",
    "DIRECTION_DEADBAND_RAD_S",
    "LIFTOFF_CONFIRM_S",
    "MAX_MEAN_S",
    "NEGATIVE_S",
    "PRIOR_AIR_MARGIN",
    "STANCE_BANDS",
    "STANCE_CONFIRM_S",
    "ResidualMachine",
    "run_samples",
]

MAX_MEAN_S = 0.03
"""The residual is averaged over at most the samples spanning this long, s (noisy recordings; 4
at 100 Hz). A time, as :data:`NEGATIVE_S`, so that another sample rate averages over as long
(until 2026-12-24 both were counts, 4 and 3 samples: the same at 100 Hz; at 50 Hz and 200 Hz
docs/detection-log.md, 2026-12-24, 22:25-23:15 UTC)."""
CROSSING_MARGIN = 3.0
"""A band entered from above is left to air after this many expected crossing angles."""
NEGATIVE_S = 0.02
"""Below the band for the samples in a row spanning this long means contact when coming from
the air, s (3 samples at 100 Hz, at least 2)."""
BASELINE_SPOKES = 1.0
"""Memory of the air level, spoke periods turned."""
PRIOR_AIR_MARGIN = 1.0
"""The band entered from above is the air after this many crossing angles (instead of
``CROSSING_MARGIN``) where the gait-phase template, known but not necessarily published (its fit
test alarmed within the last spoke period: irregular ground), labels the angle air decisively:
the prior says a foot upright is not expected there. Benchmark gain 1 / 0.1 accuracy 0.893 /
0.836 -> 0.897 / 0.837, touchdown recall 0.893 / 0.821 -> 0.907 / 0.826, val 0.894 -> 0.900, the
other sets unchanged; 0.5 was within 0.001 of it."""
DEEP_FACTOR = 1.0
"""A liftoff from below needs the stance to have reached -DEEP_FACTOR th."""
LIFTOFF_CONFIRM_S = 0.03
"""A liftoff from below (the current back from the stance's negative end into the band) is taken
once the current has been back in the band this long, s (at 100 Hz: four samples in a row;
before 2026-12-22, two). A shorter stay is a stance whose load moves between the wheels, not
an air phase: 30 ms is the shortest loss of contact that is one (a foot bouncing, two spokes
handing the load over are shorter; :data:`rimless.evaluate.DEFAULT_MIN_AIR_S` counts touchdowns
after that much air). Benchmark driving cases (MuJoCo 4.2.0), gain 1 / 0.1: accuracy 0.912 /
0.863 -> 0.913 / 0.864, false touchdowns per true one 0.073 / 0.086 -> 0.064 / 0.087,
touchdown recall 0.927 / 0.864 -> 0.922 / 0.869; generalization 0.921 -> 0.922 (false
touchdowns 0.049 -> 0.043); 60 fresh simulator runs 0.880 -> 0.881 (0.108 -> 0.102); no run
more than 0.003 worse. 20 ms: 0.912 / 0.864, false touchdowns 0.068 / 0.083; 50 ms: 0.913 / 0.866,
touchdown recall at gain 1 0.915."""
STANCE_BANDS = 2.0
"""See ``STANCE_CONFIRM_S``: how far above the air level the residual must stay, in band
half-widths."""
STANCE_CONFIRM_S = 0.03
"""Where the residual has stayed above ``STANCE_BANDS`` times the state machine's band this long,
s, up to and with the present sample (at 100 Hz: four samples in a row), the gait-phase map's
air is not published: the current shows a stance the template places elsewhere (a liftoff later
than the learnt angle, a touchdown earlier, a stance on rough ground that the periodic prior
does not hold), and the state machine, which has taken contact on the first sample above the
band, publishes (:attr:`ResidualMachine.stance_shown`). The same 30 ms as
``LIFTOFF_CONFIRM_S``: a noise sample or two above the band is not a stance. Benchmark driving
cases (MuJoCo 4.2.0, development scripts on the cached suites), online, gain 1 / 0.1: accuracy
0.914 / 0.865 -> 0.916 / 0.865, false touchdowns per true one 0.054 / 0.073 -> 0.052 / 0.071,
latency p95 60 / 110 ms both (bench04, five-spoke tripod on rough ground, at gain 1 0.835 ->
0.864); offline 0.927 / 0.870 -> 0.929 / 0.870; generalization 0.926 -> 0.925 (gen19 0.855 ->
0.829: a wheel that stops keeps its state, and it stopped in the air); 60 fresh simulator runs
0.884 -> 0.886, false touchdowns 0.090 -> 0.086. With ``STANCE_BANDS`` = 1, 0.917 / 0.866 and
0.886, but with AR(1) noise (pole 0.8) at gain 0.1 the false touchdowns rose 0.271 -> 0.388
(correlated noise stays above one band for 30 ms; with 2: 0.286), and with every second sample
(50 Hz) its touchdown recall 0.846 -> 0.806 (with 2: 0.826)."""
BRAKE_FRACTION = 0.25
"""A wheel brakes while its speed is more than this fraction below its recent mean (over
``_SPEED_MEAN_S``): the residual below the band is then the speed loop's current braking the
rotor, not a load that drives the wheel, and no touchdown (an operator's stop, in the air as on
the ground). The devloop's ``operator`` suite, lifted rover at gain 1: 0.690 -> 0.778 with it;
0.1, 0.05 and 0 gave 0.780 and cost its synchronous gait at gain 0.1 up to 0.5 points
(``docs/detection-log.md``, 2026-12-25, 08:18 UTC)."""
DIRECTION_DEADBAND_RAD_S = 0.05
"""A wheel turns (its direction is taken from its velocity, and it can lift off) while its speed
exceeds this, rad/s."""
_SPEED_MEAN_S = 0.5  # the recent mean speed that braking is measured against, s
_QSTEP = 0.02  # relative step of the amplitude's quantile tracker (converged: +-2 % per sample)


def run_samples(duration_s: float, delta_s: float) -> int:
    """The samples in a row that span ``duration_s`` after the first of them, at least two."""
    return max(1 + round(duration_s / delta_s), 2)


class ResidualMachine:
    """Each wheel's state machine (module docstring), one tick of all wheels at a time.

    Args:
        wheels: number of wheels.
        spoke_count: spokes per wheel.
        delta_s: sample period, s.
        k_sigma, band_fraction, amplitude_quantile: the core's band constants.

    The state the rest of the core reads and writes, per wheel: ``b`` the air level and ``amp``
    the contact amplitude (set by the warm-up's end, moved by the gait-phase map's air and
    :meth:`rimless.detect.ours.OursCore`'s unlocking), ``direction`` (+-1), ``z`` the state
    (0/1; the map's decision where it is published). Each :meth:`step` leaves that tick's
    per-wheel figures in ``x`` (``sgn(w) I``), ``level`` (``sgn(w) b``), ``y``, ``th`` (the
    band), ``zone`` (+1 above, -1 below, 0 in it), ``cross`` (held in contact through the band
    entered from above: the foot upright), ``followed`` (``b`` followed the current) and the
    plot traces ``filtered``, ``free`` and ``contact_current``, A.
    """

    def __init__(
        self,
        wheels: int,
        *,
        spoke_count: int,
        delta_s: float,
        k_sigma: float,
        band_fraction: float,
        amplitude_quantile: float,
    ) -> None:
        m = wheels
        self.dt = float(delta_s)
        self.period = 2.0 * math.pi / spoke_count
        self._sin_pin = math.sin(math.pi / spoke_count)
        self._k_sigma = k_sigma
        self._band_fraction = band_fraction
        self._quantile = amplitude_quantile
        self.max_mean = run_samples(MAX_MEAN_S, self.dt)
        self.negative_samples = run_samples(NEGATIVE_S, self.dt)
        # the run that is a liftoff, and the run above the band that the map's air does not
        # override
        self._lift_samples = run_samples(LIFTOFF_CONFIRM_S, self.dt)
        self._stance_samples = run_samples(STANCE_CONFIRM_S, self.dt)
        self._air_memory_rad = BASELINE_SPOKES * self.period  # the air level's memory, turned
        self.b = [0.0] * m
        # each wheel's air level as last followed while turning forwards / backwards (None: not
        # yet), recalled at a reversal: the friction current turns with the wheel, so one
        # direction's level is off by twice it in the other (benchmark driving cases under the
        # `friction` perturbation, gain 1 / 0.1: 0.9025 / 0.8772 -> 0.9084 / 0.8790; unperturbed
        # 0.9214 / 0.8823 -> 0.9215 / 0.8815; docs/detection-log.md, 2026-12-25, 07:20-10:20 UTC)
        self.b_turning: list[list[float | None]] = [[None, None] for _ in range(m)]
        # after a first reversal (none to recall), the new direction's air level from a flat
        # stretch above the carried one (rimless.detect.reversal)
        self.reversal = ReversalLevels(m, spoke_count=spoke_count, k_sigma=k_sigma)
        self.amp = [0.0] * m
        self.direction = [1.0] * m
        self.z = [1] * m
        self.last_zone = [1.0] * m
        self.band_rad = [0.0] * m
        self.high_rad = [0.0] * m  # angle turned since y was last at least 2 th
        self.descent_rad = [math.inf] * m  # that angle when the band was entered from above
        self.neg_count = [0.0] * m
        self.low = [0.0] * m
        self.from_below_run = [0] * m  # samples in a row back in the band from below
        self.above_run = [0] * m  # samples in a row turning, the residual above STANCE_BANDS bands
        self.quiet_rad = [0.0] * m  # angle turned since the residual was last out of the band
        self.quiet_forgotten = [0] * m  # its spoke periods at the last forget (0: none yet)
        self.buf = [[0.0] * self.max_mean for _ in range(m)]  # newest first
        # each wheel's recent mean speed (braking: BRAKE_FRACTION below it)
        self._speed_alpha = min(self.dt / _SPEED_MEAN_S, 1.0)
        self._speed_mean = [0.0] * m
        # the last tick's figures (class docstring)
        self.x = [0.0] * m
        self.level = [0.0] * m
        self.y = [0.0] * m
        self.th = [0.0] * m
        self.zone = [0.0] * m
        self.cross = [False] * m
        self.followed = [False] * m
        self.filtered = [0.0] * m
        self.free = [0.0] * m
        self.contact_current = [0.0] * m

    def follow_air(self, i: int, dphi: float, current: float) -> float:
        """Wheel ``i``'s air level moved towards ``current`` (A) by the share of
        ``BASELINE_SPOKES`` spoke periods that ``dphi`` (rad) turned; the new level, A."""
        b = self.b[i]
        b = b + min(dphi / self._air_memory_rad, 1.0) * (current - b)
        self.b[i] = b
        return b

    def stance_shown(self, i: int) -> bool:
        """Whether wheel ``i``'s residual has stayed above ``STANCE_BANDS`` bands for
        ``STANCE_CONFIRM_S`` up to the last tick, turning (a stance whatever the template says)."""
        return self.above_run[i] >= self._stance_samples

    def step(
        self,
        current_a: Sequence[float],
        velocity_rad_s: Sequence[float],
        enabled: Sequence[bool],
        sigma: Sequence[float],
        dphi: Sequence[float],
        *,
        warm: Sequence[bool],
        z_warm: Sequence[int],
        phase_map: PhaseMap,
    ) -> None:
        """One tick: each wheel's current (ripple removed), velocity, drive enabled, noise
        ``sigma`` and angle turned since its last sample; ``warm`` and ``z_warm`` the warm-up's
        (a warming wheel's state is its provisional decision); the gait-phase map is asked
        whether it says air at the wheel's angle and whether it is usable."""
        k_sigma = self._k_sigma
        band_fraction = self._band_fraction
        sin_pin = self._sin_pin
        wheels = range(len(self.b))
        for i in wheels:
            e = enabled[i]
            v = velocity_rad_s[i]
            if abs(v) > DIRECTION_DEADBAND_RAD_S:
                new_d = 1.0 if v > 0.0 else -1.0
                if new_d != self.direction[i] and not warm[i] and e:
                    held = self.b_turning[i]
                    held[self.direction[i] < 0.0] = self.b[i]
                    recalled = held[new_d < 0.0]
                    if recalled is not None:
                        self.b[i] = recalled
                        self.reversal.stop(i)
                    else:
                        self.reversal.start(i)
                self.direction[i] = new_d
            d = self.direction[i]
            c = current_a[i]
            amp = self.amp[i]
            sg = sigma[i]
            dp = dphi[i]
            if self.reversal.watching[i] and e and dp > 0.0:
                # (watched only once warm: ReversalLevels.start is called past the warm-up)
                # (the band of a single sample, the widest the machine uses)
                th_prev = max(k_sigma * sg, band_fraction * amp)
                peers_amp = sorted(self.amp[j] for j in wheels if j != i and not warm[j])
                structure = max(amp, peers_amp[len(peers_amp) // 2] if peers_amp else 0.0)
                air = self.reversal.step(
                    i,
                    dp,
                    d * c,
                    held=self.z[i] == 1,
                    level=d * self.b[i],
                    band=th_prev,
                    sigma=sg,
                    structure=structure,
                )
                if air is not None:
                    self.b[i] = d * air
                    self.z[i] = 0
            b = self.b[i]
            buf = self.buf[i]
            buf.pop()
            buf.insert(0, d * (c - b))
            # averaging length: the least L with K sigma / sqrt(L) <= BAND_FRACTION A
            need = min((k_sigma * sg) / max(band_fraction * amp, 1e-300), 1e3)
            ell = min(max(math.ceil(need * need), 1), self.max_mean)
            s = buf[0]
            for j in range(1, ell):
                s += buf[j]
            y = s / ell
            th = max(k_sigma * sg / math.sqrt(ell), band_fraction * amp)
            zone = 1.0 if y > th else (-1.0 if y < -th else 0.0)
            self.zone[i] = zone
            if e and zone != 0.0:
                self.quiet_rad[i] = 0.0
                self.quiet_forgotten[i] = 0
            elif e:
                self.quiet_rad[i] += dp
            if e:
                # (turning, far above the band: STANCE_CONFIRM_S)
                above = y > STANCE_BANDS * th and dp > 0.0
                self.above_run[i] = self.above_run[i] + 1 if above else 0
            z = self.z[i]
            low = self.low[i]
            # contact -> free
            in_band = zone == 0.0
            # a liftoff comes from well below (the stance's negative end) back past -th/2
            deep = min(low, y) if zone < 0.0 else (low if in_band else 0.0)
            from_below = (
                in_band and self.last_zone[i] < 0.0 and y > -0.5 * th and deep < -DEEP_FACTOR * th
            )
            band_rad = self.band_rad[i] + dp if in_band else 0.0
            high_rad = 0.0 if y >= 2.0 * th else self.high_rad[i] + dp
            descent = self.descent_rad[i]
            if in_band and band_rad <= dp and self.last_zone[i] > 0.0:
                descent = high_rad  # entering the band from above
            slope = max(max(amp, th), 1e-300) / sin_pin  # |dy/dpsi| near upright
            # the crossing angle of the band: from the model's slope, or from the descent
            # that led into it (th in y within `descent`) if that was steeper (the load taken
            # over by other wheels, not the gravity curve: the current falls and stays)
            # (where the gait-phase template says air at this angle, even while its fit
            # test keeps it from being published, the stay is the air after one crossing)
            margin = PRIOR_AIR_MARGIN if phase_map.says_air(i) else CROSSING_MARGIN
            timeout = margin * min(2.0 * th / slope, 2.0 * descent)
            # (a liftoff from below only after LIFTOFF_CONFIRM_S in the band: a spoke
            # transfer passes through it within one sample and goes on above, a stance's
            # load shared back and forth leaves it again within a few)
            below_run = self.from_below_run[i] + 1 if from_below else 0
            lift_below = below_run >= self._lift_samples
            # free -> contact
            # (below the band counts only while the wheel turns: at a standstill a free
            # wheel needs neither friction nor inertia torque, and its current falls from
            # the air level, learnt while moving, to the sensor's offset)
            turning = abs(v) >= DIRECTION_DEADBAND_RAD_S
            lift = z == 1 and in_band and turning and (lift_below or band_rad > timeout)
            # (nor while the wheel brakes, its speed well below its recent mean: the speed
            # loop's current braking the rotor, in the air as on the ground, is no load)
            speed = abs(v)
            mean_speed = self._speed_mean[i]
            braking = speed < (1.0 - BRAKE_FRACTION) * mean_speed
            if e:
                self._speed_mean[i] = mean_speed + self._speed_alpha * (speed - mean_speed)
            neg = self.neg_count[i] + 1.0 if zone < 0.0 and turning and not braking else 0.0
            touch = z == 0 and (zone > 0.0 or neg >= self.negative_samples)
            z_new = 0 if lift else (1 if touch else z)
            if touch and not lift and not phase_map.usable(i):
                # (the descent into the band is measured from the touchdown at most: an
                # excursion that never reached 2 th is left after a few times its own
                # length, not after the crossing angle of a curve it never showed; not
                # where the gait-phase map is usable: there a weak stance's touchdown, at
                # gain 0.1 with many spokes, is held as before, and the air level, which
                # follows the published air, stays off its current)
                high_rad = 0.0
            if warm[i]:
                z_new = z_warm[i]
            followed = False
            if e:
                if not warm[i]:
                    # adapt: air level in the air, amplitude in contact
                    if z_new == 0 and in_band:
                        b = self.follow_air(i, dp, c)
                        followed = True
                    elif z_new == 1 and dp > 0.0:
                        step = _QSTEP * max(amp, th)
                        if abs(y) > amp:
                            amp = amp + step * self._quantile
                        else:
                            amp = amp + -step * (1.0 - self._quantile)
                        self.amp[i] = amp
                self.z[i] = z_new
                if not in_band:
                    self.last_zone[i] = zone
                self.band_rad[i] = band_rad
                self.high_rad[i] = high_rad
                self.descent_rad[i] = descent
                self.neg_count[i] = neg
                self.from_below_run[i] = below_run
                if lift_below:
                    self.low[i] = 0.0
                elif not in_band:
                    self.low[i] = deep
            self.followed[i] = followed
            self.x[i] = d * c
            self.level[i] = d * b
            self.y[i] = y
            self.th[i] = th
            # holding contact through the band, entered from above, within the crossing
            # angle (the foot upright): the contact hypothesis predicts ~0 as well
            self.cross[i] = z_new == 1 and in_band and self.last_zone[i] > 0.0
            self.filtered[i] = d * y + b
            self.free[i] = b
            self.contact_current[i] = b + d * amp
