"""Our detector after a wheel's first reversal: the air level of a direction not yet seen.

In the air the current is the sensor's offset plus the friction current, which turns with the
wheel: going forwards the air is at ``o + f``, backwards at ``o - f``. The state machine of
:mod:`rimless.detect.ours` keeps an air level per direction and recalls it at a reversal, but
at a wheel's first reversal there is none to recall and it carries the old direction's on. In
the new direction the direction-normalised air current ``sgn(w) I`` is then ``2 f`` above that
level (friction always opposes the motion), and where ``2 f`` exceeds the band (SCOUT's own
motor no-load current, 0.069 A, against 0.02 A of noise) a free wheel is taken for a stance and
held in contact for as long as it turns: nothing says air there, so the level never follows.

:class:`ReversalLevels` watches each wheel's first ``REVERSAL_SPOKES`` spoke periods turned in a
new direction with no level of its own. A stretch of the last ``REVERSAL_FLAT_FRACTION`` of a
period turned whose direction-normalised current is flat (the warm-up's flat-air test,
:func:`rimless.detect.warmup.flat_fit`, against the wheel's contact amplitude) and lies above the
carried level by more than the band, but not above the median since the reversal by more than
the band (a flat high current is a load), is the air of the new direction: its mean becomes the
level and the machine's state air. A stance turns its gravity term by about its amplitude over
half a spoke period (eq. 3.28-3.31: from its peak after the touchdown through zero with the foot
upright), so it is never flat over one; a stance's flat negative end lies below the level, not
above it.
"""

from __future__ import annotations

import math

import numpy as np

from rimless.detect.warmup import append_sample, flat_fit

__all__ = ["REVERSAL_FLAT_FRACTION", "REVERSAL_QUIET_NOISE", "REVERSAL_SPOKES", "ReversalLevels"]

REVERSAL_FLAT_FRACTION = 0.5
"""The flat stretch tested after a first reversal: the last this fraction of a spoke period
turned (a stance's gravity term turns by about its amplitude over half a period). The devloop's
``operator`` suite, lifted rover at gain 1: 0.778 at a half, 0.740 at a quarter or an eighth
(the flatness allowance shrinks with the stretch, the noise term does not), 0.771 at three
quarters, 0.766 at a whole period (``docs/detection-log.md``, 2026-12-25, 08:18 UTC)."""
REVERSAL_SPOKES = 2.0
"""How long after a wheel's first reversal a flat stretch is looked for, spoke periods turned in
the new direction (after that the level stays as the state machine and the gait-phase map keep
it)."""
REVERSAL_QUIET_NOISE = 1.5
"""The flat stretch after a first reversal is the air only if its residual spread about its fit
(of the running median of three samples, :func:`rimless.detect.warmup.flat_fit`) is within this
many times the current's noise: a wheel in the air shows the sensor's noise, a stance on rough
ground that happens to be flat its varying load (benchmark, bench11 at current gain 1: 2.7 times,
the level adopted 0.27 A above the carried one in a stance)."""
_EVERY = 4  # the flat test runs on every _EVERY-th moving sample
_MAX_SAMPLES = 4096  # samples kept per wheel (a very slow wheel keeps the newer half)


class ReversalLevels:
    """The watch after each wheel's first reversal (module docstring), one sample at a time.

    :meth:`start` begins a wheel's watch at the reversal, :meth:`step` takes each of its moving
    samples and returns the new direction's air level once a flat stretch shows it.
    """

    def __init__(self, wheels: int, *, spoke_count: int, k_sigma: float) -> None:
        self.period = 2.0 * math.pi / spoke_count
        self._k_sigma = k_sigma
        self.watching = [False] * wheels
        self._turned = [0.0] * wheels
        self._angle = np.zeros((wheels, _MAX_SAMPLES))
        self._value = np.zeros((wheels, _MAX_SAMPLES))
        self._held = np.zeros((wheels, _MAX_SAMPLES), dtype=bool)
        self._count = [0] * wheels

    def start(self, i: int) -> None:
        """Wheel ``i`` has just reversed into a direction with no air level of its own."""
        self.watching[i] = True
        self._turned[i] = 0.0
        self._count[i] = 0

    def stop(self, i: int) -> None:
        """Wheel ``i``'s watch ends (it reversed again, into a direction whose level is known)."""
        self.watching[i] = False

    def step(
        self,
        i: int,
        dphi: float,
        value: float,
        *,
        held: bool,
        level: float,
        band: float,
        sigma: float,
        structure: float,
    ) -> float | None:
        """One moving sample of watched wheel ``i``: the angle turned since the last one and its
        direction-normalised current ``value`` and whether the state machine held contact at
        the sample before it (``held``); ``level`` the direction-normalised air level in force,
        ``band`` the state machine's band half-width, ``sigma`` the current's noise and
        ``structure`` the contact amplitude. Returns the new direction's air level
        (direction-normalised) when a flat stretch above ``level + band / 2``, held in contact
        throughout, shows it, ending the watch, else None."""
        self._turned[i] += dphi
        turned = self._turned[i]
        if turned > REVERSAL_SPOKES * self.period:
            self.watching[i] = False
            return None
        self._count[i] = count = append_sample(
            (self._angle, self._value, self._held), i, self._count[i], (turned, value, held)
        )
        if count % _EVERY or turned < REVERSAL_FLAT_FRACTION * self.period:
            return None
        ang = self._angle[i, :count]
        vals = self._value[i, :count]
        start = int(np.searchsorted(ang, turned - REVERSAL_FLAT_FRACTION * self.period))
        if not self._held[i, start:count].all():
            return None
        fit = flat_fit(
            ang[start:],
            vals[start:],
            sigma,
            structure,
            REVERSAL_FLAT_FRACTION,
            k_sigma=self._k_sigma,
        )
        if fit is None:
            return None
        mean, se = fit
        if mean - self._k_sigma * se <= level + 0.5 * band or mean > float(np.median(vals)) + band:
            return None
        # (as quiet as the sensor: the fit's residual spread, se sqrt(n / 3), within
        # REVERSAL_QUIET_NOISE of the noise; a stance on rough ground shows its varying load)
        if se * math.sqrt((count - start) / 3.0) > REVERSAL_QUIET_NOISE * sigma:
            return None
        self.watching[i] = False
        return mean
