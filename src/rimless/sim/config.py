"""Tunable figures of the simulation that are not rover parameters: compliance, drive tuning.

Every default is chosen from a stated physical argument (see ``docs/simulation.md``), not fitted
to any detector: the project is judged on other physics, so nothing downstream may depend on
these values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rimless.errors import ParameterError

__all__ = ["Compliance", "ContactTruth", "DriveTuning", "Integration"]


def _check_positive(owner: str, **values: float) -> None:
    for name, value in values.items():
        if not value > 0:
            raise ParameterError(f"{owner}.{name}: must be > 0, got {value!r}")


@dataclass(frozen=True, slots=True, kw_only=True)
class Compliance:
    """Spoke (POM) and foot (TPU) compliance.

    Attributes:
        spoke_static_deflection_m: radial deflection of a spoke standing upright under the
            largest static wheel load of the parameter set, m. The spoke is a radial slide joint
            with stiffness ``k = m_max g / deflection``. 3 mm: a 125 mm POM spoke (E ~ 3 GPa) bent
            and compressed by a 45 N wheel load deflects by a few millimetres; rigid spokes give
            kN impact spikes and a singular contact when the hub is held low.
        spoke_damping_ratio: damping ratio of the wheel load bouncing on one spoke,
            ``c = 2 zeta sqrt(k m_load)``. 0.3: polymers have loss factors of 0.05-0.1, the TPU
            foot adds more; 0.3 settles an impact within two oscillations.
        spoke_travel_m: the slide joint's range either side of rest, m (a hard stop far beyond
            any static deflection).
        foot_timeconst_s: MuJoCo contact ``solref`` time constant of the TPU foot, s (>= 2
            timesteps). 15 ms: with damping ratio 1 a foot sinks about half a millimetre under
            20 N, a millimetre under the static wheel load.
        foot_dampratio: MuJoCo contact ``solref`` damping ratio (1: critically damped).
        foot_friction: sliding friction coefficient foot-ground (TPU on rock/concrete ~ 0.8-1).

    The foot-ground contact is an explicit MuJoCo ``<pair>`` with exactly these figures. (Up
    to the performance rework the feet and the ground collided as geoms with their own
    figures, which MuJoCo mixes, with the ground's defaults: the effective contact was friction
    1.0 and a 15 ms time constant, not the 0.9 and 10 ms then documented; the defaults are now
    the figures that were actually simulated.)
    """

    spoke_static_deflection_m: float = 0.003
    spoke_damping_ratio: float = 0.6
    spoke_travel_m: float = 0.02
    foot_timeconst_s: float = 0.015
    foot_dampratio: float = 1.0
    foot_friction: float = 1.0

    def __post_init__(self) -> None:
        _check_positive(
            "Compliance",
            spoke_static_deflection_m=self.spoke_static_deflection_m,
            spoke_damping_ratio=self.spoke_damping_ratio,
            spoke_travel_m=self.spoke_travel_m,
            foot_timeconst_s=self.foot_timeconst_s,
            foot_dampratio=self.foot_dampratio,
            foot_friction=self.foot_friction,
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class DriveTuning:
    """The motion controller's cascade: position loop over a velocity PI, current limited.

    Attributes:
        velocity_bandwidth_hz: velocity-loop bandwidth, Hz: ``K_v = J 2 pi f`` with ``J`` the
            inertia seen at the wheel. 15 Hz: well below the drive's kHz current loop and well
            above the 1-5 Hz of a spoke period.
        position_bandwidth_hz: position-loop bandwidth, Hz (P gain ``2 pi f`` in 1/s).
        integral_time_s: integral time of the velocity PI acting on the position error, s.
        acceleration_limit_rad_s2: the velocity profile's acceleration limit at the wheel,
            rad/s^2 (a command from 0 to 2 rad/s takes 0.5 s).
        trip_delay_s: the over-current protection trips when the winding current stays above
            ``params.drive.overcurrent_trip_a`` for this long, s, with the wheel stuck.
        stuck_speed_rad_s: the protection counts only while the wheel turns slower than this,
            rad/s: it is a stuck-motor protection (a current command above a level "without
            the result of a significant motor speed", Elmo SimplIQ command reference, CL[2] and
            CL[3]), which is what tripped the blocked wheels of appendix A case 2. A loaded
            wheel that still turns is current-limited, not switched off. 0.1 rad/s: a
            twentieth of the 2 rad/s walking speed, far above a blocked wheel's creep.
        hold_stiffness_nm_per_rad: stiffness of a disabled drive's gearbox holding the wheel,
            N m/rad (an unpowered drive does not back-drive).
    """

    velocity_bandwidth_hz: float = 15.0
    position_bandwidth_hz: float = 2.0
    integral_time_s: float = 0.5
    acceleration_limit_rad_s2: float = 4.0
    trip_delay_s: float = 0.2
    stuck_speed_rad_s: float = 0.1
    hold_stiffness_nm_per_rad: float = 2000.0

    def __post_init__(self) -> None:
        _check_positive(
            "DriveTuning",
            velocity_bandwidth_hz=self.velocity_bandwidth_hz,
            position_bandwidth_hz=self.position_bandwidth_hz,
            integral_time_s=self.integral_time_s,
            acceleration_limit_rad_s2=self.acceleration_limit_rad_s2,
            trip_delay_s=self.trip_delay_s,
            stuck_speed_rad_s=self.stuck_speed_rad_s,
            hold_stiffness_nm_per_rad=self.hold_stiffness_nm_per_rad,
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class ContactTruth:
    """How the ground-truth contact flag is derived from MuJoCo's contact forces.

    A wheel is in contact when any foot carries a load above ``on_fraction`` of its static
    wheel weight ``m g``; it leaves contact when every foot's load falls below
    ``off_fraction`` of it (hysteresis against numerical micro-separation). A foot's load is
    its contact force averaged over the sample's physics steps
    (:attr:`rimless.sim.engine.TrueSignals.foot_load_n`), not the force of its last step: the
    contact chatters from one physics step to the next at an impact.

    Attributes:
        on_fraction: contact starts above this fraction of the static wheel weight.
        off_fraction: contact ends below this fraction (< ``on_fraction``).
    """

    on_fraction: float = 0.05
    off_fraction: float = 0.025

    def __post_init__(self) -> None:
        _check_positive(
            "ContactTruth", on_fraction=self.on_fraction, off_fraction=self.off_fraction
        )
        if self.off_fraction > self.on_fraction:
            raise ParameterError("ContactTruth.off_fraction: must be <= on_fraction")


@dataclass(frozen=True, slots=True, kw_only=True)
class Integration:
    """MuJoCo time stepping.

    Attributes:
        timestep_s: physics timestep, s (2 ms; the foot contact's time constant is 5 of them).
        control_period_s: the controller's sample and control period, s (100 Hz).
    """

    timestep_s: float = 0.002
    control_period_s: float = 0.01

    def __post_init__(self) -> None:
        _check_positive(
            "Integration", timestep_s=self.timestep_s, control_period_s=self.control_period_s
        )
        ratio = self.control_period_s / self.timestep_s
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ParameterError(
                "Integration.control_period_s: must be a whole multiple of timestep_s"
            )

    @classmethod
    def at_rate(cls, sample_rate_hz: float, *, max_timestep_s: float = 0.002) -> Integration:
        """The controller sampling at ``sample_rate_hz`` (Hz, > 0), the physics at the longest
        timestep of at most ``max_timestep_s`` (s) that divides its period: 100 Hz and 50 Hz
        keep the 2 ms step, 200 Hz takes three steps of 5/3 ms per sample."""
        if not sample_rate_hz > 0.0 or not math.isfinite(sample_rate_hz):
            raise ParameterError(
                f"Integration.at_rate: sample_rate_hz must be > 0, got {sample_rate_hz}"
            )
        _check_positive("Integration.at_rate", max_timestep_s=max_timestep_s)
        period = 1.0 / sample_rate_hz
        substeps = max(math.ceil(period / max_timestep_s - 1e-9), 1)
        return cls(timestep_s=period / substeps, control_period_s=period)

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.control_period_s / self.timestep_s)
