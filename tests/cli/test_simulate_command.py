"""``rimless simulate`` end to end."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rimless.cli.main import main
from rimless.io import read_recording


def test_simulate_writes_a_deterministic_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a = tmp_path / "a.h5"
    b = tmp_path / "b.h5"
    args = ["simulate", "rover-tripod", "--duration", "1.5", "--seed", "4", "--current-gain", "0.1"]
    assert main([*args, "-o", str(a)]) == 0
    assert main([*args, "-o", str(b)]) == 0
    assert "wrote" in capsys.readouterr().out
    ra, rb = read_recording(a), read_recording(b)
    np.testing.assert_array_equal(ra.motors["03"].current_a, rb.motors["03"].current_a)
    assert ra.attrs["current_gain"] == 0.1
    assert main([*args, "-o", str(a)]) == 2  # exists, no --force
    assert "exists" in capsys.readouterr().err
    assert main([*args, "-o", str(a), "--force"]) == 0


def test_simulate_at_another_controller_rate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "fast.h5"
    assert (
        main(["simulate", "wheel-free-spin", "--duration", "0.5", "--rate", "200", "-o", str(out)])
        == 0
    )
    assert read_recording(out).sample_rate_hz == pytest.approx(200.0)
    assert main(["simulate", "wheel-free-spin", "--rate", "0", "-o", str(tmp_path / "x.h5")]) == 2
    assert "sample_rate_hz" in capsys.readouterr().err
    assert not (tmp_path / "x.h5").exists()


def test_simulate_on_a_slope(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "up.h5"
    args = ["simulate", "rover-sync", "--duration", "1", "--slope", "0.2", "-o", str(out)]
    assert main(args) == 0
    assert read_recording(out).attrs["slope_rad"] == 0.2
    assert main(["simulate", "rover-sync", "--slope", "1", "-o", str(tmp_path / "x.h5")]) == 2
    assert "slope_rad" in capsys.readouterr().err
    assert not (tmp_path / "x.h5").exists()


def test_simulate_driven_by_an_operator(tmp_path: Path) -> None:
    out = tmp_path / "lifted.h5"
    args = ["simulate", "rover-lifted", "--commands", "operator", "--duration", "8", "--seed", "2"]
    assert main([*args, "-o", str(out)]) == 0
    assert read_recording(out).attrs["commands"] == "operator"
    with pytest.raises(SystemExit):
        main(["simulate", "rover-lifted", "--commands", "gamepad", "-o", str(tmp_path / "x.h5")])


def test_simulate_usage_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = str(tmp_path / "x.h5")
    assert main(["simulate", "-o", out]) == 2
    assert "CASE" in capsys.readouterr().err
    assert main(["simulate", "rover-sync", "--gait", "tripod", "-o", out]) == 2
    assert "gait" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["simulate", "rover-sync", "--terrain", "bumpy", "-o", out])


def test_simulate_video_gif(tmp_path: Path) -> None:
    from PIL import Image

    gif = tmp_path / "v.gif"
    out = tmp_path / "v.h5"
    code = main(
        ["simulate", "wheel-fixed-height", "--duration", "0.5", "--video", str(gif), "-o", str(out)]
    )
    assert code == 0
    with Image.open(gif) as im:
        assert getattr(im, "n_frames", 1) >= 5
    assert read_recording(out).attrs["case"] == "wheel-fixed-height"


def test_cli_names_every_case_and_suite_of_the_simulator() -> None:
    # the command keeps its own copies (its --help needs no simulator import): kept in sync
    from rimless.cli.commands import simulate as command
    from rimless.sim import CASES, COMMANDS, SUITES

    assert set(command._CASES) == set(CASES)
    assert command._SUITES == SUITES
    assert command._COMMANDS == COMMANDS
