"""Run one measurement in a fresh process: its own wall time, peak memory and a time budget."""

from __future__ import annotations

import multiprocessing
import queue as queues
import time

_POLL_S = 1.0
"""How often the parent looks whether a child that sent nothing yet is still alive."""


def in_child(function, *args, budget_s: float | None = None):
    """``function(*args)`` in a spawned process (a module-level function, its result
    picklable); None when it runs past ``budget_s`` seconds (the child is killed) or dies."""
    items = stages_in_child(_once, function, *args, budget_s=budget_s)
    return items[0] if items else None


def _once(function, *args):
    yield function(*args)


def _stages(function, args, queue) -> None:
    for item in function(*args):
        queue.put(item)
    queue.put(None)


def stages_in_child(function, *args, budget_s: float | None = None) -> list:
    """What the generator ``function(*args)`` yields, in a spawned process, as far as it
    got: all of it, or what came before ``budget_s`` seconds ran out (the child is then
    killed) or before it died. One child for the stages of one case (a synthesis, then
    its plan), where one child for each would repeat the first."""
    context = multiprocessing.get_context("spawn")
    queue = context.Queue()
    child = context.Process(target=_stages, args=(function, args, queue))
    child.start()
    deadline = None if budget_s is None else time.monotonic() + budget_s
    items: list = []
    while deadline is None or time.monotonic() < deadline:
        wait = _POLL_S if deadline is None else min(_POLL_S, deadline - time.monotonic())
        try:
            item = queue.get(timeout=max(wait, 0.0))
        except queues.Empty:
            if not child.is_alive() and queue.empty():
                break
            continue
        if item is None:
            break
        items.append(item)
    if child.is_alive():
        child.kill()
    child.join()
    return items
