"""Rover parameters: what a rimless-wheel rover is, in SI units, loaded from TOML."""

from rimless.params.load import EMBEDDED_SOURCE, load_params, params_from_mapping, params_to_mapping
from rimless.params.types import (
    DriveChain,
    Params,
    RoverBody,
    Weighing,
    WheelGeometry,
    WheelMasses,
    WheelMount,
)
from rimless.params.weighing import LoadDistribution, load_distribution

__all__ = [
    "EMBEDDED_SOURCE",
    "DriveChain",
    "LoadDistribution",
    "Params",
    "RoverBody",
    "Weighing",
    "WheelGeometry",
    "WheelMasses",
    "WheelMount",
    "load_distribution",
    "load_params",
    "params_from_mapping",
    "params_to_mapping",
]
