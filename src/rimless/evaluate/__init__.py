"""Scoring contact detections against ground truth (simulator or video labels)."""

from rimless.evaluate.align import align_labels
from rimless.evaluate.errorkinds import ERROR_KINDS, ERROR_LENGTHS_SAMPLES, error_kind_counts
from rimless.evaluate.metrics import (
    DEFAULT_MATCH_WINDOW_S,
    DEFAULT_MIN_AIR_S,
    ContactMetrics,
    Evaluation,
    evaluate,
    match_touchdowns,
    touchdown_onsets,
)
from rimless.evaluate.probability import (
    LOG_LOSS_EPS,
    ProbabilityScores,
    ReliabilityBin,
    probability_scores,
)
from rimless.evaluate.truthmap import TRUTH_MAP_BINS, truth_phase_labels, truth_phase_map

__all__ = [
    "DEFAULT_MATCH_WINDOW_S",
    "DEFAULT_MIN_AIR_S",
    "ERROR_KINDS",
    "ERROR_LENGTHS_SAMPLES",
    "LOG_LOSS_EPS",
    "TRUTH_MAP_BINS",
    "ContactMetrics",
    "Evaluation",
    "ProbabilityScores",
    "ReliabilityBin",
    "align_labels",
    "error_kind_counts",
    "evaluate",
    "match_touchdowns",
    "probability_scores",
    "touchdown_onsets",
    "truth_phase_labels",
    "truth_phase_map",
]
