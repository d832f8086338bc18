"""What a campaign analysis runs: the detectors, parameters, output options, one file's job."""

from __future__ import annotations

from dataclasses import dataclass

from rimless.errors import RimlessError

__all__ = ["DEFAULT_DETECTORS", "AnalyzeConfig", "DetectorSpec", "FileJob"]


@dataclass(frozen=True, slots=True)
class DetectorSpec:
    """One detector run: a method of :data:`rimless.detect.METHODS`, offline or online."""

    method: str
    online: bool = False

    @property
    def label(self) -> str:
        """How the report names it: ``"ours (online)"``."""
        return f"{self.method} ({'online' if self.online else 'offline'})"


DEFAULT_DETECTORS: tuple[DetectorSpec, ...] = (
    DetectorSpec("ours", online=False),
    DetectorSpec("ours", online=True),
    DetectorSpec("static", online=False),
    DetectorSpec("calculated", online=False),
    DetectorSpec("calculated", online=True),
)
"""Every detector, offline, and online where that differs: the thesis's Static detector
decides on each sample alone (its online form is the same decisions), ours and Calculated
use a centred window offline and a causal one online."""


@dataclass(frozen=True, slots=True)
class AnalyzeConfig:
    """Options of :func:`rimless.analyze.analyze_file` and :func:`rimless.analyze.run_campaign`.

    Plain values only, so a config pickles to worker processes and Dask workers.

    Attributes:
        detectors: the detector runs, in report order, each label once.
        png: also render each figure as PNG.
        max_points: display samples per continuous trace (min-max decimated).
        match_window_s: touchdown match window for the metrics; ``None``: the default of
            :func:`rimless.evaluate.evaluate`.
    """

    detectors: tuple[DetectorSpec, ...] = DEFAULT_DETECTORS
    png: bool = False
    max_points: int = 2000
    match_window_s: float | None = None

    def __post_init__(self) -> None:
        # (each detector run is reported, pooled and written under its label)
        labels = [spec.label for spec in self.detectors]
        repeated = sorted({label for label in labels if labels.count(label) > 1})
        if repeated:
            raise RimlessError(
                f"AnalyzeConfig.detectors: {', '.join(repeated)} given more than once"
            )


@dataclass(frozen=True, slots=True)
class FileJob:
    """One recording to analyse.

    Attributes:
        index: its position in the campaign (report order).
        path: the recording (any format :func:`rimless.io.read_recording` reads).
        labels_path: a contact-labels CSV for it, if any (wins over the file's ground truth).
        params_path: the rover parameter file, ``None`` for the embedded SCOUT set.
        title: the name shown in the report; ``None``: the file name.
    """

    index: int
    path: str
    labels_path: str | None = None
    params_path: str | None = None
    title: str | None = None

    @property
    def key(self) -> str:
        """A short id, unique in the campaign."""
        return f"{self.index:05d}"

    @property
    def display_title(self) -> str:
        """The title shown in the report."""
        if self.title:
            return self.title
        return self.path.replace("\\", "/").rsplit("/", 1)[-1]
