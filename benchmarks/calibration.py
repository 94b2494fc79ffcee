"""How fast the machine is at the moment a row is measured.

The machine the benchmarks run on is shared, and its speed varies between sessions: the
same seven 37-positioner cases took 81.2 s (median) on 2026-12-23 and 53.0 s on
2026-12-24, on the same code. A row therefore records ``reference_s``: the median of
:data:`REPEATS` runs of one fixed, small coordination supervisor (:data:`REFERENCE`, the
same mix of CUDD, numpy and Python as the cases), timed right before the case. Rows of
different days compare through their ratio to it.
"""

from __future__ import annotations

import statistics
import time

from assignment.scenarios import fully_assigned
from models import hex_focal_plane
from models.coordination import coordination_supervisor

REFERENCE = dict(n=7, seed=0)
"""The reference case: a fully assigned 7-positioner plane, routes model, symbolic engine."""

REPEATS = 3


def reference_seconds(repeats: int = REPEATS) -> float:
    """The median wall time of the reference case."""
    plane = hex_focal_plane(REFERENCE["n"])
    _, assignment = fully_assigned(plane, seed=REFERENCE["seed"])
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        coordination_supervisor(plane, assignment, model="routes", engine="symbolic")
        times.append(time.perf_counter() - started)
    return statistics.median(times)
