"""Running file jobs in parallel: in-process, a process pool, or a Dask cluster, in order.

:func:`iter_outcomes` yields one :class:`~rimless.analyze.job.FileOutcome` per job, in job
order, while at most ``window`` jobs are in flight or finished-but-unreported: memory stays
bounded however many files a campaign has. A worker that dies (a crash in native code, the
OOM killer) breaks a process pool: the jobs that were in flight are run again one at a time,
so only the one that kills its worker again is reported as failed.
"""

from __future__ import annotations

import multiprocessing
import os
from collections import deque
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

from rimless.analyze.config import AnalyzeConfig, FileJob
from rimless.analyze.job import FileOutcome, analyze_file
from rimless.errors import RimlessError

__all__ = ["default_jobs", "iter_outcomes"]


class _WorkerLostError(Exception):
    """The process running a job died."""


class _Backend(Protocol):
    def submit(self, job: FileJob) -> Any: ...
    def wait_any(self, handles: Sequence[Any]) -> list[Any]: ...
    def result(self, handle: Any) -> FileOutcome: ...
    def close(self) -> None: ...


class _Done:
    """A finished job's outcome, hashable by identity (a handle like a future)."""

    def __init__(self, outcome: FileOutcome) -> None:
        self.outcome = outcome


class _Serial:
    def __init__(self, config: AnalyzeConfig) -> None:
        self.config = config

    def submit(self, job: FileJob) -> Any:
        return _Done(analyze_file(job, self.config))

    def wait_any(self, handles: Sequence[Any]) -> list[Any]:
        return list(handles)

    def result(self, handle: Any) -> FileOutcome:
        done: _Done = handle
        return done.outcome

    def close(self) -> None:
        return None


class _Pool:
    def __init__(self, config: AnalyzeConfig, n_workers: int) -> None:
        self.config = config
        self.n_workers = n_workers
        self._pool: ProcessPoolExecutor | None = None
        self._generation = 0

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            # forkserver: never fork the (multi-threaded: progress bar) parent; the server
            # preloads the analysis modules so each worker starts fast.
            ctx = multiprocessing.get_context("forkserver")
            ctx.set_forkserver_preload(["rimless.analyze.job", "rimless.report"])
            self._pool = ProcessPoolExecutor(
                max_workers=self.n_workers, mp_context=ctx, max_tasks_per_child=64
            )
        return self._pool

    def submit(self, job: FileJob) -> Any:
        try:
            future = self._executor().submit(analyze_file, job, self.config)
        except BrokenProcessPool:
            self._restart(self._generation)
            future = self._executor().submit(analyze_file, job, self.config)
        return (future, self._generation)

    def wait_any(self, handles: Sequence[Any]) -> list[Any]:
        by_future = {h[0]: h for h in handles}
        done, _ = wait(list(by_future), return_when=FIRST_COMPLETED)
        return [by_future[f] for f in done]

    def result(self, handle: Any) -> FileOutcome:
        future: Future[FileOutcome] = handle[0]
        try:
            return future.result()
        except BrokenProcessPool as exc:
            self._restart(handle[1])
            raise _WorkerLostError(str(exc) or "a worker process died") from exc

    def _restart(self, generation: int) -> None:
        # Only the pool the failed job ran in is replaced (once).
        if self._pool is not None and generation == self._generation:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
            self._generation += 1

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class _Dask:
    def __init__(self, config: AnalyzeConfig, address: str) -> None:
        try:
            from distributed import Client
        except ImportError as exc:  # pragma: no cover - the dask extra is in the test set
            raise RimlessError(
                "--scheduler needs the 'dask' extra: pip install 'rimless[dask]'"
            ) from exc
        self.config = config
        from distributed import as_completed

        try:
            self.client = Client(address, timeout="20s", set_as_default=False)  # type: ignore[no-untyped-call]
        except (OSError, TimeoutError) as exc:
            raise RimlessError(f"--scheduler {address}: cannot connect: {exc}") from exc
        self._completed = as_completed(loop=self.client.loop, raise_errors=False)  # type: ignore[no-untyped-call]

    def submit(self, job: FileJob) -> Any:
        future = self.client.submit(analyze_file, job, self.config, pure=False)
        self._completed.add(future)  # type: ignore[no-untyped-call]
        return future

    def wait_any(self, handles: Sequence[Any]) -> list[Any]:
        return [next(self._completed)]

    def result(self, handle: Any) -> FileOutcome:
        from distributed import KilledWorker

        try:
            outcome: FileOutcome = handle.result()
        except KilledWorker as exc:
            raise _WorkerLostError(f"Dask worker died: {exc}") from exc
        finally:
            handle.release()
        return outcome

    def close(self) -> None:
        self.client.close()  # type: ignore[no-untyped-call]


def default_jobs() -> int:
    """The default number of worker processes: the CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def iter_outcomes(
    jobs: Sequence[FileJob],
    config: AnalyzeConfig,
    *,
    n_jobs: int = 1,
    scheduler: str | None = None,
    window: int | None = None,
) -> Iterator[FileOutcome]:
    """Analyse ``jobs`` and yield their outcomes in job order.

    Args:
        jobs: the files.
        config: what to run.
        n_jobs: worker processes; 1 runs in this process (no pool).
        scheduler: a Dask scheduler address (``tcp://host:port``); overrides ``n_jobs``.
        window: most jobs in flight or waiting to be reported (default: 2 per worker, >= 4).
    """
    backend: _Backend
    if scheduler is not None:
        backend = _Dask(config, scheduler)
        width = window or 16
    elif n_jobs > 1:
        backend = _Pool(config, n_jobs)
        width = window or max(4, 2 * n_jobs)
    else:
        backend = _Serial(config)
        width = 1
    order = {id(j): k for k, j in enumerate(jobs)}
    pending: deque[FileJob] = deque(jobs)
    suspects: deque[FileJob] = deque()
    lost: set[int] = set()
    in_flight: dict[Any, FileJob] = {}
    finished: dict[int, FileOutcome] = {}
    next_pos = 0
    try:
        while pending or suspects or in_flight:
            # A job whose worker died runs alone, so a second death is its own.
            if suspects and not in_flight:
                job = suspects.popleft()
                in_flight[backend.submit(job)] = job
            while pending and not suspects and len(in_flight) + len(finished) < width:
                job = pending.popleft()
                in_flight[backend.submit(job)] = job
            for handle in backend.wait_any(list(in_flight)):
                job = in_flight.pop(handle)
                try:
                    outcome = backend.result(handle)
                except _WorkerLostError as exc:
                    if id(job) in lost:
                        outcome = FileOutcome(job=job, ok=False, error=f"worker died: {exc}")
                    else:
                        lost.add(id(job))
                        suspects.append(job)
                        continue
                finished[order[id(job)]] = outcome
            while next_pos in finished:
                yield finished.pop(next_pos)
                next_pos += 1
    finally:
        backend.close()
