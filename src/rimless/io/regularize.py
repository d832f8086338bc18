"""Timing policy: jitter and short gaps are resampled onto the nominal grid, long gaps split.

A recording from a real controller has jittered time stamps and, now and then, dropped
samples. Detection needs a regular grid, so :func:`regularize`:

- splits the recording wherever consecutive stamps are more than ``max_gap_s`` apart: the
  segments are returned separately and nothing is ever interpolated across such a gap;
- resamples each segment onto its nominal grid ``t0 + k / sample_rate_hz``: continuous signals
  linearly (``numpy.interp``), 0/1 signals (enabled, contact, ground truth) from the nearest
  sample;
- marks a grid sample valid (``Recording.valid``) only if a recorded sample lies within half a
  nominal period of it (and that sample was valid): samples filled into a dropped-sample gap
  are invalid, jittered ones are valid.

A segment already on its grid (every stamp within 1e-6 periods) is returned unchanged.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

import numpy as np

from rimless._typing import BoolArray, FloatArray, IntArray
from rimless.recording import MotorTrace, Recording

__all__ = [
    "DEFAULT_MAX_GAP_PERIODS",
    "TimingReport",
    "long_gap_note",
    "regularize",
    "slice_recording",
    "timing_report",
]

DEFAULT_MAX_GAP_PERIODS = 10
"""Default ``max_gap_s`` in nominal sample periods (0.1 s at 100 Hz)."""
_ON_GRID = 1e-6


@dataclass(frozen=True, slots=True)
class TimingReport:
    """How regular a recording's time stamps are.

    Attributes:
        n_samples: samples.
        nominal_step_s: 1 / sample_rate_hz.
        median_step_s: median time step.
        max_jitter_s: largest deviation of a step from the nominal step, among steps that are
            not gaps.
        n_gaps: steps longer than 1.5 nominal periods (dropped samples).
        longest_gap_s: the longest step, s.
        regular: whether every stamp is on the nominal grid (within 1e-6 periods).
    """

    n_samples: int
    nominal_step_s: float
    median_step_s: float
    max_jitter_s: float
    n_gaps: int
    longest_gap_s: float
    regular: bool


def timing_report(recording: Recording) -> TimingReport:
    """Jitter and gaps of a recording's time stamps."""
    dt = 1.0 / recording.sample_rate_hz
    t = recording.time_s
    steps = np.diff(t)
    gaps = steps > 1.5 * dt
    normal = steps[~gaps]
    return TimingReport(
        n_samples=len(recording),
        nominal_step_s=dt,
        median_step_s=float(np.median(steps)) if steps.size else 0.0,
        max_jitter_s=float(np.max(np.abs(normal - dt))) if normal.size else 0.0,
        n_gaps=int(np.count_nonzero(gaps)),
        longest_gap_s=float(steps.max()) if steps.size else 0.0,
        regular=_on_grid(t, dt),
    )


def long_gap_note(recording: Recording, *, max_gap_s: float | None = None) -> str | None:
    """What a detector run on the recording as it is should say of its long gaps, or None.

    A detector takes each recorded sample as the next on the nominal grid; a jittered stamp or
    a dropped sample or two (a real controller's, and the simulator's) change little, but over
    a step longer than ``max_gap_s`` (default :data:`DEFAULT_MAX_GAP_PERIODS` periods) the
    wheel's motion and the detector's windows are cut. :func:`regularize` splits there.
    """
    limit = _max_gap_s(recording, max_gap_s)
    steps = np.diff(recording.time_s)
    long = np.flatnonzero(steps > limit)
    if not long.size:
        return None
    k = int(long[np.argmax(steps[long])])
    return (
        f"{long.size} time step(s) longer than {limit:g} s (the longest {steps[k]:.3g} s, after "
        f"t = {recording.time_s[k]:.3f} s), detected across as one sample each; "
        "`rimless convert --regularize` splits the recording there"
    )


def _max_gap_s(recording: Recording, max_gap_s: float | None) -> float:
    # the longest step that is not a long gap: given, or DEFAULT_MAX_GAP_PERIODS periods
    dt = 1.0 / recording.sample_rate_hz
    gap = DEFAULT_MAX_GAP_PERIODS * dt if max_gap_s is None else float(max_gap_s)
    if not gap >= dt:
        raise ValueError(f"max_gap_s must be at least one sample period ({dt} s), got {gap}")
    return gap


