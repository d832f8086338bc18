"""Foot-contact detection from motor currents: the thesis's detectors and ours.

See ``docs/detection.md``. Every detector is a streaming core with explicit state
(:mod:`rimless.detect.stream`); :func:`detect` runs it offline or as the onboard node would.
"""

from rimless.detect.api import (
    METHODS,
    ONLINE_CALIBRATION_S,
    detect,
    recording_head,
    stream_input,
    thesis_front_end,
)
from rimless.detect.calibration import (
    Calibration,
    CalibrationResult,
    WheelCalibration,
    calibrate,
    calibrated_currents,
    load_calibration,
    save_calibration,
)
from rimless.detect.edges import refine_edges, snap_edges
from rimless.detect.machine import ResidualMachine
from rimless.detect.modelterms import gravity_shape, spoke_deviation_rad
from rimless.detect.ours import OursCore, decide_again, decide_offline
from rimless.detect.phasemap import PhaseMap
from rimless.detect.pooling import align_peer, pool_templates
from rimless.detect.result import DetectionResult, DetectionTraces
from rimless.detect.reversal import ReversalLevels
from rimless.detect.shortcontact import ShortContactFilter, short_contact_filter
from rimless.detect.stream import DelayLine, StreamingDetector, StreamInput, StreamOutput
from rimless.detect.template import classify_template, flat_level
from rimless.detect.thesis import (
    CalculatedCore,
    StaticCore,
    ThesisBackEnd,
    ThesisFrontEnd,
    ThesisSettings,
)
from rimless.detect.warmup import WarmUp

__all__ = [
    "METHODS",
    "ONLINE_CALIBRATION_S",
    "CalculatedCore",
    "Calibration",
    "CalibrationResult",
    "DelayLine",
    "DetectionResult",
    "DetectionTraces",
    "OursCore",
    "PhaseMap",
    "ResidualMachine",
    "ReversalLevels",
    "ShortContactFilter",
    "StaticCore",
    "StreamInput",
    "StreamOutput",
    "StreamingDetector",
    "ThesisBackEnd",
    "ThesisFrontEnd",
    "ThesisSettings",
    "WarmUp",
    "WheelCalibration",
    "align_peer",
    "calibrate",
    "calibrated_currents",
    "classify_template",
    "decide_again",
    "decide_offline",
    "detect",
    "flat_level",
    "gravity_shape",
    "load_calibration",
    "pool_templates",
    "recording_head",
    "refine_edges",
    "save_calibration",
    "short_contact_filter",
    "snap_edges",
    "spoke_deviation_rad",
    "stream_input",
    "thesis_front_end",
]
