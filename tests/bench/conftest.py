"""Shared fixtures of the benchmark tests: the thesis loop module from ``benchmarks/``."""

from __future__ import annotations

from types import ModuleType

import pytest

from rimless.bench.loop import load_thesis_loop


@pytest.fixture(scope="session")
def thesis_loop() -> ModuleType:
    """``benchmarks/thesis_loop.py``, imported from the source checkout."""
    module = load_thesis_loop()
    if module is None:
        pytest.fail("benchmarks/thesis_loop.py not found beside the source tree")
    return module
