"""The motor current's ripple at the rotor's rotation frequency: estimated online and removed.

A brushed DC motor's current carries a ripple that is a periodic function of the rotor angle
(rotor eccentricity, magnet and winding asymmetry). The thesis measured it on SCOUT (appendix
A, Protocol A, case 1): about 45 mA at the motor's rotation frequency around the offset, which
at the 0.1x current scale of its recordings is as large as the gravity torque's current. The
encoder counts on the motor shaft (4096 counts per motor turn, thesis sect. 2.1.1), so the
rotor angle is ``gear_ratio x`` the wheel angle up to a constant: the ripple is
``R sin(phi + p) = a sin(phi) + b cos(phi)`` with ``phi`` known and ``a, b`` unknown.

The estimate is a least-squares fit of ``(a, b)`` on sample-to-sample *differences*: ``I[k] -
I[k-1] = a (sin phi[k] - sin phi[k-1]) + b (cos phi[k] - cos phi[k-1]) + e[k]``. Differencing
removes the air level, the sensor's offset and the slow gravity curve, which would otherwise
leak into the fit (a ramp over whole ripple periods projects onto the sine); the sampled
angles are used as they are, so the ripple may alias at 100 Hz (a motor turning faster than 50
revolutions per second) without harm. A difference larger than ``CLIP_SIGMAS`` robust standard
deviations (a touchdown's step, a drive's switching spike) is left out: on a three-spoked
wheel with a 66:1 gearbox every touchdown falls at the same rotor phase (66 / 3 = 22 rotor
turns per spoke period), and the steps would bias the fit. The sums are forgotten per rotor
angle turned (``MEMORY_REVOLUTIONS``), so speed does not matter and a wheel at a standstill
keeps its estimate. The fit is used once the rotor has turned ``MIN_REVOLUTIONS`` and while it
is significant: its Wald statistic ``[a b] S [a b]' / s^2`` (``S`` the regressors' sums, ``s``
the differences' robust standard deviation) above ``SIGNIFICANCE ** 2``; a motor without ripple
(another drive, the ideal sensor) gets its current back unchanged.

Only the first harmonic is fitted: at 100 Hz the second aliases onto the first whenever the
rotor turns a third of a revolution per sample (3.2 rad/s at the wheel with 66:1), and separate
fits would then remove the ripple twice.

Streaming by explicit state (:class:`RippleCanceller`): one decision per sample from the
samples up to it, the same arithmetic whatever the chunking, so chunked input gives bit for bit
the whole-input output; :func:`remove_ripple` is the offline form over whole arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rimless._typing import ArrayLike, BoolArray, FloatArray
from rimless.signal.median import MAD_TO_SIGMA, track_median

__all__ = [
    "CLIP_SIGMAS",
    "MEMORY_REVOLUTIONS",
    "MIN_REVOLUTIONS",
    "SIGNIFICANCE",
    "RippleCanceller",
    "RippleOutput",
    "remove_ripple",
]

MEMORY_REVOLUTIONS = 50.0
"""The fit forgets with a time constant of this many rotor revolutions turned (SCOUT: 0.76
wheel revolutions, 2.3 spoke periods). Benchmark driving accuracy was within 0.002 at 25 and
100."""
MIN_REVOLUTIONS = 4.0
"""The fit is used once the rotor has turned this many revolutions (the first differences after
a drive is switched on hold its spike, and a handful of samples fit anything)."""
SIGNIFICANCE = 3.0
"""The fit is used while its Wald statistic exceeds this squared (chi-square, 2 degrees of
freedom: a motor without ripple passes with probability exp(-4.5) = 1.1 %)."""
CLIP_SIGMAS = 4.0
"""Differences beyond this many robust standard deviations are left out of the fit."""

_TURN_RAD = 2.0 * math.pi


@dataclass(frozen=True, slots=True)
class RippleOutput:
    """One chunk of :meth:`RippleCanceller.process`.

    Attributes:
        current_a: the current with the estimated ripple removed, A, shape ``(samples, motors)``
            (disabled samples and samples before the fit is used are the input unchanged).
        ripple_a: the ripple removed, A, same shape (0 where nothing was removed).
    """

    current_a: FloatArray
    ripple_a: FloatArray


class RippleCanceller:
    """Online estimate and removal of each motor's ripple at its rotation frequency.

    Args:
        motors: number of motors (columns of every chunk).
        gear_ratio: rotor turns per wheel turn (thesis: 66), > 0.
        memory_revolutions: the fit's memory, rotor revolutions turned.
        min_revolutions: rotor revolutions before the fit is used.
        significance: the fit is used while its Wald statistic exceeds this squared.
        clip_sigmas: differences beyond this many robust standard deviations are left out.
    """

    def __init__(
        self,
        motors: int,
        *,
        gear_ratio: float,
        memory_revolutions: float = MEMORY_REVOLUTIONS,
        min_revolutions: float = MIN_REVOLUTIONS,
        significance: float = SIGNIFICANCE,
        clip_sigmas: float = CLIP_SIGMAS,
    ) -> None:
        if motors < 1:
            raise ValueError(f"motors must be >= 1, got {motors}")
        if not gear_ratio > 0.0:
            raise ValueError(f"gear_ratio must be > 0, got {gear_ratio}")
        if not memory_revolutions > 0.0:
            raise ValueError(f"memory_revolutions must be > 0, got {memory_revolutions}")
        self.motors = motors
        self.gear_ratio = float(gear_ratio)
        self._decay_per_rad = 1.0 / (_TURN_RAD * memory_revolutions)
        self._min_rad = _TURN_RAD * min_revolutions
        self._wald = significance * significance
        self._clip = clip_sigmas * MAD_TO_SIGMA
        m = motors
        self._valid = [False] * m  # the previous sample was enabled
        self._position = [0.0] * m  # its wheel angle, rad
        self._rotor = [0.0] * m  # its rotor angle, accumulated, rad
        self._sin = [0.0] * m
        self._cos = [0.0] * m
        self._current = [0.0] * m
        self._first: list[tuple[float, float] | None] = [None] * m  # (wheel, rotor) angle first
        self._turned = [0.0] * m  # rotor angle turned while enabled, rad
        self._q = [0.0] * m  # running median of |dI|
        self._q_count = [0.0] * m
        # the fit's sums: regressors (u = d sin, v = d cos) and their products with dI
        self._suu = [0.0] * m
        self._suv = [0.0] * m
        self._svv = [0.0] * m
        self._sud = [0.0] * m
        self._svd = [0.0] * m

    def coefficients_a(self) -> FloatArray:
        """Each motor's fitted ``(a, b)`` of ``a sin(phi) + b cos(phi)``, A, shape ``(motors,
        2)``, whether or not the fit is used (NaN while its sums are singular)."""
        out = np.full((self.motors, 2), np.nan)
        for i in range(self.motors):
            fit = self._fit(i)
            if fit is not None:
                out[i] = fit[:2]
        return out

    def amplitude_a(self) -> FloatArray:
        """Each motor's fitted ripple amplitude ``sqrt(a^2 + b^2)``, A (NaN while its sums are
        singular)."""
        c = self.coefficients_a()
        out: FloatArray = np.hypot(c[:, 0], c[:, 1])
        return out

    def rewind(self) -> None:
        """Start the recording again with what has been fitted: the next sample of each motor
        is taken as the one it first saw (same wheel angle), so its rotor angle is that sample's
        and the ripple is removed with the fit of the whole recording from the start (the
        offline form of ``ours``). A motor not seen yet is unchanged."""
        for i, first in enumerate(self._first):
            if first is not None:
                self._position[i], self._rotor[i] = first
                self._valid[i] = False

    def _fit(self, i: int) -> tuple[float, float, float] | None:
        # the least-squares (a, b) and their Wald statistic; None if the sums are singular
        suu, suv, svv = self._suu[i], self._suv[i], self._svv[i]
        det = suu * svv - suv * suv
        if not det > 1e-12 * max(suu * svv, 1e-300):
            return None
        sud, svd = self._sud[i], self._svd[i]
        a = (svv * sud - suv * svd) / det
        b = (suu * svd - suv * sud) / det
        sigma = MAD_TO_SIGMA * self._q[i]
        quad = a * a * suu + 2.0 * a * b * suv + b * b * svv
        wald = quad / (sigma * sigma) if sigma > 0.0 else 0.0
        return a, b, wald

    def process(
        self, current_a: ArrayLike, position_rad: ArrayLike, enabled: ArrayLike
    ) -> RippleOutput:
        """One chunk, time along axis 0 and one column per motor.

        ``position_rad`` is the wheel's encoder angle (it may be wrapped to a turn: no wheel
        turns half a revolution between two samples), ``enabled`` whether the drive was on.
        """
        cur = np.asarray(current_a, dtype=np.float64)
        pos = np.asarray(position_rad, dtype=np.float64)
        en = np.asarray(enabled, dtype=bool)
        if cur.ndim != 2 or cur.shape[1] != self.motors:
            raise ValueError(f"current_a must have shape (samples, {self.motors}), got {cur.shape}")
        if pos.shape != cur.shape or en.shape != cur.shape:
            raise ValueError(
                f"position_rad and enabled must have the shape of current_a {cur.shape}, got "
                f"{pos.shape} and {en.shape}"
            )
        ripple = np.array(
            [
                self.process_row(*row)[1]
                for row in zip(cur.tolist(), pos.tolist(), en.tolist(), strict=True)
            ]
        ).reshape(cur.shape)
        return RippleOutput(cur - ripple, ripple)

    def process_row(
        self, current_a: list[float], position_rad: list[float], enabled: list[bool]
    ) -> tuple[list[float], list[float]]:
        """One sample of every motor as lists (the onboard path: no arrays): the current with
        the ripple removed, and the ripple removed, A."""
        out = list(current_a)
        removed = [0.0] * self.motors
        for i in range(self.motors):
            if enabled[i]:
                r = self._sample(i, current_a[i], position_rad[i])
                removed[i] = r
                out[i] = current_a[i] - r
            else:
                self._valid[i] = False
        return out, removed

    def _sample(self, i: int, c: float, p: float) -> float:
        # one enabled sample of motor i: update the fit, return the ripple removed
        ratio = self.gear_ratio
        if not self._valid[i]:
            # (re)started: the rotor angle goes on from where it was, the first difference is
            # the next sample's
            if self._turned[i] == 0.0 and self._q_count[i] == 0.0:
                self._rotor[i] = ratio * p
                self._first[i] = (p, self._rotor[i])
            else:
                self._rotor[i] += ratio * math.remainder(p - self._position[i], _TURN_RAD)
            self._valid[i] = True
            self._position[i] = p
            self._current[i] = c
            self._sin[i] = math.sin(self._rotor[i])
            self._cos[i] = math.cos(self._rotor[i])
            return self._removed(i, self._sin[i], self._cos[i])
        turn = ratio * math.remainder(p - self._position[i], _TURN_RAD)
        rotor = self._rotor[i] + turn
        s, co = math.sin(rotor), math.cos(rotor)
        d = c - self._current[i]
        ad = abs(d)
        q = self._q[i]
        # robust scale of the differences: the running median of |dI| (track_median)
        keep = q > 0.0 and ad <= self._clip * q
        self._q[i], self._q_count[i] = track_median(q, self._q_count[i], ad)
        dphi = abs(turn)
        if dphi > 0.0:
            f = math.exp(-dphi * self._decay_per_rad)
            u = s - self._sin[i]
            v = co - self._cos[i]
            if keep:
                self._suu[i] = self._suu[i] * f + u * u
                self._suv[i] = self._suv[i] * f + u * v
                self._svv[i] = self._svv[i] * f + v * v
                self._sud[i] = self._sud[i] * f + u * d
                self._svd[i] = self._svd[i] * f + v * d
            else:
                self._suu[i] *= f
                self._suv[i] *= f
                self._svv[i] *= f
                self._sud[i] *= f
                self._svd[i] *= f
            self._turned[i] += dphi
        self._rotor[i] = rotor
        self._position[i] = p
        self._current[i] = c
        self._sin[i] = s
        self._cos[i] = co
        return self._removed(i, s, co)

    def _removed(self, i: int, s: float, co: float) -> float:
        # the ripple removed from motor i at rotor angle (sin, cos) = (s, co): 0 until the rotor
        # has turned min_revolutions and while the fit is not significant
        if self._turned[i] < self._min_rad:
            return 0.0
        fit = self._fit(i)
        if fit is None or fit[2] <= self._wald:
            return 0.0
        return fit[0] * s + fit[1] * co


def remove_ripple(
    current_a: ArrayLike, position_rad: ArrayLike, enabled: ArrayLike, *, gear_ratio: float
) -> RippleOutput:
    """A :class:`RippleCanceller` with its default options over whole arrays ``(samples,
    motors)`` (or one motor's 1-D arrays, returned 1-D): causal, so its output equals the
    streaming form's. (Other options: the class.)"""
    cur = np.asarray(current_a, dtype=np.float64)
    one = cur.ndim == 1
    pos = np.asarray(position_rad, dtype=np.float64)
    en: BoolArray = np.asarray(enabled, dtype=bool)
    if one:
        cur, pos, en = cur[:, None], pos[:, None], en[:, None]
    if cur.ndim != 2:
        raise ValueError(f"current_a must be 1-D or 2-D, got shape {cur.shape}")
    out = RippleCanceller(cur.shape[1], gear_ratio=gear_ratio).process(cur, pos, en)
    if one:
        return RippleOutput(out.current_a[:, 0], out.ripple_a[:, 0])
    return out
