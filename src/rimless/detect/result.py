"""Result objects of :func:`rimless.detect.detect`."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from rimless._typing import FloatArray, UInt8Array

__all__ = [
    "LAYER_EDGES",
    "LAYER_HELD",
    "LAYER_MACHINE",
    "LAYER_MAP",
    "LAYER_NAMES",
    "LAYER_WARM_UP",
    "DetectionResult",
    "DetectionTraces",
]

LAYER_MACHINE, LAYER_MAP, LAYER_WARM_UP, LAYER_HELD, LAYER_EDGES = 0, 1, 2, 3, 4
"""What published each decision of ``ours`` (:attr:`DetectionTraces.layer`,
:attr:`rimless.detect.ours.OursCore.last_layers`): the state machine, the gait-phase map, the
warm-up, or nothing (a disabled drive: the last decision held); offline also the edge
refinement (:func:`rimless.detect.ours.decide_offline`: a decision it moved)."""
LAYER_NAMES = ("machine", "map", "warm-up", "held", "edges")
"""The names of the ``LAYER_*`` codes, indexed by code (the first three are also the keys of
their error rates in :data:`rimless.detect.probability.LAYER_ERROR`)."""


@dataclass(frozen=True, slots=True)
class DetectionTraces:
    """Signals behind a detection, for plots, in the recording's current scale.

    Attributes:
        filtered_current_a: the current the detector compared (SG-filtered for the thesis
            detectors; for "ours" the direction-normalised residual ``sgn(w) (I - b)``,
            averaged over as few samples as the noise needs, put back on the air level ``b``),
            A.
        free_current_a: expected free-wheel current I_f (calibrated), A.
        contact_current_a: expected contact current I_c (calibrated), A.
        static_lower_a: Static-Detection only: the tube's lower bound b_l per sample (eq.
            4.2, thesis fig. 5.3), A; NaN where an online detector is not calibrated yet;
            None for the other detectors.
        static_upper_a: likewise the upper bound b_u, A.
        layer: "ours" only (else None): what published each decision, a
            ``LAYER_*`` code (names in :data:`LAYER_NAMES`): the state
            machine, the gait-phase map, the warm-up, a disabled drive's held decision, or
            (offline) the edge refinement that moved it.
    """

    filtered_current_a: FloatArray
    free_current_a: FloatArray
    contact_current_a: FloatArray
    static_lower_a: FloatArray | None = None
    static_upper_a: FloatArray | None = None
    layer: UInt8Array | None = None


@dataclass(frozen=True, slots=True)
class DetectionResult:
    """Contact decisions of one detector on one recording.

    Attributes:
        method: "ours", "static" or "calculated".
        online: True: ``contact[k]`` is what the streaming detector had published when
            sample ``k`` arrived (its delay shows as latency); False: the decision about
            sample ``k`` (offline, may look ahead).
        delay_samples: the streaming form's fixed delay, samples.
        time_s: sample times, s.
        contact: motor id -> 0/1 per sample.
        probability: motor id -> contact probability per sample.
        traces: motor id -> signals for plots (aligned with ``contact`` in offline form; in
            online form, as published).
    """

    method: str
    online: bool
    delay_samples: int
    time_s: FloatArray
    contact: Mapping[str, UInt8Array]
    probability: Mapping[str, FloatArray]
    traces: Mapping[str, DetectionTraces]