def _on_grid(t: FloatArray, dt: float) -> bool:
    if t.size < 2:
        return True
    grid = t[0] + np.arange(t.size) * dt
    return bool(np.max(np.abs(t - grid)) <= _ON_GRID * dt)


def slice_recording(recording: Recording, start: int, stop: int) -> Recording:
    """Samples ``start:stop`` of a recording (a chunk or a segment), same attrs and source."""
    s = slice(start, stop)

    def cut(values: np.ndarray | None) -> np.ndarray | None:
        return None if values is None else values[s]

    motors = {
        m: MotorTrace(
            current_a=tr.current_a[s],
            position_rad=tr.position_rad[s],
            velocity_rad_s=tr.velocity_rad_s[s],
            enabled=cut(tr.enabled),
            velocity_command_rad_s=cut(tr.velocity_command_rad_s),
        )
        for m, tr in recording.motors.items()
    }
    return Recording(
        time_s=recording.time_s[s],
        sample_rate_hz=recording.sample_rate_hz,
        motors=motors,
        contact={m: v[s] for m, v in recording.contact.items()},
        contact_probability={m: v[s] for m, v in recording.contact_probability.items()},
        ground_truth_contact={m: v[s] for m, v in recording.ground_truth_contact.items()},
        valid=cut(recording.valid),
        attrs=recording.attrs,
        source=recording.source,
    )


def _resample(seg: Recording, dt: float) -> Recording:
    t = seg.time_s
    n_grid = round((t[-1] - t[0]) / dt) + 1
    grid = t[0] + np.arange(n_grid) * dt
    right = np.clip(np.searchsorted(t, grid), 0, t.size - 1)
    left = np.clip(right - 1, 0, t.size - 1)
    nearest: IntArray = np.where(np.abs(t[left] - grid) <= np.abs(t[right] - grid), left, right)
    valid: BoolArray = np.abs(t[nearest] - grid) <= 0.5 * dt * (1 + 1e-9)
    if seg.valid is not None:
        valid &= seg.valid[nearest]

    def lin(x: FloatArray) -> FloatArray:
        return np.asarray(np.interp(grid, t, x), dtype=np.float64)

    motors = {
        m: MotorTrace(
            current_a=lin(tr.current_a),
            position_rad=lin(tr.position_rad),
            velocity_rad_s=lin(tr.velocity_rad_s),
            enabled=None if tr.enabled is None else tr.enabled[nearest],
            velocity_command_rad_s=(
                None if tr.velocity_command_rad_s is None else lin(tr.velocity_command_rad_s)
            ),
        )
        for m, tr in seg.motors.items()
    }
    return Recording(
        time_s=grid,
        sample_rate_hz=seg.sample_rate_hz,
        motors=motors,
        contact={m: v[nearest] for m, v in seg.contact.items()},
        contact_probability={m: lin(v) for m, v in seg.contact_probability.items()},
        ground_truth_contact={m: v[nearest] for m, v in seg.ground_truth_contact.items()},
        valid=valid,
        attrs=seg.attrs,
        source=seg.source,
    )


def regularize(recording: Recording, *, max_gap_s: float | None = None) -> list[Recording]:
    """Segments of ``recording`` on the nominal grid; see the module docstring for the policy.

    Args:
        recording: any recording with strictly increasing time stamps.
        max_gap_s: a step longer than this splits the recording; default
            ``DEFAULT_MAX_GAP_PERIODS / sample_rate_hz``. Shorter gaps are filled (and marked
            invalid).

    Returns:
        the segments in time order (one if there is no long gap), each with ``valid`` set if
        any of its samples was filled in; attrs gain ``segment_index`` and ``segment_start_s``
        when the recording is split.
    """
    dt = 1.0 / recording.sample_rate_hz
    gap = _max_gap_s(recording, max_gap_s)
    n = len(recording)
    if n == 0:
        return [recording]
    cuts = np.flatnonzero(np.diff(recording.time_s) > gap) + 1
    bounds = [0, *cuts.tolist(), n]
    out = []
    for i, (a, b) in enumerate(itertools.pairwise(bounds)):
        seg = slice_recording(recording, a, b) if (a, b) != (0, n) else recording
        if not _on_grid(seg.time_s, dt):
            seg = _resample(seg, dt)
            if seg.valid is not None and bool(np.all(seg.valid)) and recording.valid is None:
                seg = replace(seg, valid=None)
        if len(bounds) > 2:
            attrs = {**seg.attrs, "segment_index": i, "segment_start_s": float(seg.time_s[0])}
            seg = replace(seg, attrs=attrs)
        out.append(seg)
    return out
