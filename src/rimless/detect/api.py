"""``detect()``: run one of the detectors over a recording, offline or as the onboard node would.

Calibration when none is given (the scale, offset and angle reference of a real rover are
unknown, ERRATA scale check): offline, :func:`~rimless.detect.calibrate` on the recording itself
(offline may look ahead); online, the thesis detectors calibrate each wheel after a short
warm-up (``ThesisSettings.warmup_samples`` moving samples, 1 s at 100 Hz, and one spoke period
turned: :data:`ONLINE_CALIBRATION_S`) and publish no contact before that, then keep adapting
slowly (:mod:`rimless.detect.adaptive`), while "ours" adapts from its first samples on
(:mod:`rimless.detect.ours`: scale-free, it needs no calibration and none is fitted for it;
offline, what its gait-phase map did not publish online is decided again with what the whole
recording taught it, :func:`~rimless.detect.ours.decide_offline`). A calibration that does not
know this recording's angle references (they change at every power-up) gets them estimated the
same way (offline on the recording, online at the warm-up; the rest of the calibration is then
kept).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from types import MappingProxyType

import numpy as np

from rimless._typing import FloatArray
from rimless.detect.adaptive import OnlineCalibrator
from rimless.detect.calibration import Calibration, WheelCalibration, calibrate
from rimless.detect.ours import OursCore, decide_offline
from rimless.detect.result import DetectionResult, DetectionTraces
from rimless.detect.stream import StreamInput, StreamOutput
from rimless.detect.thesis import ThesisBackEnd, ThesisFrontEnd, ThesisSettings, static_bounds
from rimless.errors import RimlessError
from rimless.params import Params, load_params
from rimless.recording import MotorTrace, Recording

__all__ = [
    "METHODS",
    "ONLINE_CALIBRATION_S",
    "detect",
    "recording_head",
    "stream_input",
    "thesis_front_end",
]

METHODS = ("ours", "static", "calculated")
ONLINE_CALIBRATION_S = 1.0
"""The online thesis detectors' shortest warm-up at 100 Hz, s: ``ThesisSettings.warmup_samples``
moving samples (and at least one spoke period turned) before a wheel is calibrated."""


_STACK_ROWS = 65536  # rows per block when stacking the columns (the writes stay in cache)


def _owner(x: np.ndarray) -> object:
    while isinstance(x.base, np.ndarray):
        x = x.base
    return x if x.base is None else x.base


def _side_by_side(columns: Sequence[np.ndarray]) -> FloatArray | None:
    """The columns as a read-only ``(n, len(columns))`` view, if they are equally spaced
    float64 rows of one array (as :func:`rimless.io.read_recording` reads them); else None."""
    c0 = columns[0]
    if c0.dtype != np.float64 or len(columns) < 2:
        return None
    base = c0.__array_interface__["data"][0]
    spacing = columns[1].__array_interface__["data"][0] - base
    owner = _owner(c0)
    for j, c in enumerate(columns):
        if (
            c.dtype != np.float64
            or c.strides != c0.strides
            or c.__array_interface__["data"][0] != base + j * spacing
            or _owner(c) is not owner
        ):
            return None
    return np.lib.stride_tricks.as_strided(
        c0, shape=(c0.shape[0], len(columns)), strides=(c0.strides[0], spacing), writeable=False
    )


def _stack_columns(columns: Sequence[np.ndarray]) -> FloatArray:
    """``np.column_stack(columns)`` as float64, written block of rows by block of rows; a
    read-only view instead when the columns already lie side by side in one array."""
    if not columns or any(np.ndim(c) != 1 for c in columns):
        return np.column_stack(columns).astype(np.float64, copy=False)
    n = columns[0].shape[0]
    if any(c.shape[0] != n for c in columns):
        return np.column_stack(columns).astype(np.float64, copy=False)  # its own error
    view = _side_by_side(columns) if n else None
    if view is not None:
        return view
    out = np.empty((n, len(columns)), dtype=np.float64)
    for a in range(0, n, _STACK_ROWS):
        b = a + _STACK_ROWS
        for j, c in enumerate(columns):
            out[a:b, j] = c[a:b]
    return out


def stream_input(recording: Recording) -> StreamInput:
    """The recording's motors as ``(samples, motors)`` arrays, in ``motor_ids`` order.

    The float arrays are read-only views of the recording's own traces when these lie side by
    side in one array (a recording read by :func:`rimless.io.read_recording`), else copies.
    """
    ids = recording.motor_ids
    tr = [recording.motors[i] for i in ids]
    return StreamInput(
        current_a=_stack_columns([t.current_a for t in tr]),
        position_rad=_stack_columns([t.position_rad for t in tr]),
        velocity_rad_s=_stack_columns([t.velocity_rad_s for t in tr]),
        enabled=np.column_stack([recording.observable(i) for i in ids]),
    )


def thesis_front_end(
    params: Params,
    motor_ids: Sequence[str],
    calibration: Calibration,
    source: str,
    *,
    sample_rate_hz: float,
    settings: ThesisSettings | None = None,
    variant: str = "physical",
) -> ThesisFrontEnd:
    """The thesis detectors' front end (filters, calibrated model) for a known calibration.

    Wheels the calibration does not name get the neutral :class:`WheelCalibration`, angle
    references it does not know for ``source`` are 0. Pair it with a
    :class:`~rimless.detect.ThesisBackEnd` (decision and short-contact filter).
    """
    wheels = [calibration.wheels.get(i, WheelCalibration()) for i in motor_ids]
    refs = np.array([calibration.angle_reference(i, source) or 0.0 for i in motor_ids])
    return ThesisFrontEnd(
        params,
        motor_ids,
        wheels,
        refs,
        settings=ThesisSettings() if settings is None else settings,
        variant=variant,
        delta_s=1.0 / sample_rate_hz,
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

    def fit(rec: Recording) -> Calibration:
        return calibrate([rec], params=params, variant=variant).calibration

    if method == "ours":
        # (scale-free: a calibration, if given, is passed on, and none is fitted for it)
        wheels: list[WheelCalibration] | None = None
        refs: list[float | None] = [None] * len(ids)
        if calibration is not None:
            wheels = [calibration.wheels.get(i, WheelCalibration()) for i in ids]
            refs = [calibration.angle_reference(i, recording.source) for i in ids]
        ours = OursCore(params, ids, delta_s=dt, wheels=wheels, angle_references_rad=refs)
        core: OursCore | ThesisBackEnd = ours
        out = ours.process(block) if online else decide_offline(ours, block)
        delay = 0
    else:
        tube: tuple[np.ndarray, np.ndarray] | None = None
        if online:
            out, delay, tube = _thesis_online(
                recording, block, method, params, calibration, variant, settings
            )
        else:
            if calibration is None:
                calibration = fit(recording)
            elif any(calibration.angle_reference(i, recording.source) is None for i in ids):
                found = fit(recording)
                calibration = replace(calibration, angle_references=found.angle_references)
            front = thesis_front_end(
                params,
                ids,
                calibration,
                recording.source,
                sample_rate_hz=recording.sample_rate_hz,
                settings=settings,
                variant=variant,
            )
            back = ThesisBackEnd(method, settings, bounds=_no_tube(len(ids)))
            if method == "static":
                typical = np.median(block.velocity_rad_s, axis=0)
                lo, hi = static_bounds(
                    params,
                    ids,
                    front.wheels,
                    typical_velocity_rad_s=typical,
                    variant=variant,
                    half_width=settings.static_half_width,
                )
                back = ThesisBackEnd(method, settings, bounds=(lo, hi))
                shape = (n_rows, len(ids))
                tube = (np.broadcast_to(lo, shape), np.broadcast_to(hi, shape))
            out = back.whole(*front.offline(block))
            delay = front.delay_samples + back.delay_samples
        return _result(method, online, delay, recording, out, tube)
    if not online:
        out = _offline(core, out)
    return _result(method, online, delay, recording, out, layers=ours.last_layers)


def _result(
    method: str,
    online: bool,
    delay: int,
    recording: Recording,
    out: StreamOutput,
    tube: tuple[np.ndarray, np.ndarray] | None = None,
    *,
    layers: np.ndarray | None = None,
) -> DetectionResult:
    """The per-wheel result from ``(rows, motors)`` outputs (and the Static tube, or ours'
    publishing layers, if any)."""
    ids = recording.motor_ids
    cols = {k: _columns(getattr(out, k)) for k in _TRACE_FIELDS}
    lows = None if tube is None else _columns(tube[0])
    highs = None if tube is None else _columns(tube[1])
    by_layer = None if layers is None else _columns(layers)
    traces = {
        mid: DetectionTraces(
            filtered_current_a=cols["filtered_current_a"][j],
            free_current_a=cols["free_current_a"][j],
            contact_current_a=cols["contact_current_a"][j],
            static_lower_a=None if lows is None else lows[j],
            static_upper_a=None if highs is None else highs[j],
            layer=None if by_layer is None else by_layer[j],
        )
        for j, mid in enumerate(ids)
    }
    return DetectionResult(
        method=method,
        online=online,
        delay_samples=delay,
        time_s=recording.time_s,
        contact=MappingProxyType({mid: cols["contact"][j] for j, mid in enumerate(ids)}),
        probability=MappingProxyType({mid: cols["probability"][j] for j, mid in enumerate(ids)}),
        traces=MappingProxyType(traces),
    )


def _no_tube(motors: int) -> tuple[np.ndarray, np.ndarray]:
    zeros = np.zeros(motors)
    return zeros, zeros


def _thesis_online(
    recording: Recording,
    block: StreamInput,
    method: str,
    params: Params,
    calibration: Calibration | None,
    variant: str,
    settings: ThesisSettings,
) -> tuple[StreamOutput, int, tuple[np.ndarray, np.ndarray] | None]:
    """The streaming thesis detector over the recording: (published rows, delay, tube)."""
    ids = recording.motor_ids
    dt = 1.0 / recording.sample_rate_hz
    known = calibration is not None and all(
        calibration.angle_reference(i, recording.source) is not None for i in ids
    )
    calibrator: OnlineCalibrator | None = None
    if calibration is not None:
        wheels = [calibration.wheels.get(i, WheelCalibration()) for i in ids]
    else:
        wheels = [WheelCalibration() for _ in ids]
    refs = np.zeros(len(ids))
    if known:
        assert calibration is not None
        refs = np.array([calibration.angle_reference(i, recording.source) or 0.0 for i in ids])
    else:
        calibrator = OnlineCalibrator(
            params,
            ids,
            variant=variant,
            warmup_samples=settings.warmup_samples,
            block_samples=settings.adapt_block_samples,
            half_life_samples=settings.adapt_half_life_samples,
            static_half_width=settings.static_half_width,
            wheels=None if calibration is None else wheels,
        )
    front = ThesisFrontEnd(
        params,
        ids,
        wheels,
        refs,
        settings=settings,
        variant=variant,
        delta_s=dt,
        calibrator=calibrator,
    )
    bounds = _no_tube(len(ids))
    if method == "static" and calibrator is None:
        # the speed the tube is drawn at: the median so far would need a buffer; the
        # recording's median (as offline) is what a rover configured for its drive speed knows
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
    rows = front.stream(block)
    tube: tuple[np.ndarray, np.ndarray] | None = None
    if calibrator is not None and front.last_tube is not None:
        lo, hi = front.last_tube
        out = back.process(*rows, lower_a=lo, upper_a=hi)
        # published row k is about front-end row k - back.delay_samples (first rows repeat)
        d = back.delay_samples
        if method == "static":
            tube = (_delayed(lo, d), _delayed(hi, d))
    else:
        out = back.process(*rows)
        if method == "static":
            shape = (len(recording), len(ids))
            tube = (np.broadcast_to(bounds[0], shape), np.broadcast_to(bounds[1], shape))
    return out, front.delay_samples + back.delay_samples, tube


def _delayed(x: np.ndarray, d: int) -> np.ndarray:
    if d == 0 or x.shape[0] == 0:
        return x
    return np.concatenate([np.repeat(x[:1], d, axis=0), x[:-d]])[: x.shape[0]]


_TRACE_FIELDS = (
    "contact",
    "probability",
    "filtered_current_a",
    "free_current_a",
    "contact_current_a",
)


def _columns(x: np.ndarray) -> np.ndarray:
    """The columns of ``(rows, motors)``, one per motor, as strided views (no copy: a
    transposing copy of every trace costs more than the whole detector)."""
    return np.asarray(x).T
