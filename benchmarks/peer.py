"""What the benchmarks share: the libFAUDES peer (the core's bridge, :mod:`supervisor.libfaudes`)
and the peak-memory measurement.

``faudes`` is None when the package is absent (the tables then have our columns only).
Peak memory is the resident peak a call adds (Linux ``VmHWM`` reset through
``/proc/self/clear_refs``), after ``malloc_trim`` has returned the freed heap of earlier
calls to the system: without it the C++ peer reuses resident pages and seems to add nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import time
from pathlib import Path
from typing import Any

from supervisor.libfaudes import from_faudes, lift, to_faudes

try:
    import faudes
    faudes.StateNamesOff()
except ImportError:
    faudes = None

_malloc_trim: Any
try:
    _malloc_trim = ctypes.CDLL(ctypes.util.find_library("c")).malloc_trim
except (OSError, AttributeError, TypeError):
    _malloc_trim = None


def kib(field: str) -> int:
    """A field of /proc/self/status in KiB (0 where unavailable)."""
    try:
        for line in open("/proc/self/status"):
            if line.startswith(field):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def peak_added(function):
    """``(result, seconds, MiB the call added to the peak resident memory)``."""
    gc.collect()
    if _malloc_trim is not None:
        _malloc_trim(0)
    baseline = kib("VmRSS")
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        pass
    started = time.perf_counter()
    result = function()
    seconds = time.perf_counter() - started
    return result, seconds, max(kib("VmHWM") - baseline, 0) / 1024


def faudes_sync(components):
    """``Parallel`` of libFAUDES systems, left to right."""
    result = components[0]
    for c in components[1:]:
        step = faudes.System()
        faudes.Parallel(result, c, step)
        result = step
    return result


def faudes_supcon(plant, spec):
    """``SupCon`` with the spec lifted to the plant alphabet (``InvProject``)."""
    result = faudes.System()
    faudes.SupCon(plant, lift(spec, plant), result)
    return result


__all__ = ["faudes", "faudes_supcon", "faudes_sync", "from_faudes", "kib", "lift",
           "peak_added", "to_faudes"]
