"""The gait-phase prior of ``ours``: a per-wheel template of the residual over the spoke angle.

On a periodic gait every spoke touches down and lifts off at the same encoder angle modulo the
spoke period ``2 pi / n`` whatever the current scale (the encoder is exact and its scale known;
no angle reference is needed because the map lives in encoder coordinates). So the
direction-normalised current ``x = sgn(w) I`` is, up to noise, a function of
``theta = position mod 2 pi / n``. The map holds, per wheel, ``BINS`` bins over ``theta`` and in
each an exponentially forgotten weighted mean and variance of ``x`` over the visits (a
*template*; its noise falls as ``1 / sqrt(visits)``), and it classifies the template
``REFRESH_PER_SPOKE`` times per spoke period with the same physics as the per-sample state
machine (:mod:`rimless.detect.template`: contact bins, the air level, the foot upright, a
stance's negative end within the band). A label is *decisive* where the template could have
told contact from air: contact bins, and air bins whose band is narrow against the template's
own excursion; a template without structure beyond its noise is a wheel in the air. The air
level of the template is its median over its own air bins; if the per-sample air level leaves
too few of them (it follows the decisions and may have locked off the air), the level of the
template's longest flat stretch, if it is longer than a contact curve can stay in a band, or of
its flat bottom or quiet flat stretch, or, where the other wheels carry the load while this one
is at its lowest, the other wheels' median air level, else the template's median.
:meth:`PhaseMap.low_flat_level` is the template's flat bottom
(:func:`rimless.detect.template.low_flat_level`): ``ours`` moves a per-sample air level locked
above the air there. A new classification does not start a stance in the middle of an air
phase (:func:`hold_air_phase`): the air phase in progress keeps its old touchdown angle.

What is classified is the wheel's template pooled with the other wheels'
(:func:`rimless.detect.pooling.pool_templates`): every wheel walks the same gait at its own
encoder angle, load and offset, so the others', aligned and scaled, are further measurements of
the same bins. Only wheels that turn the same way and whose map fits their own current
(reliable) are peers. A noisy template (current gain 0.1) takes its edges from every wheel; a
clean one keeps its own (its precision outweighs the peers', whose shape difference counts as
their noise). The fit test stays with the wheel's own template and its own noise.

Reliability is a sequential test of the template against each new sample (a one-sided CUSUM of
the normalised squared prediction error ``e^2 / s^2``, ``s^2`` the noise variance of the sample
and of the template plus the square of a band half-width; an outlier beyond ``OUTLIER_SIGMAS``
``s`` is tested, and learnt, as that far): while the template predicts the
current, the map is followed (transitions at the learnt angles, no measurement latency); when a
sample run contradicts it (a wheel lifted off the ground, an unexpected obstacle, irregular
terrain, a reversal) the test alarms and the map is not used until it has again predicted the
current for ``RELEARN_SPOKES`` spoke periods turned.

The map is a prior for a steady gait: it is not used while the wheel turns more than
``PACE_FACTOR`` times faster or slower than the template was learnt at (braking to a stop,
speeding up), where the angles of touchdown and liftoff move.

Forgetting is per spoke period turned, not per second: speed does not matter, and a wheel that
does not turn changes nothing (it is neither tested nor learnt). Reversing walks the same bins
in the other order, and ``x`` has another shape: each wheel keeps one template per direction of
rotation; on a reversal the other one is used and its fit is tested anew. Every
constant is relative to the recording's own noise, amplitude or spoke period.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TypeAlias

import numpy as np
import numpy.typing as npt

from rimless.detect.pooling import pool_templates
from rimless.detect.template import (
    MAP_K_SIGMA,
    SMOOTH_NOISE,
    classify_template,
    flat_level_near,
    flat_run_level,
    grow_into_loud_air,
    longest_flat_run,
    low_flat_run_level,
    quiet_flat_run_level,
    run_descends,
    small_median,
    smooth_template,
)

__all__ = [
    "AIR_FRACTION",
    "AIR_LEVEL_BINS",
    "ALARM_LEVEL",
    "BINS",
    "CUSUM_ALLOWANCE",
    "FLAT_FAR_SPAN",
    "FLAT_VISITS",
    "LOW_FLAT_FRACTION",
    "MAP_BAND_FRACTION",
    "MAP_MEMORY_SPOKES",
    "MIN_VISITS",
    "OFFSET_SPOKES",
    "OUTLIER_SIGMAS",
    "PACE_FACTOR",
    "PEER_FLAT_FRACTION",
    "REFRESH_PER_SPOKE",
    "RELEARN_SPOKES",
    "PhaseMap",
    "hold_air_phase",
]

BINS = 96
"""Bins per spoke period (n = 3: 1.25 deg, about one sample at 2 rad/s and 100 Hz)."""
MAP_MEMORY_SPOKES = 16.0
"""The template forgets with a time constant of this many spoke periods turned."""
MIN_VISITS = 0.75
"""A bin is known once it holds this much weight (one full visit weighs 1)."""
CUSUM_ALLOWANCE = 2.0
"""Per-sample allowance of the CUSUM on ``e^2 / s^2`` (its mean is <= 1 while the map fits)."""
ALARM_LEVEL = 40.0
"""The CUSUM alarms above this: a contradiction of 3 noise units (``s``) alarms within 6
samples, a lifted wheel's missing stance (5 or more) within 2. Below that the map's labels are
kept: on irregular ground the current's amplitude varies from stance to stance while the
angles of touchdown and liftoff still hold (an angle-only map fitted in hindsight scores 0.90
on the benchmark suite's rough runs). Was 10: benchmark gain 1 / 0.1 accuracy 0.872 / 0.818 ->
0.874 / 0.819, false touchdowns 0.065 / 0.160 -> 0.071 / 0.146, generalization 0.906 -> 0.910
(false touchdowns 0.074 -> 0.057); 20 was in between."""
MAP_BAND_FRACTION = 0.1
"""Floor of the template's band half-width, a fraction of the contact amplitude (the air level
carries spoke-periodic ripple of a few per cent of it that averaging does not remove)."""
AIR_FRACTION = 0.5
"""An air bin is decisive when its band half-width is at most this fraction of the template's
largest excursion from the air level (a standing spoke there would have left the band)."""
FLAT_VISITS = 1.5
"""A template whose range is within two (median) band half-widths is a wheel in the air, decisive
after this many visits (a standing spoke always adds the gravity curve, +-A around the air)."""
AIR_LEVEL_BINS = 8
"""With at least 1/AIR_LEVEL_BINS of the bins in the air, the template's own median there is its
air level (classified again with it)."""
OFFSET_SPOKES = 0.25
"""Memory (spoke periods turned) of the common offset between current and template that the
fit test tolerates (drift is slow; a lost or new gravity curve changes within the period)."""
FLAT_FAR_SPAN = 0.5
"""A flat stretch far from the per-sample air level is the air if it spans more than this
fraction of the spoke period and does not descend in the order of rotation
(:func:`rimless.detect.template.run_descends`): the negative end of a stance (foot upright to
liftoff) spans at most ``pi / n``, half the period, and a gravity curve is not flat over all of
it (it descends: a synchronous gait at 0.25 rad/s and current gain 0.1, whose wheels never
leave the ground, had a pooled template's 53-bin negative half taken as the air, and a fifth of
a wheel's samples published air)."""
LOW_FLAT_FRACTION = 0.25
"""A flat bottom of the template (:func:`rimless.detect.template.low_flat_level`) is the air if
it spans more than this fraction of the spoke period."""
PEER_FLAT_FRACTION = 0.125
"""A stretch of the template at the other wheels' air level
(:func:`rimless.detect.template.flat_level_near`) is the air if it spans more than this fraction
of the spoke period (half of ``LOW_FLAT_FRACTION``: it need not be the template's bottom, but it
must be at a level known from elsewhere)."""
PACE_FACTOR = 2.0
"""The map is published only while the angle the wheel turns per sample is within this factor of
the one its template was learnt at (the mean over the template's memory, weighted by the angle
turned as the bins are): the gait-phase prior is that of a steady gait, and while the rover
brakes to a stop or speeds up the angles of touchdown and liftoff move (generalization suite,
rough ground with a stop, gen20: a stance's braking load published air at the learnt angle of
liftoff just before the stop, and a standstill keeps the state, 0.716 -> 0.864)."""
OUTLIER_SIGMAS = 5.0
"""A sample further from its bin's template than this many of the fit test's standard
deviations counts as this far, in the fit test and in what the bin learns (winsorised). An
isolated spike of the current sensor (a glitch, interference) then neither alarms the test
alone nor drags the template. A real contradiction still alarms: at most ``5^2 - 2`` = 23 per
sample against ``ALARM_LEVEL`` = 40, so a lifted wheel's missing stance (5 or more) still alarms
within 2 samples. A real change is still learnt, at first this many deviations per visit. With
current spikes of 0.5 A on 0.2 % of the samples, on the benchmark driving cases at gain 0.1:
accuracy 0.859 -> 0.864, false touchdowns 0.098 -> 0.077; unperturbed 0.8654 -> 0.8655 (gain 1
0.9163 -> 0.9158). The fit test alone clipped recovered nothing: the spikes learnt into the
templates moved the classification (development scripts, ``docs/detection-log.md``)."""
RELEARN_SPOKES = 1.0
"""After an alarm the map is used again once it has fitted for this many spoke periods."""
REFRESH_PER_SPOKE = 4
"""The template is re-classified this many times per spoke period turned (one wheel a tick)."""


def hold_air_phase(
    old_labels: Sequence[int],
    old_decisive: Sequence[bool],
    labels: Sequence[int],
    decisive: Sequence[bool],
    *,
    at: int,
    step: int,
    max_bins: int,
) -> tuple[list[int], list[bool]]:
    """New template labels with the air phase in progress kept to its touchdown.

    Where the old labels say air at bin ``at`` (the wheel's angle) and the new ones contact, the
    old labels and decisive flags stay in force from ``at`` onwards, in the order of rotation
    (``step`` = +1 or -1 bins), up to the old labels' touchdown and for at most ``max_bins``
    bins (``PhaseMap`` passes a refresh interval, so the hold ends about when the next
    classification comes); elsewhere, and everywhere when the label at ``at`` does not go from air
    to contact, the new ones. A classification of a template that moves within its noise
    would otherwise start a stance in the middle of an air phase (at current gain 0.1, 55 of
    the 91 false touchdowns of the benchmark suite's driving cases came within a sample of a
    classification that changed the label at the wheel's angle); a touchdown earlier than the
    old labels' is still seen in the current (:mod:`rimless.detect.ours` publishes the state
    machine's stance over the map's air). Bins are circular.
    """
    new_labels = list(labels)
    new_decisive = list(decisive)
    b = len(new_labels)
    if old_labels[at] != 0 or new_labels[at] != 1:
        return new_labels, new_decisive
    k = at
    for _ in range(max_bins):
        if old_labels[k] != 0:
            break
        new_labels[k] = 0
        new_decisive[k] = old_decisive[k]
        k = (k + step) % b
    return new_labels, new_decisive


_Values: TypeAlias = Sequence[float] | npt.NDArray[np.floating]
_Flags: TypeAlias = Sequence[bool] | npt.NDArray[np.bool_]


class PhaseMap:
    """Per-wheel templates over the spoke angle, vectorised over wheels (module docstring)."""

    def __init__(
        self, motors: int, spoke_count: int, *, crossing_margin: float, bins: int = BINS
    ) -> None:
        self.crossing_margin = crossing_margin
        self.m = motors
        self.n = spoke_count
        self.bins = bins
        self.period = 2.0 * math.pi / spoke_count
        self.bin_rad = self.period / bins
        self._decay_per_rad = 1.0 / (MAP_MEMORY_SPOKES * self.period)
        self._sin_pin = math.sin(math.pi / spoke_count)
        # per-wheel and per-bin state as (nested) lists: the per-sample loop is scalar
        self._mu = [[0.0] * bins for _ in range(2 * motors)]
        self._w = [[0.0] * bins for _ in range(2 * motors)]
        self._w2 = [[0.0] * bins for _ in range(2 * motors)]
        self._var = [[0.0] * bins for _ in range(2 * motors)]
        self._stamp = [[0.0] * bins for _ in range(2 * motors)]
        self._th = [[0.0] * bins for _ in range(2 * motors)]
        self._smoothed = [[0.0] * bins for _ in range(2 * motors)]
        self._th_fit = [[0.0] * bins for _ in range(2 * motors)]
        # the longest flat run of each slot's classified template, once asked for (None: not
        # yet; it changes only when the template is classified again)
        self._flat_runs: list[np.ndarray | None] = [None] * (2 * motors)
        # templates per wheel and direction of rotation (slot 2 i forwards, 2 i + 1 backwards)
        self._slot = [2 * i for i in range(motors)]
        self._labels = [[0] * bins for _ in range(motors)]
        self._decisive = [[False] * bins for _ in range(motors)]
        self._level = [0.0] * motors
        self._offset = [0.0] * motors
        self._turned = [0.0] * motors
        self._level_ok = [False] * motors
        self._known = [False] * motors
        self._cusum = [0.0] * motors
        self._fitted = [0.0] * motors
        self._since = [0.0] * motors
        self._order_dir = [1.0] * motors
        self._started = [False] * motors
        self._bin_prev = [0] * motors
        self._sweep = [0.0] * motors  # bins swept per sample, forgotten per spoke period turned
        # the angle per sample the template was learnt at (per slot, its memory) and the last
        self._pace = [0.0] * (2 * motors)
        self._pace_w = [0.0] * (2 * motors)
        self._step_rad = [0.0] * motors
        self._sigma = [0.0] * motors  # the per-sample noise of the last sample learnt
        # whether the other wheels carry the load while wheel i's current is at its lowest
        # (set by the caller, rimless.detect.ours): its flat bottom may then be the air below
        # zero (low_flat_level's floor)
        self.load_elsewhere = [False] * motors
        # each template's largest excursion from its air level, as last classified
        self.peak = [0.0] * motors
        # the last tested sample's squared error against the template (no offset removed), in
        # units of the fit test's variance
        self._error_z2 = [math.inf] * motors

    def bin_of(self, position_rad: np.ndarray) -> np.ndarray:
        """Bin index of each wheel's encoder angle."""
        frac = np.mod(position_rad, self.period) / self.period
        idx: np.ndarray = np.minimum((frac * self.bins).astype(np.int64), self.bins - 1)
        return idx

    @property
    def mean(self) -> np.ndarray:
        """The templates, shape ``(motors, bins)`` (a copy)."""
        return np.array([self._mu[j] for j in self._slot])

    @property
    def weight(self) -> np.ndarray:
        """The bins' weights (one full visit weighs 1) as last updated (a copy)."""
        return np.array([self._w[j] for j in self._slot])

    @property
    def labels(self) -> np.ndarray:
        """The templates' contact labels, shape ``(motors, bins)`` (a copy)."""
        return np.array(self._labels, dtype=np.uint8)

    @property
    def decisive(self) -> np.ndarray:
        """Where the labels are decisive, shape ``(motors, bins)`` (a copy)."""
        return np.array(self._decisive, dtype=bool)

    @property
    def level(self) -> np.ndarray:
        """Each template's air level (direction-normalised current)."""
        return np.array(self._level)

    @property
    def known(self) -> np.ndarray:
        """Wheels whose every bin has been visited enough to be classified."""
        return np.array(self._known, dtype=bool)

    @property
    def reliable(self) -> np.ndarray:
        """Wheels whose map is known and has fitted the current for ``RELEARN_SPOKES``."""
        return np.array([self._reliable(i) for i in range(self.m)], dtype=bool)

    def _reliable(self, i: int) -> bool:
        return self._known[i] and self._fitted[i] >= RELEARN_SPOKES * self.period

    def _classified(self, i: int) -> tuple[np.ndarray, np.ndarray] | None:
        # wheel i's smoothed template and its band half-widths as last classified; None while
        # it is not known
        if not self._known[i]:
            return None
        slot = self._slot[i]
        return np.array(self._smoothed[slot]), np.array(self._th[slot])

    def low_flat_level(
        self, i: int, *, min_fraction: float = LOW_FLAT_FRACTION, floor: float = 0.0
    ) -> float | None:
        """:func:`rimless.detect.template.low_flat_level` of wheel ``i``'s template; None while it
        is not known."""
        got = self._classified(i)
        if got is None:
            return None
        t, th = got
        run = self._flat_run(self._slot[i], t, th)
        return low_flat_run_level(
            t,
            th,
            run,
            min_bins=min_fraction * self.bins,
            floor=floor,
            forward=self._forward(i),
            throughout=self.load_elsewhere[i],
        )

    def _forward(self, i: int) -> bool:
        # whether wheel i's template in force is of forward rotation (slot 2 i)
        return self._slot[i] % 2 == 0

    def _flat_run(self, slot: int, t: np.ndarray, th: np.ndarray) -> np.ndarray:
        # the longest flat run of slot's classified template t (band th), computed once per
        # classification
        run = self._flat_runs[slot]
        if run is None:
            run = longest_flat_run(t, th)
            self._flat_runs[slot] = run
        return run

    def shape(self, i: int) -> tuple[float, float, float] | None:
        """Wheel ``i``'s template as classified: its lower quartile, its median and its
        spread (the 0.9 quantile of its distance from the median); None while it is not
        known."""
        got = self._classified(i)
        if got is None:
            return None
        t = got[0]
        low, mid = (float(v) for v in np.quantile(t, [0.25, 0.5]))
        return low, mid, float(np.quantile(np.abs(t - mid), 0.9))

    def flat_level_near(
        self, i: int, *, level: float, min_fraction: float = PEER_FLAT_FRACTION
    ) -> float | None:
        """:func:`rimless.detect.template.flat_level_near` of wheel ``i``'s template; None while it
        is not known."""
        got = self._classified(i)
        if got is None:
            return None
        return flat_level_near(
            *got, level=level, min_bins=min_fraction * self.bins, forward=self._forward(i)
        )

    def predict(self) -> tuple[np.ndarray, np.ndarray]:
        """The map's label at each wheel's angle of the last step, and whether it is decisive."""
        j = self._bin_prev
        lab = [self._labels[i][j[i]] for i in range(self.m)]
        dec = [self._decisive[i][j[i]] for i in range(self.m)]
        return np.array(lab, dtype=np.uint8), np.array(dec, dtype=bool)

    def usable(self, i: int) -> bool:
        """Whether wheel ``i``'s map is reliable and decisive at its angle of the last step."""
        return (
            self._decisive[i][self._bin_prev[i]]
            and self._reliable(i)
            and self._pace[self._slot[i]] <= PACE_FACTOR * self._step_rad[i]
            and self._step_rad[i] <= PACE_FACTOR * self._pace[self._slot[i]]
        )

    def says_contact(self, i: int, *, k_sigma: float) -> bool:
        """Whether wheel ``i``'s template, once known, labels its angle of the last step contact
        (always decisive) and predicted the last sample tested within ``k_sigma`` of the fit
        test's standard deviation (the template itself, no drift of the air level taken off:
        a lifted wheel's current at the air level contradicts the stances its template holds),
        whether or not the fit test lets the map be published."""
        return (
            self._known[i]
            and self._labels[i][self._bin_prev[i]] == 1
            and self._error_z2[i] <= k_sigma * k_sigma
        )

    def says_air(self, i: int) -> bool:
        """Whether wheel ``i``'s template, once known, labels its angle of the last step air,
        decisively, whether or not the fit test lets the map be published."""
        j = self._bin_prev[i]
        return self._known[i] and self._labels[i][j] == 0 and self._decisive[i][j]

    def label(self, i: int) -> int:
        """The map's label of wheel ``i`` at its angle of the last step."""
        return self._labels[i][self._bin_prev[i]]

    def expected(self, i: int) -> tuple[float, float]:
        """Wheel ``i``'s (smoothed) template at its angle of the last step, and its air level.

        Direction-normalised current, the template of the current direction of rotation.
        """
        return self._smoothed[self._slot[i]][self._bin_prev[i]], self._level[i]

    def step(
        self,
        position_rad: _Values,
        dphi_rad: _Values,
        direction: _Values,
        x: _Values,
        sigma: _Values,
        amp: _Values,
        level: _Values,
        active: _Flags,
        ready: _Flags,
    ) -> None:
        """One sample: test the template against ``x``, then learn ``x`` into the bins swept.

        ``x = sgn(w) I`` is the direction-normalised current, ``level`` its air level
        ``sgn(w) b``, ``dphi_rad`` the angle turned since the previous sample (>= 0),
        ``direction`` the sign of rotation, ``sigma`` the per-sample noise, ``amp`` the contact
        amplitude, ``active`` the wheels observed and ``ready`` those whose air level and
        amplitude are known (only they are classified). Sequences of one value per wheel.
        """
        # a scalar loop over the wheels: for six motors it is several times faster than array
        # operations on arrays of six
        bins = self.bins
        period = self.period
        rate = self._decay_per_rad
        due_best = -1.0
        due_wheel = -1
        for i in range(self.m):
            if not active[i]:
                continue
            p = float(position_rad[i])
            b_cur = min(int((p % period) / period * bins), bins - 1)
            if not self._started[i]:
                self._started[i] = True
                self._bin_prev[i] = b_cur
            d = float(dphi_rad[i])
            self._step_rad[i] = max(d, 0.0)
            if d <= 0.0:  # not turning: nothing is tested, learnt or forgotten
                self._bin_prev[i] = b_cur
                continue
            xi = float(x[i])
            sig = float(sigma[i])
            self._sigma[i] = sig
            turned = self._turned[i]
            sgn = 1 if direction[i] >= 0.0 else -1
            slot = 2 * i + (sgn < 0)
            if slot != self._slot[i]:
                # a reversal: x = sgn(w) I has another shape, so the other direction's template
                # is used, and its fit is tested anew
                self._slot[i] = slot
                self._cusum[i] = 0.0
                self._fitted[i] = 0.0
                self._offset[i] = 0.0
                self._known[i] = False
            # sequential test of the map against this sample (before it is learnt)
            f = math.exp(-(turned - self._stamp[slot][b_cur]) * rate)
            w = self._w[slot][b_cur] * f
            w_sq = self._w2[slot][b_cur] * f * f
            var_t = w_sq / (w * w) if w > 0.0 else 1.0
            var_x = max(self._var[slot][b_cur], sig * sig)
            th = max(self._th_fit[slot][b_cur], MAP_BAND_FRACTION * float(amp[i]))
            s2 = max(var_x * (1.0 + var_t) + th * th, 1e-300)
            # a slow common offset (drift of the air level) is not a contradiction of the map
            mu_b = self._mu[slot][b_cur]
            e = xi - mu_b
            self._error_z2[i] = e * e / s2  # (without that offset: says_contact)
            # an outlier counts as OUTLIER_SIGMAS deviations, in the test and in what is learnt
            limit = OUTLIER_SIGMAS * math.sqrt(s2)
            e = min(max(e, -limit), limit)
            x_learn = min(max(xi, mu_b - limit), mu_b + limit) if w >= MIN_VISITS else xi
            off = self._offset[i]
            off += min(d / (OFFSET_SPOKES * period), 1.0) * (e - off)
            self._offset[i] = off
            e -= off
            fitted = self._fitted[i] + d
            if self._known[i]:
                cus = max(0.0, self._cusum[i] + e * e / s2 - CUSUM_ALLOWANCE)
                if cus > ALARM_LEVEL:
                    cus = 0.0
                    fitted = 0.0
                self._cusum[i] = cus
            self._fitted[i] = fitted
            # learn into the swept bins; forgetting per angle turned is applied lazily per bin
            turned += d
            self._turned[i] = turned
            steps = min(((b_cur - self._bin_prev[i]) * sgn) % bins, bins // 2)
            if steps <= 1:
                wt = min(d / self.bin_rad, 1.0) if steps == 0 else 1.0
                self._learn(slot, b_cur, wt, x_learn, turned)
            else:
                start = self._bin_prev[i]
                for k in range(1, steps + 1):
                    self._learn(slot, (start + sgn * k) % bins, 1.0, x_learn, turned)
            self._bin_prev[i] = b_cur
            self._sweep[i] += min(d / period, 1.0) * (d / self.bin_rad - self._sweep[i])
            # (a mean weighted by the angle turned and forgotten per angle, as the bins are)
            f_pace = math.exp(-d * rate)
            w_pace = self._pace_w[slot] * f_pace + d
            self._pace_w[slot] = w_pace
            self._pace[slot] += d * (d - self._pace[slot]) / w_pace
            # re-classification: due every 1/REFRESH_PER_SPOKE period, at once after a reversal
            since = self._since[i] + d
            self._since[i] = since
            if ready[i]:
                due = math.inf if sgn != self._order_dir[i] else since - period / REFRESH_PER_SPOKE
                if due >= 0.0 and due > due_best:
                    due_best = due
                    due_wheel = i
        if due_wheel >= 0:  # one wheel a tick
            j = due_wheel
            self.refresh(j, float(direction[j]), float(sigma[j]), float(amp[j]), float(level[j]))

    def forget(self, i: int, factor: float) -> None:
        """Scale the memory of wheel ``i``'s template (of its current direction) by ``factor``:
        every bin's weight, its means and variances kept, so the next samples weigh that much
        more against what was learnt (a wheel off its gait, :mod:`rimless.detect.ours`)."""
        slot = self._slot[i]
        self._w[slot] = [w * factor for w in self._w[slot]]
        self._w2[slot] = [w * factor * factor for w in self._w2[slot]]

    def _learn(self, slot: int, j: int, wt: float, x: float, turned: float) -> None:
        # exponentially forgotten weighted mean and variance (West 1979) of bin j, forgetting
        # applied lazily: the weights decay by the angle turned since the bin was last updated
        stamp = self._stamp[slot]
        f = math.exp(-(turned - stamp[j]) * self._decay_per_rad)
        stamp[j] = turned
        weight = self._w[slot]
        wnew = weight[j] * f + wt
        mu = self._mu[slot]
        old = mu[j]
        new = old + wt * (x - old) / wnew
        var = self._var[slot]
        var[j] += wt * ((x - old) * (x - new) - var[j]) / wnew
        mu[j] = new
        weight[j] = wnew
        w2 = self._w2[slot]
        w2[j] = w2[j] * f * f + wt * wt

    def _classify(
        self, t: np.ndarray, th: np.ndarray, direction: float, scale: float, transfer: float
    ) -> np.ndarray:
        dip = scale / self.crossing_margin
        if direction < 0.0:
            rev = classify_template(
                t[::-1],
                th[::-1],
                crossing_scale_bins=scale,
                dip_scale_bins=dip,
                transfer_bins=transfer,
            )
            return rev[::-1]
        return classify_template(
            t, th, crossing_scale_bins=scale, dip_scale_bins=dip, transfer_bins=transfer
        )

    def refresh(self, i: int, direction: float, sigma: float, amp: float, level: float) -> None:
        """Classify wheel ``i``'s template (air level ``level``) in the order of rotation."""
        band = MAP_BAND_FRACTION * amp
        # the direction of rotation, spelled once: the template's slot (2 i forwards, 2 i + 1
        # backwards, as in step) and the order of rotation of its bins
        backward = direction < 0.0
        forward = not backward
        slot = 2 * i + backward
        # the labels in force, if of this direction of rotation (_install)
        same = self._known[i] and (self._order_dir[i] < 0.0) == backward
        old = (self._labels[i], self._decisive[i]) if same else None
        self._since[i] = 0.0
        self._order_dir[i] = direction
        own = self._standard_error(i, slot, sigma)
        if own is None:
            self._known[i] = False
            self._level_ok[i] = False
            return
        se, se_sensor, w_min = own
        # pooled with the templates of the other wheels that turn the same way and whose map
        # fits their current (pool_templates: the same gait at other angles; a noisy
        # template's edges from every wheel, a clean one's its own; a wheel in phase with
        # this one shares the spread beyond the sensor noise, the rover's own motion)
        peers = []
        same_time = []
        for j in range(self.m):
            peer_slot = 2 * j + backward
            if j == i or self._slot[j] != peer_slot or not self._reliable(j):
                continue
            got = self._standard_error(j, peer_slot, self._sigma[j])
            if got is not None:
                peers.append((np.array(self._mu[peer_slot]), got[0]))
                same_time.append((self._bin_prev[i] - self._bin_prev[j]) % self.bins)
        mi, se_pooled = pool_templates(
            np.array(self._mu[slot]),
            se,
            peers,
            shared_se=np.sqrt(np.maximum(se * se - se_sensor * se_sensor, 0.0)),
            same_time_shifts=same_time,
        )
        # smoothed over neighbouring bins (circular): [1, 2, 1] / 4, noise x sqrt(6) / 4, or
        # wider where the template's noise needs it (smooth_template)
        t, noise_factor, window = smooth_template(mi, se_pooled)
        self._smoothed[slot] = t.tolist()
        th = np.maximum((MAP_K_SIGMA * noise_factor) * se_pooled, band)
        self._th[slot] = th.tolist()
        self._flat_runs[slot] = None
        # the fit test's band: the template's own noise band at the [1, 2, 1] / 4 smoothing,
        # whatever smoothing (and pooling) the classification needed (a wider one, or the
        # peers, narrow the band, and the test would alarm on the noise they take away)
        self._th_fit[slot] = np.maximum((MAP_K_SIGMA * SMOOTH_NOISE) * se, band).tolist()
        slope = max(amp, band, 1e-300) / self._sin_pin
        scale = self.crossing_margin * 2.0 / slope / self.bin_rad
        min_air = self.bins // AIR_LEVEL_BINS
        # a spoke transfer's step between two samples is spread over the bins one sample
        # sweeps, and by the smoothing over its window
        transfer = self._sweep[i] + window
        # no structure beyond the template's own noise: a wheel in the air, whatever the level
        if float(t.max() - t.min()) <= 2.0 * small_median(th):
            self._install(i, [0] * self.bins, [w_min >= FLAT_VISITS] * self.bins, old, direction)
            self._known[i] = True
            self._level[i] = small_median(t)
            self._level_ok[i] = True
            self.peak[i] = 0.0  # (no stance expected)
            return
        lab = self._classify(t - level, th, direction, scale, transfer)
        n_air = self.bins - int(np.count_nonzero(lab))
        if n_air < min_air:
            # too little air at the per-sample level: noise splits the air bins if that level is
            # off by a fraction of the band; the template's longest flat stretch, if long enough
            # to be air and within the band of the per-sample level (a flat stretch far from it
            # is a stance's flat end, e.g. the negative end of a synchronous gait's stance), or
            # the other levels of _fallback_air_level, else the template's median (a symmetric
            # contact curve without air has its median at the air level)
            flat = self._fallback_air_level(
                i, slot, t, th, level=level, sigma=sigma, scale=scale, forward=forward
            )
            alt = small_median(t) if flat is None else flat
            lab2 = self._classify(t - alt, th, direction, scale, transfer)
            n_air2 = self.bins - int(np.count_nonzero(lab2))
            if n_air2 >= min_air:
                lab, n_air = lab2, n_air2
        # the air level seen by the template itself (the per-sample one follows the decisions)
        if n_air >= min_air:
            level = small_median(t[lab == 0])
            lab = self._classify(t - level, th, direction, scale, transfer)
            # air bins that vary from visit to visit beside a stance: its edge, at an angle
            # that varies from stride to stride (grow_into_loud_air); not a stretch within the
            # bins one sample sweeps, which a sharp step at one angle fills at some visits
            # and not at others
            lab = grow_into_loud_air(
                lab, self._visit_spread(slot), noise=sigma, min_bins=self._sweep[i] + 1.0
            )
            self._level[i] = level
            self._level_ok[i] = True
        else:
            self._level_ok[i] = False
        # an air label is decisive where a standing spoke would have shown: the band is narrow
        # against the template's own amplitude, or the template has no structure at all
        a_t = float(np.abs(t - level).max())
        self.peak[i] = a_t
        decisive = ((lab == 1) | (th <= AIR_FRACTION * a_t)).tolist()
        self._install(i, lab.tolist(), decisive, old, direction)
        self._known[i] = True

    def _fallback_air_level(
        self,
        i: int,
        slot: int,
        t: np.ndarray,
        th: np.ndarray,
        *,
        level: float,
        sigma: float,
        scale: float,
        forward: bool,
    ) -> float | None:
        # the air level to classify the smoothed template t (bands th) at where the per-sample
        # level leaves too little air (refresh): the first of the rules below that finds one,
        # None if none does (refresh then takes the template's median)
        # (longer than a contact curve can stay in the band where it is widest)
        band_th = small_median(th)
        flat = flat_run_level(t, self._flat_run(slot, t, th), min_bins=scale * float(th.max()))
        if flat is not None and abs(flat - level) > band_th:
            flat = None
        if flat is None:
            # a flat stretch longer than a stance's half from the foot upright to liftoff
            # can be (pi / n, half the spoke period) is the air wherever its level is: the
            # per-sample level is then locked off the air (it follows the decisions); not
            # if it descends in the order of rotation (its first third half a band above
            # its last, as for the template's flat bottom): a shallow gravity curve that
            # never leaves the ground (a slow synchronous gait whose load is shared)
            # descends along it
            run = self._flat_run(slot, t, th)
            flat = flat_run_level(t, run, min_bins=FLAT_FAR_SPAN * self.bins)
            if flat is not None and run_descends(t, run, by=0.5 * band_th, forward=forward):
                flat = None
        if flat is None:
            # a flat bottom at zero or above: the air of a contact bump without a negative end
            # (below zero too while the other wheels carry the load when this one is at its
            # lowest: a sensor offset larger than the friction current, not a stance's
            # negative end, which a synchronous gait's wheels all reach together)
            floor = -math.inf if self.load_elsewhere[i] else 0.0
            flat = low_flat_run_level(
                t,
                th,
                self._flat_run(slot, t, th),
                min_bins=LOW_FLAT_FRACTION * self.bins,
                floor=floor,
                forward=forward,
                throughout=self.load_elsewhere[i],
            )
        if flat is None:
            # a flat stretch far quieter over its visits than the rest of the template
            # (the air: friction and sensor noise; a stance's load varies from stance to
            # stance), wherever its level: on rough ground a stance that brakes the wheel
            # has its current below the air throughout, and a level locked below the air
            # makes the air read as contact too (docs/detection-log.md, 2026-12-25)
            flat = quiet_flat_run_level(
                t,
                th,
                self._flat_run(slot, t, th),
                self._visit_spread(slot),
                min_bins=LOW_FLAT_FRACTION * self.bins,
                noise=sigma,
                forward=forward,
            )
        if flat is None and self.load_elsewhere[i]:
            # the other wheels' air level, where they carry the load while this wheel is at
            # its lowest (a tripod's other group, rough ground): the air current is friction
            # and offset, the same drive and sensor on every wheel, and a short air phase
            # between a stance's negative end and the next touchdown is no flat bottom; not
            # on a synchronous gait, whose wheels reach their stances' flat negative ends
            # together, at that level (docs/detection-log.md, 2026-12-25, 11:57 UTC)
            flat = self._peer_level(i, slot)
        return flat

    def _peer_level(self, i: int, slot: int) -> float | None:
        # the median air level of the other wheels whose map is reliable and whose template in
        # force turns the way slot does and has its air level (None: fewer than two of them)
        backward = slot % 2
        levels = sorted(
            self._level[j]
            for j in range(self.m)
            if j != i
            and self._slot[j] == 2 * j + backward
            and self._level_ok[j]
            and self._reliable(j)
        )
        return levels[len(levels) // 2] if len(levels) >= 2 else None

    def _visit_spread(self, slot: int) -> np.ndarray:
        # each bin's standard deviation of the current over its visits (template `slot`): the
        # quiet air and the loud stances of quiet_flat_run_level and grow_into_loud_air
        spread: np.ndarray = np.sqrt(np.maximum(np.array(self._var[slot]), 0.0))
        return spread

    def _standard_error(
        self, i: int, slot: int, sigma: float
    ) -> tuple[np.ndarray, np.ndarray, float] | None:
        # the standard error of each bin of wheel i's template `slot` (the bin's spread over
        # its visits, at least the per-sample noise `sigma`, over its effective visits), the
        # part of it the per-sample noise alone gives, and the least weight of a bin; None
        # while a bin holds less than MIN_VISITS
        f = np.exp((np.array(self._stamp[slot]) - self._turned[i]) * self._decay_per_rad)
        w = np.array(self._w[slot]) * f
        w_min = float(w.min())
        if w_min < MIN_VISITS:
            return None
        per_visit = np.sqrt(np.array(self._w2[slot]) * f * f) / w
        spread = np.sqrt(np.maximum(np.array(self._var[slot]), sigma * sigma))
        return spread * per_visit, sigma * per_visit, w_min

    def _install(
        self,
        i: int,
        labels: list[int],
        decisive: list[bool],
        old: tuple[list[int], list[bool]] | None,
        direction: float,
    ) -> None:
        # wheel i's new labels, the air phase in progress held to its touchdown
        # (hold_air_phase) if the old labels are of this direction
        if old is not None:
            labels, decisive = hold_air_phase(
                old[0],
                old[1],
                labels,
                decisive,
                at=self._bin_prev[i],
                step=-1 if direction < 0.0 else 1,
                max_bins=max(self.bins // REFRESH_PER_SPOKE, 1),
            )
        self._labels[i] = labels
        self._decisive[i] = decisive
