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

The state machine (:mod:`rimless.detect.machine`, the measurement layer): per wheel, zones of
``y`` against a scale-free band ``th = max(K_SIGMA sigma_y, BAND_FRACTION A)`` (``sigma`` the
noise, the running median of ``|dI|`` times 1.4826/sqrt 2; ``A`` the contact amplitude, a
running ``AMPLITUDE_QUANTILE`` quantile of ``|y|`` in contact); a touchdown when ``y`` leaves
the band upwards (or stays below it while the wheel turns and does not brake), a liftoff when
it comes back into the band from a stance's negative end, or stays in the band, entered from
above, for longer than the crossing angle of a foot upright; the air level ``b`` starts as
the warm-up ends it and follows the current in the air, one level per direction of rotation.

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
from rimless.detect.machine import (
    CROSSING_MARGIN,
    DIRECTION_DEADBAND_RAD_S,
    ResidualMachine,
)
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
from rimless.detect.stream import StreamInput, StreamOutput
from rimless.detect.warmup import WarmUp
from rimless.params import Params
from rimless.signal.median import MAD_TO_SIGMA, track_median
from rimless.signal.ripple import RippleCanceller

__all__ = [
    "AMPLITUDE_QUANTILE",
    "BAND_FRACTION",
    "CONSENSUS_WHEELS",
    "K_SIGMA",
    "LOAD_MEMORY_SPOKES",
    "QUIET_FORGET",
    "QUIET_PEAK_BANDS",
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
CONSENSUS_WHEELS = 3
"""A flat bottom below zero is the air if this many wheels (and at least half of them) have
their flat bottoms at that level (:meth:`OursCore._agreed`): with a sensor offset
larger than the air current (-40 mA at SCOUT's 0.1x current scale) and every wheel's air level
locked at power-up, the other wheels' air levels cannot vouch for it. Five-spoke tripods at
current gain 0.3 on fresh simulator runs: 0.786 / 0.708 -> 0.863 / 0.847."""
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
_TURN_RAD = 2.0 * math.pi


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
        # per-wheel state as Python lists: the per-sample loop is scalar (for a handful of
        # motors several times faster than numpy calls on arrays of that size)
        self.started = [False] * m
        # the measurement layer: the state machine on the residual, with the air level and the
        # contact amplitude (rimless.detect.machine)
        self.machine = ResidualMachine(
            m,
            spoke_count=n,
            delta_s=self.dt,
            k_sigma=K_SIGMA,
            band_fraction=BAND_FRACTION,
            amplitude_quantile=AMPLITUDE_QUANTILE,
        )
        # each wheel's start, until its air level is known (rimless.detect.warmup)
        self.warmup = WarmUp(
            m,
            spoke_count=n,
            delta_s=self.dt,
            negative_samples=self.machine.negative_samples,
            k_sigma=K_SIGMA,
            band_fraction=BAND_FRACTION,
            amplitude_quantile=AMPLITUDE_QUANTILE,
        )
        self.q_d = [0.0] * m  # median |dI|
        self.q_count = [0.0] * m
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
        self._load_mean = [0.0] * m
        self._load_mean_on = [False] * m
        self._shape: list[tuple[float, float, float] | None] = [None] * m
        self._carried = [0.0] * m
        self._carried_on = [False] * m

    @property
    def warm(self) -> list[bool]:
        """Per wheel: still warming up (:attr:`rimless.detect.warmup.WarmUp.warm`)."""
        return self.warmup.warm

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
        sig_of_q = MAD_TO_SIGMA / math.sqrt(2.0)
        wheels = range(m)
        started, q_d, q_count = self.started, self.q_d, self.q_count
        pos_prev, cur_prev = self.pos_prev, self.cur_prev
        pmap = self.map
        machine = self.machine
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
                if e:
                    pos_prev[i] = pos[i]
                    cur_prev[i] = c
            # 2. the warm-up (rimless.detect.warmup), while a wheel's air level is not known
            warmup = self.warmup
            if warmup.active:
                for i in warmup.step(
                    cur,
                    en,
                    sigma,
                    dphi,
                    direction=machine.direction,
                    started=started,
                    air_level=machine.b,
                    amplitude=machine.amp,
                ):
                    machine.z[i] = 0  # (ended at a flat stretch: the air)
            warm = warmup.warm
            z_warm = warmup.z
            # 3. the state machine on the residual sgn(w) (I - b) (rimless.detect.machine)
            machine.step(cur, vel, en, sigma, dphi, warm=warm, z_warm=z_warm, phase_map=pmap)
            filt[k] = machine.filtered
            free[k] = machine.free
            cont[k] = machine.contact_current
            # 4. the gait-phase map learns and tests the sample (and whether the other wheels
            # carry the load while this one is at its lowest)
            self._load_share(machine.x, en, dphi)
            pmap.step(
                pos,
                dphi,
                machine.direction,
                machine.x,
                sigma,
                machine.amp,
                machine.level,
                en,
                [not w for w in warm],
            )
            # 5. publish: the map where usable, else the warm-up or the machine; the probability
            self._publish(en, cur, dphi, warm, z_warm, prob[k], layers[k])
            # (once per spoke period turned, one wheel a tick: a locked air level freed)
            self._unlock(dphi)
            contact[k] = self.z_pub
        self.last_layers = layers
        return StreamOutput(contact, prob, filt, free, cont)

    def _publish(
        self,
        en: list[bool],
        cur: list[float],
        dphi: list[float],
        warm: list[bool],
        z_warm: list[int],
        prob_row: np.ndarray,
        layers_row: np.ndarray,
    ) -> None:
        # step 5 of one sample (process): each wheel's published decision into self.z_pub, its
        # probability into prob_row and self.p_pub, the layer that published it into
        # layers_row (a disabled drive: its last probability, the row's LAYER_HELD)
        machine = self.machine
        pmap = self.map
        for i in range(len(en)):
            if not en[i]:
                prob_row[i] = self.p_pub[i]
                continue
            zp = z_warm[i] if warm[i] else machine.z[i]
            layer = LAYER_WARM_UP if warm[i] else LAYER_MACHINE
            residual: float | None = None if warm[i] else machine.y[i]
            expected: float | None = 0.0 if machine.cross[i] else None
            # off its gait: the residual has stayed in the band for a spoke period turned
            # although the template expects a stance that leaves it (a wheel lifted or
            # hanging free after driving); the template's contact is not published, and
            # once per such period its memory is scaled by QUIET_FORGET, so it relearns
            # (until the residual leaves the band again, however far the relearning
            # template's stances have shrunk)
            off_gait = (
                not warm[i]
                and machine.quiet_rad[i] >= self.period
                and (
                    machine.quiet_forgotten[i] > 0
                    or pmap.peak[i] > QUIET_PEAK_BANDS * machine.th[i]
                )
            )
            if off_gait:
                # (once per period: a wheel found off its gait after several quiet periods
                # is forgotten once, not once per period it has been quiet)
                quiet_periods = int(machine.quiet_rad[i] / self.period)
                if quiet_periods > machine.quiet_forgotten[i]:
                    machine.quiet_forgotten[i] = quiet_periods
                    pmap.forget(i, QUIET_FORGET)
            # the current above STANCE_BANDS bands for STANCE_CONFIRM_S: a stance, whatever the
            # template says (the machine, in contact since the first sample above, publishes)
            stance_shown = not warm[i] and machine.stance_shown(i)
            if pmap.usable(i) and not (
                (off_gait and pmap.label(i) == 1) or (stance_shown and pmap.label(i) == 0)
            ):
                zp = pmap.label(i)
                layer = LAYER_MAP
                if not warm[i]:
                    # the probability's evidence: the current against the template
                    tmpl, lvl = pmap.expected(i)
                    residual = machine.x[i] - lvl
                    expected = tmpl - lvl if zp == 1 else None
                    # the state machine adopts the map's belief (so it cannot be held in
                    # contact while the map knows the wheel is in the air), and the air
                    # level follows the current wherever the map says air
                    machine.z[i] = zp
                    if zp == 0 and not machine.followed[i] and dphi[i] > 0.0:
                        machine.follow_air(i, dphi[i], cur[i])
            elif zp == 0 and not warm[i] and not off_gait and pmap.says_contact(i, k_sigma=K_SIGMA):
                # the machine publishes (the map's fit test alarmed within the last spoke
                # period, or the pace is off the template's) but the known template labels
                # this angle contact and predicts the current: a stance is expected here,
                # and the machine's air is more often a stance whose load the other wheels
                # took than the air (rough ground); not where the current contradicts the
                # template (a wheel lifted off a gait whose template still holds its
                # stances); the machine keeps its own state
                zp = 1
            # a stalled or jammed wheel (not turning, current above the band): contact
            if dphi[i] <= 0.0 and machine.zone[i] > 0.0 and not warm[i]:
                zp = 1
            self.z_pub[i] = zp
            layers_row[i] = layer
            p_i = contact_probability(
                zp,
                prior_error=LAYER_ERROR[LAYER_NAMES[layer]],
                residual=residual,
                band=machine.th[i],
                amplitude=machine.amp[i],
                k_sigma=K_SIGMA,
                amplitude_quantile=AMPLITUDE_QUANTILE,
                expected=expected,
            )
            self.p_pub[i] = p_i
            prob_row[i] = p_i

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
        d = self.machine.direction[i]
        th = BAND_FRACTION * self.machine.amp[i]
        # the flat bottom must be above zero (friction), or above the band below the median
        # of the other wheels' air levels (the same drive and sensor on every wheel, and a
        # sensor offset, -40 mA on SCOUT at 0.1x current scale, can put the air below zero),
        # or agree with the flat bottoms of CONSENSUS_WHEELS wheels
        peers = sorted(
            self.machine.direction[j] * self.machine.b[j]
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
        if flat < d * self.machine.b[i] - th:
            self.machine.b[i] = d * flat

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
            deadband_rad_s=DIRECTION_DEADBAND_RAD_S,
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
