"""`rimless model`: parameters and figures as text and JSON; bad files give one line."""

from __future__ import annotations

import json
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import pytest
import tomli_w

from rimless.cli.main import main


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["model", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_output(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(capsys, "--format", "json")
    assert code == 0
    assert err == ""
    data = json.loads(out)
    ids = ["01", "02", "03", "04", "05", "06"]
    assert data["variant"] == "physical"
    assert sorted(data["load_fraction"]) == ids
    assert sorted(data["wheel_load_kg"]) == ids
    assert sorted(data["peak_gravity_current_a"]) == ids
    assert data["load_fraction"]["04"] == pytest.approx(4.3708, abs=0.5e-4)  # eq. B.5
    assert data["wheel_load_kg"]["04"] == pytest.approx(4.5758, rel=1e-3)  # eq. B.6
    assert data["weighing"]["measured_sum_kg"] == pytest.approx(21.924)  # eq. B.3
    assert data["parameters"]["drive"]["gear_ratio"] == 66.0
    for key in ("wheel_inertia_kg_m2", "inertia_at_wheel_kg_m2", "inertia_at_motor_kg_m2"):
        assert data[key] > 0
    thesis = json.loads(_run(capsys, "--format", "json", "--variant", "thesis")[1])
    assert thesis["variant"] == "thesis"
    assert thesis["wheel_inertia_kg_m2"] == pytest.approx(2.7911e-3, rel=1e-3)  # eq. 3.9


def test_text_output(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "--variant", "thesis")
    assert code == 0
    assert "variant thesis" in out
    assert "drive.gear_ratio" in out
    lines = out.splitlines()
    row = next(line for line in lines if line.strip().startswith("r_c1"))
    assert row.split()[-2:] == ["28.7", "mm"]
    wheel_rows = [line.split() for line in lines if line.strip()[:3] in ("01 ", "04 ")]
    assert [r[0] for r in wheel_rows] == ["01", "04"]
    assert wheel_rows[1][3] == "4.3708"
    # Aligned: every row of the per-wheel table has the same length.
    start = next(i for i, line in enumerate(lines) if line.startswith("Per wheel"))
    table = lines[start + 2 : start + 9]
    assert len({len(line) for line in table}) == 1


def _scout() -> dict[str, Any]:
    text = resources.files("rimless.params").joinpath("data/scout.toml").read_text("utf-8")
    return tomllib.loads(text)


_DELETE = object()


@pytest.mark.parametrize(
    ("table", "key", "value", "message"),
    [
        ("drive", "gear_ratio", _DELETE, "drive.gear_ratio: missing key"),
        ("drive", "gear_ratio_x", 3.0, "drive.gear_ratio_x: unknown key"),
        ("drive", "gear_ratio", "66", "drive.gear_ratio: must be float"),
        ("wheel.masses", "foot_kg", -0.027, "wheel.masses.foot_kg: must be a positive number"),
        ("wheel.geometry", "spoke_count", 1, "wheel.geometry.spoke_count: must be >= 2"),
        ("drive", "gearbox_efficiency", 0.0, "drive.gearbox_efficiency: must lie in (0, 1]"),
        ("drive", "motor_efficiency", 1.5, "drive.motor_efficiency: must lie in (0, 1]"),
    ],
)
def test_bad_parameter_file_gives_one_line(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    table: str,
    key: str,
    value: Any,
    message: str,
) -> None:
    data = _scout()
    section = data
    for part in table.split("."):
        section = section[part]
    if value is _DELETE:
        del section[key]
    else:
        section[key] = value
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(data), "utf-8")
    code, out, err = _run(capsys, "--params", str(path))
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1
    assert "Traceback" not in err
    assert f"{path}: " in err
    assert message in err


def test_missing_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _, err = _run(capsys, "--params", str(tmp_path / "none.toml"))
    assert code == 2
    assert err.count("\n") == 1
    assert "none.toml: cannot read" in err
