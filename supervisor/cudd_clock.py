"""CUDD's own time limit, set on a ``dd.cudd`` manager.

A time limit checked between BDD operations cannot stop one long operation: on a
37-positioner plane one image ran 123 s past the synthesis's ``max_seconds``. CUDD 3 has a
limit of its own (``Cudd_SetTimeLimit``): when its node allocator needs a new block after
the limit, the operation gives up and returns NULL, with the manager's error code
``CUDD_TIMEOUT_EXPIRED``, and the manager stays usable. dd 0.6 binds neither that function
nor the manager's pointer, but its extension module exports CUDD's symbols, and the pointer
is the first field of its ``BDD`` object after the Cython method table. :func:`cudd_clock`
reads it there only from dd 0.6, only when the object has exactly the size of that
release's ``BDD``, and checks it before any use: CUDD's constant one at that pointer must be
the node dd wraps as ``bdd.true``. Where a check fails it returns None, and the limit is
again checked between operations only (docs/symbolic.md).

CUDD measures the process's user CPU time, not the wall clock. Inside one BDD operation
that is the time of the core it runs on, so the limit falls at or after the wall-clock one;
a process that runs other busy threads at the same time reaches it sooner.
"""
from __future__ import annotations

import ctypes
import sys
from functools import cache

__all__ = ["CuddClock", "cudd_clock"]

CUDD_TIMEOUT_EXPIRED = 4
"""``Cudd_ReadErrorCode`` after an operation stopped at the time limit (CUDD 3's
``Cudd_ErrorType``)."""

_POINTER = ctypes.sizeof(ctypes.c_void_p)
_MANAGER_OFFSET = object.__basicsize__ + _POINTER
"""Where dd 0.6's ``BDD`` holds its ``DdManager *``: after the object header and the Cython
method table."""
_BDD_BASICSIZE = _MANAGER_OFFSET + _POINTER + 3 * _POINTER
"""dd 0.6's ``BDD``: the manager pointer, then three Python attributes (``vars``,
``_index_of_var``, ``_var_with_index``)."""

_KNOWN_LAYOUT = "0.6."
"""The dd releases whose ``BDD`` layout is the one above: another release may keep the size
and move the fields, and a wrong pointer handed to CUDD would crash the process."""

_SIGNATURES = {
    "Cudd_ReadOne": (ctypes.c_void_p, [ctypes.c_void_p]),
    "Cudd_ResetStartTime": (None, [ctypes.c_void_p]),
    "Cudd_SetTimeLimit": (ctypes.c_ulong, [ctypes.c_void_p, ctypes.c_ulong]),
    "Cudd_UnsetTimeLimit": (None, [ctypes.c_void_p]),
    "Cudd_TimeLimited": (ctypes.c_int, [ctypes.c_void_p]),
    "Cudd_ReadErrorCode": (ctypes.c_int, [ctypes.c_void_p]),
    "Cudd_ClearErrorCode": (None, [ctypes.c_void_p]),
}


@cache
def _library(path: str) -> ctypes.CDLL | None:
    """CUDD's functions, from dd's extension module at ``path`` (None when it lacks one)."""
    if not path:
        return None
    try:
        lib = ctypes.CDLL(path)
        for name, (restype, argtypes) in _SIGNATURES.items():
            function = getattr(lib, name)
            function.restype, function.argtypes = restype, argtypes
    except (OSError, AttributeError):
        return None
    return lib


class CuddClock:
    """CUDD's time limit on one manager (made by :func:`cudd_clock`)."""

    def __init__(self, lib: ctypes.CDLL, manager: int, owner):
        self._lib = lib
        self._manager = manager
        self._owner = owner          # the dd.cudd.BDD, kept alive as long as the clock

    def limit(self, seconds: float) -> None:
        """Stop any operation that is still allocating nodes ``seconds`` from now."""
        self._lib.Cudd_ResetStartTime(self._manager)
        self._lib.Cudd_SetTimeLimit(self._manager, max(1, round(seconds * 1000)))

    def limited(self) -> bool:
        """Whether a time limit is set."""
        return bool(self._lib.Cudd_TimeLimited(self._manager))

    def expired(self) -> bool:
        """Whether the last operation that failed stopped at the time limit."""
        return self._lib.Cudd_ReadErrorCode(self._manager) == CUDD_TIMEOUT_EXPIRED

    def clear(self) -> None:
        """No time limit, and no error recorded: the manager works as before."""
        self._lib.Cudd_UnsetTimeLimit(self._manager)
        self._lib.Cudd_ClearErrorCode(self._manager)


def cudd_clock(bdd) -> CuddClock | None:
    """The time limit of ``bdd``'s CUDD manager (a ``dd.cudd.BDD``), or None where this
    build of dd does not let it be reached safely (see the module's docstring)."""
    module = type(bdd).__module__
    package = sys.modules.get(module.partition(".")[0])
    if not str(getattr(package, "__version__", "")).startswith(_KNOWN_LAYOUT):
        return None
    lib = _library(getattr(sys.modules[module], "__file__", None) or "")
    if lib is None or type(bdd).__basicsize__ != _BDD_BASICSIZE:
        return None
    manager = ctypes.c_void_p.from_address(id(bdd) + _MANAGER_OFFSET).value
    if not manager or manager % _POINTER:
        return None
    if lib.Cudd_ReadOne(manager) != int(bdd.true) - 2:   # dd's integer of a node: pointer + 2
        return None
    return CuddClock(lib, manager, bdd)
