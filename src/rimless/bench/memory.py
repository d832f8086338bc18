"""Peak-memory measurement: the resident set of this process, and of one call in a fresh one.

The peak resident set size is a high-water mark of the whole process. A clean figure for one
piece of work therefore runs it in a fresh process (:func:`run_isolated`): it imports what the
work needs and warms up, then resets the high-water mark to the current resident set (Linux:
``/proc/self/clear_refs``; elsewhere the mark is the peak since the start), notes the resident
set, does the work, and reports the peak's growth over that: what the work itself needed on top
of the interpreter, its libraries and their caches. RSS counts every allocation (numpy, HDF5's
chunk cache and decompression buffers), which ``tracemalloc`` would miss.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rimless.errors import RimlessError

__all__ = ["current_rss_bytes", "peak_rss_bytes", "reset_peak_rss", "run_isolated"]


def _status_kib(field: str) -> int | None:
    try:
        text = Path("/proc/self/status").read_text(encoding="ascii")
    except OSError:
        return None
    for line in text.splitlines():
        if line.startswith(f"{field}:"):
            return int(line.split()[1])
    return None


def peak_rss_bytes() -> int:
    """This process's peak resident set size, bytes: since the last :func:`reset_peak_rss`
    (Linux ``VmHWM``), else since the start (``ru_maxrss``; KiB on Linux, bytes on macOS)."""
    hwm = _status_kib("VmHWM")
    if hwm is not None:
        return hwm * 1024
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(peak) if sys.platform == "darwin" else int(peak) * 1024


def reset_peak_rss() -> bool:
    """Reset the peak to the current resident set (Linux >= 4.0: ``/proc/self/clear_refs``).

    Returns whether it worked; if not, :func:`peak_rss_bytes` is the peak since the start.
    """
    try:
        Path("/proc/self/clear_refs").write_text("5", encoding="ascii")
    except OSError:
        return False
    return True


def current_rss_bytes() -> int:
    """This process's resident set size now, bytes (``/proc/self/statm``; else the peak)."""
    try:
        fields = Path("/proc/self/statm").read_text(encoding="ascii").split()
    except OSError:
        return peak_rss_bytes()
    return int(fields[1]) * os.sysconf("SC_PAGE_SIZE")


def run_isolated(
    module: str,
    args: Sequence[str],
    *,
    timeout_s: float = 1800.0,
    env: Mapping[str, str] | None = None,
) -> dict[str, Any]:
    """Run ``python -m module *args`` in a fresh interpreter; return the JSON it prints last.

    The worker prints one JSON object on its last line of stdout. A worker that fails or prints
    no JSON raises a :class:`RimlessError` carrying its stderr's tail.
    """
    cmd = [sys.executable, "-m", module, *args]
    run_env = dict(os.environ if env is None else env)
    try:
        proc = subprocess.run(
            cmd, capture_output=True, text=True, timeout=timeout_s, env=run_env, check=False
        )
    except subprocess.TimeoutExpired as exc:
        raise RimlessError(f"{module}: timed out after {timeout_s:.0f} s") from exc
    lines = [line for line in proc.stdout.splitlines() if line.strip()]
    if proc.returncode != 0 or not lines:
        tail = "\n".join(proc.stderr.strip().splitlines()[-5:])
        raise RimlessError(f"{module} {' '.join(args)}: exit {proc.returncode}: {tail}")
    try:
        result = json.loads(lines[-1])
    except json.JSONDecodeError as exc:
        raise RimlessError(f"{module}: last line of output is not JSON: {lines[-1]!r}") from exc
    if not isinstance(result, dict):
        raise RimlessError(f"{module}: expected a JSON object, got {type(result).__name__}")
    return result
