"""The memory budget of every operation that builds a state space.

An operation that lists states (``sync``, ``supcon``, ``project``, the language checks) or
grows BDDs (``symbolic_supcon``) stops with :class:`~supervisor.errors.StateLimitError` once
it would use more memory than the budget, instead of running into a ``MemoryError``. The
budget is, in this order:

1. the value given to :func:`set_memory_budget` (the CLI's ``--max-memory``);
2. the environment variable ``FIBERSCT_MAX_MEMORY`` (``"4G"``, ``"512M"``, bytes);
3. :data:`MEMORY_FRACTION` of the memory available when the operation starts (the smaller
   of the system's available memory and the cgroup's remaining limit).

An explicit ``max_states`` is a second, independent limit: the smaller one stops the run.
The explicit engine's memory is estimated from its counts (deterministic for a given
budget): :data:`STATE_BYTES` per state and :data:`TRANSITION_BYTES` per transition, the
peaks measured on compositions of 10^5 to 10^7 states (docs/reliability.md). The symbolic
engine hands the budget to CUDD as its hard memory limit.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

from supervisor.errors import StateLimitError

__all__ = ["MEMORY_FRACTION", "STATE_BYTES", "TRANSITION_BYTES", "StateBudget",
           "available_memory", "format_size", "memory_budget", "parse_size",
           "set_memory_budget"]

MEMORY_FRACTION = 0.5
"""Share of the available memory one operation may use by default."""

STATE_BYTES = 600
"""Peak bytes per state of an explicit composition (hash index, codes, per-level chunks)."""

TRANSITION_BYTES = 32
"""Peak bytes per transition of an explicit composition (three int32 columns, sorting)."""

ENVIRONMENT_VARIABLE = "FIBERSCT_MAX_MEMORY"

_UNITS = {"": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}
_override: int | None = None


def parse_size(text: str) -> int:
    """Bytes from ``"4G"``, ``"512M"``, ``"1.5G"``, ``"100000"`` (binary units, ``B`` optional).

    >>> parse_size("1.5K"), parse_size("2G")
    (1536, 2147483648)
    """
    match = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*([KMGT]?)(I?B)?\s*", str(text).upper())
    if match is None:
        raise ValueError(f"{text!r} is not a memory size (examples: 4G, 512M, 100000)")
    value = float(match.group(1)) * _UNITS[match.group(2)]
    if not math.isfinite(value) or value < 1:
        raise ValueError(f"{text!r} is not a positive memory size")
    return int(value)


def format_size(nbytes: int) -> str:
    """``"1.5 GiB"``, ``"300 MiB"``: a size for messages.

    >>> format_size(3 * 2**29), format_size(300 * 2**20)
    ('1.5 GiB', '300 MiB')
    """
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if nbytes >= scale:
            text = f"{nbytes / scale:.3g}"
            return f"{nbytes / scale:.0f} {unit}" if "e" in text else f"{text} {unit}"
    return f"{nbytes} B"


def available_memory() -> int:
    """Bytes this process can still allocate: the system's available memory, bounded by
    the cgroup (v2 or v1) limit minus its usage when there is one."""
    candidates = []
    meminfo = _read("/proc/meminfo")
    match = re.search(r"^MemAvailable:\s+(\d+) kB", meminfo, flags=re.M)
    if match:
        candidates.append(int(match.group(1)) * 1024)
    else:  # not Linux: physical memory
        try:
            candidates.append(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
        except (ValueError, OSError, AttributeError):  # pragma: no cover
            candidates.append(4 * 2**30)
    for limit, usage in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                         ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                          "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        cap, used = _read(limit).strip(), _read(usage).strip()
        if cap.isdigit() and used.isdigit() and int(cap) < 2**60:
            candidates.append(max(int(cap) - int(used), 0))
    return max(min(candidates), 1)


def _read(path: str) -> str:
    try:
        return Path(path).read_text()
    except OSError:
        return ""


def set_memory_budget(nbytes: int | str | None) -> None:
    """Set the budget of every later operation in this process (``None``: the default).

    Accepts bytes or a size string (``"4G"``).
    """
    global _override
    if nbytes is None:
        _override = None
        return
    value = parse_size(nbytes) if isinstance(nbytes, str) else nbytes
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"memory budget must be a positive number of bytes, got {nbytes!r}")
    _override = value


def memory_budget() -> int:
    """The bytes one operation may use now (see the module's documentation)."""
    if _override is not None:
        return _override
    text = os.environ.get(ENVIRONMENT_VARIABLE)
    if text:
        try:
            return parse_size(text)
        except ValueError:
            raise ValueError(f"{ENVIRONMENT_VARIABLE}={text!r} is not a memory size "
                             "(examples: 4G, 512M)") from None
    return int(MEMORY_FRACTION * available_memory())


class StateBudget:
    """The limits of one explicit operation: ``max_states`` and the memory budget.

    >>> budget = StateBudget("sync", max_states=10, memory=10**9)
    >>> budget.check(5, 20)
    >>> budget.check(11, 20)
    Traceback (most recent call last):
    ...
    supervisor.errors.StateLimitError: sync stopped at 11 states (max_states=10)
    """

    def __init__(self, operation: str, max_states: int | None = None,
                 memory: int | None = None):
        if max_states is not None and (isinstance(max_states, bool)
                                       or not isinstance(max_states, int) or max_states < 0):
            raise ValueError(f"{operation}: max_states must be a whole number ≥ 0 or None, "
                             f"got {max_states!r}")
        self.operation = operation
        self.max_states = max_states
        self.memory = memory_budget() if memory is None else memory
        self.reached = 0

    def check(self, states: int, transitions: int = 0) -> None:
        """Raise :class:`StateLimitError` once ``states`` (and ``transitions``) pass a limit."""
        self.reached = states
        if self.max_states is not None and states > self.max_states:
            raise StateLimitError(self.operation, states, self.max_states)
        if states * STATE_BYTES + transitions * TRANSITION_BYTES > self.memory:
            raise self.out_of_memory(states)

    def out_of_memory(self, states: int) -> StateLimitError:
        """The error for a run that met the memory budget (or a ``MemoryError``) here."""
        return StateLimitError(self.operation, states, self.memory // STATE_BYTES,
                               reason=f"memory budget {format_size(self.memory)}")

    def __enter__(self) -> StateBudget:
        return self

    def __exit__(self, kind, error, trace) -> None:
        """A ``MemoryError`` inside the block becomes the budget's error (at the states
        reached by the last check)."""
        if kind is not None and issubclass(kind, MemoryError):
            raise self.out_of_memory(self.reached) from None
