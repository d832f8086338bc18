"""Named sets of simulations: ``protocol-a`` (thesis table A.1 + sect. 4.2.2), ``benchmark`` and
``generalization`` (held-out physics: other speeds, controller tunings, compliance, spoke count,
loads and current scales than ``benchmark``)."""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rimless.errors import OutputExistsError, ParameterError
from rimless.params import Params, load_params
from rimless.recording import Recording
from rimless.sim.config import Compliance, DriveTuning, Integration
from rimless.sim.simulate import simulate

__all__ = ["SUITES", "SimSpec", "run_suite", "suite"]

SUITES = ("protocol-a", "benchmark", "generalization")


@dataclass(frozen=True, slots=True, kw_only=True)
class SimSpec:
    """One simulation of a suite (arguments of :func:`rimless.sim.simulate`).

    Attributes:
        name: file stem, unique within the suite.
        case: the case.
        gait: ``"sync"``, ``"tripod"`` or None (case default).
        speed_rad_s: commanded wheel velocity, rad/s.
        duration_s: length, s.
        terrain: ``"flat"``, ``"rough"``, a terrain seed, or None (case default).
        slope_rad: the ground's inclination along the driving direction, rad (positive uphill).
        seed: random seed.
        current_gain: reported current scale.
        load_scale: factor on the wheel loads.
        spoke_count: spokes per wheel, or None for the parameter set's.
        tuning: the motion controller's tuning, or None for the simulator's default.
        compliance: spoke and foot compliance, or None for the simulator's default.
        commands: ``"constant"``, ``"operator"`` or None (case default;
            :data:`rimless.sim.cases.COMMANDS`).
    """

    name: str
    case: str
    gait: str | None = None
    speed_rad_s: float = 2.0
    duration_s: float = 10.0
    terrain: str | int | None = None
    slope_rad: float = 0.0
    seed: int = 0
    current_gain: float = 1.0
    load_scale: float = 1.0
    spoke_count: int | None = None
    tuning: DriveTuning | None = None
    compliance: Compliance | None = None
    commands: str | None = None

    def params(self, base: Params | None = None) -> Params:
        """The parameter set of this run (``base`` or SCOUT, spoke count replaced)."""
        p = load_params() if base is None else base
        if self.spoke_count is None or self.spoke_count == p.geometry.spoke_count:
            return p
        geometry = dataclasses.replace(p.geometry, spoke_count=self.spoke_count)
        return dataclasses.replace(
            p, geometry=geometry, source=f"{p.source} (n={self.spoke_count})"
        )

    def run(
        self, *, params: Params | None = None, integration: Integration | None = None
    ) -> Recording:
        """Simulate it (``integration``: the time stepping, e.g. another controller rate,
        :meth:`Integration.at_rate`; None for the simulator's 100 Hz)."""
        rec = simulate(
            self.case,
            gait=self.gait,
            commands=self.commands,
            speed_rad_s=self.speed_rad_s,
            duration_s=self.duration_s,
            terrain=self.terrain,
            slope_rad=self.slope_rad,
            seed=self.seed,
            current_gain=self.current_gain,
            params=self.params(params),
            load_scale=self.load_scale,
            tuning=self.tuning,
            compliance=self.compliance,
            integration=integration,
        )
        attrs = dict(rec.attrs)
        attrs["suite_run"] = self.name
        return dataclasses.replace(rec, attrs=attrs)

    def to_dict(self) -> dict[str, object]:
        """Plain data (JSON-ready)."""
        return dataclasses.asdict(self)


# thesis table A.1: Protocol A case -> (rover case, durations of the three attempts, s)
_TABLE_A1 = (
    (1, "rover-lifted", (31.0, 46.0, 62.0)),
    (2, "rover-bench", (3.0, 3.0, 5.0)),
    (3, "rover-sync", (12.0, 21.0, 31.0)),
    (4, "rover-tripod", (11.0, 21.0, 25.0)),
    (5, "rover-rough", (31.0, 45.0, 65.0)),
)
_WHEEL = ("wheel-free-spin", "wheel-flat", "wheel-fixed-height", "wheel-crevice", "wheel-rough")


def _protocol_a() -> list[SimSpec]:
    specs = [
        SimSpec(name=f"case{c}-{a + 1}_{case}", case=case, duration_s=d, seed=10 * c + a + 1)
        for c, case, durations in _TABLE_A1
        for a, d in enumerate(durations)
    ]
    # the single-wheel cases of sect. 4.2.2, 20 s each (sect. 4.2.1: "simulation time 20 s")
    specs += [
        SimSpec(name=f"wheel{i + 1}_{case}", case=case, duration_s=20.0, seed=100 + i)
        for i, case in enumerate(_WHEEL)
    ]
    return specs


