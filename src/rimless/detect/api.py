"""``detect()``: run one of the detectors over a recording, offline or as the onboard node would.

Calibration when none is given (the scale, offset and angle reference of a real rover are
unknown, ERRATA scale check): offline, :func:`~rimless.detect.calibrate` on the recording itself
(offline may look ahead); online, the thesis detectors calibrate on the first
``ONLINE_CALIBRATION_S`` seconds and publish no contact before that, while "ours" adapts from
its first samples on (:mod:`rimless.detect.ours`). A calibration that does not know this
recording's angle references (they change at every power-up) gets them estimated the same way.
"""

from __future__ import annotations

from dataclasses import replace
from types import MappingProxyType

import numpy as np

from rimless.detect.calibration import Calibration, WheelCalibration, calibrate
from rimless.detect.ours import OursCore
from rimless.detect.result import DetectionResult, DetectionTraces
from rimless.detect.stream import StreamInput, StreamOutput
from rimless.detect.thesis import ThesisBackEnd, ThesisFrontEnd, ThesisSettings, static_bounds
from rimless.errors import RimlessError
from rimless.params import Params, load_params
from rimless.recording import MotorTrace, Recording

__all__ = ["METHODS", "ONLINE_CALIBRATION_S", "detect", "recording_head", "stream_input"]

METHODS = ("ours", "static", "calculated")
ONLINE_CALIBRATION_S = 5.0


def stream_input(recording: Recording) -> StreamInput:
    """The recording's motors as ``(samples, motors)`` arrays, in ``motor_ids`` order."""
    ids = recording.motor_ids
    tr = [recording.motors[i] for i in ids]
    return StreamInput(
        current_a=np.column_stack([t.current_a for t in tr]).astype(np.float64),
        position_rad=np.column_stack([t.position_rad for t in tr]).astype(np.float64),
        velocity_rad_s=np.column_stack([t.velocity_rad_s for t in tr]).astype(np.float64),
        enabled=np.column_stack([recording.observable(i) for i in ids]),
    )


def recording_head(recording: Recording, samples: int) -> Recording:
    """The first ``samples`` samples of a recording (same source)."""
    sl = slice(0, samples)

    def cut(t: MotorTrace) -> MotorTrace:
        return MotorTrace(
            current_a=t.current_a[sl],
            position_rad=t.position_rad[sl],
            velocity_rad_s=t.velocity_rad_s[sl],
            enabled=None if t.enabled is None else t.enabled[sl],
        )

    return Recording(
        time_s=recording.time_s[sl],
        sample_rate_hz=recording.sample_rate_hz,
        motors={k: cut(v) for k, v in recording.motors.items()},
        valid=None if recording.valid is None else recording.valid[sl],
        source=recording.source,
    )


def _offline(core: OursCore | ThesisBackEnd, out: StreamOutput) -> StreamOutput:
    tail = core.flush()
    d = core.delay_samples
    n = len(out)

    def join(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.concatenate([a[d:], b], axis=0)[:n]

    return StreamOutput(
        join(out.contact, tail.contact),
        join(out.probability, tail.probability),
        join(out.filtered_current_a, tail.filtered_current_a),
        join(out.free_current_a, tail.free_current_a),
        join(out.contact_current_a, tail.contact_current_a),
    )


def detect(
    recording: Recording,
    *,
    method: str = "ours",
    online: bool = False,
    params: Params | None = None,
    calibration: Calibration | None = None,
    variant: str = "physical",
    settings: ThesisSettings | None = None,
) -> DetectionResult:
    """Contact decisions per wheel.

    Args:
        recording: the recording.
        method: "ours" (default), "static" (eq. 4.2) or "calculated" (eq. 3.32-3.33).
        online: False: the decision about each sample (offline, may look ahead). True: what
            the streaming detector had published when each sample arrived (its delay shows).
        params: rover parameters (default: the embedded SCOUT set).
        calibration: scale, offset, friction, angle references; None: self-calibrate (module
            docstring).
        variant: model variant of the thesis detectors ("physical" or "thesis").
        settings: the thesis detectors' settings.
    """
    if method not in METHODS:
        raise RimlessError(f"method: must be one of {', '.join(METHODS)}, got {method!r}")
    params = load_params(None) if params is None else params
    settings = ThesisSettings() if settings is None else settings
    ids = recording.motor_ids
    block = stream_input(recording)
    dt = 1.0 / recording.sample_rate_hz
    n_rows = len(recording)
    warm = min(round(ONLINE_CALIBRATION_S * recording.sample_rate_hz), n_rows)

    def fit(rec: Recording) -> Calibration:
        return calibrate([rec], params=params, variant=variant).calibration

    if method == "ours":
        wheels: list[WheelCalibration] | None = None
        refs: list[float | None] = [None] * len(ids)
        if calibration is None and not online:
            calibration = fit(recording)
        if calibration is not None:
            wheels = [calibration.wheels.get(i, WheelCalibration()) for i in ids]
            refs = [calibration.angle_reference(i, recording.source) for i in ids]
        ours = OursCore(params, ids, delta_s=dt, wheels=wheels, angle_references_rad=refs)
        core: OursCore | ThesisBackEnd = ours
        out = ours.process(block)
        delay = 0
    else:
        if calibration is None:
            calibration = fit(recording if not online else recording_head(recording, warm))
        elif any(calibration.angle_reference(i, recording.source) is None for i in ids):
            found = fit(recording if not online else recording_head(recording, warm))
            calibration = replace(calibration, angle_references=found.angle_references)
        else:
            warm = 0
        if calibration is not None and not online:
            warm = 0
        wheels = [calibration.wheels.get(i, WheelCalibration()) for i in ids]
        refs_arr = np.array([calibration.angle_reference(i, recording.source) or 0.0 for i in ids])
        front = ThesisFrontEnd(
            params, ids, wheels, refs_arr, settings=settings, variant=variant, delta_s=dt
        )
        typical = np.median(block.velocity_rad_s, axis=0)
        bounds = static_bounds(
            params,
            ids,
            wheels,
            typical_velocity_rad_s=typical,
            variant=variant,
            half_width=settings.static_half_width,
        )
        back = ThesisBackEnd(method, settings, bounds=bounds)
        core = back
        if online:
            out = back.process(*front.stream(block))
            delay = front.delay_samples + core.delay_samples
            if warm:
                out.contact[:warm] = 0
                out.probability[:warm] = 0.0
        else:
            out = back.process(*front.offline(block))
            delay = front.delay_samples + back.delay_samples
    if not online:
        out = _offline(core, out)
    contact = {mid: np.ascontiguousarray(out.contact[:, j]) for j, mid in enumerate(ids)}
    prob = {mid: np.ascontiguousarray(out.probability[:, j]) for j, mid in enumerate(ids)}
    traces = {
        mid: DetectionTraces(
            filtered_current_a=np.ascontiguousarray(out.filtered_current_a[:, j]),
            free_current_a=np.ascontiguousarray(out.free_current_a[:, j]),
            contact_current_a=np.ascontiguousarray(out.contact_current_a[:, j]),
        )
        for j, mid in enumerate(ids)
    }
    return DetectionResult(
        method=method,
        online=online,
        delay_samples=delay,
        time_s=recording.time_s,
        contact=MappingProxyType(contact),
        probability=MappingProxyType(prob),
        traces=MappingProxyType(traces),
    )
