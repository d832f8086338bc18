"""Run the benchmark sections in order and collect a :class:`BenchReport`.

A section whose dependency is missing (an optional extra, a layer not there yet) is reported as
``"not measured: ..."``; a section that crashes is reported as ``"failed: ..."`` with its
traceback on the progress channel, and the other sections still run.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable, Mapping, Sequence

from rimless.bench.environment import capture_environment
from rimless.bench.report import BenchReport, Section
from rimless.bench.targets import PLANNED, planned_target

__all__ = ["SECTIONS", "Progress", "SectionFunc", "run_bench"]

Progress = Callable[[str], None]
SectionFunc = Callable[..., Section]


def _quality(*, quick: bool, progress: Progress) -> Section:
    from rimless.bench.quality import measure_quality

    return measure_quality(quick=quick, progress=progress)


def _generalization(*, quick: bool, progress: Progress) -> Section:
    from rimless.bench.quality import measure_generalization

    return measure_generalization(quick=quick, progress=progress)


def _robustness(*, quick: bool, progress: Progress) -> Section:
    from rimless.bench.robustness import measure_robustness

    return measure_robustness(quick=quick, progress=progress)


def _throughput(*, quick: bool, progress: Progress) -> Section:
    from rimless.bench.throughput import measure_throughput

    return measure_throughput(quick=quick, progress=progress)


def _scaling(*, quick: bool, progress: Progress) -> Section:
    from rimless.bench.scaling import measure_scaling

    return measure_scaling(quick=quick, progress=progress)


def _onboard(*, quick: bool, progress: Progress) -> Section:
    from rimless.bench.onboard import measure_onboard

    return measure_onboard(quick=quick, progress=progress)


def _simulator(*, quick: bool, progress: Progress) -> Section:
    from rimless.bench.simulator import measure_simulator

    return measure_simulator(quick=quick, progress=progress)


SECTIONS: Mapping[str, SectionFunc] = {
    "quality": _quality,
    "generalization": _generalization,
    "robustness": _robustness,
    "throughput": _throughput,
    "scaling": _scaling,
    "onboard": _onboard,
    "simulator": _simulator,
}
"""Section name -> the function that measures it, in run order."""


def _quiet(message: str) -> None:
    del message


def run_bench(
    *,
    quick: bool = False,
    sections: Sequence[str] | None = None,
    progress: Progress | None = None,
    command: str | None = None,
) -> BenchReport:
    """Run the benchmark.

    Args:
        quick: the short run (under two minutes): fewer and shorter recordings.
        sections: names from :data:`SECTIONS` to run (default: all, in order).
        progress: called with one line per step (default: silent).
        command: the command line to record in the report.
    """
    say = progress if progress is not None else _quiet
    names = list(SECTIONS) if sections is None else [n for n in SECTIONS if n in sections]
    env = capture_environment(command=command)
    start = time.perf_counter()
    results: dict[str, Section] = {}
    for name in names:
        say(f"{name} ...")
        t0 = time.perf_counter()
        try:
            section = SECTIONS[name](quick=quick, progress=say)
        except ImportError as exc:
            section = Section(name=name, status=f"not measured: {exc}")
        except Exception as exc:
            say(traceback.format_exc().rstrip())
            section = Section(name=name, status=f"failed: {type(exc).__name__}: {exc}")
        elapsed = time.perf_counter() - t0
        targets = section.targets
        if not targets:  # not measured: still list what it would have checked
            why = section.status
            targets = tuple(planned_target(t, None, note=why) for t in PLANNED.get(name, ()))
        results[name] = Section(
            name=section.name,
            status=section.status,
            data=section.data,
            targets=targets,
            elapsed_s=elapsed,
        )
        say(f"{name}: {section.status} ({elapsed:.1f} s)")
    return BenchReport(
        environment=env, quick=quick, sections=results, elapsed_s=time.perf_counter() - start
    )
