"""Where a benchmark ran: machine, software versions, date, and the command that made it.

Every figure ``rimless bench`` prints is only meaningful with the machine it came from, so the
report's header and its JSON carry this record.
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import sys
from dataclasses import asdict, dataclass
from importlib import metadata
from pathlib import Path

__all__ = ["Environment", "capture_environment"]

_PACKAGES = ("rimless", "numpy", "scipy", "h5py", "mujoco", "rich")


@dataclass(frozen=True, slots=True)
class Environment:
    """The machine and software a benchmark ran on.

    Attributes:
        date_utc: start of the run, ISO 8601, UTC, seconds.
        hostname: the machine's network name.
        cpu_model: the processor's model name (``/proc/cpuinfo``), or the platform's guess.
        cpu_count: logical processors the process may use.
        memory_total_bytes: physical memory, bytes (0 if unknown).
        os: operating system and kernel release.
        python: interpreter version.
        versions: package name -> installed version ("missing" if not installed).
        command: the command line that made the run.
    """

    date_utc: str
    hostname: str
    cpu_model: str
    cpu_count: int
    memory_total_bytes: int
    os: str
    python: str
    versions: dict[str, str]
    command: str

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready mapping of every field."""
        return asdict(self)

    def summary(self) -> str:
        """One line naming the machine: CPU, cores, memory, OS."""
        gib = self.memory_total_bytes / 2**30
        return (
            f"{self.cpu_model}, {self.cpu_count} logical CPUs, {gib:.1f} GiB RAM, {self.os}, "
            f"Python {self.python}"
        )


def _cpu_model() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return platform.processor() or platform.machine() or "unknown"
    for line in text.splitlines():
        if line.lower().startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine() or "unknown"


def _memory_total_bytes() -> int:
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 0


def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "missing"


def capture_environment(*, command: str | None = None) -> Environment:
    """Record the machine, the package versions and the time now (UTC).

    Args:
        command: the command line to record; default: this process's ``sys.argv``.
    """
    if command is None:
        command = " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv else ""
    return Environment(
        date_utc=_dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat(),
        hostname=platform.node(),
        cpu_model=_cpu_model(),
        cpu_count=_cpu_count(),
        memory_total_bytes=_memory_total_bytes(),
        os=f"{platform.system()} {platform.release()}",
        python=platform.python_version(),
        versions={name: _version(name) for name in _PACKAGES},
        command=command,
    )