def _benchmark() -> list[SimSpec]:
    """24 runs of 10-20 s: speeds 0.5-5 rad/s, loads, terrains, gains 0.1 and 1, n = 3 and 5."""
    rng = np.random.default_rng(20240123)
    cases = (
        "rover-tripod",
        "rover-sync",
        "rover-rough",
        "rover-tripod",
        "wheel-flat",
        "wheel-fixed-height",
        "wheel-rough",
        "rover-lifted",
    )
    speeds = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0)
    specs: list[SimSpec] = []
    for i in range(24):
        case = cases[i % len(cases)]
        terrain: str | None = None
        if case == "rover-tripod" and i % 2:
            terrain = "rough"
        specs.append(
            SimSpec(
                name=f"bench{i + 1:02d}_{case}",
                case=case,
                speed_rad_s=speeds[(i * 5) % len(speeds)],
                duration_s=float(rng.choice((10.0, 15.0, 20.0))),
                terrain=terrain,
                seed=1000 + i,
                current_gain=(1.0, 0.1)[(i // 2) % 2],
                load_scale=float(rng.choice((0.7, 1.0, 1.3))),
                spoke_count=(3, 5)[(i // 3) % 2],
            )
        )
    return specs


# the generalization suite's controller and compliance variants (by variant name)
_GENERALIZATION_TUNING = {
    "slow-controller": DriveTuning(velocity_bandwidth_hz=5.0),
    "fast-controller": DriveTuning(velocity_bandwidth_hz=40.0, integral_time_s=0.1),
}
_GENERALIZATION_COMPLIANCE = {
    "soft": Compliance(spoke_static_deflection_m=0.008, foot_timeconst_s=0.03),
}


def _generalization() -> list[SimSpec]:
    """23 runs of 12-20 s whose physics ``benchmark`` does not contain (a held-out check).

    Speeds 0.25, 0.5, 6 and 8 rad/s (tripod and synchronous gaits); at 2 rad/s on the tripod,
    synchronous and rough cases: a slow (5 Hz) and a fast (40 Hz, 0.1 s integral) velocity
    controller, soft spokes and feet (8 mm static deflection, 30 ms foot time constant), four
    spokes, loads x1.6; current gains 0.3 or 3.
    """
    rng = np.random.default_rng(777)
    runs: list[tuple[str, float, str]] = [
        (case, speed, "base")
        for case in ("rover-tripod", "rover-sync")
        for speed in (0.25, 0.5, 6.0, 8.0)
    ]
    runs += [
        (case, 2.0, variant)
        for case in ("rover-tripod", "rover-sync", "rover-rough")
        for variant in ("slow-controller", "fast-controller", "soft", "four-spokes", "heavy")
    ]
    specs: list[SimSpec] = []
    for k, (case, speed, variant) in enumerate(runs):
        gain = float(rng.choice((0.3, 3.0)))
        specs.append(
            SimSpec(
                name=f"gen{k + 1:02d}_{case}_{variant}_{speed:g}",
                case=case,
                speed_rad_s=speed,
                duration_s=20.0 if speed < 1.0 else 12.0,
                seed=5000 + k,
                current_gain=gain,
                load_scale=1.6 if variant == "heavy" else 1.0,
                spoke_count=4 if variant == "four-spokes" else None,
                tuning=_GENERALIZATION_TUNING.get(variant),
                compliance=_GENERALIZATION_COMPLIANCE.get(variant),
            )
        )
    return specs


def suite(name: str) -> list[SimSpec]:
    """The specs of a named suite (:data:`SUITES`)."""
    if name == "protocol-a":
        return _protocol_a()
    if name == "benchmark":
        return _benchmark()
    if name == "generalization":
        return _generalization()
    raise ParameterError(f"suite: unknown {name!r} (known: {', '.join(SUITES)})")


def run_suite(
    name: str,
    out_dir: str | os.PathLike[str],
    *,
    force: bool = False,
    params: Params | None = None,
    integration: Integration | None = None,
) -> list[Path]:
    """Simulate a suite into ``out_dir`` (one ``<spec.name>.h5`` each, plus ``manifest.json``),
    each run with ``integration`` (:meth:`SimSpec.run`).

    Raises:
        OutputExistsError: a file exists and ``force`` is False (checked before simulating).
    """
    from rimless.io import atomic_write, write_recording

    specs = suite(name)
    out = Path(out_dir)
    paths = [out / f"{s.name}.h5" for s in specs]
    manifest = out / "manifest.json"
    if not force:
        for path in [*paths, manifest]:
            if path.exists():
                raise OutputExistsError(f"{path}: exists (use force to overwrite)")
    out.mkdir(parents=True, exist_ok=True)
    for spec, path in zip(specs, paths, strict=True):
        write_recording(path, spec.run(params=params, integration=integration), force=force)
    with atomic_write(manifest, force=force) as tmp:
        tmp.write_text(
            json.dumps(
                {
                    "suite": name,
                    "runs": [
                        dict(s.to_dict(), file=p.name) for s, p in zip(specs, paths, strict=True)
                    ],
                },
                indent=2,
            )
            + "\n",
            encoding="utf-8",
        )
    return paths
