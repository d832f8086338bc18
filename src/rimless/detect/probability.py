"""Contact probability of ``ours``: its published decision, tempered by the sample's evidence.

Bayes' rule per sample and wheel, two hypotheses (air, contact):

- prior: the published decision, wrong with the probability ``LAYER_ERROR`` of the layer that
  published it (the warm-up's provisional evidence, the gait-phase map, the per-sample state
  machine);
- likelihood of the direction-normalised residual ``y = sgn(w) (I - b)``: in the air
  ``N(0, s^2)`` with ``s = th / K_SIGMA`` (the band ``+-th`` is ``K_SIGMA`` of it); in contact
  anywhere on the gravity curve, which sweeps ``[-A_c, A_c]`` (``A_c = A /
  AMPLITUDE_QUANTILE``): a uniform density blurred by the same noise, held at its edge value
  beyond (impact peaks); where the contact hypothesis predicts a value (the gait-phase
  template where the map is published and labels contact, ~0 while the state machine holds
  contact through the band with the foot upright) an even mixture of that prediction and the
  curve;
- the log likelihood ratio counts with ``EVIDENCE_WEIGHT`` (< 1): the residuals of successive
  samples are not independent (the residual is a mean over up to four samples, and ripple and
  model error are correlated), so one sample is worth less than independent Gaussian noise
  would make it.

So a residual far out of the band makes contact near certain whatever the layer; one in the
band lowers a contact decision's probability where the contact hypothesis does not predict
it. During the warm-up ``b`` is unknown and the residual says nothing: the layer's prior.
The decision stays the layer's (``p > 0.5`` agrees with it on 98.5 % of the benchmark suite's
driving samples); docs/detection.md has the calibration measured on the held-out suite.
"""

from __future__ import annotations

import math

__all__ = ["EVIDENCE_WEIGHT", "LAYER_ERROR", "contact_probability"]

LAYER_ERROR = {"warm-up": 0.26, "map": 0.11, "machine": 0.23}
"""Probability that the layer's published decision is wrong: its error rate on the benchmark
suite's driving cases, both current gains pooled (measured 2026-12-13 evening,
docs/detection.md)."""
EVIDENCE_WEIGHT = 0.5
"""Weight of one sample's log likelihood ratio (module docstring; 1 would treat successive
residuals as independent: on the generalization suite the Brier score is 0.085 at 1, 0.080 at
1/2, 0.089 with the prior alone; on the benchmark suite's driving cases 0.127, 0.120, 0.124)."""

_SQRT_2PI = math.sqrt(2.0 * math.pi)
_SQRT_2 = math.sqrt(2.0)
_FLAT_SIGMAS = 6.0  # erfc(6 / sqrt 2) / 2 ~ 1e-9


def contact_probability(
    decision: int,
    *,
    prior_error: float,
    residual: float | None,
    band: float,
    amplitude: float,
    k_sigma: float,
    amplitude_quantile: float,
    expected: float | None = None,
) -> float:
    """P(contact) of one sample (module docstring); ``residual`` None: the prior alone.

    ``expected``: the residual the contact hypothesis predicts for this sample (the gait-phase
    template where the map is published and labels contact; 0 while the state machine holds
    contact through the band with the foot upright), else None (any value on the gravity
    curve).
    """
    prior = 1.0 - prior_error if decision else prior_error
    if residual is None or band <= 0.0:
        return prior
    s = band / k_sigma
    z = residual / s
    # (log densities up to the common -log(sqrt(2 pi) s), which cancels in the ratio)
    log_air = -0.5 * z * z
    # contact, anywhere on the gravity curve: uniform on [-a_c, a_c] blurred by N(0, s^2);
    # beyond a_c (impact peaks exceed the amplitude quantile) held at its edge value, so
    # far-out residuals are contact
    a_c = max(amplitude, band) / amplitude_quantile
    y = max(-a_c, min(a_c, residual))
    if abs(y) < a_c - _FLAT_SIGMAS * s:
        mass = 1.0  # the blur leaves the uniform's height within 1e-9 here
    else:
        cdf_hi = 0.5 * math.erfc((y - a_c) / (_SQRT_2 * s))
        cdf_lo = 0.5 * math.erfc((y + a_c) / (_SQRT_2 * s))
        mass = max(cdf_hi - cdf_lo, 1e-300)
    # the curve's density times sqrt(2 pi) s, in logs
    log_curve = math.log(mass * _SQRT_2PI * s / (2.0 * a_c))
    if expected is None:
        log_contact = log_curve
    else:
        # an even mixture with the prediction, to within the same noise (log-sum-exp)
        z_c = (residual - expected) / s
        log_pred = -0.5 * z_c * z_c
        top = max(log_pred, log_curve)
        log_contact = top + math.log(
            0.5 * math.exp(log_pred - top) + 0.5 * math.exp(log_curve - top)
        )
    # the log odds of air against contact, bounded so exp cannot overflow
    log_odds = EVIDENCE_WEIGHT * (log_air - log_contact) + math.log((1.0 - prior) / prior)
    return 1.0 / (1.0 + math.exp(min(max(log_odds, -700.0), 700.0)))
