"""Final poses that do not collide: the exact repair of an assignment.

An assigner that ignores geometry (OAS, random, drainage, flow, matching) often gives two
neighbours final poses whose arms overlap; no coordination can end there. A survey pipeline
does not send fibers to such targets: :func:`resolve_final_collisions` repairs an assignment
before coordination, the way a researcher would — it keeps the most it can, exactly.
"""

from __future__ import annotations

import numpy as np

from assignment.conflicts import PARITIES, Options, check_parities, on_home_side
from assignment.optimal import DEFAULT_SOLVER, DEFAULT_TIME_LIMIT_S, best_options
from assignment.result import Assignment, target_poses
from models.focal_plane import FocalPlane
from models.targets import Targets

__all__ = ["PARITIES", "resolve_final_collisions"]


def resolve_final_collisions(focal_plane: FocalPlane, targets: Targets,
                             assignment: Assignment, *, seed=None,
                             parities: str = "home_side", solver: str = DEFAULT_SOLVER,
                             time_limit_s: float = DEFAULT_TIME_LIMIT_S) -> Assignment:
    """The assignment with every final-pose collision removed, dropping the least.

    Among the sub-assignments that keep some of the assigned (positioner, target) pairs, each
    with its parity or the other one, and in which no assigned final pose collides with a
    neighbour's (free positioners at home), the result has the largest total target
    priority; among those, the most targets; among those, the fewest parity flips. It is the
    exact optimum per independent conflict component (:func:`~assignment.optimal.best_options`,
    the solver of the ``optimal`` assigner), so no dropped target can be given back and no
    other choice of drops keeps more priority.

    With ``parities="home_side"`` (the default) a flip may only land on the side of beta = 0
    where the folded home pose is (beta < 0 for ``PAPER``): the beta joint cannot wrap, so a
    pose on the other side is reached only by turning the beta arm through full extension,
    and in docs/hybrid.md such poses almost never get coordinated. ``parities="any"`` allows
    both sides. A pair's own parity is always allowed. ``seed`` is accepted for a uniform
    signature; the result does not depend on it.

    Returns a new :class:`Assignment` (same ``method``; ``options`` gain
    ``final_collisions="resolved"``, the counts ``flipped`` and ``dropped``, and the
    solver's record under ``repair``) in which no assigned positioner's final pose collides
    with a neighbour's (:func:`~assignment.metrics.final_pose_collisions` is empty on a
    regular grid, whose home poses never touch; two home poses of an irregular, denser layout
    may, and stay). When the time limit stops a component first, the record's ``gap`` says
    how far from proven the kept priority is; the result is clear all the same.

    Examples
    --------
    >>> plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    >>> field = Targets([[12.5, 10.0], [13.5, 10.0]], priority=[2, 1])
    >>> a = Assignment.from_pairs(plane, field, [(0, 0), (1, 1)])
    >>> b = resolve_final_collisions(plane, field, a)
    >>> b.pairs, b.options["dropped"]             # the ferrules 1 mm apart cannot both stay
    ([(0, 0)], 1)
    """
    n = focal_plane.n_positioners
    if assignment.target_of.shape != (n,):
        raise ValueError(f"the assignment has {assignment.target_of.size} positioners, the "
                         f"focal plane {n}: an assignment of another focal plane")
    check_parities(parities)
    options = _repair_options(focal_plane, targets, assignment, parities)
    chosen, record = best_options(focal_plane, targets, options, solver=solver,
                                  time_limit_s=time_limit_s)
    flipped = int(np.count_nonzero(~options.preferred[chosen]))
    repaired = dict(assignment.options, final_collisions="resolved", flipped=flipped,
                    dropped=assignment.n_assigned - int(chosen.size), repair=record)
    return Assignment.from_pairs(focal_plane, targets,
                                 zip(options.positioner[chosen], options.target[chosen]),
                                 parity=options.sign[chosen], method=assignment.method,
                                 options=repaired)


def _repair_options(focal_plane: FocalPlane, targets: Targets, assignment: Assignment,
                    parities: str) -> Options:
    """Each assigned pair with its own parity, and with the other where it reaches (and, for
    ``home_side``, stays on the home side); the own parity is the preferred one."""
    assigned = np.flatnonzero(assignment.assigned)
    target = assignment.target_of[assigned]
    own = np.asarray(assignment.parity, dtype=np.int64)[assigned]
    other = target_poses(focal_plane, targets, assigned, target, -own)
    allowed = ~np.isnan(other).any(axis=1)
    if parities == "home_side":
        allowed &= on_home_side(focal_plane, assigned, other)
    return Options.build(focal_plane, targets, np.concatenate([assigned, assigned[allowed]]),
                         np.concatenate([target, target[allowed]]),
                         np.concatenate([own, -own[allowed]]),
                         preferred_sign=np.concatenate([own, own[allowed]]))
