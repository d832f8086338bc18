"""The one place that imports MuJoCo (the optional 'sim' extra)."""

from __future__ import annotations

import os
from types import ModuleType

from rimless.errors import RimlessError

__all__ = ["import_mujoco"]


def import_mujoco() -> ModuleType:
    """Import :mod:`mujoco`, or raise a :class:`RimlessError` naming the extra to install.

    Offscreen rendering needs a GL backend before the first import; EGL is the default unless
    ``MUJOCO_GL`` says otherwise (``osmesa`` for software rendering).
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import mujoco
    except ImportError:
        raise RimlessError(
            "rimless.sim needs the 'sim' extra: pip install 'rimless[sim]'"
        ) from None
    return mujoco  # type: ignore[no-any-return]
