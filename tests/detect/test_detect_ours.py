"""``ours``: the motor ripple is removed before the detector sees the current."""

from __future__ import annotations

import math

import numpy as np

from rimless.detect import OursCore, StreamInput
from rimless.params import load_params


def test_ours_removes_the_ripple_at_the_rotor_frequency() -> None:
    params = load_params(None)
    gear = params.drive.gear_ratio
    rng = np.random.default_rng(0)
    t = np.arange(3000) / 100.0
    pos = 1.5 * t
    ripple = 0.045 * np.sin(gear * pos + 1.1)
    cur = 0.05 + ripple + rng.normal(0.0, 0.02, t.size)  # a wheel in the air
    block = StreamInput(
        cur[:, None], pos[:, None], np.full((t.size, 1), 1.5), np.ones((t.size, 1), bool)
    )
    out = OursCore(params, ["01"], delta_s=0.01).process(block)
    late = slice(1000, None)
    basis = np.column_stack((np.sin(gear * pos[late]), np.cos(gear * pos[late])))
    seen, *_ = np.linalg.lstsq(basis, out.filtered_current_a[late, 0] - 0.05, rcond=None)
    assert math.hypot(*seen) < 0.1 * 0.045
