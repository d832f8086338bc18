"""Contact-detection metrics: per-sample scores, touchdown events and an error timeline.

Everything is counted only where contact is observable (the drive is enabled, thesis sect. 5.1,
case 4.1: an unpowered wheel's contact cannot show in its current).

Per-sample scores (contact = the positive class): accuracy, precision, recall, F1, balanced
accuracy (mean of recall and specificity), intersection over union (TP / (TP + FP + FN)).

Touchdowns are 0 -> 1 onsets (sample ``k`` with ``x[k - 1] == 0`` and ``x[k] == 1``, both
observable) that end an air phase of at least ``min_air_s`` (default 30 ms): a shorter loss of
contact is a foot bouncing or two spokes handing the load over (the simulator's truth shows
one at many synchronous-gait transfers), not the start of a stance, and no 100 Hz current can
show it. The same rule applies to true and detected onsets; the per-sample scores use the raw
contact. True and detected onsets are matched one to one within ``match_window_s`` (before or
after): the most pairs, and of those matchings the least total distance
(:func:`match_touchdowns`); the latency of a match is detected minus true onset time
(positive: late). Unmatched true onsets are missed touchdowns, unmatched detected onsets false
touchdowns. Undefined ratios (no positives, no touchdowns) are NaN.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from rimless._typing import ArrayLike, BoolArray, FloatArray, IntArray
from rimless.errors import RimlessError
from rimless.evaluate.errorkinds import ERROR_KINDS, error_kind_counts

__all__ = [
    "DEFAULT_MATCH_WINDOW_S",
    "DEFAULT_MIN_AIR_S",
    "ContactMetrics",
    "Evaluation",
    "evaluate",
    "match_touchdowns",
    "touchdown_onsets",
]

DEFAULT_MATCH_WINDOW_S = 0.25
"""A detected touchdown counts if within 250 ms of the true one: a quarter of a spoke period
at the fastest drive speed of interest (5 rad/s, n = 3: 0.42 s per spoke) would be tighter, a
full SG delay (250 ms, ERRATA 9) still counts as found, but late."""


DEFAULT_MIN_AIR_S = 0.03
"""Shortest air phase before an onset that makes it a touchdown, s: three samples at 100 Hz.
Spoke transfers and foot bounces (1-2 samples in the simulator's truth) are shorter; the
shortest air phase of a gait, a tripod wheel at 5 rad/s, lasts about 0.15 s."""


def _ratio(num: float, den: float) -> float:
    return float(num) / float(den) if den > 0 else math.nan


@dataclass(frozen=True, slots=True)
class ContactMetrics:
    """Scores of one wheel, or pooled over wheels (counts summed, latencies pooled)."""

    accuracy: float
    precision: float
    recall: float
    f1: float
    balanced_accuracy: float
    iou: float
    n_samples: int
    true_positive: int
    false_positive: int
    true_negative: int
    false_negative: int
    touchdowns_true: int
    touchdowns_matched: int
    touchdowns_missed: int
    touchdowns_false: int
    touchdown_recall: float
    false_touchdown_rate: float
    latency_ms_median: float
    latency_ms_p95: float

    def to_dict(self) -> dict[str, float | int | None]:
        """Plain data (JSON-ready; NaN becomes None)."""
        out: dict[str, float | int | None] = {}
        for key, value in asdict(self).items():
            out[key] = None if isinstance(value, float) and math.isnan(value) else value
        return out


@dataclass(frozen=True, slots=True)
class Evaluation:
    """The metrics of one detection against the truth.

    Attributes:
        per_wheel: motor id -> its metrics.
        pooled: all wheels together.
        error_timeline: motor id -> int8 per sample: +1 false contact, -1 missed contact,
            0 right or not observable (see ``observable``), like thesis fig. 5.8, 5.10, 5.11.
        observable: motor id -> the samples that were scored.
        latencies_ms: motor id -> latencies of the matched touchdowns, ms.
        error_kinds: motor id -> its wrong scored samples by kind and run length
            (:func:`rimless.evaluate.error_kind_counts`: a row per
            :data:`~rimless.evaluate.ERROR_KINDS`, a column per length bin).
    """

    per_wheel: Mapping[str, ContactMetrics]
    pooled: ContactMetrics
    error_timeline: Mapping[str, np.ndarray]
    observable: Mapping[str, BoolArray]
    latencies_ms: Mapping[str, FloatArray]
    error_kinds: Mapping[str, IntArray]

    def wrong_by_kind(self, motor_id: str | None = None) -> dict[str, int]:
        """Wrong scored samples per :data:`~rimless.evaluate.ERROR_KINDS` (any run length), of
        one wheel, or of all wheels (``None``)."""
        ids = sorted(self.error_kinds) if motor_id is None else [motor_id]
        total = np.zeros(len(ERROR_KINDS), dtype=np.int64)
        for k in ids:
            total += self.error_kinds[k].sum(axis=1)
        return {kind: int(v) for kind, v in zip(ERROR_KINDS, total.tolist(), strict=True)}

    def to_dict(self) -> dict[str, Any]:
        """Plain data: ``{"pooled": {...}, "per_wheel": {id: {...}}}``."""
        return {
            "pooled": self.pooled.to_dict(),
            "per_wheel": {k: v.to_dict() for k, v in sorted(self.per_wheel.items())},
        }


def touchdown_onsets(
    contact: ArrayLike, observable: ArrayLike | None = None, *, min_air_samples: int = 1
) -> IntArray:
    """Sample indices ``k`` of 0 -> 1 onsets with samples ``k - 1`` and ``k`` observable and at
    least ``min_air_samples`` samples of no contact before ``k`` (the start of the recording
    counts as air)."""
    x = np.asarray(contact) != 0
    on = np.zeros(x.shape, dtype=bool)
    on[1:] = x[1:] & ~x[:-1]
    if observable is not None:
        obs = np.asarray(observable, dtype=bool)
        on[1:] &= obs[1:] & obs[:-1]
        on[0] = False
    onsets = np.flatnonzero(on).astype(np.int64)
    if min_air_samples > 1 and onsets.size:
        index = np.arange(x.size, dtype=np.int64)
        last_contact = np.maximum.accumulate(np.where(x, index, -1))
        before = last_contact[onsets - 1]  # the last contact sample before each onset
        air = np.where(before < 0, onsets, onsets - 1 - before)
        onsets = onsets[air >= min_air_samples]
    return onsets


def match_touchdowns(
    true_onsets: ArrayLike, detected_onsets: ArrayLike, *, window_samples: float
) -> tuple[IntArray, IntArray]:
    """(true index, detected index) pairs of the best one-to-one matching within the window.

    Best: the most pairs within ``window_samples`` of each other, and among such matchings the
    least total distance (of equals, the one found first: earlier detected onsets). Both onset
    lists sorted. The matching is order-preserving: an optimal one always is, since uncrossing
    two crossed pairs keeps both within the window and adds no distance. Dynamic programming
    over the true onsets, each against the detected onsets within its window: linear in the
    number of onsets (times the square of the onsets one window holds).

    (Until 2026-12-22 each true onset took the earliest free detected onset within the window.
    Where a gait's onsets are closer than the window, e.g. six spokes at 4.5 rad/s, one missed
    touchdown then shifted every later match by one spoke period: latencies of 230 ms where the
    detector was within a sample.)
    """
    t = np.asarray(true_onsets, dtype=np.int64)
    d = np.asarray(detected_onsets, dtype=np.int64)
    for name, onsets in (("true_onsets", t), ("detected_onsets", d)):
        if onsets.ndim != 1 or (onsets.size > 1 and bool((np.diff(onsets) < 0).any())):
            raise RimlessError(f"match_touchdowns: {name} must be a sorted 1-D sequence")
    if not window_samples >= 0.0:
        raise RimlessError(f"match_touchdowns: window_samples must be >= 0, got {window_samples}")
    empty = np.zeros(0, dtype=np.int64)
    if t.size == 0 or d.size == 0:
        return empty, empty
    lo = np.searchsorted(d, t - window_samples, side="left").tolist()
    hi = np.searchsorted(d, t + window_samples, side="right").tolist()
    tl, dl = t.tolist(), d.tolist()
    # best[p]: (pairs, -distance, last pair) of the best matching of the true onsets so far
    # that uses detected onsets before p only; kept up to the last window's end (beyond it the
    # same as its last entry), non-decreasing in p
    best: list[tuple[int, int, int]] = [(0, 0, -1)]
    pair_true: list[int] = []
    pair_det: list[int] = []
    pair_prev: list[int] = []
    for i in range(t.size):
        a, b = lo[i], hi[i]
        if a >= b:
            continue
        while len(best) <= b:
            best.append(best[-1])
        extended = [
            (best[j][0] + 1, best[j][1] - abs(tl[i] - dl[j]), j, best[j][2]) for j in range(a, b)
        ]
        for pairs, neg_distance, j, prev in extended:
            pair = len(pair_true)
            pair_true.append(i)
            pair_det.append(j)
            pair_prev.append(prev)
            for p in range(j + 1, len(best)):
                if (pairs, neg_distance) <= best[p][:2]:
                    break  # (and every later p: non-decreasing)
                best[p] = (pairs, neg_distance, pair)
    out_t: list[int] = []
    out_d: list[int] = []
    pair = best[-1][2]
    while pair >= 0:
        out_t.append(pair_true[pair])
        out_d.append(pair_det[pair])
        pair = pair_prev[pair]
    return np.asarray(out_t[::-1], dtype=np.int64), np.asarray(out_d[::-1], dtype=np.int64)


@dataclass(slots=True)
class _Counts:
    tp: int = 0
    fp: int = 0
    tn: int = 0
    fn: int = 0
    td_true: int = 0
    td_matched: int = 0
    td_det: int = 0

    def add(self, other: _Counts) -> None:
        for name in ("tp", "fp", "tn", "fn", "td_true", "td_matched", "td_det"):
            setattr(self, name, getattr(self, name) + getattr(other, name))

    def metrics(self, latencies_ms: FloatArray) -> ContactMetrics:
        tp, fp, tn, fn = self.tp, self.fp, self.tn, self.fn
        n = tp + fp + tn + fn
        precision = _ratio(tp, tp + fp)
        recall = _ratio(tp, tp + fn)
        specificity = _ratio(tn, tn + fp)
        rates = [r for r in (recall, specificity) if not math.isnan(r)]
        f1 = _ratio(2 * tp, 2 * tp + fp + fn)
        missed = self.td_true - self.td_matched
        false = self.td_det - self.td_matched
        lat = latencies_ms
        return ContactMetrics(
            accuracy=_ratio(tp + tn, n),
            precision=precision,
            recall=recall,
            f1=f1,
            balanced_accuracy=float(np.mean(rates)) if rates else math.nan,
            iou=_ratio(tp, tp + fp + fn),
            n_samples=n,
            true_positive=tp,
            false_positive=fp,
            true_negative=tn,
            false_negative=fn,
            touchdowns_true=self.td_true,
            touchdowns_matched=self.td_matched,
            touchdowns_missed=missed,
            touchdowns_false=false,
            touchdown_recall=_ratio(self.td_matched, self.td_true),
            false_touchdown_rate=_ratio(false, self.td_true),
            latency_ms_median=float(np.median(lat)) if lat.size else math.nan,
            latency_ms_p95=float(np.percentile(lat, 95)) if lat.size else math.nan,
        )


def evaluate(
    truth: Mapping[str, ArrayLike],
    detected: Mapping[str, ArrayLike],
    *,
    sample_rate_hz: float,
    observable: Mapping[str, ArrayLike] | None = None,
    match_window_s: float = DEFAULT_MATCH_WINDOW_S,
    min_air_s: float = DEFAULT_MIN_AIR_S,
) -> Evaluation:
    """Score detected contacts against the truth, per wheel and pooled.

    Args:
        truth: motor id -> 0/1 true contact, on the samples of ``detected`` (labels on another
            time base: :func:`~rimless.evaluate.align_labels` first).
        detected: motor id -> 0/1 detected contact. Every id of ``truth`` must be there.
        sample_rate_hz: sample rate, Hz (latencies and the match window).
        observable: motor id -> bool per sample, where contact is observable (drive enabled);
            ``None``: everywhere.
        match_window_s: largest distance between a true and a detected touchdown that still
            matches, s.
        min_air_s: shortest air phase before an onset that makes it a touchdown, s (module
            docstring); 0 counts every 0 -> 1 onset.
    """
    if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0):
        raise RimlessError(f"sample_rate_hz: must be positive, got {sample_rate_hz}")
    if not match_window_s >= 0.0:
        raise RimlessError(f"match_window_s: must be >= 0, got {match_window_s}")
    if not truth:
        raise RimlessError("evaluate: no ground truth wheels")
    window = match_window_s * sample_rate_hz
    min_air = max(1, round(min_air_s * sample_rate_hz))
    per_wheel: dict[str, ContactMetrics] = {}
    timeline: dict[str, np.ndarray] = {}
    obs_out: dict[str, BoolArray] = {}
    lat_out: dict[str, FloatArray] = {}
    kinds_out: dict[str, IntArray] = {}
    pooled = _Counts()
    for motor_id in sorted(truth):
        if motor_id not in detected:
            raise RimlessError(f"evaluate: no detection for wheel {motor_id}")
        t = np.asarray(truth[motor_id]) != 0
        d = np.asarray(detected[motor_id]) != 0
        if t.shape != d.shape or t.ndim != 1:
            raise RimlessError(
                f"evaluate: wheel {motor_id}: truth {t.shape} and detection {d.shape} differ"
            )
        if observable is not None and motor_id in observable:
            obs = np.asarray(observable[motor_id], dtype=bool)
            if obs.shape != t.shape:
                raise RimlessError(f"evaluate: wheel {motor_id}: observable has shape {obs.shape}")
        else:
            obs = np.ones(t.shape, dtype=bool)
        c = _Counts(
            tp=int(np.count_nonzero(t & d & obs)),
            fp=int(np.count_nonzero(~t & d & obs)),
            tn=int(np.count_nonzero(~t & ~d & obs)),
            fn=int(np.count_nonzero(t & ~d & obs)),
        )
        on_t = touchdown_onsets(t, obs, min_air_samples=min_air)
        on_d = touchdown_onsets(d, obs, min_air_samples=min_air)
        mi, mj = match_touchdowns(on_t, on_d, window_samples=window)
        c.td_true, c.td_det, c.td_matched = int(on_t.size), int(on_d.size), int(mi.size)
        lat = (on_d[mj] - on_t[mi]).astype(np.float64) * (1000.0 / sample_rate_hz)
        per_wheel[motor_id] = c.metrics(lat)
        pooled.add(c)
        err = np.zeros(t.shape, dtype=np.int8)
        err[d & ~t & obs] = 1
        err[~d & t & obs] = -1
        timeline[motor_id] = err
        obs_out[motor_id] = obs
        lat_out[motor_id] = lat
        kinds_out[motor_id] = error_kind_counts(t, d, obs)
    all_lat = np.concatenate([lat_out[k] for k in sorted(lat_out)])
    return Evaluation(
        per_wheel=MappingProxyType(per_wheel),
        pooled=pooled.metrics(all_lat),
        error_timeline=MappingProxyType(timeline),
        observable=MappingProxyType(obs_out),
        latencies_ms=MappingProxyType(lat_out),
        error_kinds=MappingProxyType(kinds_out),
    )
