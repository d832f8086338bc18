"""The simulated cases: thesis sect. 4.2.2 (one wheel) and Protocol A (the whole rover).

One wheel on a test rig (sect. 4.2.2, fig. 5.13):

- ``wheel-free-spin``: axle fixed above the ground, the wheel spins freely (case 1);
- ``wheel-flat``: the axle carries the wheel load and moves freely forward on flat ground (2);
- ``wheel-fixed-height``: the axle is held at a height where the feet touch, free forward (3);
- ``wheel-crevice``: trapped between two walls, free vertically, blocked forward (4);
- ``wheel-rough``: as ``wheel-flat`` on random terrain (5).

The whole rover (Protocol A, table A.1):

- ``rover-lifted``: chassis clamped, every wheel spins in the air (case 1);
- ``rover-bench``: chassis clamped, wheels 01 and 06 blocked: stall, over-current trip (2);
- ``rover-sync``: synchronous gait on flat ground (3);
- ``rover-tripod``: tripod gait on flat ground (4);
- ``rover-rough``: driving at random on rough ground: speed changes, stops, reversing, turning
  by a left/right speed difference (5).

Every case is commanded a constant speed except ``rover-rough``, which is driven at random
(the operator's commands, :func:`_random_drive`); ``commands`` chooses either for any case
(``COMMANDS``): an operator with a gamepad drives the lifted rover of case 1 backwards as well.

Every recording starts and ends with the drives off (standby), as in Protocol A: the drives
are switched on after ``min(0.5 s, 10 %)`` of the duration and off as long before the end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rimless.errors import ParameterError
from rimless.model import wheel_inertia
from rimless.params import Params
from rimless.sim.config import Compliance
from rimless.sim.engine import Schedule
from rimless.sim.mjcf import Crevice, Heightfield, SceneSpec, spoke_stiffness_n_per_m
from rimless.sim.terrain import rough_terrain

__all__ = [
    "CASES",
    "COMMANDS",
    "GAITS",
    "ROVER_CASES",
    "WHEEL_CASES",
    "CaseSetup",
    "build_case",
    "gait_groups",
]

WHEEL_CASES = (
    "wheel-free-spin",
    "wheel-flat",
    "wheel-fixed-height",
    "wheel-crevice",
    "wheel-rough",
)
ROVER_CASES = ("rover-lifted", "rover-bench", "rover-sync", "rover-tripod", "rover-rough")
CASES = WHEEL_CASES + ROVER_CASES
GAITS = ("sync", "tripod")
COMMANDS = ("constant", "operator")
"""The velocity commands a case can be driven by: the constant speed, or the operator's random
commands (forward, turns, stops, reversing; Protocol A case 5)."""

#: Wheels tied to the test bench in Protocol A case 2.
BENCH_BLOCKED = ("01", "06")

_ROUGH_BY_DEFAULT = ("wheel-rough", "rover-rough")


@dataclass(frozen=True, slots=True)
class CaseSetup:
    """Everything the engine needs for one case.

    Attributes:
        spec: the scene.
        schedule: the commands per control period.
        initial_angle_rad: (wheels,) the wheels' starting ``phi``.
        settle_s: time simulated before the recording starts (drives off, settling).
        gait: the gait, or ``"none"``.
        terrain: ``"flat"`` or ``"rough:<seed>"``.
        attrs: case parameters for the recording's attrs.
    """

    spec: SceneSpec
    schedule: Schedule
    initial_angle_rad: np.ndarray
    settle_s: float
    gait: str
    terrain: str
    attrs: dict[str, str | int | float | bool] = field(default_factory=dict)


def gait_groups(params: Params) -> dict[str, int]:
    """Tripod group (0 or 1) per wheel: alternating along each side, opposite across.

    For SCOUT this gives 01/04/05 in group 0 and 02/03/06 in group 1 (Protocol A, fig. 2.1).
    """
    order = {"front": 0, "middle": 1, "rear": 2}
    return {
        w.wheel_id: (order[w.segment] + (0 if w.side == "left" else 1)) % 2
        for w in params.rover.wheels
    }


def _terrain(case: str, terrain: str | int | None, seed: int) -> tuple[Heightfield | None, str]:
    if terrain is None:
        terrain = "rough" if case in _ROUGH_BY_DEFAULT else "flat"
    if isinstance(terrain, bool):
        raise ParameterError(f"terrain: must be 'flat', 'rough' or a seed, got {terrain!r}")
    if isinstance(terrain, int):
        t_seed = terrain
    elif terrain == "flat":
        return None, "flat"
    elif terrain == "rough":
        t_seed = seed
    else:
        try:
            t_seed = int(terrain)
        except ValueError:
            raise ParameterError(
                f"terrain: must be 'flat', 'rough' or an integer seed, got {terrain!r}"
            ) from None
    return rough_terrain(t_seed), f"rough:{t_seed}"


def _enable_window(n: int, dt: float) -> np.ndarray:
    pad = max(1, min(round(0.5 / dt), n // 10))
    enable = np.zeros(n, dtype=bool)
    enable[pad : n - pad] = True
    return enable


def _random_drive(
    rng: np.random.Generator, n: int, dt: float, speed: float, left: np.ndarray
) -> np.ndarray:
    """Operator's random commands: forward, turns, stops, reversing (Protocol A case 5)."""
    out = np.zeros((n, left.shape[0]))
    k = 0
    while k < n:
        length = int(rng.uniform(2.0, 6.0) / dt)
        kind = rng.choice(["forward", "turn", "stop", "reverse"], p=[0.4, 0.25, 0.15, 0.2])
        base = rng.uniform(0.3, 1.3) * speed
        if kind == "forward":
            cmd = np.full(left.shape[0], base)
        elif kind == "turn":
            diff = rng.uniform(0.1, 0.3) * base * rng.choice((-1.0, 1.0))
            cmd = np.where(left, base - diff, base + diff)
        elif kind == "stop":
            cmd = np.zeros(left.shape[0])
        else:
            cmd = np.full(left.shape[0], -base)
        out[k : k + length] = cmd
        k += length
    return out


