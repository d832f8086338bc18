"""``rimless model``: the parameter set and the drive-chain figures derived from it."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from typing import Any

from rimless.model import VARIANTS, DriveFigures, drive_figures
from rimless.params import Params, load_distribution, load_params, params_to_mapping

__all__ = ["HELP", "NAME", "add_arguments", "figures_to_mapping", "format_text", "run"]

NAME = "model"
HELP = "print the rover parameters and the drive-chain figures derived from them"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``rimless model``."""
    parser.add_argument(
        "--params",
        metavar="FILE",
        default=None,
        help="parameter file (TOML); default: the embedded SCOUT set",
    )
    parser.add_argument(
        "--variant",
        choices=VARIANTS,
        default=VARIANTS[0],
        help="model variant (default: %(default)s; 'thesis' = equations as printed)",
    )
    parser.add_argument(
        "--format",
        choices=("text", "json"),
        default="text",
        help="output format (default: %(default)s)",
    )


def figures_to_mapping(params: Params, figures: DriveFigures) -> dict[str, Any]:
    """Parameters and figures as plain JSON-ready data (the keys of ``--format json``)."""
    inertia = figures.inertia
    weighing: dict[str, float] | None = None
    if params.rover.weighing is not None:
        dist = load_distribution(params.rover.weighing)
        weighing = {
            "measured_sum_kg": dist.measured_sum_kg,
            "discrepancy_kg": dist.discrepancy_kg,
        }
    return {
        "source": params.source,
        "variant": figures.variant,
        "parameters": params_to_mapping(params),
        "hub_area_m2": inertia.hub_area_m2,
        "r_c1_m": inertia.r_c1_m,
        "r_c2_m": inertia.r_c2_m,
        "r_c3_m": inertia.r_c3_m,
        "area_c12_m2": inertia.area_c12_m2,
        "area_c23_m2": inertia.area_c23_m2,
        "wheel_mass_kg": inertia.wheel_mass_kg,
        "j1_kg_m2": inertia.j1_kg_m2,
        "j2_kg_m2": inertia.j2_kg_m2,
        "j3_kg_m2": inertia.j3_kg_m2,
        "wheel_inertia_kg_m2": figures.wheel_inertia_kg_m2,
        "inertia_at_wheel_kg_m2": figures.inertia_at_wheel_kg_m2,
        "inertia_at_motor_kg_m2": figures.inertia_at_motor_kg_m2,
        "coulomb_friction_nm": params.drive.coulomb_friction_nm,
        "reference_velocity_rad_s": figures.reference_velocity_rad_s,
        "peak_gravity_angle_rad": figures.peak_gravity_angle_rad,
        "weighing": weighing,
        "load_fraction": dict(figures.load_fraction),
        "wheel_load_kg": dict(figures.wheel_load_kg),
        "peak_gravity_torque_nm": dict(figures.peak_gravity_torque_nm),
        "peak_gravity_current_a": dict(figures.peak_gravity_current_a),
    }


def _flatten(data: Mapping[str, Any], prefix: str = "") -> list[tuple[str, str]]:
    rows: list[tuple[str, str]] = []
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            rows.extend(_flatten(value, f"{name}."))
        elif isinstance(value, float):
            rows.append((name, f"{value:.6g}"))
        else:
            rows.append((name, str(value)))
    return rows


def _table(title: str, rows: Sequence[tuple[str, ...]]) -> list[str]:
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = [title, "-" * len(title)]
    for row in rows:
        cells = [row[0].ljust(widths[0])] + [
            c.rjust(w) for c, w in zip(row[1:], widths[1:], strict=True)
        ]
        lines.append("  " + "  ".join(cells).rstrip())
    return [*lines, ""]


def format_text(params: Params, figures: DriveFigures) -> str:
    """The human-readable report of ``rimless model``."""
    data = figures_to_mapping(params, figures)
    params_rows = [(k, v) for k, v in _flatten(data["parameters"]) if ".wheels." not in k]
    lines = [f"rimless model: {params.source} (variant {figures.variant})", ""]
    lines += _table("Parameters", params_rows)
    inertia = figures.inertia
    derived = [
        ("hub area A_H (eq. 3.1)", f"{inertia.hub_area_m2 * 1e6:.1f}", "mm^2"),
        ("r_c1 (eq. 3.1)", f"{inertia.r_c1_m * 1e3:.1f}", "mm"),
        ("r_c2 (eq. 3.2)", f"{inertia.r_c2_m * 1e3:.1f}", "mm"),
        ("r_c3 (eq. 3.3)", f"{inertia.r_c3_m * 1e3:.1f}", "mm"),
        ("A_c12 (eq. 3.2)", f"{inertia.area_c12_m2 * 1e6:.1f}", "mm^2"),
        ("A_c23 (eq. 3.3)", f"{inertia.area_c23_m2 * 1e6:.1f}", "mm^2"),
        ("wheel mass, hub + n spokes + n feet (eq. B.1)", f"{inertia.wheel_mass_kg:.4f}", "kg"),
        ("J1, hub (eq. 3.6-3.8)", f"{inertia.j1_kg_m2:.4e}", "kg m^2"),
        ("J2, spokes (eq. 3.6-3.8)", f"{inertia.j2_kg_m2:.4e}", "kg m^2"),
        ("J3, feet (eq. 3.6-3.8)", f"{inertia.j3_kg_m2:.4e}", "kg m^2"),
        ("J_W (eq. 3.9)", f"{figures.wheel_inertia_kg_m2:.4e}", "kg m^2"),
        ("inertia seen at the wheel", f"{figures.inertia_at_wheel_kg_m2:.4e}", "kg m^2"),
        ("inertia seen at the motor", f"{figures.inertia_at_motor_kg_m2:.4e}", "kg m^2"),
        ("Coulomb friction k_t I_0 (motor)", f"{params.drive.coulomb_friction_nm:.4e}", "N m"),
        ("psi of the peak gravity torque", f"{figures.peak_gravity_angle_rad:.4f}", "rad"),
        ("currents at wheel speed", f"{figures.reference_velocity_rad_s:g}", "rad/s"),
    ]
    if data["weighing"] is not None:
        derived += [
            ("weighed sum m_sum (eq. B.3)", f"{data['weighing']['measured_sum_kg']:.3f}", "kg"),
            ("m_sum - m_real (eq. B.4)", f"{data['weighing']['discrepancy_kg']:.3f}", "kg"),
        ]
    lines += _table("Derived figures", [("figure", "value", "unit"), *derived])
    wheel_rows: list[tuple[str, ...]] = [
        ("wheel", "segment", "side", "Q_i", "load kg", "peak M_g N m", "peak I_g A")
    ]
    for mount in params.rover.wheels:
        w = mount.wheel_id
        wheel_rows.append(
            (
                w,
                mount.segment,
                mount.side,
                f"{figures.load_fraction[w]:.4f}",
                f"{figures.wheel_load_kg[w]:.4f}",
                f"{figures.peak_gravity_torque_nm[w]:.3f}",
                f"{figures.peak_gravity_current_a[w]:.3f}",
            )
        )
    lines += _table("Per wheel (eq. B.5, B.6; peak gravity torque and its current)", wheel_rows)
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Print the parameters and derived figures; a bad file raises a ParameterError."""
    params = load_params(args.params)
    figures = drive_figures(params, variant=args.variant)
    if args.format == "json":
        json.dump(figures_to_mapping(params, figures), sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(format_text(params, figures) + "\n")
    return 0
