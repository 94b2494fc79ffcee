"""Run one measurement in a fresh process: its own wall time, peak memory and a time budget."""

from __future__ import annotations

import multiprocessing


def _call(function, args, queue) -> None:
    queue.put(function(*args))


def in_child(function, *args, budget_s: float | None = None):
    """``function(*args)`` in a spawned process (a module-level function, its result
    picklable); None when it runs past ``budget_s`` seconds (the child is killed) or dies."""
    context = multiprocessing.get_context("spawn")
    queue = context.Queue()
    child = context.Process(target=_call, args=(function, args, queue))
    child.start()
    child.join(budget_s)
    if child.is_alive():
        child.kill()
        child.join()
        return None
    return queue.get() if not queue.empty() else None
