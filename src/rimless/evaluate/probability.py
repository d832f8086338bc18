"""Scoring contact probabilities against ground truth: Brier score, log loss, reliability.

A detector's ``probability`` is useful to a state estimator only if it is calibrated: of the
samples given ``p ~ 0.8``, about 80 % should be in contact. :func:`probability_scores` pools
every wheel's observable samples and returns the Brier score (mean squared error of ``p``
against the 0/1 truth; the 0/1 decision's own Brier score is its error rate), the log loss
(probabilities clipped to ``[LOG_LOSS_EPS, 1 - LOG_LOSS_EPS]``) and a reliability table (mean
``p`` and the fraction in contact per bin of ``p``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rimless._typing import ArrayLike
from rimless.errors import RimlessError

__all__ = ["LOG_LOSS_EPS", "ProbabilityScores", "ReliabilityBin", "probability_scores"]

LOG_LOSS_EPS = 1e-6
"""Probabilities are clipped to ``[eps, 1 - eps]`` for the log loss (a certain mistake would
make it infinite)."""


@dataclass(frozen=True, slots=True)
class ReliabilityBin:
    """Samples whose probability is in ``[low, high)`` (the last bin includes 1)."""

    low: float
    high: float
    n_samples: int
    mean_probability: float
    contact_fraction: float


@dataclass(frozen=True, slots=True)
class ProbabilityScores:
    """Calibration of a contact probability, pooled over wheels (module docstring).

    Attributes:
        n_samples: observable samples scored.
        brier: mean of ``(p - truth)^2``.
        brier_decision: the same for the 0/1 decision, if given (its error rate).
        log_loss: mean of ``-log p`` where in contact, ``-log (1 - p)`` where not.
        reliability: one entry per non-empty bin of ``p``.
    """

    n_samples: int
    brier: float
    brier_decision: float | None
    log_loss: float
    reliability: tuple[ReliabilityBin, ...]

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON."""
        return {
            "n_samples": self.n_samples,
            "brier": self.brier,
            "brier_decision": self.brier_decision,
            "log_loss": self.log_loss,
            "reliability": [
                {
                    "low": b.low,
                    "high": b.high,
                    "n_samples": b.n_samples,
                    "mean_probability": b.mean_probability,
                    "contact_fraction": b.contact_fraction,
                }
                for b in self.reliability
            ],
        }


def probability_scores(
    truth: Mapping[str, ArrayLike],
    probability: Mapping[str, ArrayLike],
    *,
    observable: Mapping[str, ArrayLike] | None = None,
    decision: Mapping[str, ArrayLike] | None = None,
    bins: int = 10,
) -> ProbabilityScores:
    """Score ``probability`` (motor id -> P(contact) per sample) against ``truth`` (0/1).

    ``observable`` (motor id -> bool per sample) restricts the samples, as in
    :func:`~rimless.evaluate.evaluate`; ``decision`` (motor id -> 0/1) adds its Brier score
    for comparison; ``bins`` equal-width bins of ``p`` form the reliability table.
    """
    if not truth:
        raise RimlessError("probability_scores: no ground truth wheels")
    if bins < 1:
        raise RimlessError(f"probability_scores: bins must be >= 1, got {bins}")
    ps: list[np.ndarray] = []
    ts: list[np.ndarray] = []
    ds: list[np.ndarray] = []
    for motor_id in sorted(truth):
        if motor_id not in probability:
            raise RimlessError(f"probability_scores: no probability for wheel {motor_id}")
        t = (np.asarray(truth[motor_id]) != 0).astype(np.float64)
        p = np.asarray(probability[motor_id], dtype=np.float64)
        if p.shape != t.shape or t.ndim != 1:
            raise RimlessError(
                f"probability_scores: wheel {motor_id}: truth {t.shape} and probability "
                f"{p.shape} differ"
            )
        if not np.all((p >= 0.0) & (p <= 1.0)):
            raise RimlessError(f"probability_scores: wheel {motor_id}: probability outside [0, 1]")
        obs = np.ones(t.shape, dtype=bool)
        if observable is not None and motor_id in observable:
            obs = np.asarray(observable[motor_id], dtype=bool)
        ps.append(p[obs])
        ts.append(t[obs])
        if decision is not None:
            ds.append((np.asarray(decision[motor_id]) != 0)[obs].astype(np.float64))
    p_all = np.concatenate(ps)
    t_all = np.concatenate(ts)
    n = int(p_all.size)
    if n == 0:
        raise RimlessError("probability_scores: no observable samples")
    brier = float(np.mean((p_all - t_all) ** 2))
    brier_dec = None if decision is None else float(np.mean((np.concatenate(ds) - t_all) ** 2))
    clipped = np.clip(p_all, LOG_LOSS_EPS, 1.0 - LOG_LOSS_EPS)
    log_loss = float(-np.mean(t_all * np.log(clipped) + (1.0 - t_all) * np.log1p(-clipped)))
    idx = np.minimum((p_all * bins).astype(np.int64), bins - 1)
    counts = np.bincount(idx, minlength=bins)
    sum_p = np.bincount(idx, p_all, minlength=bins)
    sum_t = np.bincount(idx, t_all, minlength=bins)
    table = tuple(
        ReliabilityBin(
            low=b / bins,
            high=(b + 1) / bins,
            n_samples=int(counts[b]),
            mean_probability=float(sum_p[b] / counts[b]),
            contact_fraction=float(sum_t[b] / counts[b]),
        )
        for b in range(bins)
        if counts[b]
    )
    return ProbabilityScores(
        n_samples=n, brier=brier, brier_decision=brier_dec, log_loss=log_loss, reliability=table
    )
