"""Run a study's tasks in this process, in a process pool, or on a Dask cluster.

Whatever the backend, every finished task's record is handed to ``on_record`` in the parent
process as soon as it arrives (the caller appends it to ``results.jsonl``), so the order of
the file is the order of completion and nothing finished is lost when the run stops.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context

from fibersct.results import StudyError
from fibersct.scenarios import Task

__all__ = ["default_jobs", "run_tasks"]


def default_jobs() -> int:
    """All the cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _run(study, task: Task) -> dict:
    return study.run(task)


def run_tasks(study, tasks: Iterable[Task], on_record: Callable[[dict], None], *,
              jobs: int = 1, scheduler: str | None = None) -> None:
    """Run ``study.run(task)`` for every task; call ``on_record`` with each record.

    Parameters
    ----------
    study : StatesStudy or HybridStudy
    tasks : iterable of Task
    on_record : callable
        Called in this process once per finished task, in the order they finish.
    jobs : int
        Worker processes (1: run here, no pool). Ignored with ``scheduler``.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``); one Dask task per
        study task, results streamed back as they finish.

    Ctrl-C stops the run: tasks not yet started are cancelled, the exception propagates.
    """
    tasks = list(tasks)
    if not tasks:
        return
    if scheduler is not None:
        _run_dask(study, tasks, on_record, scheduler)
    elif jobs <= 1:
        for task in tasks:
            on_record(study.run(task))
    else:
        _run_pool(study, tasks, on_record, jobs)


def _run_pool(study, tasks, on_record, jobs):
    # forkserver: workers start clean (no inherited threads or locks from the parent)
    pool = ProcessPoolExecutor(max_workers=min(jobs, len(tasks)),
                               mp_context=get_context("forkserver"))
    try:
        pending = {pool.submit(_run, study, task) for task in tasks}
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                on_record(future.result())
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def _run_dask(study, tasks, on_record, address):
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise StudyError("--scheduler needs Dask distributed: pip install 'fibersct[dask]'"
                         ) from None
    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError) as error:
        raise StudyError(f"cannot reach the Dask scheduler at {address}: {error}") from None
    futures = []
    try:
        futures = [client.submit(_run, study, task, pure=False,
                                 key=f"fibersct-{study.COMMAND}-{task.population}-"
                                     f"{task.scenario}-{task.assigner}-{os.getpid()}")
                   for task in tasks]
        for future in as_completed(futures):
            on_record(future.result())
    finally:
        client.cancel(futures)
        client.close()