def build_case(
    case: str,
    *,
    params: Params,
    gait: str | None,
    speed_rad_s: float,
    duration_s: float,
    terrain: str | int | None,
    seed: int,
    dt: float,
    compliance: Compliance,
    rng: np.random.Generator,
    commands: str | None = None,
) -> CaseSetup:
    """The scene, commands and start state of a case (module docstring); ``commands`` one of
    ``COMMANDS``, default per case."""
    if case not in CASES:
        raise ParameterError(f"case: unknown {case!r} (known: {', '.join(CASES)})")
    if commands is not None and commands not in COMMANDS:
        raise ParameterError(f"commands: must be one of {COMMANDS}, got {commands!r}")
    operator = (commands or ("operator" if case == "rover-rough" else "constant")) == "operator"
    if gait is not None and gait not in GAITS:
        raise ParameterError(f"gait: must be one of {GAITS}, got {gait!r}")
    if not (math.isfinite(speed_rad_s) and abs(speed_rad_s) <= 20.0):
        raise ParameterError(
            f"speed_rad_s: must be a finite number within +-20, got {speed_rad_s!r}"
        )
    if not (math.isfinite(duration_s) and duration_s >= 0.1):
        raise ParameterError(f"duration_s: must be >= 0.1 s, got {duration_s!r}")
    n = max(2, round(duration_s / dt))
    enable = _enable_window(n, dt)
    geo = params.geometry
    nsp = geo.spoke_count
    ell = geo.leg_length_m
    r = geo.foot_radius_m
    half_period = math.pi / nsp
    hf, terrain_name = _terrain(case, terrain, seed)
    attrs: dict[str, str | int | float | bool] = {
        "commands": "operator" if operator else "constant"
    }

    if case in WHEEL_CASES:
        if gait is not None:
            raise ParameterError(f"gait: only the rover cases have a gait, not {case!r}")
        wheel_id = params.rover.wheel_ids[0]
        load = params.rover.wheel_load_kg[wheel_id]
        deflection = load * params.rover.gravity_m_s2 / spoke_stiffness_n_per_m(params, compliance)
        psi0 = rng.uniform(-half_period, half_period)
        phi0 = math.pi + psi0
        standing = ell * math.cos(psi0) + r
        x_free = case in ("wheel-flat", "wheel-fixed-height", "wheel-rough")
        z_free = case in ("wheel-flat", "wheel-crevice", "wheel-rough")
        crevice = None
        if case == "wheel-free-spin":
            height = ell + r + 0.05
        elif case == "wheel-fixed-height":
            # feet reach 2 static deflections into the ground when upright
            height = ell + r - 2.0 * deflection
            phi0 = math.pi - half_period * 0.999
        else:
            height = standing + 0.002
        if case == "wheel-crevice":
            # walls closer than the feet reach: a foot jams against a wall below axle height
            crevice = Crevice(
                half_width_m=ell * math.sin(2.0 * half_period) * 0.9 + r * 0.5, height_m=ell + r
            )
            phi0 = math.pi
            height = ell + r + 0.002
        spec = SceneSpec(
            rover=False,
            wheel_ids=(wheel_id,),
            rig_x_free=x_free,
            rig_z_free=z_free,
            rig_load_kg=load,
            axle_height_m=height,
            crevice=crevice,
            terrain=hf,
        )
        if operator:
            target = _random_drive(rng, n, dt, speed_rad_s, np.zeros(1, dtype=bool))
        else:
            target = np.full((n, 1), speed_rad_s)
        attrs["wheel_load_kg"] = load
        return CaseSetup(
            spec=spec,
            schedule=Schedule(velocity_target_rad_s=target, enable=enable),
            initial_angle_rad=np.array([phi0]),
            settle_s=0.5,
            gait="none",
            terrain=terrain_name,
            attrs=attrs,
        )

    ids = params.rover.wheel_ids
    default_gait = {"rover-sync": "sync", "rover-tripod": "tripod"}.get(case)
    if default_gait is not None and gait is not None and gait != default_gait:
        raise ParameterError(f"gait: {case!r} is the {default_gait} gait, got {gait!r}")
    use_gait = gait or default_gait or "tripod"
    groups = gait_groups(params)
    phase = rng.uniform(-half_period, half_period)
    offsets = np.array(
        [half_period * groups[w] if use_gait == "tripod" else 0.0 for w in ids], dtype=np.float64
    )
    phi0_all = math.pi + phase + offsets
    psi = (phi0_all - math.pi + half_period) % (2 * half_period) - half_period
    fixed = case in ("rover-lifted", "rover-bench")
    height = ell + r + 0.06 if fixed else float(np.max(ell * np.cos(psi) + r)) + 0.003
    spec = SceneSpec(
        rover=True,
        wheel_ids=ids,
        axle_height_m=height,
        chassis_fixed=fixed,
        blocked_wheels=BENCH_BLOCKED if case == "rover-bench" else (),
        terrain=hf,
    )
    left = np.array([params.rover.wheel(w).side == "left" for w in ids])
    if operator:
        target = _random_drive(rng, n, dt, speed_rad_s, left)
    else:
        target = np.full((n, len(ids)), speed_rad_s)
    wheel_mass = wheel_inertia(params.geometry, params.masses).wheel_mass_kg
    attrs["wheel_mass_kg"] = wheel_mass
    for w in ids:
        attrs[f"wheel_load_kg_{w}"] = params.rover.wheel_load_kg[w]
        attrs[f"gait_group_{w}"] = groups[w]
    return CaseSetup(
        spec=spec,
        schedule=Schedule(velocity_target_rad_s=target, enable=enable),
        initial_angle_rad=phi0_all,
        settle_s=1.0 if not fixed else 0.2,
        gait=use_gait,
        terrain=terrain_name,
        attrs=attrs,
    )
