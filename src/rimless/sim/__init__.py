"""MuJoCo simulation of rimless wheels and the SCOUT rover: the project's ground truth.

``simulate(case, ...)`` returns a :class:`rimless.recording.Recording` as a motion controller
logs it, with ``ground_truth_contact`` from MuJoCo's contact forces. See ``docs/simulation.md``.
"""

from rimless.sim.cases import CASES, COMMANDS, GAITS, ROVER_CASES, WHEEL_CASES, gait_groups
from rimless.sim.config import Compliance, ContactTruth, DriveTuning, Integration
from rimless.sim.sensor import SensorModel
from rimless.sim.simulate import MAX_SLOPE_RAD, scale_loads, simulate
from rimless.sim.suites import SUITES, SimSpec, run_suite, suite

__all__ = [
    "CASES",
    "COMMANDS",
    "GAITS",
    "MAX_SLOPE_RAD",
    "ROVER_CASES",
    "SUITES",
    "WHEEL_CASES",
    "Compliance",
    "ContactTruth",
    "DriveTuning",
    "Integration",
    "SensorModel",
    "SimSpec",
    "gait_groups",
    "run_suite",
    "scale_loads",
    "simulate",
    "suite",
]
