"""The block form of the FFT Savitzky-Golay filter: the same bits however it is cut."""

from __future__ import annotations

import numpy as np
import pytest

from rimless.signal import savgol as savgol_module
from rimless.signal import savgol_smooth, savgol_smooth_blocks, savgol_smooth_many


@pytest.mark.parametrize("n", [0, 1, 50, 101, 102, 4095, 4096, 4097, 12_345, 40_000])
@pytest.mark.parametrize("parts", [1, 2, 3, 16])
def test_blocks_cover_every_row_once_and_equal_the_whole(n: int, parts: int) -> None:
    # drawn whole, or in shares as threads filtering one signal together draw them: every row
    # once, with savgol_smooth_many's values
    x = np.random.default_rng(n + parts).standard_normal((n, 2))
    whole = savgol_smooth_many(x, derivs=(0, 1), delta_s=0.01)
    seen = np.zeros(n, dtype=int)
    got = [np.full_like(x, np.nan) for _ in range(2)]
    for part in range(parts):
        for lo, hi, ys in savgol_smooth_blocks(
            x, derivs=(0, 1), delta_s=0.01, part=part, parts=parts
        ):
            seen[lo:hi] += 1
            for out, y in zip(got, ys, strict=True):
                out[lo:hi] = y
    assert (seen == 1).all()
    for g, w in zip(got, whole, strict=True):
        np.testing.assert_array_equal(g, w)
    if n:
        np.testing.assert_allclose(whole[0], savgol_smooth(x, delta_s=0.01), rtol=0, atol=1e-12)


def test_grouping_and_memory_layout_do_not_change_a_bit(monkeypatch: pytest.MonkeyPatch) -> None:
    x = np.random.default_rng(5).standard_normal((30_000, 3))
    want = savgol_smooth_many(x, derivs=(0, 1), delta_s=0.01)
    for values in (1, 4096 * 3 * 5, 1 << 22):
        monkeypatch.setattr(savgol_module, "_FFT_GROUP_VALUES", values)
        for layout in (x, np.asfortranarray(x), np.repeat(x, 2, axis=1)[:, ::2]):
            got = savgol_smooth_many(layout, derivs=(1, 0), delta_s=0.01)
            np.testing.assert_array_equal(got[0], want[1])
            np.testing.assert_array_equal(got[1], want[0])


@pytest.mark.parametrize(("part", "parts"), [(-1, 2), (2, 2), (0, 0)])
def test_a_part_outside_the_parts_is_refused(part: int, parts: int) -> None:
    with pytest.raises(ValueError, match="part"):
        next(savgol_smooth_blocks(np.zeros((500, 1)), derivs=(0,), part=part, parts=parts))
