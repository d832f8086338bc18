"""Our detector: the gravity residual's level and the direction of its steps, per wheel.

Physics (docs/detection.md): in the air the current is a constant ``b`` (offset plus friction)
plus noise; a standing spoke adds the gravity torque ``~ A s(psi)``, ``s = -sin(psi)/sin(pi/n)``
(eq. 3.28-3.31), which is positive after a touchdown (the foot lifts the body), falls smoothly
through 0 with the foot upright and is negative before liftoff (the body falls forward). So a
touchdown is an upward step of the direction-normalised residual ``y = sgn(w) (I - b)`` to a
positive level; a liftoff is an upward step from a negative level back to ~0; the spoke
transfer of a synchronous gait is an upward step from negative to positive; and the only place
where a wheel in contact has ``y ~ 0`` is the downward zero crossing with the foot upright.

Before anything else the motor's ripple at its rotation frequency (thesis appendix A: about
45 mA, as large as the gravity current at the 0.1x current scale) is fitted online against the
rotor angle, ``gear_ratio x`` the encoder angle, and removed while the fit is significant
(:class:`rimless.signal.RippleCanceller`); every current below is the current without it.

The streaming state machine, all wheels at once (arrays of shape ``(motors,)``):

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
- thresholds scale-free: ``th = max(K_SIGMA sigma_y, BAND_FRACTION A)`` with ``sigma`` the noise
  (median of ``|dI|`` times 1.4826/sqrt 2, a robust standard deviation, tracked online by a
  multiplicative quantile tracker started at the first nonzero ``|dI|``) and
  ``A`` the contact amplitude (a running ``AMPLITUDE_QUANTILE`` quantile of ``|y|`` in
  contact); ``y`` is the mean of the last ``L`` samples, ``L`` the smallest, from 1 up to
  the samples spanning ``MAX_MEAN_S`` (4 at 100 Hz), that brings ``K_SIGMA sigma / sqrt(L)``
  within ``BAND_FRACTION A`` (only noisy recordings pay latency);
- the air level ``b`` starts as the median current over the first spoke period turned (a
  symmetric contact curve and an air phase both have their median at ``b``) and then follows
  the current in the air, with a memory of ``BASELINE_SPOKES`` spoke periods turned; one level
  per direction of rotation (the friction current turns with the wheel), recalled at a
  reversal, and after a wheel's first reversal, with none to recall, set from a flat stretch
  above the carried level (:mod:`rimless.detect.reversal`).

The per-sample loop is scalar Python over the wheels (for a handful of motors several times
faster than numpy calls on arrays of that size).

Gait-phase prior (:mod:`rimless.detect.phasemap`): on a periodic gait the contact state is a
function of the encoder angle modulo the spoke period. A per-wheel template of ``sgn(w) I`` over
that angle (exponentially forgotten per spoke period turned) is classified with the same
physics, pooled with the other wheels' templates (:mod:`rimless.detect.pooling`: the same gait
at other angles, loads and offsets), and tested against every new sample; while it predicts the
current, its label at the wheel's angle is published where it is decisive (contact bins; air
bins where a standing spoke would have shown), so transitions follow the learnt angles with no
measurement latency; elsewhere, and whenever the fit test has alarmed within the last spoke
period (a lifted wheel, an obstacle, irregular ground, a reversal), the state machine above is
published, except where it says air while the known template labels the angle contact and
predicts the current (within ``K_SIGMA`` of the fit test's spread): contact is published there
(on rough ground the machine's air inside a learnt stance is more often a stance whose load the
other wheels took). Nor is the map's air published where the residual has stayed above
``STANCE_BANDS`` bands for ``STANCE_CONFIRM_S``: the current shows a stance there that the
template places elsewhere (a liftoff later than the learnt angle), and the machine publishes it.
A template with no structure beyond its own noise is a wheel in the air. Where the map is
published, the state machine adopts its decision, and the air level ``b`` follows the current
wherever the map says air (so neither can lock off the air while the machine is held in
contact). A wheel whose residual stays in the band for a spoke period turned while its template
expects a stance beyond ``QUIET_PEAK_BANDS`` bands is off its gait (lifted or hanging free after
driving): the template's contact is not published, and its memory is scaled by ``QUIET_FORGET``
once per such period, until the residual leaves the band again.

Unlocking the air level: ``b`` only follows the current in published air inside the band, so a
level set too high (the warm-up period was all contact, e.g. a positive contact bump without a
negative end on a tripod gait) sees the real air phases as "below the band" = contact and never
moves. Once per spoke period turned, the template's flat bottom
(:meth:`PhaseMap.low_flat_level`: longer than ``LOW_FLAT_FRACTION`` of the period, at the
template's minimum, not descending along it; where the other wheels carry the load, not
descending in both its halves, ``RAMP_HALF_FRACTION``) more than the band below ``b`` is taken
as the air and ``b`` moves there. A wheel that never leaves the ground has no such stretch: its
current follows the gravity curve (a ramp through the air level). The flat bottom must also be above
zero direction-normalised current (in the air the drive supplies the friction torque,
``sgn(w) I > 0``; a flat stretch below zero is the load driving the wheel, a stance's negative
end with the other wheels sharing the load), unless the other wheels' air levels are there too
(a sensor offset larger than the air current); in the map's own classification, also while the
other wheels carry the load whenever this one is at its lowest (:meth:`OursCore._load_share`: a
tripod's other group; a synchronous gait's wheels are all low together, at their stances'
negative ends). A wheel without such a bottom (nearly always in
contact) takes a flat stretch at the other wheels' median air level
(:meth:`PhaseMap.flat_level_near`): the air current is friction and offset, the same drive on
every wheel, and the load does not enter it.

Start-up (:mod:`rimless.detect.warmup`): until the wheel has turned one spoke period with
the drive enabled, ``b`` is not known; the warm-up publishes a provisional decision from
the start prior, contact, and ends with ``b`` and the amplitude, early at a flat stretch
(the air). A wheel that does not turn keeps its state (the map is neither tested nor
learnt) unless the evidence is unambiguous (a stall or jam: the residual above the band at
zero speed is published as contact). A disabled drive is unobservable: its last decision is
kept and published. Delay 0: the decision about sample
``k`` is published with sample ``k``, and with it a contact probability
(:mod:`rimless.detect.probability`: the decision as a prior, wrong with the error rate of the
layer that published it, updated by the sample's residual).

Offline (:func:`decide_offline`) the same core runs twice: over the whole recording, then
rewound with what it learnt, and where the gait-phase map did not publish the first time but is
usable the second, its decision is taken (:func:`decide_again`); then each stance edge is moved
to where the current around it places it (:mod:`rimless.detect.edges`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rimless.detect.calibration import WheelCalibration
from rimless.detect.edges import refine_edges
from rimless.detect.phasemap import PhaseMap
from rimless.detect.probability import LAYER_ERROR, contact_probability
from rimless.detect.result import (
    LAYER_EDGES,
    LAYER_HELD,
    LAYER_MACHINE,
    LAYER_MAP,
    LAYER_NAMES,
    LAYER_WARM_UP,
)
from rimless.detect.reversal import ReversalLevels
from rimless.detect.stream import StreamInput, StreamOutput
from rimless.detect.warmup import WarmUp
from rimless.params import Params
from rimless.signal.median import MAD_TO_SIGMA, track_median
from rimless.signal.ripple import RippleCanceller

__all__ = [
    "AMPLITUDE_QUANTILE",
    "BAND_FRACTION",
    "BASELINE_SPOKES",
    "BRAKE_FRACTION",
    "CONSENSUS_WHEELS",
    "CROSSING_MARGIN",
    "DEEP_FACTOR",
    "K_SIGMA",
    "LIFTOFF_CONFIRM_S",
    "LOAD_MEMORY_SPOKES",
    "MAX_MEAN_S",
    "NEGATIVE_S",
    "PRIOR_AIR_MARGIN",
    "QUIET_FORGET",
    "QUIET_PEAK_BANDS",
    "STANCE_BANDS",
    "STANCE_CONFIRM_S",
    "OursCore",
    "decide_again",
    "decide_offline",
]

K_SIGMA = 3.0
"""Band half-width in noise sigmas (a Gaussian sample leaves it with probability 0.3 %)."""
BAND_FRACTION = 0.25
"""Band half-width as a fraction of the contact amplitude."""
AMPLITUDE_QUANTILE = 0.9
"""The contact amplitude A is this quantile of |y| in contact."""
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
CONSENSUS_WHEELS = 3
"""A flat bottom below zero is the air if this many wheels (and at least half of them) have
their flat bottoms at that level (:meth:`OursCore._agreed`): with a sensor offset
larger than the air current (-40 mA at SCOUT's 0.1x current scale) and every wheel's air level
locked at power-up, the other wheels' air levels cannot vouch for it. Five-spoke tripods at
current gain 0.3 on fresh simulator runs: 0.786 / 0.708 -> 0.863 / 0.847."""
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
band, publishes. The same 30 ms as ``LIFTOFF_CONFIRM_S``: a noise sample or two above the band
is not a stance. Benchmark driving cases (MuJoCo 4.2.0, development scripts on the cached
suites), online, gain 1 / 0.1: accuracy 0.914 / 0.865 -> 0.916 / 0.865, false touchdowns per
true one 0.054 / 0.073 -> 0.052 / 0.071, latency p95 60 / 110 ms both (bench04, five-spoke
tripod on rough ground, at gain 1 0.835 -> 0.864); offline 0.927 / 0.870 -> 0.929 / 0.870;
generalization 0.926 -> 0.925 (gen19 0.855 -> 0.829: a wheel that stops keeps its state, and
it stopped in the air); 60 fresh simulator runs 0.884 -> 0.886, false touchdowns 0.090 ->
0.086. With ``STANCE_BANDS`` = 1, 0.917 / 0.866 and 0.886, but with AR(1) noise (pole 0.8) at
gain 0.1 the false touchdowns rose 0.271 -> 0.388 (correlated noise stays above one band for
30 ms; with 2: 0.286), and with every second sample (50 Hz) its touchdown recall 0.846 ->
0.806 (with 2: 0.826)."""
QUIET_PEAK_BANDS = 2.0
"""A wheel is off its gait when its residual has stayed inside the band for a spoke period
turned while its gait-phase template's largest excursion from the air level (its stance's
peak) is more than this many band half-widths: a stance of that gait would have left the band.
Its template's contact labels are then not published, until the residual leaves the band again.
A tripod lifted after driving (4 rad/s, the current after 8-10 s replaced by its air level) was
published in contact at the old stance angles for half its samples from 2 s after the lift to
the end of the run, as the template's bins took the air current into their variance and the fit
test stopped alarming; now for none from 1 s after it (``tests/detect/test_detect_ours.py``). A
template whose stances stay within twice the band (a wheel held at a fixed height, its foot
brushing the ground) expects nothing the band would show: with one band, bench22 at gain 0.1
fell 0.853 -> 0.737."""
QUIET_FORGET = 0.5
"""Once per spoke period turned off its gait, the wheel's template memory is scaled by this, so
that it relearns the current (its forgetting of 16 spoke periods would keep the old stances'
labels for tens of periods, and publish them again once they sink under twice the band)."""
LOAD_MEMORY_SPOKES = 2.0
"""Memory, spoke periods turned, of whether the other wheels carry the load while a wheel's
current is at its lowest (:meth:`OursCore._load_share`)."""
_LOAD_MEAN_S = 0.08  # the currents compared across wheels are averaged over this long, s (so
# that the largest of the other wheels' is not the largest of their noise)
_SPEED_MEAN_S = 0.5  # the recent mean speed that braking is measured against, s
BRAKE_FRACTION = 0.25
"""A wheel brakes while its speed is more than this fraction below its recent mean (over
``_SPEED_MEAN_S``): the residual below the band is then the speed loop's current braking the
rotor, not a load that drives the wheel, and no touchdown (an operator's stop, in the air as on
the ground). The devloop's ``operator`` suite, lifted rover at gain 1: 0.690 -> 0.778 with it;
0.1, 0.05 and 0 gave 0.780 and cost its synchronous gait at gain 0.1 up to 0.5 points
(``docs/detection-log.md``, 2026-12-25, 08:18 UTC)."""
_DIRECTION_DEADBAND_RAD_S = 0.05
_TURN_RAD = 2.0 * math.pi
_QSTEP = 0.02  # relative step of the amplitude's quantile tracker (converged: +-2 % per sample)


class OursCore:
    """The streaming core (module docstring)."""

    delay_samples = 0

    def __init__(
        self,
        params: Params,
        motor_ids: Sequence[str],
        *,
        delta_s: float,
        wheels: Sequence[WheelCalibration] | None = None,
        angle_references_rad: Sequence[float | None] | None = None,
        variant: str = "physical",
    ) -> None:
        del wheels, angle_references_rad, variant  # scale-free: needs none of them
        self.motor_ids = tuple(motor_ids)
        m = len(self.motor_ids)
        n = params.geometry.spoke_count
        self.n = n
        self.dt = float(delta_s)
        self.period = 2.0 * math.pi / n
        self._sin_pin = math.sin(math.pi / n)
        # per-wheel state as Python lists: the per-sample loop is scalar (for a handful of
        # motors several times faster than numpy calls on arrays of that size)
        self.started = [False] * m
        self._max_mean = self._run_samples(MAX_MEAN_S)
        self._neg_samples = self._run_samples(NEGATIVE_S)
        # each wheel's start, until its air level is known (rimless.detect.warmup)
        self.warmup = WarmUp(
            m,
            spoke_count=n,
            delta_s=self.dt,
            negative_samples=self._neg_samples,
            k_sigma=K_SIGMA,
            band_fraction=BAND_FRACTION,
            amplitude_quantile=AMPLITUDE_QUANTILE,
        )
        self.b = [0.0] * m
        # each wheel's air level as last followed while turning forwards / backwards (None: not
        # yet), recalled at a reversal: the friction current turns with the wheel, so one
        # direction's level is off by twice it in the other (benchmark driving cases under the
        # `friction` perturbation, gain 1 / 0.1: 0.9025 / 0.8772 -> 0.9084 / 0.8790; unperturbed
        # 0.9214 / 0.8823 -> 0.9215 / 0.8815; docs/detection-log.md, 2026-12-25, 07:20-10:20 UTC)
        self.b_turning: list[list[float | None]] = [[None, None] for _ in range(m)]
        # after a first reversal (none to recall), the new direction's air level from a flat
        # stretch above the carried one (rimless.detect.reversal)
        self.reversal = ReversalLevels(m, spoke_count=n, k_sigma=K_SIGMA)
        self.q_d = [0.0] * m  # median |dI|
        self.q_count = [0.0] * m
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
        self.quiet_rad = [0.0] * m  # angle turned since the residual was last out of the band
        self._quiet_forgotten = [0] * m  # its spoke periods at the last forget (0: none yet)
        # the run that is a liftoff, and the run above the band that the map's air does not
        # override
        self._lift_samples = self._run_samples(LIFTOFF_CONFIRM_S)
        self._stance_samples = self._run_samples(STANCE_CONFIRM_S)
        self.above_run = [0] * m  # samples in a row turning, the residual above STANCE_BANDS bands
        self.buf = [[0.0] * self._max_mean for _ in range(m)]  # newest first
        self.pos_prev = [0.0] * m
        self.cur_prev = [0.0] * m
        self.map = PhaseMap(m, n, crossing_margin=CROSSING_MARGIN)
        # published while a drive is disabled before its first enabled sample: the warm-up's
        # start prior (a rover at power-up stands on its wheels), as it publishes once enabled
        self.z_pub = [1] * m
        self.p_pub = [1.0 - LAYER_ERROR["warm-up"]] * m
        self.unlock_rad = [0.0] * m  # angle turned since the air level was last checked
        # the motor's ripple at its rotation frequency, removed before anything else
        self._ripple = RippleCanceller(m, gear_ratio=params.drive.gear_ratio)
        # what published each row of the last output, shape (rows, motors), LAYER_*: of the
        # last process() call, or after decide_again / decide_offline of their whole recording
        self.last_layers = np.zeros((0, m), dtype=np.uint8)
        # whether the other wheels carry the load while a wheel is at its lowest (_load_share)
        self._load_alpha = min(self.dt / _LOAD_MEAN_S, 1.0)
        # each wheel's recent mean speed (braking: BRAKE_FRACTION below it)
        self._speed_alpha = min(self.dt / _SPEED_MEAN_S, 1.0)
        self._speed_mean = [0.0] * m
        self._load_mean = [0.0] * m
        self._load_mean_on = [False] * m
        self._shape: list[tuple[float, float, float] | None] = [None] * m
        self._carried = [0.0] * m
        self._carried_on = [False] * m

    @property
    def warm(self) -> list[bool]:
        """Per wheel: still warming up (:attr:`rimless.detect.warmup.WarmUp.warm`)."""
        return self.warmup.warm

    def _run_samples(self, duration_s: float) -> int:
        # samples in a row that span `duration_s` after the first of them, at least two
        return max(1 + round(duration_s / self.dt), 2)

    def process(self, block: StreamInput) -> StreamOutput:
        """One published decision per input row."""
        rows = len(block)
        m = len(self.motor_ids)
        contact = np.empty((rows, m), dtype=np.uint8)
        layers = np.full((rows, m), LAYER_HELD, dtype=np.uint8)
        prob = np.empty((rows, m))
        filt = np.empty((rows, m))
        free = np.empty((rows, m))
        cont = np.empty((rows, m))
        cur_all = block.current_a.tolist()
        pos_all = block.position_rad.tolist()
        vel_all = block.velocity_rad_s.tolist()
        en_all = block.enabled.tolist()
        sin_pin = self._sin_pin
        sig_of_q = MAD_TO_SIGMA / math.sqrt(2.0)
        a_b_rad = BASELINE_SPOKES * self.period
        wheels = range(m)
        started, q_d, q_count = self.started, self.q_d, self.q_count
        pos_prev, cur_prev = self.pos_prev, self.cur_prev
        pmap = self.map
        ripple = self._ripple
        for k in range(rows):
            pos = pos_all[k]
            vel = vel_all[k]
            en = en_all[k]
            # 1. the ripple removed; the angle turned and the noise (docs/detection.md, ours,
            # In brief: the steps of one sample in this order)
            cur = ripple.process_row(cur_all[k], pos, en)[0]
            dphi = [0.0] * m
            sigma = [0.0] * m
            for i in wheels:
                c = cur[i]
                e = en[i]
                first = e and not started[i]
                if first:
                    pos_prev[i] = pos[i]
                    cur_prev[i] = c
                if e:
                    started[i] = True
                    # (modulo a turn: an encoder angle reported wrapped to one revolution
                    # jumps by 2 pi; no wheel turns half a revolution in one sample)
                    dphi[i] = abs(math.remainder(pos[i] - pos_prev[i], _TURN_RAD))
                # noise: running median of |dI| (rimless.signal.median.track_median: started
                # from the first nonzero |dI|, it converges within tens of samples whatever the
                # scale)
                q = q_d[i]
                if e and not (first and q <= 0.0):
                    q, q_count[i] = track_median(q, q_count[i], abs(c - cur_prev[i]))
                    q_d[i] = q
                sigma[i] = q * sig_of_q
            # 2. the warm-up (rimless.detect.warmup), while a wheel's air level is not known
            warmup = self.warmup
            if warmup.active:
                for i in warmup.step(
                    cur,
                    en,
                    sigma,
                    dphi,
                    direction=self.direction,
                    started=started,
                    air_level=self.b,
                    amplitude=self.amp,
                ):
                    self.z[i] = 0  # (ended at a flat stretch: the air)
            warm = warmup.warm
            z_warm = warmup.z
            x = [0.0] * m
            level = [0.0] * m
            ev_y = [0.0] * m
            ev_th = [0.0] * m
            ev_cross = [False] * m
            zones = [0.0] * m
            followed = [False] * m
            # 3. the state machine on the residual sgn(w) (I - b)
            for i in wheels:
                e = en[i]
                v = vel[i]
                if abs(v) > _DIRECTION_DEADBAND_RAD_S:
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
                c = cur[i]
                amp = self.amp[i]
                sg = sigma[i]
                dp = dphi[i]
                if self.reversal.watching[i] and e and dp > 0.0:
                    # (watched only once warm: ReversalLevels.start is called past the warm-up)
                    # (the band of a single sample, the widest the machine uses)
                    th_prev = max(K_SIGMA * sg, BAND_FRACTION * amp)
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
                need = min((K_SIGMA * sg) / max(BAND_FRACTION * amp, 1e-300), 1e3)
                ell = min(max(math.ceil(need * need), 1), self._max_mean)
                s = buf[0]
                for j in range(1, ell):
                    s += buf[j]
                y = s / ell
                th = max(K_SIGMA * sg / math.sqrt(ell), BAND_FRACTION * amp)
                zone = 1.0 if y > th else (-1.0 if y < -th else 0.0)
                zones[i] = zone
                if e and zone != 0.0:
                    self.quiet_rad[i] = 0.0
                    self._quiet_forgotten[i] = 0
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
                    in_band
                    and self.last_zone[i] < 0.0
                    and y > -0.5 * th
                    and deep < -DEEP_FACTOR * th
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
                margin = PRIOR_AIR_MARGIN if pmap.says_air(i) else CROSSING_MARGIN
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
                turning = abs(v) >= _DIRECTION_DEADBAND_RAD_S
                lift = z == 1 and in_band and turning and (lift_below or band_rad > timeout)
                # (nor while the wheel brakes, its speed well below its recent mean: the speed
                # loop's current braking the rotor, in the air as on the ground, is no load)
                speed = abs(v)
                mean_speed = self._speed_mean[i]
                braking = speed < (1.0 - BRAKE_FRACTION) * mean_speed
                if e:
                    self._speed_mean[i] = mean_speed + self._speed_alpha * (speed - mean_speed)
                neg = self.neg_count[i] + 1.0 if zone < 0.0 and turning and not braking else 0.0
                touch = z == 0 and (zone > 0.0 or neg >= self._neg_samples)
                z_new = 0 if lift else (1 if touch else z)
                if touch and not lift and not pmap.usable(i):
                    # (the descent into the band is measured from the touchdown at most: an
                    # excursion that never reached 2 th is left after a few times its own
                    # length, not after the crossing angle of a curve it never showed; not
                    # where the gait-phase map is usable: there a weak stance's touchdown, at
                    # gain 0.1 with many spokes, is held as before, and the air level, which
                    # follows the published air, stays off its current)
                    high_rad = 0.0
                if warm[i]:
                    z_new = z_warm[i]
                if e:
                    if not warm[i]:
                        # adapt: air level in the air, amplitude in contact
                        if z_new == 0 and in_band:
                            b = b + min(dp / a_b_rad, 1.0) * (c - b)
                            self.b[i] = b
                            followed[i] = True
                        elif z_new == 1 and dp > 0.0:
                            step = _QSTEP * max(amp, th)
                            if abs(y) > amp:
                                amp = amp + step * AMPLITUDE_QUANTILE
                            else:
                                amp = amp + -step * (1.0 - AMPLITUDE_QUANTILE)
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
                    pos_prev[i] = pos[i]
                    cur_prev[i] = c
                x[i] = d * c
                level[i] = d * b
                ev_y[i] = y
                ev_th[i] = th
                # holding contact through the band, entered from above, within the crossing
                # angle (the foot upright): the contact hypothesis predicts ~0 as well
                ev_cross[i] = z_new == 1 and in_band and self.last_zone[i] > 0.0
                filt[k, i] = d * y + b
                free[k, i] = b
                cont[k, i] = b + d * amp
            # 4. the gait-phase map learns and tests the sample (and whether the other wheels
            # carry the load while this one is at its lowest)
            self._load_share(x, en, dphi)
            pmap.step(
                pos, dphi, self.direction, x, sigma, self.amp, level, en, [not w for w in warm]
            )
            # 5. publish: the map where usable, else the warm-up or the machine; the probability
            for i in wheels:
                if not en[i]:
                    prob[k, i] = self.p_pub[i]
                    continue
                zp = z_warm[i] if warm[i] else self.z[i]
                layer = LAYER_WARM_UP if warm[i] else LAYER_MACHINE
                residual: float | None = None if warm[i] else ev_y[i]
                expected: float | None = 0.0 if ev_cross[i] else None
                # off its gait: the residual has stayed in the band for a spoke period turned
                # although the template expects a stance that leaves it (a wheel lifted or
                # hanging free after driving); the template's contact is not published, and
                # once per such period its memory is scaled by QUIET_FORGET, so it relearns
                # (until the residual leaves the band again, however far the relearning
                # template's stances have shrunk)
                off_gait = (
                    not warm[i]
                    and self.quiet_rad[i] >= self.period
                    and (self._quiet_forgotten[i] > 0 or pmap.peak[i] > QUIET_PEAK_BANDS * ev_th[i])
                )
                if off_gait:
                    # (once per period: a wheel found off its gait after several quiet periods
                    # is forgotten once, not once per period it has been quiet)
                    quiet_periods = int(self.quiet_rad[i] / self.period)
                    if quiet_periods > self._quiet_forgotten[i]:
                        self._quiet_forgotten[i] = quiet_periods
                        pmap.forget(i, QUIET_FORGET)
                # the current above STANCE_BANDS bands for STANCE_CONFIRM_S: a stance, whatever the
                # template says (the machine, in contact since the first sample above, publishes)
                stance_shown = not warm[i] and self.above_run[i] >= self._stance_samples
                if pmap.usable(i) and not (
                    (off_gait and pmap.label(i) == 1) or (stance_shown and pmap.label(i) == 0)
                ):
                    zp = pmap.label(i)
                    layer = LAYER_MAP
                    if not warm[i]:
                        # the probability's evidence: the current against the template
                        tmpl, lvl = pmap.expected(i)
                        residual = x[i] - lvl
                        expected = tmpl - lvl if zp == 1 else None
                        # the state machine adopts the map's belief (so it cannot be held in
                        # contact while the map knows the wheel is in the air), and the air
                        # level follows the current wherever the map says air
                        self.z[i] = zp
                        if zp == 0 and not followed[i] and dphi[i] > 0.0:
                            b = self.b[i]
                            self.b[i] = b + min(dphi[i] / a_b_rad, 1.0) * (cur[i] - b)
                elif (
                    zp == 0
                    and not warm[i]
                    and not off_gait
                    and pmap.says_contact(i, k_sigma=K_SIGMA)
                ):
                    # the machine publishes (the map's fit test alarmed within the last spoke
                    # period, or the pace is off the template's) but the known template labels
                    # this angle contact and predicts the current: a stance is expected here,
                    # and the machine's air is more often a stance whose load the other wheels
                    # took than the air (rough ground); not where the current contradicts the
                    # template (a wheel lifted off a gait whose template still holds its
                    # stances); the machine keeps its own state
                    zp = 1
                # a stalled or jammed wheel (not turning, current above the band): contact
                if dphi[i] <= 0.0 and zones[i] > 0.0 and not warm[i]:
                    zp = 1
                self.z_pub[i] = zp
                layers[k, i] = layer
                p_i = contact_probability(
                    zp,
                    prior_error=LAYER_ERROR[LAYER_NAMES[layer]],
                    residual=residual,
                    band=ev_th[i],
                    amplitude=self.amp[i],
                    k_sigma=K_SIGMA,
                    amplitude_quantile=AMPLITUDE_QUANTILE,
                    expected=expected,
                )
                self.p_pub[i] = p_i
                prob[k, i] = p_i
            # (once per spoke period turned, one wheel a tick: a locked air level freed)
            self._unlock(dphi)
            contact[k] = self.z_pub
        self.last_layers = layers
        return StreamOutput(contact, prob, filt, free, cont)

    def _load_share(self, x: list[float], en: list[bool], dphi: list[float]) -> None:
        # one sample: while a wheel's current (averaged over _LOAD_MEAN_S) is in the lower
        # quartile of its gait-phase template, how far above their templates' medians the
        # other wheels are, the largest of them in units of their templates' spread, remembered
        # over LOAD_MEMORY_SPOKES periods turned. Above 0: when this wheel is at its lowest
        # another carries the load (a tripod's other group), so its flat bottom can be the air
        # even below zero (a sensor offset larger than the friction current); below 0: every
        # wheel is at its lowest together, the negative ends of a synchronous gait's stances
        # (the rover's weight is on some foot at every instant). Over whole runs of the
        # benchmark and generalization suites: +0.14 to +1.05 on every tripod and rough-ground
        # wheel, -0.01 to -0.54 on every synchronous one, at every current gain.
        mean = self._load_mean
        alpha = self._load_alpha
        for i, e in enumerate(en):
            if e and dphi[i] > 0.0:
                if self._load_mean_on[i]:
                    mean[i] += alpha * (x[i] - mean[i])
                else:
                    mean[i] = x[i]
                    self._load_mean_on[i] = True
        shape = self._shape
        for i, sh in enumerate(shape):
            if sh is None or not en[i] or dphi[i] <= 0.0 or mean[i] > sh[0]:
                continue
            best = -math.inf
            count = 0
            for j, other in enumerate(shape):
                if j != i and other is not None and en[j] and other[2] > 0.0:
                    best = max(best, (mean[j] - other[1]) / other[2])
                    count += 1
            if count < 2:
                continue
            if self._carried_on[i]:
                w = min(dphi[i] / (LOAD_MEMORY_SPOKES * self.period), 1.0)
                self._carried[i] += w * (best - self._carried[i])
            else:
                self._carried[i] = best
                self._carried_on[i] = True
            self.map.load_elsewhere[i] = self._carried[i] > 0.0

    def _unlock(self, dphi: list[float]) -> None:
        # once per spoke period turned (one wheel a tick): a flat bottom of the gait-phase
        # template longer than LOW_FLAT_FRACTION of the period and more than the band below the
        # air level is the air the level has locked off (a contact bump without a negative end
        # that filled the warm-up period: the air phases look "below the band" = contact, so the
        # level never follows them); a wheel that never leaves the ground has no long flat
        # bottom (its current follows the gravity curve: PhaseMap.low_flat_level rejects a
        # ramp). Whatever the machine published meanwhile: a gate on that (only if less than
        # 10 % of the period was published air) made the unlock hang on the machine's flicker
        # and so on the refresh schedule (bench17 gain 1, wheel 05: 0.944 or 0.768 as another
        # wheel's warm-up ended at one sample or another)
        due = -1
        for i, dp in enumerate(dphi):
            if self.warm[i] or dp <= 0.0:
                continue
            self.unlock_rad[i] += dp
            if self.unlock_rad[i] >= self.period and (
                due < 0 or self.unlock_rad[i] > self.unlock_rad[due]
            ):
                due = i
        if due < 0:
            return
        i = due
        self.unlock_rad[i] = 0.0
        self._shape[i] = self.map.shape(i)  # (for _load_share, once per period turned)
        d = self.direction[i]
        th = BAND_FRACTION * self.amp[i]
        # the flat bottom must be above zero (friction), or above the band below the median
        # of the other wheels' air levels (the same drive and sensor on every wheel, and a
        # sensor offset, -40 mA on SCOUT at 0.1x current scale, can put the air below zero),
        # or agree with the flat bottoms of CONSENSUS_WHEELS wheels
        peers = sorted(
            self.direction[j] * self.b[j]
            for j in range(len(self.warm))
            if j != i and not self.warm[j]
        )
        peer_air = peers[len(peers) // 2] if peers else 0.0
        floor = min(0.0, peer_air - th) if peers else 0.0
        bottom = self.map.low_flat_level(i, floor=-math.inf)  # whatever its sign
        flat = None
        if bottom is not None and (bottom > floor or self._agreed(i, bottom, within=th)):
            flat = bottom
        if flat is None and len(peers) >= 2:
            # no flat bottom (a wheel nearly always in contact, its air phases short): a flat
            # stretch at the other wheels' median air level (the air current is friction and
            # offset, the same drive on every wheel; the load does not enter it)
            flat = self.map.flat_level_near(i, level=peer_air)
        if flat is None:
            return
        if flat < d * self.b[i] - th:
            self.b[i] = d * flat

    def _agreed(self, i: int, bottom: float, *, within: float) -> bool:
        # whether the flat bottoms (whatever their sign) of CONSENSUS_WHEELS wheels, wheel i
        # with its `bottom` among them, and at least half of all, lie within `within` of it:
        # the air current (friction and the sensor's offset) is the same on every wheel, a
        # stance's flat negative end depends on the wheel's share of the load
        agree = 1
        for j in range(len(self.warm)):
            if j == i or self.warm[j]:
                continue
            other = self.map.low_flat_level(j, floor=-math.inf)
            if other is not None and abs(other - bottom) <= within:
                agree += 1
        return agree >= max(CONSENSUS_WHEELS, (len(self.warm) + 1) // 2)

    def flush(self) -> StreamOutput:
        """Nothing is held (delay 0)."""
        m = len(self.motor_ids)
        z = np.zeros((0, m))
        return StreamOutput(z.astype(np.uint8), z, z, z, z)

    def rewind(self) -> None:
        """Start the recording again with what has been learnt (the air levels, amplitudes,
        noise, gait-phase maps and the ripple fit): the next row is taken as the recording's
        first, so no angle is turned between the last row and it (:func:`decide_offline`)."""
        self.started = [False] * len(self.motor_ids)
        self._ripple.rewind()


def decide_again(core: OursCore, block: StreamInput) -> StreamOutput:
    """The streaming core over the whole recording, then the recording again with what the
    whole of it taught the core (the first step of :func:`decide_offline`).

    Online, a wheel's gait-phase map is published only where it is known and its fit test has
    held (:mod:`rimless.detect.phasemap`); elsewhere the warm-up (before the air level is known,
    a prior of contact) or the state machine publishes. Offline the future is known: the core,
    having run to the end, is rewound (:meth:`OursCore.rewind`) and fed the recording again, and
    where the online decision was not the map's but the rewound core's map (learnt over the
    whole recording, and tested against the current as online) is usable, its decision and
    probability replace it. Rows the map published online, wheels whose warm-up never ended and
    the plot traces are the online ones; :attr:`OursCore.last_layers` is left with each row's
    layer (``LAYER_MAP`` where the rewound map's decision was taken). Benchmark suite, driving
    cases, gain 1 / 0.1 (the online form 0.899 / 0.847): 0.903 / 0.852, false touchdowns 0.064
    / 0.088 -> 0.064 / 0.085, no run worse by more than 0.001 (development script,
    2026-12-14).
    """
    out = core.process(block)
    first = core.last_layers
    ended = np.array([not w for w in core.warm], dtype=bool)
    if not ended.any():
        return out
    core.rewind()
    again = core.process(block)
    take = (
        (first != LAYER_MAP)
        & (first != LAYER_HELD)
        & (core.last_layers == LAYER_MAP)
        & ended[None, :]
    )
    core.last_layers = np.where(take, np.uint8(LAYER_MAP), first)
    return StreamOutput(
        np.where(take, again.contact, out.contact),
        np.where(take, again.probability, out.probability),
        out.filtered_current_a,
        out.free_current_a,
        out.contact_current_a,
    )


def decide_offline(core: OursCore, block: StreamInput) -> StreamOutput:
    """The offline form of ``ours``: :func:`decide_again`, then each wheel's stance edges
    refined by the current around them (:func:`rimless.detect.edges.refine_edges`: within
    ``EDGE_WINDOW_S`` of an edge, where the current's noise allows).

    A moved sample's probability is mirrored to the side of its new decision (``p`` or
    ``1 - p``, whichever agrees with it), and its layer in :attr:`OursCore.last_layers` is
    ``LAYER_EDGES``. The plot traces are :func:`decide_again`'s.
    """
    out = decide_again(core, block)
    contact = out.contact.copy()
    probability = out.probability.copy()
    for i in range(contact.shape[1]):
        refined = refine_edges(
            block.current_a[:, i],
            block.velocity_rad_s[:, i],
            contact[:, i],
            block.enabled[:, i],
            sample_rate_hz=1.0 / core.dt,
            deadband_rad_s=_DIRECTION_DEADBAND_RAD_S,
        )
        p = probability[:, i]
        moved = refined != contact[:, i]
        core.last_layers[moved, i] = LAYER_EDGES
        probability[:, i] = np.where(
            moved, np.where(refined == 1, np.maximum(p, 1.0 - p), np.minimum(p, 1.0 - p)), p
        )
        contact[:, i] = refined
    return StreamOutput(
        contact,
        probability,
        out.filtered_current_a,
        out.free_current_a,
        out.contact_current_a,
    )
