"""Run a study's tasks in this process, in a process pool, or on a Dask cluster.

Whatever the backend, every finished task's record is handed to ``on_record`` in the parent
process as soon as it arrives (the caller appends it to ``results.jsonl``), so the order of
the file is the order of completion and nothing finished is lost when the run stops.

Stopping a run (Ctrl-C, SIGTERM, an error) stops its work: pending tasks are cancelled and
the worker processes are terminated at once, not left to finish tasks whose results nobody
collects. Workers ignore SIGINT (the parent decides) and exit by themselves within
:data:`PARENT_POLL_S` when the parent disappears without a word (SIGKILL).

With workers, a signal does not raise where it lands (an exception inside the executor's
locks can leave them held, and the exit then hangs): :func:`stopping_on_signals` records it,
and the loop that collects the results, waking every :data:`POLL_S`, raises
:class:`Interrupted` in its own code. In this process (``jobs=1``) the signal raises at once,
as Ctrl-C does in Python, and an error that follows a signal is reported as the stop.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager
from multiprocessing import get_context

from fibersct.results import StudyError
from fibersct.scenarios import Task

__all__ = ["Interrupted", "PARENT_POLL_S", "POLL_S", "SCHEDULER_CONNECT_S", "STOP_GRACE_S",
           "default_jobs", "run_tasks", "stopping_on_signals"]

POLL_S = 0.1
"""How often the parent, waiting for results, looks whether it was asked to stop."""

PARENT_POLL_S = 0.5
"""How often a worker checks that the process that started the run is still there."""

STOP_GRACE_S = 1.0
"""How long a terminated worker gets before it is killed."""

SCHEDULER_CONNECT_S = 10.0
"""How long ``--scheduler`` tries to reach the Dask scheduler before the run stops."""


def default_jobs() -> int:
    """All the cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


class Interrupted(KeyboardInterrupt):
    """A run stopped by a signal (``signum``: SIGINT or SIGTERM)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class _StopRequest(threading.Event):
    signum: int = signal.SIGINT

    def check(self, cause: BaseException | None = None) -> None:
        """Raise :class:`Interrupted` if a stop was asked (from ``cause``, when given)."""
        if self.is_set():
            raise Interrupted(self.signum) from cause


@contextmanager
def stopping_on_signals(raise_now: bool) -> Iterator[_StopRequest]:
    """SIGINT and SIGTERM set the yielded request (and raise :class:`Interrupted` at once
    when ``raise_now``); the previous handlers come back at the end."""
    stop = _StopRequest()

    def handler(signum, frame):
        stop.signum = signum
        stop.set()
        if raise_now:
            raise Interrupted(signum)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def _run(study, task: Task) -> dict:
    return study.run(task)


def run_tasks(study, tasks: Iterable[Task], on_record: Callable[[dict], None], *,
              jobs: int = 1, scheduler: str | None = None,
              stop: _StopRequest | None = None) -> None:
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
    stop : from :func:`stopping_on_signals`, optional
        Checked while waiting for results; once set, the run stops with
        :class:`Interrupted`.

    Ctrl-C stops the run: tasks not yet started are cancelled, running ones are ended, the
    exception propagates.
    """
    stop = stop or _StopRequest()
    tasks = list(tasks)
    if not tasks:
        return
    if scheduler is not None:
        _run_dask(study, tasks, on_record, scheduler, stop)
    elif jobs <= 1:
        for task in tasks:
            stop.check()
            on_record(_run_here(study, task, stop))
    else:
        _run_pool(study, tasks, on_record, jobs, stop)


def _run_here(study, task: Task, stop: _StopRequest) -> dict:
    """``study.run(task)`` in this process, where a signal raises :class:`Interrupted`
    wherever it lands. A library can turn that into an error of its own (numpy raises a
    TypeError when it lands inside a comparison of structured arrays), so once a stop was
    asked, any error is the stop."""
    try:
        return study.run(task)
    except Exception as error:
        stop.check(cause=error)
        raise


def _run_pool(study, tasks, on_record, jobs, stop):
    pool = ProcessPoolExecutor(max_workers=min(jobs, len(tasks)),
                               mp_context=_worker_context(study),
                               initializer=_start_worker, initargs=(os.getpid(),))
    try:
        pending = {pool.submit(_run, study, task) for task in tasks}
        while pending:
            finished, pending = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
            for future in finished:
                on_record(future.result())
            stop.check()
    except BaseException:
        _stop(pool)
        raise
    pool.shutdown()


def _worker_context(study):
    """The forkserver context: workers start clean (no inherited threads or locks from the
    parent), forked from a server that imported the study's modules once, so that each
    worker does not import them again (about 1.5 s of numpy, scipy, shapely and the rest)."""
    context = get_context("forkserver")
    context.set_forkserver_preload([__name__, type(study).__module__])
    return context


def _start_worker(parent: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent, os.getppid()), daemon=True,
                     name="fibersct-parent-watch").start()


def _watch_parent(parent: int, starter: int) -> None:
    """Exit once the run's process is gone (or a zombie) or the process that forked this
    worker (the forkserver, which ends with the run) was replaced: nobody collects this
    worker's results any more."""
    while True:
        time.sleep(PARENT_POLL_S)
        if os.getppid() != starter or not _alive(parent):
            os._exit(1)


def _alive(pid: int) -> bool:
    try:
        stat = open(f"/proc/{pid}/stat").read()
    except FileNotFoundError:
        return False
    except OSError:  # pragma: no cover - no /proc: ask the kernel
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True
    return stat[stat.rindex(")") + 2] != "Z"


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the workers now."""
    # the executor offers no way to stop running tasks: its worker table is the only handle
    workers = list((getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for worker in workers:
        worker.terminate()
    deadline = time.monotonic() + STOP_GRACE_S
    for worker in workers:
        worker.join(max(deadline - time.monotonic(), 0))
        if worker.is_alive():
            worker.kill()
            worker.join()
    # the executor's manager thread sees the dead workers and ends, closing its wake-up
    # pipe; waiting for it here keeps the interpreter's exit hook from writing to that pipe
    # while it closes (which printed "OSError: Bad file descriptor" with a traceback once,
    # on a loaded machine). shutdown(wait=False) has already dropped the pool's handle.
    if manager is not None:
        manager.join(STOP_GRACE_S)


def _run_dask(study, tasks, on_record, address, stop):
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise StudyError("--scheduler needs Dask distributed: pip install 'fibersct[dask]'"
                         ) from None
    try:
        client = Client(address, timeout=f"{SCHEDULER_CONNECT_S}s")
    except (OSError, TimeoutError) as error:
        raise StudyError(f"cannot reach the Dask scheduler at {address}: {error}") from None
    futures = []
    try:
        futures = [client.submit(_run, study, task, pure=False,
                                 key=f"fibersct-{study.COMMAND}-{task.population}-"
                                     f"{task.scenario}-{task.assigner}-{os.getpid()}")
                   for task in tasks]
        finished = as_completed(futures)
        while not finished.is_empty():
            stop.check()
            if not finished.has_ready():
                time.sleep(POLL_S)
                continue
            for future in finished.next_batch(block=False):
                on_record(future.result())
    finally:
        client.cancel(futures)
        client.close()
