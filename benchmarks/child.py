"""Run one measurement in a fresh process: its own wall time, peak memory and a time budget."""

from __future__ import annotations

import multiprocessing
import queue as queues
import resource
import time
from dataclasses import dataclass, field
from pathlib import Path

_POLL_S = 1.0
"""How often the parent looks whether a child that sent nothing yet is still alive."""


@dataclass
class ChildRun:
    """What a child yielded as far as it got, and its peak resident memory."""

    items: list = field(default_factory=list)
    peak_mib: float | None = None
    """The child's peak resident set (MiB): as it reported with its last item, or as the
    kernel holds it when the child is killed; None where neither is known."""

    def saw_peak(self, mib: float | None) -> None:
        if mib is not None:
            self.peak_mib = mib if self.peak_mib is None else max(self.peak_mib, mib)


def in_child(function, *args, budget_s: float | None = None):
    """``function(*args)`` in a spawned process (a module-level function, its result
    picklable); None when it runs past ``budget_s`` seconds (the child is killed) or dies."""
    items = stages_in_child(_once, function, *args, budget_s=budget_s).items
    return items[0] if items else None


def _once(function, *args):
    yield function(*args)


def _own_peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024   # KiB on Linux


def _killed_peak_mib(pid: int | None) -> float | None:
    """The peak resident set of a live process from the kernel (Linux), else None."""
    if pid is None:
        return None
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    for line in status.splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return None


def _stages(function, args, queue) -> None:
    for item in function(*args):
        queue.put((item, _own_peak_mib()))
    queue.put((None, _own_peak_mib()))


def stages_in_child(function, *args, budget_s: float | None = None) -> ChildRun:
    """What the generator ``function(*args)`` yields, in a spawned process, as far as it
    got: all of it, or what came before ``budget_s`` seconds ran out (the child is then
    killed) or before it died. One child for the stages of one case (a synthesis, then
    its plan), where one child for each would repeat the first."""
    context = multiprocessing.get_context("spawn")
    queue = context.Queue()
    child = context.Process(target=_stages, args=(function, args, queue))
    child.start()
    deadline = None if budget_s is None else time.monotonic() + budget_s
    run = ChildRun()
    while deadline is None or time.monotonic() < deadline:
        wait = _POLL_S if deadline is None else min(_POLL_S, deadline - time.monotonic())
        try:
            item, peak = queue.get(timeout=max(wait, 0.0))
        except queues.Empty:
            if not child.is_alive() and queue.empty():
                break
            continue
        run.saw_peak(peak)
        if item is None:
            break
        run.items.append(item)
    if child.is_alive():
        run.saw_peak(_killed_peak_mib(child.pid))
        child.kill()
    child.join()
    return run
