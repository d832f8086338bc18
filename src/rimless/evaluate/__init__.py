"""Scoring contact detections against ground truth (simulator or video labels)."""

from rimless.evaluate.align import align_labels
from rimless.evaluate.metrics import (
    DEFAULT_MATCH_WINDOW_S,
    DEFAULT_MIN_AIR_S,
    ContactMetrics,
    Evaluation,
    evaluate,
    match_touchdowns,
    touchdown_onsets,
)

__all__ = [
    "DEFAULT_MATCH_WINDOW_S",
    "DEFAULT_MIN_AIR_S",
    "ContactMetrics",
    "Evaluation",
    "align_labels",
    "evaluate",
    "match_touchdowns",
    "touchdown_onsets",
]
