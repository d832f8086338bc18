"""Offscreen video of a simulated case (like thesis fig. 5.13), written as an animated GIF.

MuJoCo's renderer draws offscreen through EGL (default) or OSMesa (``MUJOCO_GL=osmesa``);
Pillow (a matplotlib dependency) encodes the GIF, so no video encoder is needed.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from rimless.errors import OutputExistsError, RimlessError
from rimless.recording import Recording
from rimless.sim._mujoco import import_mujoco
from rimless.sim.simulate import simulate

__all__ = ["simulate_with_video"]


class _Frames:
    def __init__(self, *, every: int, width: int, height: int) -> None:
        self.every = every
        self.width = width
        self.height = height
        self.count = 0
        self.frames: list[np.ndarray] = []
        self.renderer: Any = None
        self.camera: Any = None

    def __call__(self, model: Any, data: Any, time_s: float) -> None:
        self.count += 1
        if (self.count - 1) % self.every:
            return
        mujoco = import_mujoco()
        if self.renderer is None:
            try:
                self.renderer = mujoco.Renderer(model, height=self.height, width=self.width)
            except Exception as exc:  # the GL backend's own errors vary
                raise RimlessError(
                    f"--video: offscreen rendering failed ({exc}); set MUJOCO_GL=osmesa or egl"
                ) from None
            self.camera = mujoco.MjvCamera()
            self.camera.distance = 0.9 if model.nbody < 8 else 2.2
            self.camera.elevation = -15.0
            self.camera.azimuth = 90.0
        body = 1  # the carriage or the front segment
        self.camera.lookat[:] = data.xpos[body] + np.array([0.0, 0.0, -0.05])
        if model.nbody >= 8:
            self.camera.lookat[0] -= 0.4
        self.renderer.update_scene(data, camera=self.camera)
        self.frames.append(self.renderer.render().copy())

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()


def simulate_with_video(
    video_path: str | os.PathLike[str],
    case: str,
    *,
    fps: float = 20.0,
    width: int = 480,
    height: int = 360,
    force: bool = False,
    **kwargs: Any,
) -> Recording:
    """:func:`rimless.sim.simulate` that also writes an animated GIF of the run."""
    from PIL import Image

    from rimless.io import atomic_write

    path = Path(video_path)
    if path.suffix.lower() != ".gif":
        raise RimlessError(f"{path}: --video writes an animated GIF; name it *.gif")
    if path.exists() and not force:
        raise OutputExistsError(f"{path}: exists (use --force to overwrite)")
    every = max(1, round(100.0 / fps))
    frames = _Frames(every=every, width=width, height=height)
    try:
        rec = simulate(case, frame_callback=frames, **kwargs)
    finally:
        frames.close()
    images = [Image.fromarray(f) for f in frames.frames]
    if not images:
        raise RimlessError(f"{path}: no frames rendered")
    with atomic_write(path, force=force) as tmp:
        images[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=round(1000.0 * every / 100.0),
            loop=0,
        )
    return rec
