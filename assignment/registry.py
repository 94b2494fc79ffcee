"""One entry point for every assigner: ``assign(focal_plane, targets, method, ...)``."""

from __future__ import annotations

from collections.abc import Callable

from assignment.drainage import drainage
from assignment.flow import flow
from assignment.matching import matching
from assignment.oas import oas
from assignment.optimal import optimal
from assignment.random_assignment import random_assignment
from assignment.result import Assignment
from assignment.target_based import target_based
from models.focal_plane import FocalPlane
from models.targets import Targets

__all__ = ["ASSIGNERS", "assign"]

ASSIGNERS: dict[str, Callable[..., Assignment]] = {
    "oas": oas,
    "random": random_assignment,
    "drainage": drainage,
    "target_based": target_based,
    "flow": flow,
    "matching": matching,
    "optimal": optimal,
}
"""Method name → assigner. Each takes ``(focal_plane, targets, *, seed, reachability,
**options)`` and returns an :class:`~assignment.result.Assignment`."""


def assign(focal_plane: FocalPlane, targets: Targets, method: str = "oas", *, seed=None,
           **options) -> Assignment:
    """Assign ``targets`` to the positioners of ``focal_plane`` with the named method.

    Parameters
    ----------
    focal_plane : FocalPlane
    targets : Targets
    method : str
        One of ``ASSIGNERS``: ``oas``, ``random``, ``drainage``, ``target_based``, ``flow``,
        ``matching``, ``optimal``.
    seed : int, optional
        Seeds the tie-breaking (and the choices of ``random``): same seed, same assignment.
    **options
        Passed to the method (``oas``: ``numerator``, ``criterion``; ``optimal``: ``solver``,
        ``time_limit_s``, ``parities``; every method:
        ``reachability``, a precomputed :meth:`FocalPlane.reachability` table).

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> from models.targets import random_targets
    >>> plane = hex_focal_plane(19)
    >>> field = random_targets(plane, 19, seed=0)
    >>> a = assign(plane, field, "oas", seed=0)
    >>> a.n_assigned <= 19 and len(set(a.target_of[a.assigned].tolist())) == a.n_assigned
    True
    """
    if method not in ASSIGNERS:
        raise ValueError(f"unknown assignment method {method!r}; choose one of "
                         f"{', '.join(ASSIGNERS)}")
    return ASSIGNERS[method](focal_plane, targets, seed=seed, **options)
