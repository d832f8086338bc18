"""Random rough terrain: a smooth heightfield from a seed (thesis sect. 4.2.1, "Noise" surface)."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter

from rimless.sim.mjcf import Heightfield

__all__ = ["rough_terrain"]


def rough_terrain(
    seed: int,
    *,
    half_size_m: float = 15.0,
    cell_m: float = 0.1,
    rms_height_m: float = 0.012,
    correlation_length_m: float = 0.4,
    flat_radius_m: float = 0.8,
) -> Heightfield:
    """Gaussian-filtered white noise scaled to ``rms_height_m``, flat (zero) near the origin.

    The start area (within ``flat_radius_m`` of the origin) blends smoothly into the terrain so
    that the rover or wheel starts on level ground at height 0.
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x7E44A1]))
    cells = round(2.0 * half_size_m / cell_m) + 1
    noise = rng.normal(0.0, 1.0, (cells, cells))
    h = gaussian_filter(noise, correlation_length_m / cell_m, mode="wrap")
    h *= rms_height_m / max(float(h.std()), 1e-12)
    axis = np.linspace(-half_size_m, half_size_m, cells)
    rr = np.hypot(axis[None, :], axis[:, None])
    blend = np.clip((rr - flat_radius_m) / flat_radius_m, 0.0, 1.0)
    h *= blend**2 * (3.0 - 2.0 * blend)
    return Heightfield(heights_m=np.asarray(h, dtype=np.float64), half_size_m=half_size_m)
