"""Counting the BDDs alive, to show that a computation leaves none to the garbage collector.

dd's manager must outlive its BDDs. Freed by reference counts they go in order (a BDD
holds its manager), but a reference cycle that holds them is freed by the garbage
collector in any order, and dd then prints "Still N nodes referenced upon shutdown".
"""

import gc
from contextlib import contextmanager


def live_bdds() -> int:
    """The dd.cudd BDDs (``Function`` objects) alive now."""
    from dd.cudd import Function

    return sum(isinstance(x, Function) for x in gc.get_objects())


@contextmanager
def without_garbage_collection():
    """The garbage collector off inside: what a reference cycle holds stays alive."""
    was_enabled = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()
