"""Find and import the thesis-loop baseline, ``benchmarks/thesis_loop.py``.

The loop is a script beside the package, not part of it (it is the baseline the package is
measured against). It is found in the source checkout rimless runs from, or in the directory
``RIMLESS_BENCHMARKS_DIR`` names; an installed wheel has no loop, and the throughput section
then says so instead of a speed-up.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path
from types import ModuleType

import rimless

__all__ = ["LOOP_ENV", "find_thesis_loop", "load_thesis_loop"]

LOOP_ENV = "RIMLESS_BENCHMARKS_DIR"
"""Environment variable naming a directory that holds ``thesis_loop.py``."""

_MODULE_NAME = "rimless_benchmarks_thesis_loop"


def find_thesis_loop() -> Path | None:
    """The path of ``thesis_loop.py``, or ``None`` if there is none."""
    candidates = []
    if os.environ.get(LOOP_ENV):
        candidates.append(Path(os.environ[LOOP_ENV]))
    # src/rimless/__init__.py -> the checkout's root is two levels above the package.
    candidates.append(Path(rimless.__file__).resolve().parents[2] / "benchmarks")
    candidates.append(Path.cwd() / "benchmarks")
    for directory in candidates:
        path = directory / "thesis_loop.py"
        if path.is_file():
            return path
    return None


def load_thesis_loop() -> ModuleType | None:
    """Import ``thesis_loop.py`` (once per process), or ``None`` if it cannot be found."""
    if _MODULE_NAME in sys.modules:
        return sys.modules[_MODULE_NAME]
    path = find_thesis_loop()
    if path is None:
        return None
    spec = importlib.util.spec_from_file_location(_MODULE_NAME, path)
    if spec is None or spec.loader is None:
        return None
    module = importlib.util.module_from_spec(spec)
    sys.modules[_MODULE_NAME] = module  # dataclasses look their module up while executing it
    spec.loader.exec_module(module)
    return module
