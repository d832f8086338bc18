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
  the sensor's offset);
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
  band (from ``2 th`` to ``th``): a current that falls faster than the gravity curve and stays is
  the load taken over by the other wheels, not the foot passing upright;
- thresholds scale-free: ``th = max(K_SIGMA sigma_y, BAND_FRACTION A)`` with ``sigma`` the noise
  (median of ``|dI|`` times 1.4826/sqrt 2, a robust standard deviation, tracked online by a
  multiplicative quantile tracker started at the first nonzero ``|dI|``) and
  ``A`` the contact amplitude (a running ``AMPLITUDE_QUANTILE`` quantile of ``|y|`` in
  contact); ``y`` is the mean of the last ``L`` samples, ``L`` the smallest, from 1 up to
  the samples spanning ``MAX_MEAN_S`` (4 at 100 Hz), that brings ``K_SIGMA sigma / sqrt(L)``
  within ``BAND_FRACTION A`` (only noisy recordings pay latency);
- the air level ``b`` starts as the median current over the first spoke period turned (a
  symmetric contact curve and an air phase both have their median at ``b``) and then follows
  the current in the air, with a memory of ``BASELINE_SPOKES`` spoke periods turned.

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

Start-up: until the wheel has turned one spoke period with the drive enabled, ``b`` is not
known; the published decision starts at contact (a rover at power-up stands on its wheels) and
follows provisional evidence: the mean of the currents over the last ``NEGATIVE_S`` out of a band
around the median current so far is contact; inside it for longer than the angle the contact
curve needs to cross it, back into it from below after a stretch below at least that long (a
liftoff from the stance's negative end; an inertia dip at low speed turns too little), or with
no structure at all after half a spoke period turned (a free-spinning wheel: most single samples
within the band, or the means of ``_FLAT_MEAN`` samples within ``K_SIGMA`` of their own noise
around the median; a contact curve turns its gravity term through the window), air. At the end
of the warm-up ``b`` is the median over the provisional air (if a quarter of the period or
more), else over the period. The warm-up ends early, in the air, at a flat stretch: the
longest of the last ``FLAT_AIR_ANGLES`` of the period turned (a quarter down to a sixteenth,
in steps of a sixty-fourth: the stretch grows with the air phase) whose quadratic fit varies
(plus ``K_SIGMA`` standard errors) by less than ``FLAT_AIR_STRUCTURE`` of the structure seen so
far (a contact curve turns its gravity term by ~0.3 of its amplitude over that angle; the
structure is the larger of the wheel's own and the median of the other wheels', the same drive
on every wheel), at a level not above the warm-up's median by more than the band and not
significantly below zero, unless the current before it held a stance's negative end lower
than it by more than the band (:meth:`OursCore._after_a_liftoff`: the upward step of a liftoff;
a sensor offset below the friction current puts the air below zero, -40 mA at SCOUT's 0.1x
current scale, where a flat stretch that is the lowest current seen is still a stance's
negative end), and not while every other wheel is low too (``WARM_LOAD_SPREADS``: a synchronous
gait's common stance end, whatever the offset); ``b`` is its mean and the amplitude at least
that structure (a stance that is a
positive bump only, then the air: the running median lies between the two and the band around
it tells neither). A wheel that does not turn keeps its state (the map is neither tested nor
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
from scipy.ndimage import median_filter

from rimless.detect.calibration import WheelCalibration
from rimless.detect.edges import refine_edges
from rimless.detect.phasemap import PhaseMap
from rimless.detect.probability import LAYER_ERROR, contact_probability
from rimless.detect.stream import StreamInput, StreamOutput
from rimless.params import Params
from rimless.signal.median import MAD_TO_SIGMA, track_median
from rimless.signal.ripple import RippleCanceller

__all__ = [
    "AMPLITUDE_QUANTILE",
    "BAND_FRACTION",
    "BASELINE_SPOKES",
    "CONSENSUS_WHEELS",
    "CROSSING_MARGIN",
    "DEEP_FACTOR",
    "FLAT_AIR_ANGLES",
    "FLAT_AIR_STRUCTURE",
    "FLAT_MEDIAN_SAMPLES",
    "K_SIGMA",
    "LAYER_EDGES",
    "LAYER_HELD",
    "LAYER_MACHINE",
    "LAYER_MAP",
    "LAYER_NAMES",
    "LAYER_WARM_UP",
    "LIFTOFF_CONFIRM_S",
    "LOAD_MEMORY_SPOKES",
    "MAX_MEAN_S",
    "NEGATIVE_S",
    "PRIOR_AIR_MARGIN",
    "QUIET_FORGET",
    "QUIET_PEAK_BANDS",
    "STANCE_BANDS",
    "STANCE_CONFIRM_S",
    "WARM_LOAD_SPREADS",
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
FLAT_AIR_ANGLES = tuple(k / 64 for k in range(16, 3, -1))
"""Warm-up: a flat stretch of one of these fractions of the spoke period turned (the last
samples) is the air, the longest first: from a quarter down to a sixteenth (the shorter ones
catch the air phases of slow wheels; the sixteenth: the generalization suite's tripods at 0.25
and 0.5 rad/s 0.922 / 0.951 -> 0.933 / 0.953) in steps of a quarter of the shortest, so that
the stretch tested grows with the air phase instead of waiting for the next length to fit in
it: with only 1/4, 1/8 and 1/16 a stretch of the last quarter held the stance before the air
until a quarter period into it, the eighth being too noisy at current gain 0.1. Benchmark
driving cases (online, ``benchmarks/devloop.py``, both with the liftoff rule of
:meth:`OursCore._after_a_liftoff`), gain 1 / 0.1: accuracy 0.9166 / 0.8805 -> 0.9187 /
0.8817, false touchdowns per true one 0.040 / 0.043 -> 0.039 / 0.043; generalization 0.9265 ->
0.9276; probe 0.8680 -> 0.8697 (steps of an eighth of a quarter: 0.9181 / 0.8812, 0.9271,
0.8695; the ladder up to half a period instead of a quarter: 0.9167 / 0.8812)."""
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
FLAT_MEDIAN_SAMPLES = 3
"""The warm-up's flat-air test fits its stretch after a running median over this many samples
(``scipy.ndimage.median_filter``, the stretch is past samples, so no delay): an isolated spike
of the current sensor inside an air stretch would otherwise make the fit's residual and curve
fail the test, and the warm-up went on publishing contact in the air. A contact curve is
smooth over three samples and keeps its structure. With current spikes of 0.5 A on 0.2 % of
the samples, benchmark driving cases online at gain 1: accuracy 0.911 -> 0.916 (unperturbed
0.9158 -> 0.9164; gain 0.1 0.8655 -> 0.8652; with AR(1) noise at gain 1 0.903 -> 0.908;
generalization 0.9245 -> 0.9248; development scripts on the cached suites)."""
FLAT_AIR_STRUCTURE = 0.15
"""Flat: its fitted variation plus K_SIGMA standard errors below this fraction of the
structure seen, per quarter period of stretch (a contact curve turns by ~0.3 of its amplitude
over a quarter period)."""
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
WARM_LOAD_SPREADS = 0.25
"""Warm-up: a flat stretch is not the air while every other wheel's current is below its warm-up
median by more than this many of its spreads (its AMPLITUDE_QUANTILE deviation from the
median; :meth:`OursCore._all_low`): the rover's weight is on some foot at every instant, so a
stretch that all wheels spend low together is a synchronous gait's common stance end, whatever
its level. The zero rule beside it (a level not significantly below zero) hinges on the
sensor's offset: under a common offset of +0.3 A x gain the flat negative ends of bench18 at
gain 1 (synchronous, always in contact; wheels 05 and 06, the other wheels 0.29 to 0.62 spreads
below their medians) were above zero, taken as the air, and its accuracy fell 0.999 -> 0.957;
with this test 0.999. At 0.5 they passed. The converse (another wheel well above its median:
the air even below zero) is no test: under -0.3 A x gain the air stretches the zero rule
rejected showed 0.07 to 0.84 spreads, stances' flat negative ends 0.72 to 1.2
(``docs/detection-log.md``, 2026-12-24, 20-22 UTC)."""
LAYER_MACHINE, LAYER_MAP, LAYER_WARM_UP, LAYER_HELD, LAYER_EDGES = 0, 1, 2, 3, 4
"""What published each decision (:attr:`OursCore.last_layers`): the state machine, the gait-phase
map, the warm-up, or nothing (a disabled drive: the last decision held); offline also the edge
refinement (:func:`decide_offline`: a decision it moved)."""
LAYER_NAMES = ("machine", "map", "warm-up", "held", "edges")
"""The names of the ``LAYER_*`` codes, indexed by code (the first three are also the keys of
their error rates in :data:`rimless.detect.probability.LAYER_ERROR`)."""
LOAD_MEMORY_SPOKES = 2.0
"""Memory, spoke periods turned, of whether the other wheels carry the load while a wheel's
current is at its lowest (:meth:`OursCore._load_share`)."""
_LOAD_MEAN_S = 0.08  # the currents compared across wheels are averaged over this long, s (so
# that the largest of the other wheels' is not the largest of their noise)
_DIRECTION_DEADBAND_RAD_S = 0.05
_TURN_RAD = 2.0 * math.pi
_QSTEP = 0.02  # relative step of the amplitude's quantile tracker (converged: +-2 % per sample)
_FLAT_MEAN = 8  # warm-up flatness test: samples averaged
_FLAT_MIN = 8  # warm-up flat-air test: fewest samples in the stretch and before it
_FLAT_EVERY = 4  # the flat-air test runs on every _FLAT_EVERY-th moving warm-up sample
# the warm-up's windows are durations, so that they cover the same stretch of motion at any
# sample rate (as sample counts, 256 rows were 0.5 s at 500 Hz, a quarter of a spoke period at
# 1 rad/s: the provisional median followed a synchronous gait's contact curve and its flat
# bottom was taken as the air; simulator, rover-sync at 1 rad/s and current gain 0.1, seeds
# 1-6: the least contact fraction published per run 0.73-0.98 -> 0.88-0.99; at 100 Hz they
# are the sample counts they were)
_WARM_MAX_S = 40.96  # warm-up buffers: at most this long, s (4096 samples at 100 Hz)
_FLAT_HISTORY_S = 5.12  # warm-up flat-air test: its structure is that of this long, s
_PROVISIONAL_S = 2.56  # warm-up evidence: median over at most this long, s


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
        self.warm = [True] * m
        self.turned = [0.0] * m
        self._warm_buf: list[np.ndarray] = []
        self._warm_z: list[np.ndarray] = []
        self._warm_rows = np.zeros(m, dtype=np.int64)
        # the warm-up's windows in samples at this rate
        self._warm_max = max(round(_WARM_MAX_S / self.dt), 4 * _FLAT_MIN)
        self._flat_history = max(round(_FLAT_HISTORY_S / self.dt), 2 * _FLAT_MIN)
        self._max_mean = self._run_samples(MAX_MEAN_S)
        self._neg_samples = self._run_samples(NEGATIVE_S)
        self._provisional_rows = max(round(_PROVISIONAL_S / self.dt), self._neg_samples)
        self.b = [0.0] * m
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
        self.z_warm = [1] * m
        self.warm_in = [0.0] * m
        self.warm_last = [0.0] * m  # sign of the last provisional excursion out of the band
        self.warm_dir = [1.0] * m  # the direction it was seen in
        self.warm_below = [0.0] * m  # angle turned in that excursion if below
        self._any_warm = True
        self.unlock_rad = [0.0] * m  # angle turned since the air level was last checked
        # warm-up: angle turned and direction-normalised current of each moving sample
        self._mv_angle = np.zeros((m, self._warm_max))
        self._mv_value = np.zeros((m, self._warm_max))
        self._mv_count = [0] * m
        self._structure = [0.0] * m
        # the motor's ripple at its rotation frequency, removed before anything else
        self._ripple = RippleCanceller(m, gear_ratio=params.drive.gear_ratio)
        # what published each row of the last output, shape (rows, motors), LAYER_*: of the
        # last process() call, or after decide_again / decide_offline of their whole recording
        self.last_layers = np.zeros((0, m), dtype=np.uint8)
        # whether the other wheels carry the load while a wheel is at its lowest (_load_share)
        self._load_alpha = min(self.dt / _LOAD_MEAN_S, 1.0)
        self._load_mean = [0.0] * m
        self._load_mean_on = [False] * m
        self._shape: list[tuple[float, float, float] | None] = [None] * m
        self._carried = [0.0] * m
        self._carried_on = [False] * m

    def _run_samples(self, duration_s: float) -> int:
        # samples in a row that span `duration_s` after the first of them, at least two
        return max(1 + round(duration_s / self.dt), 2)

    def _end_warmup(self, done: np.ndarray) -> None:
        rows = np.asarray(self._warm_buf)
        states = np.asarray(self._warm_z)
        for i in np.flatnonzero(done).tolist():
            n_i = max(int(self._warm_rows[i]), 1)
            col = rows[-n_i:, i]
            air = col[states[-n_i:, i] == 0]
            # the median over the provisional air if there is enough of it, else over the period
            # (a symmetric contact curve and an air phase both have their median at b)
            self.b[i] = float(np.median(air if 4 * air.size >= col.size else col))
            self.amp[i] = float(np.quantile(np.abs(col - self.b[i]), AMPLITUDE_QUANTILE))

    def _flat_air(self, i: int, sigma: float) -> bool:
        # warm-up, wheel i: is the last stretch of FLAT_AIR_ANGLES of the spoke period turned
        # the air? In contact the gravity term turns with the angle (over a quarter period by
        # at least ~0.3 of its amplitude, n = 3 and 5, over an eighth by about half that); in
        # the air the current is flat. So: a quadratic fit over the stretch whose variation,
        # plus K_SIGMA standard errors, is below FLAT_AIR_STRUCTURE (per quarter period) of
        # the structure seen (the AMPLITUDE_QUANTILE deviation from the median), at a level not
        # significantly below zero direction-normalised current (the drive supplies the
        # friction torque in the air) unless it is where a liftoff went (_after_a_liftoff), not
        # above the warm-up's median by more than the band (a flat high current is a load), and
        # not while every other wheel is low too (_all_low); the longest stretch first, the
        # shorter for slow wheels whose air phase turns less than it
        count = self._mv_count[i]
        ang = self._mv_angle[i, :count]
        vals = self._mv_value[i, :count]
        # the structure seen: over the last _FLAT_HISTORY_S of moving samples (the median and the
        # quantile by partition: np.quantile costs several times more)
        hist = vals[max(count - self._flat_history, 0) :]
        if hist.size < 2 * _FLAT_MIN:
            return False
        mid = hist.size // 2
        med = float(np.partition(hist, mid)[mid])
        dev = np.abs(hist - med)
        q = min(int(AMPLITUDE_QUANTILE * dev.size), dev.size - 1)
        structure = float(np.partition(dev, q)[q])
        self._structure[i] = structure
        # the other wheels' structure (their contact amplitude once warm) as well: the same
        # drive on every wheel, so a wheel whose current has stayed flat from power-up (in the
        # air before it showed any contact) is flat against the others' contact curves
        peers = [
            self._structure[j] if self.warm[j] else self.amp[j]
            for j in range(len(self.warm))
            if j != i and self.started[j]
        ]
        if peers:
            structure = max(structure, sorted(peers)[len(peers) // 2])
        band = BAND_FRACTION * structure
        starts = [
            int(np.searchsorted(ang, ang[-1] - fraction * self.period, side="left"))
            for fraction in FLAT_AIR_ANGLES
        ]
        shortest = count - starts[-1]  # samples in the shortest stretch
        for fraction, start in zip(FLAT_AIR_ANGLES, starts, strict=True):
            if start < _FLAT_MIN:  # (too little before it: no fit)
                continue
            fit = self._flat_fit(ang[start:], vals[start:], sigma, structure, fraction)
            if fit is None:
                continue
            level, se = fit
            if level > med + band:
                continue
            if level <= -2.0 * K_SIGMA * se and not self._after_a_liftoff(
                vals[count - hist.size : start], shortest, level - K_SIGMA * se, sigma, band
            ):
                continue
            # nor while every other wheel is low too (_all_low: a synchronous gait's common
            # stance end, above zero too where the sensor's offset is)
            if self._all_low(i, count - start):
                continue
            self.b[i] = self.direction[i] * level
            air = float(np.quantile(np.abs(hist - level), AMPLITUDE_QUANTILE))
            self.amp[i] = max(air, structure)
            return True
        return False

    def _all_low(self, i: int, rows: int) -> bool:
        # warm-up, wheel i, its last `rows` samples: is every other wheel's direction-normalised
        # current meanwhile below its median (over the last _FLAT_HISTORY_S of rows) by more
        # than WARM_LOAD_SPREADS of its spread (its AMPLITUDE_QUANTILE deviation from that
        # median)? The rover's weight is on some foot at every instant, so a stretch that every
        # wheel spends low is the negative end of a synchronous gait's stances, not the air,
        # whatever the current's offset (as _load_share does with the templates). False
        # without two other wheels that have turned, or if the stretch is more than half the
        # history
        x = np.asarray(self._warm_buf[-self._flat_history :]) * np.asarray(self.direction)
        if rows < _FLAT_MIN or rows > x.shape[0] // 2:
            return False
        med = np.median(x, axis=0)
        spread = np.quantile(np.abs(x - med), AMPLITUDE_QUANTILE, axis=0)
        recent = x[-rows:].mean(axis=0)
        others = [
            float((recent[j] - med[j]) / spread[j])
            for j in range(x.shape[1])
            if j != i and self.started[j] and self.turned[j] > 0.0 and spread[j] > 0.0
        ]
        return len(others) >= 2 and max(others) < -WARM_LOAD_SPREADS

    @staticmethod
    def _after_a_liftoff(
        before: np.ndarray, ell: int, floor: float, sigma: float, band: float
    ) -> bool:
        # warm-up: is a flat stretch significantly below zero, at least at `floor`, where a
        # liftoff from a stance's negative end went? Since the current `before` it was last
        # above `floor` by more than the band (a contact curve's positive part, the start-up's
        # transient), a mean of `ell` samples (the shortest flat stretch's) was below `floor` by
        # more than the band and K_SIGMA of its noise: the upward step out of a stance into the
        # air, whatever the air's sign (a sensor offset below the friction current)
        ell = max(ell, _FLAT_MIN)
        before = median_filter(before, size=FLAT_MEDIAN_SAMPLES, mode="nearest")
        high = np.flatnonzero(before > floor + band)
        if high.size:
            before = before[high[-1] + 1 :]
        if before.size < ell:
            return False
        csum = np.concatenate(([0.0], np.cumsum(before)))
        low = float(((csum[ell:] - csum[:-ell]) / ell).min())
        return low + K_SIGMA * sigma / math.sqrt(ell) + band < floor

    @staticmethod
    def _flat_fit(
        ang: np.ndarray, win: np.ndarray, sigma: float, structure: float, fraction: float
    ) -> tuple[float, float] | None:
        # the mean of a flat stretch and its standard error, None if it is not flat or too short
        nwin = win.size
        if nwin < _FLAT_MIN:
            return None
        allowed = FLAT_AIR_STRUCTURE * (4.0 * fraction) * structure
        # (the cheap test first: no fit can pass if its noise alone fills the allowance)
        if K_SIGMA * sigma * math.sqrt(3.0 / nwin) >= allowed:
            return None
        # (an isolated spike is not the stretch's shape)
        win = median_filter(win, size=FLAT_MEDIAN_SAMPLES, mode="nearest")
        # least squares in u (the angle scaled to [-1, 1]) by the normal equations, solved by
        # Cramer's rule (a handful of dot products: numpy's solvers cost more on 3 x 3)
        lo, hi = float(ang[0]), float(ang[-1])
        half = max(0.5 * (hi - lo), 1e-300)
        u = (ang - 0.5 * (lo + hi)) / half
        u2 = u * u
        s1, s2, s3, s4 = float(u.sum()), float(u2.sum()), float(u2 @ u), float(u2 @ u2)
        t0, t1, t2 = float(win.sum()), float(u @ win), float(u2 @ win)
        s0 = float(nwin)
        det = s0 * (s2 * s4 - s3 * s3) - s1 * (s1 * s4 - s2 * s3) + s2 * (s1 * s3 - s2 * s2)
        if abs(det) <= 1e-12 * s0 * s4 * s4:
            return None
        c0 = (t0 * (s2 * s4 - s3 * s3) - s1 * (t1 * s4 - s3 * t2) + s2 * (t1 * s3 - s2 * t2)) / det
        c1 = (s0 * (t1 * s4 - s3 * t2) - t0 * (s1 * s4 - s2 * s3) + s2 * (s1 * t2 - t1 * s2)) / det
        c2 = (s0 * (s2 * t2 - t1 * s3) - s1 * (s1 * t2 - t1 * s2) + t0 * (s1 * s3 - s2 * s2)) / det
        ss_res = float(win @ win) - (c0 * t0 + c1 * t1 + c2 * t2)
        s_res = math.sqrt(max(ss_res / (nwin - 3), sigma * sigma))
        se = s_res * math.sqrt(3.0 / nwin)  # mean standard error of a quadratic fit
        # the fitted curve's range over the stretch: its ends, and its vertex if inside
        ends = [c0 + c1 * v + c2 * v * v for v in (float(u[0]), float(u[-1]))]
        if c2 != 0.0 and abs(c1 / (2.0 * c2)) < 1.0:
            ends.append(c0 - c1 * c1 / (4.0 * c2))
        level = t0 / s0
        if max(ends) - min(ends) + K_SIGMA * se >= allowed:
            return None
        return level, se

    def _provisional(self, sigma: np.ndarray, dphi: np.ndarray) -> None:
        # warm-up evidence, starting from contact (a rover at power-up stands on its wheels):
        # the mean of the currents over the last NEGATIVE_S out of a band around the median
        # current so far is contact; inside it for longer than the angle the contact curve
        # needs to cross it, back in it from below (a liftoff), or with no structure at all (a
        # free wheel), air
        # (only rows with the drives enabled: a disabled drive's current says nothing about the
        # air level; the window is the shortest enabled history among the warming wheels)
        counts = [int(c) for c, w in zip(self._warm_rows.tolist(), self.warm, strict=True) if w]
        window = min([c for c in counts if c > 0], default=1)
        buf = self._warm_buf
        rows = np.asarray(buf[-min(window, self._provisional_rows) :])
        # the reference and the spread over the whole window, every stride-th row (no more rows
        # than _PROVISIONAL_S holds, the newest included): the warm-up's own period turned, not
        # the last seconds (at a slow wheel those are a fraction of a period and the median
        # follows the contact curve; rover-sync at 0.1 and 0.25 rad/s, current gain 0.1, seeds
        # 11-12: 0.858 / 0.870 and 0.932 / 0.973 -> 0.955 / 0.888 and 0.995 / 0.974)
        n = min(window, len(buf))
        stride = -(-n // self._provisional_rows)
        sparse = np.asarray(buf[len(buf) - n + (n - 1) % stride :: stride])
        ref = np.median(sparse, axis=0)
        d = np.asarray(self.direction)
        spread = np.quantile(np.abs(sparse - ref), AMPLITUDE_QUANTILE, axis=0)
        k = min(self._neg_samples, rows.shape[0])
        y = d * (rows[-k:].mean(axis=0) - ref)
        th = np.maximum(K_SIGMA * sigma / math.sqrt(k), BAND_FRACTION * spread)
        zone = np.where(y > th, 1.0, np.where(y < -th, -1.0, 0.0))
        out = zone != 0.0
        # (a reversal starts afresh: the sign of an excursion is relative to the direction)
        last = np.where(d == np.asarray(self.warm_dir), np.asarray(self.warm_last), 0.0)
        self.warm_dir = d.tolist()
        slope = np.maximum(spread, 1e-300) / self._sin_pin
        timeout = 2.0 * th / slope
        # back into the band from below after a stance's negative end (below for at least the
        # angle the contact curve needs to cross the band: not an inertia dip at low speed)
        below = np.where(zone < 0.0, np.asarray(self.warm_below) + dphi, 0.0)
        below = np.where(out, below, np.asarray(self.warm_below))
        lift = ~out & (last < 0.0) & (y > -0.5 * th) & (below >= timeout)
        self.warm_below = np.where(lift, 0.0, below).tolist()
        self.warm_last = np.where(out, zone, np.where(lift, 0.0, last)).tolist()
        warm_in = np.where(out, 0.0, np.asarray(self.warm_in) + dphi)
        self.warm_in = warm_in.tolist()
        # no structure at all after half a period (at current gain 0.1 a contact curve needs
        # that long to show above the noise; a quarter called most stances air): most
        # deviations inside the band, or the
        # mean of _FLAT_MEAN samples within K_SIGMA of its own noise (a contact curve turns
        # its gravity term through the window; a free wheel only shows noise)
        ell = min(_FLAT_MEAN, rows.shape[0])
        csum = np.cumsum(rows, axis=0)
        smooth = (csum[ell - 1 :] - np.vstack([np.zeros((1, rows.shape[1])), csum[:-ell]])) / ell
        smooth_spread = np.quantile(np.abs(smooth - ref), AMPLITUDE_QUANTILE, axis=0)
        flat = ((spread <= th) | (smooth_spread <= K_SIGMA * sigma / math.sqrt(ell))) & (
            np.asarray(self.turned) >= 0.5 * self.period
        )
        z = np.where(
            out, 1, np.where((warm_in > timeout) | flat | lift, 0, np.asarray(self.z_warm))
        )
        self.z_warm = [int(v) for v in z.tolist()]

    def _warmup(
        self, cur: list[float], en: list[bool], sigma: list[float], dphi: list[float]
    ) -> None:
        m = len(self.motor_ids)
        for i in range(m):
            self.turned[i] += dphi[i]
        self._warm_buf.append(np.array(cur))
        self._warm_z.append(np.array(self.z_warm, dtype=np.uint8))
        if len(self._warm_buf) > self._warm_max:
            self._warm_buf.pop(0)
            self._warm_z.pop(0)
        warm = np.array(self.warm)
        self._warm_rows = np.minimum(self._warm_rows + (warm & np.array(en)), self._warm_max)
        done = warm & (np.array(self.turned) >= self.period)
        if done.any():
            self._end_warmup(done)
            for i in np.flatnonzero(done).tolist():
                self.warm[i] = False
        for i in range(m):
            if not self.warm[i] or not en[i] or dphi[i] <= 0.0:
                continue
            count = self._mv_count[i]
            if count == self._warm_max:  # (a very slow warm-up) keep the newer half
                half = self._warm_max // 2
                self._mv_angle[i, :half] = self._mv_angle[i, half:]
                self._mv_value[i, :half] = self._mv_value[i, half:]
                count = half
            self._mv_angle[i, count] = self.turned[i]
            self._mv_value[i, count] = self.direction[i] * cur[i]
            self._mv_count[i] = count = count + 1
            # (every _FLAT_EVERY moving samples, the wheels staggered)
            if count % _FLAT_EVERY == i % _FLAT_EVERY and self._flat_air(i, sigma[i]):
                self.warm[i] = False
                self.z[i] = 0
                self.z_warm[i] = 0
        if not any(self.warm):
            self._any_warm = False
            self._warm_buf = []
            self._warm_z = []
        else:
            self._provisional(np.array(sigma), np.array(dphi))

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
            if self._any_warm:
                self._warmup(cur, en, sigma, dphi)
            warm = self.warm
            x = [0.0] * m
            level = [0.0] * m
            ev_y = [0.0] * m
            ev_th = [0.0] * m
            ev_cross = [False] * m
            zones = [0.0] * m
            followed = [False] * m
            for i in wheels:
                e = en[i]
                v = vel[i]
                if abs(v) > _DIRECTION_DEADBAND_RAD_S:
                    self.direction[i] = 1.0 if v > 0.0 else -1.0
                d = self.direction[i]
                c = cur[i]
                b = self.b[i]
                amp = self.amp[i]
                sg = sigma[i]
                dp = dphi[i]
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
                neg = self.neg_count[i] + 1.0 if zone < 0.0 and turning else 0.0
                touch = z == 0 and (zone > 0.0 or neg >= self._neg_samples)
                z_new = 0 if lift else (1 if touch else z)
                if warm[i]:
                    z_new = self.z_warm[i]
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
            self._load_share(x, en, dphi)
            pmap.step(
                pos, dphi, self.direction, x, sigma, self.amp, level, en, [not w for w in warm]
            )
            for i in wheels:
                if not en[i]:
                    prob[k, i] = self.p_pub[i]
                    continue
                zp = self.z_warm[i] if warm[i] else self.z[i]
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
