"""MJCF (MuJoCo XML) of a rimless wheel on a test rig, or of the whole rover, from ``Params``.

The wheel (any spoke count ``n``): a hub body on an x and a z slide joint (the spoke and foot
compliance, lumped at the hub) and a hinge about the body's y axis (positive rotation drives
forward, +x); per spoke a visual rod and a foot, a sphere of the foot radius (in the wheel plane
the semicircular foot of thesis fig. 3.4). The hinge angle is the model's ``phi``
(docs/architecture.md): spoke ``k`` points along ``(sin(phi + k 2pi/n), 0, cos(phi + k 2pi/n))``,
so ``phi = 0`` has the reference foot straight up. Rotor and gearbox inertia are the hinge's
``armature``, ``N^2 (J_M + J_GB)`` (ERRATA 4, 5). The wheel's own inertia is set to the
model's ``J_W`` (thesis eq. 3.9) by the hub's inertial element.

Per wheel two actuators act on the hinge: ``pos_<id>`` integrates the velocity command into the
position reference (``dyntype="integrator"``) and applies the position and velocity feedback
of the drive's cascade; ``ff_<id>`` takes the feed-forward and integral torque that the control
step computes. The hinge's ``actuatorfrcrange`` (set every control step) is the current limit
seen at the wheel. All ``pos_*`` actuators come first, then all ``ff_*``, and the only sensors
are the per-foot load sensors, so the engine reads and writes them as contiguous slices.

Contacts: only explicit foot-ground ``<pair>`` elements (every geom has ``contype`` and
``conaffinity`` 0), with the :class:`~rimless.sim.config.Compliance` friction and ``solref``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rimless._typing import FloatArray
from rimless.model import wheel_inertia
from rimless.params import Params
from rimless.sim.config import Compliance

__all__ = ["Crevice", "Heightfield", "SceneSpec", "build_mjcf", "spoke_stiffness_n_per_m"]

# No geom collides dynamically: every contact the scene can have is an explicit foot-ground
# ``<pair>`` (build_mjcf), so MuJoCo skips the broad phase and never tests feet against feet,
# spokes or bodies. The pair carries the foot's contact parameters.
_GROUND_CLASS = 'contype="0" conaffinity="0"'
_FOOT_CLASS = 'contype="0" conaffinity="0"'
_VISUAL = 'contype="0" conaffinity="0"'


@dataclass(frozen=True, slots=True, kw_only=True)
class Heightfield:
    """A terrain heightfield centred on the origin.

    Attributes:
        heights_m: elevation grid (rows along y, columns along x), m, zero mean near the start.
        half_size_m: half extent in x and y, m.
    """

    heights_m: FloatArray
    half_size_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class Crevice:
    """Two walls either side of the wheel's axle (thesis sect. 4.2.2 case 4).

    Attributes:
        half_width_m: distance from the axle to each wall's face, m.
        height_m: wall height above the ground, m.
    """

    half_width_m: float
    height_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class SceneSpec:
    """What to build.

    Attributes:
        rover: the whole rover (True) or one wheel on a test rig (False).
        wheel_ids: the wheels to build (one on the rig).
        rig_x_free: rig only: the axle may move forward (slide x).
        rig_z_free: rig only: the axle may move vertically (slide z), carrying the wheel load.
        rig_load_kg: rig only: the wheel load the carriage puts on the axle (incl. the wheel).
        axle_height_m: the axle's start height above the ground (fixed if not free), m.
        chassis_fixed: rover only: the chassis is clamped (test bench, wheels lifted).
        blocked_wheels: wheels whose rotation is blocked (tied to the bench).
        crevice: rig only: walls that trap the wheel.
        terrain: a heightfield instead of the flat plane.
        slope_rad: the ground's inclination along +x, the direction in which a positive wheel
            velocity drives, rad (positive: uphill). Built as gravity tilted by it in the x-z
            plane (the ground and every start height stay as on the level).
    """

    rover: bool
    wheel_ids: tuple[str, ...]
    rig_x_free: bool = False
    rig_z_free: bool = False
    rig_load_kg: float = 0.0
    axle_height_m: float = 0.3
    chassis_fixed: bool = False
    blocked_wheels: tuple[str, ...] = ()
    crevice: Crevice | None = None
    terrain: Heightfield | None = field(default=None, compare=False)
    slope_rad: float = 0.0


def spoke_stiffness_n_per_m(params: Params, compliance: Compliance) -> float:
    """Radial spoke stiffness: the largest static wheel load deflects a spoke by the set amount."""
    load = max(params.rover.wheel_load_kg.values())
    return load * params.rover.gravity_m_s2 / compliance.spoke_static_deflection_m


def _f(x: float) -> str:
    return f"{x:.9g}"


def _vec(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def _wheel_xml(
    params: Params,
    wheel_id: str,
    *,
    pos: tuple[float, float, float],
    compliance: Compliance,
    blocked: bool,
) -> str:
    geo = params.geometry
    masses = params.masses
    drive = params.drive
    n = geo.spoke_count
    ell = geo.leg_length_m
    r = geo.foot_radius_m
    half_w = geo.width_m / 2.0
    inertia = wheel_inertia(geo, masses)
    r_hub = inertia.r_c1_m
    j_w = inertia.wheel_inertia_kg_m2
    armature = drive.gear_ratio**2 * (drive.motor_inertia_kg_m2 + drive.gearbox_inertia_kg_m2)
    stiffness = spoke_stiffness_n_per_m(params, compliance)
    load = params.rover.wheel_load_kg.get(wheel_id, max(params.rover.wheel_load_kg.values()))
    damping = 2.0 * compliance.spoke_damping_ratio * math.sqrt(stiffness * load)
    travel = _vec(-compliance.spoke_travel_m, compliance.spoke_travel_m)
    spring = f'stiffness="{_f(stiffness)}" damping="{_f(damping)}" limited="true" range="{travel}"'
    blocked_attr = ' limited="true" range="-0.02 0.02"' if blocked else ""
    lines = [
        f'<body name="wheel_{wheel_id}" pos="{_vec(*pos)}">',
        f'  <joint name="flex_x_{wheel_id}" type="slide" axis="1 0 0" {spring}/>',
        f'  <joint name="flex_z_{wheel_id}" type="slide" axis="0 0 1" {spring}/>',
        f'  <joint name="hinge_{wheel_id}" type="hinge" axis="0 1 0" armature="{_f(armature)}"'
        f' actuatorfrclimited="true" actuatorfrcrange="-1 1"{blocked_attr}/>',
        f'  <inertial pos="0 0 0" mass="{_f(inertia.wheel_mass_kg)}"'
        f' diaginertia="{_vec(j_w / 2.0, j_w, j_w / 2.0)}"/>',
        f'  <geom type="cylinder" size="{_vec(r_hub, half_w * 1.1)}" zaxis="0 1 0"'
        f' rgba="0.6 0.6 0.65 1" {_VISUAL}/>',
    ]
    for k in range(n):
        theta = 2.0 * math.pi * k / n
        u = (math.sin(theta), 0.0, math.cos(theta))
        foot = tuple(ell * x for x in u)
        rod_from = tuple(r_hub * x for x in u)
        rod_to = tuple((ell - 0.5 * r) * x for x in u)
        colour = "0.1 0.6 0.2 1" if k == 0 else "0.15 0.15 0.15 1"
        lines += [
            f'  <geom type="capsule" fromto="{_vec(*rod_from, *rod_to)}" size="0.008"'
            f' rgba="0.9 0.9 0.85 1" {_VISUAL}/>',
            f'  <geom name="foot_{wheel_id}_{k}" type="sphere" pos="{_vec(*foot)}"'
            f' size="{_f(r)}" rgba="{colour}" {_FOOT_CLASS}/>',
        ]
    lines.append("</body>")
    return "\n".join(lines)


def _box_inertia(mass: float, sx: float, sy: float, sz: float) -> tuple[float, float, float]:
    return (
        mass * (sy**2 + sz**2) / 12.0,
        mass * (sx**2 + sz**2) / 12.0,
        mass * (sx**2 + sy**2) / 12.0,
    )


def _rover_body_xml(params: Params, spec: SceneSpec, compliance: Compliance) -> str:
    rover = params.rover
    wheel_mass = wheel_inertia(params.geometry, params.masses).wheel_mass_kg
    order = [s for s in ("front", "middle", "rear") if any(w.segment == s for w in rover.wheels)]
    segs: list[tuple[str, float, float, float, list[str]]] = []  # name, x, com_x, com_y, ids
    masses: list[float] = []
    for seg in order:
        mounts = [w for w in rover.wheels if w.segment == seg and w.wheel_id in spec.wheel_ids]
        loads = np.array([rover.wheel_load_kg[w.wheel_id] for w in mounts])
        xs = np.array([w.position_m[0] for w in mounts])
        ys = np.array([w.position_m[1] for w in mounts])
        x_seg = float(xs.mean())
        com_x = float((loads * xs).sum() / loads.sum())
        com_y = float((loads * ys).sum() / loads.sum())
        segs.append((seg, x_seg, com_x, com_y, [w.wheel_id for w in mounts]))
        masses.append(max(float(loads.sum()) - len(mounts) * wheel_mass, 0.1))
    track = 2.0 * max(abs(w.position_m[1]) for w in rover.wheels)
    body_w = max(track - params.geometry.width_m * 2.0, 0.1)
    lines: list[str] = []
    x_prev = 0.0
    for i, (seg, x_seg, com_x, com_y, ids) in enumerate(segs):
        mass = masses[i]
        if i == 0:
            lines.append(f'<body name="seg_{seg}" pos="{_vec(x_seg, 0.0, spec.axle_height_m)}">')
            if not spec.chassis_fixed:
                lines.append('  <freejoint name="chassis"/>')
        else:
            dx = x_seg - x_prev
            lines.append(f'<body name="seg_{seg}" pos="{_vec(dx, 0.0, 0.0)}">')
            if not spec.chassis_fixed:
                hinge_pos = _vec(-dx / 2.0, 0.0, 0.0)
                lines += [
                    f'  <joint name="pitch_{seg}" type="hinge" axis="0 1 0" pos="{hinge_pos}"'
                    ' stiffness="400" damping="20" limited="true" range="-0.5 0.5"/>',
                    f'  <joint name="roll_{seg}" type="hinge" axis="1 0 0" pos="{hinge_pos}"'
                    ' stiffness="150" damping="10" limited="true" range="-0.5 0.5"/>',
                ]
        size = (0.25, body_w, 0.08)
        lines += [
            f'  <inertial pos="{_vec(com_x - x_seg, com_y, 0.0)}" mass="{_f(mass)}"'
            f' diaginertia="{_vec(*_box_inertia(mass, *size))}"/>',
            f'  <geom type="box" size="{_vec(size[0] / 2, size[1] / 2, size[2] / 2)}"'
            f' pos="0 0 0.02" rgba="0.85 0.55 0.2 1" {_VISUAL}/>',
        ]
        for wheel_id in ids:
            mount = rover.wheel(wheel_id)
            lines.append(
                _wheel_xml(
                    params,
                    wheel_id,
                    pos=(mount.position_m[0] - x_seg, mount.position_m[1], 0.0),
                    compliance=compliance,
                    blocked=wheel_id in spec.blocked_wheels,
                )
            )
        x_prev = x_seg
    lines += ["</body>"] * len(segs)
    return "\n".join(lines)


def _rig_xml(params: Params, spec: SceneSpec, compliance: Compliance) -> str:
    wheel_id = spec.wheel_ids[0]
    wheel_mass = wheel_inertia(params.geometry, params.masses).wheel_mass_kg
    carriage = max(spec.rig_load_kg - wheel_mass, 0.05)
    lines = [f'<body name="carriage" pos="{_vec(0.0, 0.0, spec.axle_height_m)}">']
    if spec.rig_x_free:
        lines.append('  <joint name="rig_x" type="slide" axis="1 0 0"/>')
    if spec.rig_z_free:
        lines.append('  <joint name="rig_z" type="slide" axis="0 0 1"/>')
    lines += [
        f'  <inertial pos="0 0 0" mass="{_f(carriage)}" diaginertia="0.01 0.01 0.01"/>',
        f'  <geom type="box" size="0.03 0.01 0.03" pos="0 0.06 0" rgba="0.3 0.3 0.8 1" {_VISUAL}/>',
        _wheel_xml(
            params,
            wheel_id,
            pos=(0.0, 0.0, 0.0),
            compliance=compliance,
            blocked=wheel_id in spec.blocked_wheels,
        ),
        "</body>",
    ]
    return "\n".join(lines)


def _ground_xml(spec: SceneSpec) -> tuple[str, str]:
    """(asset XML, worldbody XML) of the ground."""
    if spec.terrain is None:
        ground = f'<geom name="ground" type="plane" size="0 0 1" material="grid" {_GROUND_CLASS}/>'
        return "", ground
    hf = spec.terrain
    rows, cols = hf.heights_m.shape
    lo = float(hf.heights_m.min())
    span = max(float(hf.heights_m.max()) - lo, 1e-4)
    asset = (
        f'<hfield name="terrain" nrow="{rows}" ncol="{cols}"'
        f' size="{_vec(hf.half_size_m, hf.half_size_m, span, 0.1)}"/>'
    )
    ground = (
        f'<geom name="ground" type="hfield" hfield="terrain" pos="{_vec(0.0, 0.0, lo)}"'
        f' rgba="0.55 0.5 0.45 1" {_GROUND_CLASS}/>'
    )
    return asset, ground


def build_mjcf(
    params: Params, spec: SceneSpec, *, compliance: Compliance, timestep_s: float
) -> str:
    """The MJCF text of a scene (the heightfield's data is set after compiling)."""
    asset, ground = _ground_xml(spec)
    walls = ""
    grounds = ["ground"]
    if spec.crevice is not None:
        cv = spec.crevice
        t = 0.05
        for i, side in enumerate((-1.0, 1.0)):
            x = side * (cv.half_width_m + t)
            walls += (
                f'<geom name="wall_{i}" type="box" size="{_vec(t, 0.2, cv.height_m / 2)}"'
                f' pos="{_vec(x, 0.0, cv.height_m / 2)}" rgba="0.5 0.4 0.35 1"'
                f" {_GROUND_CLASS}/>\n"
            )
            grounds.append(f"wall_{i}")
    # the foot contact (TPU on rock): sliding friction only (condim 3), soft (solref)
    contact = (
        f'condim="3" friction="{_vec(compliance.foot_friction, compliance.foot_friction)}'
        f' 0.005 0.0001 0.0001"'
        f' solref="{_vec(compliance.foot_timeconst_s, compliance.foot_dampratio)}"'
    )
    pairs = [
        f'<pair geom1="foot_{wheel_id}_{k}" geom2="{g}" {contact}/>'
        for wheel_id in spec.wheel_ids
        for k in range(params.geometry.spoke_count)
        for g in grounds
    ]
    body = (
        _rover_body_xml(params, spec, compliance)
        if spec.rover
        else _rig_xml(params, spec, compliance)
    )
    sensors = []
    for wheel_id in spec.wheel_ids:
        for k in range(params.geometry.spoke_count):
            sensors.append(
                f'<contact name="load_{wheel_id}_{k}" geom1="foot_{wheel_id}_{k}"'
                ' data="force" reduce="netforce"/>'
            )
    # all position actuators first, then all feed-forward ones: ``ctrl`` and ``act`` are then
    # contiguous per kind, so the control step writes them as slices
    actuators = [
        f'<general name="pos_{wheel_id}" joint="hinge_{wheel_id}" dyntype="integrator"'
        ' gaintype="fixed" biastype="affine" gainprm="1" biasprm="0 -1 -1"/>'
        for wheel_id in spec.wheel_ids
    ] + [
        f'<motor name="ff_{wheel_id}" joint="hinge_{wheel_id}" gear="1"/>'
        for wheel_id in spec.wheel_ids
    ]
    g = params.rover.gravity_m_s2
    # on a slope of angle a, uphill towards +x: gravity (-g sin a, 0, -g cos a) (0 - x: no
    # negative zero on the level)
    gravity = _vec(0.0 - g * math.sin(spec.slope_rad), 0.0, -g * math.cos(spec.slope_rad))
    return f"""<mujoco model="rimless">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(timestep_s)}" integrator="implicitfast" solver="Newton" jacobian="dense"
          gravity="{gravity}" cone="pyramidal" iterations="30" ls_iterations="10">
    <flag energy="disable"/>
  </option>
  <visual><global offwidth="640" offheight="480"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.75 0.75 0.7" rgb2="0.65 0.65 0.6"/>
    <material name="grid" texture="grid" texrepeat="4 4" texuniform="true"/>
    {asset}
  </asset>
  <worldbody>
    <light pos="0 -1 3" dir="0 0.3 -1" directional="true"/>
    {ground}
    {walls}
    {body}
  </worldbody>
  <contact>
    {chr(10).join(pairs)}
  </contact>
  <actuator>
    {chr(10).join(actuators)}
  </actuator>
  <sensor>
    {chr(10).join(sensors)}
  </sensor>
</mujoco>
"""
