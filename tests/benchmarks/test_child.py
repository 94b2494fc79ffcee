"""The benchmarks' child process: its stages as far as they got, and its peak memory."""

import time

import numpy as np

from benchmarks.child import in_child, stages_in_child

_MIB = 1 << 20
_HELD_MIB = 200


def _hold_then(sleep_s: float):
    """Yield, touch _HELD_MIB MiB, sleep (past a short budget), then yield what it holds:
    only the kernel knows the peak of a child killed in its sleep."""
    yield "started"
    block = np.ones(_HELD_MIB * _MIB, dtype=np.uint8)
    time.sleep(sleep_s)
    yield int(block[::4096].sum())


def _square(x: int) -> int:
    return x * x


def test_a_finished_child_reports_what_it_yielded_and_its_peak():
    run = stages_in_child(_hold_then, 0.0, budget_s=60)
    assert run.items == ["started", _HELD_MIB * _MIB // 4096]
    assert run.peak_mib is not None and run.peak_mib >= _HELD_MIB


def test_a_killed_child_keeps_its_early_stages_and_the_kernels_peak():
    # (the budget leaves a loaded machine time to spawn the child and import numpy)
    run = stages_in_child(_hold_then, 60.0, budget_s=8)
    assert run.items == ["started"]
    assert run.peak_mib is not None and run.peak_mib >= _HELD_MIB


def test_in_child_returns_the_one_result():
    assert in_child(_square, 7, budget_s=60) == 49
