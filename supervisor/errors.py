"""The exceptions of the discrete-event core.

Every error says where the fault is: the file and line for a malformed file, the state and
event for a malformed model, the operation and the count reached for an exhausted limit.
"""

from __future__ import annotations

__all__ = ["SupervisorError", "ModelError", "StateLimitError", "FormatError"]


class SupervisorError(Exception):
    """Base class of every error raised by :mod:`supervisor`."""


class ModelError(SupervisorError, ValueError):
    """A model is malformed: nondeterminism, an unknown state, an alphabet mismatch."""


class StateLimitError(SupervisorError, RuntimeError):
    """An operation reached more states than its ``max_states`` or its memory budget allows.

    Attributes
    ----------
    operation : str
        The operation that stopped (``"sync"``, ``"supcon"``, ``"project"``, ...).
    reached : int
        The number of states (or BDD nodes, see ``unit``) it had reached when it stopped.
    max_states : int
        The limit that was met: the ``max_states`` passed, or the states the memory budget
        holds.
    reason : str
        ``""`` for ``max_states``; ``"memory budget 12 GiB"`` when memory stopped it.
    unit : str
        ``"states"``, or ``"BDD nodes"`` for the symbolic engine.
    """

    def __init__(self, operation: str, reached: int, max_states: int, *, reason: str = "",
                 unit: str = "states"):
        self.operation = operation
        self.reached = reached
        self.max_states = max_states
        self.reason = reason
        self.unit = unit
        super().__init__(f"{operation} stopped at {reached:,} {unit} "
                         f"({self.limit_text('max_states')})")

    def detached(self) -> StateLimitError:
        """This error without the frames it was raised through, nor the error it came
        from: kept in a result, or raised on, it then keeps none of their objects alive.
        (A symbolic synthesis' frames hold its BDDs; freed by the garbage collector instead
        of in order, dd's manager can go before its BDDs, and dd prints "Still N nodes
        referenced upon shutdown".)"""
        self.__context__ = None
        self.__cause__ = None
        return self.with_traceback(None)

    def limit_text(self, name: str) -> str:
        """The limit met, for messages: ``max_states=500`` (``name`` names the option) or
        the memory budget with the way to raise it."""
        if self.reason:
            return f"{self.reason}; raise it with --max-memory or supervisor.set_memory_budget"
        return f"{name}={self.max_states:,}"


class FormatError(SupervisorError, ValueError):
    """A file does not follow its format; the message starts with ``path:line:``.

    Attributes
    ----------
    path : str
        The file at fault.
    line : int
        The 1-based line of the offending token (0 when the file as a whole is at fault).
    """

    def __init__(self, path: str, line: int, message: str):
        self.path = str(path)
        self.line = line
        super().__init__(f"{path}:{line}: {message}")
