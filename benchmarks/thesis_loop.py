"""The thesis's post-processing program as a careful student would write it: one sample at a time.

This is the baseline of ``rimless bench``'s throughput figure ("speedup vs loop"). It
transcribes the Calculated-Detection of Jentsch 2024 (sect. 3.2-3.4 and 4.1.2) as a plain Python
loop over the samples, with the printing errors of the thesis corrected as ERRATA.md says
(the physical model variant by default), and computes what ``rimless.detect.detect(recording,
method="calculated")`` computes, so that the two can be checked against each other
(``tests/bench/test_thesis_loop.py``) and timed on the same input.

It is meant to be an honest baseline, not a straw man: constants (inertia, Savitzky-Golay
coefficients) are computed once, the per-sample work uses Python floats from ``.tolist()``
(faster than indexing numpy arrays element by element), and nothing is repeated needlessly. But
every per-sample step is a loop, as the thesis describes it:

1. Savitzky-Golay filters (order 4, window 51), per sample, as a dot product of the window
   around the sample with least-squares coefficients (at the edges, the polynomial of the first
   or last full window evaluated at the sample: scipy's ``mode="interp"``): the current, the
   velocity, and the velocity's first derivative (the filtered form of eq. 4.1);
2. per sample, the expected free and contact currents: eq. 3.17/3.21 and 3.29-3.31 as printed
   (``variant="thesis"``) or corrected (``variant="physical"``: ERRATA 5-8, winding current
   ``I = tau / k_t``), with the wheel's calibration (gain, offset, friction, angle reference:
   the ERRATA scale check says the current's scale is unknown) applied as
   :func:`rimless.detect.calibrated_currents` does;
3. per sample, the windowed sums of |I_r - I_f| and |I_r - I_c| of eq. 3.32 over
   ``t_i - h_t .. t_i + h_t`` (the ends repeating the first or last sample), and C = 1 where
   A_f >= A_c and the drive is on (eq. 3.33);
4. the short-contact filter of fig. 4.1: for every t_i, where C is 0 at both borders of the
   window ``[t_i - t_v, t_i - t_v + c_t]``, C is set to 0 inside it.

The calibration itself is an input here (the thesis program had its constants); the rimless
pipeline it is compared with gets the same calibration, so neither is timed fitting it.

Run as a script to time it on a synthetic recording::

    python benchmarks/thesis_loop.py --seconds 20
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from rimless.params import Params, load_params
from rimless.recording import Recording

__all__ = [
    "LoopSettings",
    "LoopWheel",
    "expected_currents_loop",
    "savgol_loop",
    "short_contact_filter_loop",
    "thesis_loop",
    "thesis_loop_motor",
    "wheel_inertia_kg_m2",
    "windowed_decision_loop",
]


@dataclass(frozen=True, slots=True)
class LoopSettings:
    """The knobs of the thesis's program.

    Attributes:
        window: Savitzky-Golay window, samples (thesis sect. 4.3.2: 51).
        order: Savitzky-Golay polynomial order (thesis sect. 4.3.2: 4).
        horizon_samples: h_t of eq. 3.32: the mean runs over 2 h_t + 1 samples.
        short_contact_samples: c_t of fig. 4.1, samples: runs of contact strictly inside a
            window of this width, with no contact at both its borders, are removed.
        verification_samples: t_v of sect. 4.1.2, samples (>= c_t): how far behind the newest
            sample the window is checked.
        variant: ``"physical"`` (ERRATA applied) or ``"thesis"`` (as printed).
        velocity_scale_rad_s: the smooth sign ``tanh(w / w_s)`` of the physical model, rad/s.
        phi_min_rad: the thesis variant's smallest |phi| in eq. 3.14, rad.
        angle_reference_rad: added to the recorded position to get the model's phi, rad.
    """

    window: int = 51
    order: int = 4
    horizon_samples: int = 10
    short_contact_samples: int = 10
    verification_samples: int = 10
    variant: str = "physical"
    velocity_scale_rad_s: float = 0.02
    phi_min_rad: float = 0.01
    angle_reference_rad: float = 0.0


def wheel_inertia_kg_m2(params: Params, *, variant: str = "physical") -> float:
    """J_W = J_1 + J_2 + J_3 (eq. 3.1-3.9 with ERRATA 1-3): hub, n spokes, n feet.

    A hollow cylinder has m/2 (r_o^2 + r_i^2) (the exact integral of eq. 3.4); the thesis
    prints m/2 (r_o^2 - r_i^2) (``variant="thesis"``, from which its J_W = 2.7911e-3 follows).
    """
    g = params.geometry
    m = params.masses
    if g.hub_area_m2 is not None:
        area = g.hub_area_m2
    else:
        area = math.sqrt(3) / 2 * g.hub_inner_diameter_m**2  # regular hexagon
    sign = -1.0 if variant == "thesis" else 1.0
    r1 = math.sqrt(area / math.pi)  # eq. 3.1
    r2 = g.spoke_length_m + g.hub_inner_diameter_m / 2  # eq. 3.2
    r3 = r2 + g.foot_height_m  # eq. 3.3
    n = g.spoke_count
    j1 = m.hub_kg / 2 * r1**2  # eq. 3.6/3.7
    j2 = n * m.spoke_kg / 2 * (r2**2 + sign * r1**2)
    j3 = n * m.foot_kg / 2 * (r3**2 + sign * r2**2)
    return j1 + j2 + j3  # eq. 3.9


def _savgol_rows(window: int, order: int, deriv: int, delta_s: float) -> list[list[float]]:
    """Least-squares coefficients: row p gives the fit over a window (or its first derivative,
    ``deriv=1``) at window position p."""
    offsets = np.arange(window, dtype=np.float64)
    rows = []
    for pos in range(window):
        vander = np.vander(offsets - pos, order + 1, increasing=True)
        rows.append((np.linalg.pinv(vander)[deriv] / delta_s**deriv).tolist())
    return rows


def savgol_loop(
    x: list[float], *, window: int, order: int, deriv: int = 0, delta_s: float = 1.0
) -> list[float]:
    """Centred Savitzky-Golay smoothing (or first derivative), one output sample at a time."""
    n = len(x)
    if n < window:
        raise ValueError(f"the loop needs at least {window} samples, got {n}")
    rows = _savgol_rows(window, order, deriv, delta_s)
    half = window // 2
    centre = rows[half]
    out = [0.0] * n
    for i in range(n):
        if i < half:
            start, coeffs = 0, rows[i]
        elif i >= n - half:
            start, coeffs = n - window, rows[i - (n - window)]
        else:
            start, coeffs = i - half, centre
        acc = 0.0
        for j in range(window):
            acc += coeffs[j] * x[start + j]
        out[i] = acc
    return out


def expected_currents_loop(
    phi: list[float],
    velocity: list[float],
    acceleration: list[float],
    *,
    params: Params,
    wheel_load_kg: float,
    settings: LoopSettings,
    coulomb_friction_nm: float | None = None,
    viscous_friction_nm_s_per_rad: float | None = None,
) -> tuple[list[float], list[float]]:
    """I_f and I_c per sample (eq. 3.17/3.21, 3.28-3.31; physical: ERRATA 5-8).

    The physical variant's motor-side friction defaults to the parameter set's (``k_t I_0``
    Coulomb, the viscous coefficient); the thesis variant has none.
    """
    d = params.drive
    geo = params.geometry
    iota = d.gear_ratio
    eta = d.gearbox_efficiency
    g = params.rover.gravity_m_s2
    n_spokes = geo.spoke_count
    v = 2 * math.pi / n_spokes
    ell = geo.leg_length_m
    r = geo.foot_radius_m
    j_w = wheel_inertia_kg_m2(params, variant=settings.variant)
    j_r = d.gearbox_inertia_kg_m2 + d.motor_inertia_kg_m2
    k_t = d.torque_constant_nm_per_a
    tau_coulomb = d.coulomb_friction_nm if coulomb_friction_nm is None else coulomb_friction_nm
    visc = d.viscous_friction_nm_s_per_rad
    if viscous_friction_nm_s_per_rad is not None:
        visc = viscous_friction_nm_s_per_rad
    thesis = settings.variant == "thesis"
    j_tot = iota * (j_w / iota + j_r)  # eq. 3.16 as printed
    to_current = iota / (d.motor_efficiency * d.supply_voltage_v)
    free: list[float] = []
    contact: list[float] = []
    for k in range(len(phi)):
        p = phi[k]
        w = velocity[k]
        a = acceleration[k]
        if thesis:
            m = p % v
            if m >= v:
                m -= v
            v_s = math.pi - v / 2 + m  # eq. 3.28
            ca = -ell * math.sin(v_s)  # eq. 3.26
            cb = ell * math.cos(v_s) - r
            c = math.hypot(ca, cb)  # eq. 3.27
            m_g = c * wheel_load_kg * g * math.sin(math.atan2(cb + r, ca) - math.pi / 2)  # 3.29
            den = (1.0 if p >= 0 else -1.0) * max(abs(p), settings.phi_min_rad)
            m_f = j_tot * iota * (a + (1 - eta) / 2 * w * w / den)  # eq. 3.17
            free.append(m_f * w * to_current)  # eq. 3.21
            contact.append((m_f + m_g) * w * to_current)  # eq. 3.30, 3.31
            continue
        # Physical variant. Standing spoke's deviation from the downward vertical:
        m = (p - math.pi + math.pi / n_spokes) % v
        if m >= v:
            m -= v
        psi = m - math.pi / n_spokes
        m_g = -wheel_load_kg * g * ell * math.sin(psi)  # ERRATA 8: lever arm l sin(v_S)
        s = math.tanh(w / settings.velocity_scale_rad_s)
        motor_side = j_r * iota * a + tau_coulomb * s + visc * iota * w
        mean = (1 / eta + eta) / 2
        half = (1 / eta - eta) / 2
        tw_free = j_w * a
        tw_contact = j_w * a + m_g
        # ERRATA 6: the efficiency acts in the direction of power flow.
        tau_free = (mean * tw_free + half * s * abs(tw_free)) / iota + motor_side
        tau_contact = (mean * tw_contact + half * s * abs(tw_contact)) / iota + motor_side
        free.append(tau_free / k_t)  # ERRATA 7: winding current
        contact.append(tau_contact / k_t)
    return free, contact


def windowed_decision_loop(
    measured: list[float],
    free: list[float],
    contact: list[float],
    enabled: list[bool],
    *,
    horizon: int,
) -> list[int]:
    """C(t_i) = 1 where A_f(t_i) >= A_c(t_i) and the drive is on (eq. 3.32-3.33).

    Past the ends the window repeats the first or last sample (nearest), as the streaming
    detector does.
    """
    n = len(measured)
    out = [0] * n
    last = n - 1
    for i in range(n):
        a_f = 0.0
        a_c = 0.0
        for j in range(i - horizon, i + horizon + 1):
            k = 0 if j < 0 else (last if j > last else j)
            a_f += abs(measured[k] - free[k])
            a_c += abs(measured[k] - contact[k])
        # eq. 3.32 divides both sums by 2 h_t; the comparison of eq. 3.33 does not need it.
        out[i] = 1 if (a_f >= a_c and enabled[i]) else 0
    return out


def short_contact_filter_loop(c: list[int], *, threshold: int, verification: int) -> list[int]:
    """Fig. 4.1, sect. 4.1.2: for every t_i, if C is 0 at both borders of [t_i - t_v, t_i - t_v
    + c_t], set C to 0 inside the open interval (in place, in time order)."""
    out = list(c)
    n = len(out)
    for i in range(n):
        a = i - verification
        b = a + threshold
        if a < 0 or b >= n:
            continue
        if out[a] == 0 and out[b] == 0:
            for j in range(a + 1, b):
                out[j] = 0
    return out


@dataclass(frozen=True, slots=True)
class LoopWheel:
    """One wheel's calibration, as :class:`rimless.detect.WheelCalibration` holds it.

    Attributes:
        gain: recorded current per model ampere.
        offset_a: current offset, A (recording units).
        coulomb_friction_nm: motor-side Coulomb friction, N m.
        viscous_friction_nm_s_per_rad: motor-side viscous friction per motor rad/s.
        angle_reference_rad: phi = position + this, rad.
    """

    gain: float = 1.0
    offset_a: float = 0.0
    coulomb_friction_nm: float = 0.0
    viscous_friction_nm_s_per_rad: float = 0.0
    angle_reference_rad: float = 0.0


def thesis_loop_motor(
    current_a: list[float],
    position_rad: list[float],
    velocity_rad_s: list[float],
    enabled: list[bool],
    *,
    params: Params,
    wheel_load_kg: float,
    wheel: LoopWheel,
    dt_s: float,
    settings: LoopSettings,
) -> list[int]:
    """The whole program for one motor: filter, model, decide, short-contact filter."""
    w, o = settings.window, settings.order
    filtered = savgol_loop(current_a, window=w, order=o)
    velocity = savgol_loop(velocity_rad_s, window=w, order=o)
    # The filtered form of eq. 4.1: the Savitzky-Golay first derivative of the velocity.
    acceleration = savgol_loop(velocity_rad_s, window=w, order=o, deriv=1, delta_s=dt_s)
    phi = [p + wheel.angle_reference_rad for p in position_rad]
    model_free, model_contact = expected_currents_loop(
        phi,
        velocity,
        acceleration,
        params=params,
        wheel_load_kg=wheel_load_kg,
        settings=settings,
        coulomb_friction_nm=0.0,
        viscous_friction_nm_s_per_rad=0.0,
    )
    # The calibration: I = offset + gain (model current + friction current).
    k_t = params.drive.torque_constant_nm_per_a
    k_c = wheel.gain * wheel.coulomb_friction_nm / k_t
    k_v = wheel.gain * wheel.viscous_friction_nm_s_per_rad * params.drive.gear_ratio / k_t
    free = [0.0] * len(phi)
    contact = [0.0] * len(phi)
    for k in range(len(phi)):
        v = velocity[k]
        f = wheel.offset_a + wheel.gain * model_free[k]
        f += k_c * math.tanh(v / settings.velocity_scale_rad_s) + k_v * v
        free[k] = f
        contact[k] = f + wheel.gain * (model_contact[k] - model_free[k])
    decision = windowed_decision_loop(
        filtered, free, contact, enabled, horizon=settings.horizon_samples
    )
    return short_contact_filter_loop(
        decision,
        threshold=settings.short_contact_samples,
        verification=settings.verification_samples,
    )


def thesis_loop(
    recording: Recording,
    *,
    wheels: Mapping[str, LoopWheel] | None = None,
    params: Params | None = None,
    settings: LoopSettings | None = None,
) -> dict[str, list[int]]:
    """Run the program on every motor of ``recording``; motor id -> 0/1 per sample.

    Args:
        recording: the input.
        wheels: motor id -> calibration (default: gain 1, no offset, friction or reference).
        params: the rover (default: the embedded SCOUT set).
        settings: the program's knobs (default: :class:`LoopSettings`).
    """
    p = load_params() if params is None else params
    s = LoopSettings() if settings is None else settings
    cal = {} if wheels is None else wheels
    loads = p.rover.wheel_load_kg
    mean_load = sum(loads.values()) / len(loads)
    dt_s = 1.0 / recording.sample_rate_hz
    result: dict[str, list[int]] = {}
    for motor_id in recording.motor_ids:
        trace = recording.motors[motor_id]
        result[motor_id] = thesis_loop_motor(
            trace.current_a.tolist(),
            trace.position_rad.tolist(),
            trace.velocity_rad_s.tolist(),
            recording.observable(motor_id).tolist(),
            params=p,
            wheel_load_kg=float(loads.get(motor_id, mean_load)),
            wheel=cal.get(motor_id, LoopWheel()),
            dt_s=dt_s,
            settings=s,
        )
    return result


def _main() -> None:
    from rimless.bench.synthetic import synthetic_recording

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="rover time, s")
    args = parser.parse_args()
    recording = synthetic_recording(n_samples=round(args.seconds * 100))
    start = time.perf_counter()
    thesis_loop(recording)
    elapsed = time.perf_counter() - start
    samples = len(recording) * len(recording.motors)
    print(f"{samples} samples (time steps x motors) in {elapsed:.3f} s: {samples / elapsed:.0f}/s")


if __name__ == "__main__":
    _main()
