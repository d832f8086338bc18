"""``rimless demo``: a small Protocol-A-like campaign simulated, analysed and reported.

Thesis appendix A recorded five cases on SCOUT; the demo simulates four of them with the
MuJoCo model (:mod:`rimless.sim`): lifted (case 1, wheels spin freely), synchronous and
tripod gait on flat ground (cases 3 and 4), tripod over rough ground (case 5); a few seconds
each, then the whole pipeline of ``rimless analyze`` on them.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from rimless.analyze.campaign import CampaignResult, make_jobs, run_campaign
from rimless.analyze.config import AnalyzeConfig
from rimless.analyze.present import model_validation_html, params_html

__all__ = ["DEMO_CASES", "run_demo"]

DEMO_CASES: tuple[tuple[str, str | None], ...] = (
    ("rover-lifted", None),
    ("rover-sync", "sync"),
    ("rover-tripod", "tripod"),
    ("rover-rough", "tripod"),
)
"""(simulator case, gait): thesis Protocol A cases 1, 3, 4 and 5."""


def run_demo(
    out_dir: str | os.PathLike[str],
    *,
    force: bool = False,
    duration_s: float = 8.0,
    n_jobs: int = 1,
    progress: bool = False,
    cases: Sequence[tuple[str, str | None]] = DEMO_CASES,
) -> CampaignResult:
    """Simulate ``cases`` into ``out_dir/recordings``, analyse them, write the report."""
    from rimless.errors import RimlessError
    from rimless.io import write_recording

    try:
        from rimless.sim import simulate
    except ImportError as exc:  # pragma: no cover - mujoco is in the 'sim' extra
        raise RimlessError(
            "rimless demo needs the 'sim' extra: pip install 'rimless[sim]'"
        ) from exc
    out = Path(out_dir)
    rec_dir = out / "recordings"
    rec_dir.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    for k, (case, gait) in enumerate(cases):
        name = case.removeprefix("rover-") + (f"-{gait}" if gait and gait not in case else "")
        path = rec_dir / f"{k + 1:02d}-{name}.h5"
        recording = simulate(case, gait=gait, duration_s=duration_s, seed=k)
        write_recording(path, recording, force=force)
        paths.append(path)
    jobs = make_jobs(paths)
    appendices = [
        ("model-validation", "Model validation", model_validation_html(variant="physical")),
        ("parameters", "Parameters", params_html([None])),
    ]
    return run_campaign(
        jobs,
        out,
        config=AnalyzeConfig(),
        n_jobs=n_jobs,
        force=force,
        progress=progress,
        title="rimless demo: a simulated Protocol-A campaign",
        appendices=appendices,
        options={"demo_cases": [list(c) for c in cases], "duration_s": duration_s},
    )
