"""The result every assigner returns, and the invariants it keeps (one-to-one, reachable)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from models.focal_plane import FocalPlane
from models.geometry import inverse_kinematics, move_seconds
from models.targets import Targets

__all__ = ["Assignment", "default_parity", "target_poses"]


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def target_poses(focal_plane: FocalPlane, targets: Targets, positioner, target, parity):
    """Poses ``(alpha_deg, beta_deg)`` as an (m, 2) array that put the given positioners'
    ferrules on the given targets with the given parities (NaN where unreachable)."""
    positioner = np.asarray(positioner, dtype=np.int64)
    target = np.asarray(target, dtype=np.int64)
    alpha, beta = inverse_kinematics(focal_plane.spec, focal_plane.centers[positioner],
                                     targets.xy[target], np.asarray(parity),
                                     focal_plane.joint_limits[positioner])
    return np.column_stack([alpha, beta]).reshape(-1, 2)


def default_parity(focal_plane: FocalPlane, targets: Targets, positioner, target,
                   parities) -> np.ndarray:
    """The parity each pair uses when the assigner has no reason of its own to choose.

    Among the parities that reach (``parities``: bit flags 1 for +1, 2 for -1), the one whose
    move from the home pose is shortest in time (the slower joint's angle over its speed);
    ties go to -1, the parity of the folded home pose.
    """
    positioner = np.asarray(positioner, dtype=np.int64)
    target = np.asarray(target, dtype=np.int64)
    parities = np.asarray(parities, dtype=np.int64)
    home = focal_plane.home_poses[positioner] if positioner.size else np.zeros((0, 2))
    times = []
    for sign, flag in ((-1, 2), (1, 1)):
        pose = target_poses(focal_plane, targets, positioner, target, np.full(positioner.size,
                                                                              sign))
        seconds = move_seconds(focal_plane.spec, home, pose)
        times.append(np.where((parities & flag) > 0, seconds, np.inf))
    return np.where(times[1] < times[0], 1, -1).astype(np.int8)


@dataclass(frozen=True, eq=False)
class Assignment:
    """Targets given to positioners: one-to-one, every pair reachable with its parity.

    Attributes
    ----------
    target_of : ndarray of int64, one per positioner
        Target index, or -1 for a free positioner (it stays home).
    parity : ndarray of int8, one per positioner
        Elbow sign of the final pose (+1 / -1); -1 for free positioners (the folded home).
    poses : ndarray, shape (n_positioners, 2)
        Final pose ``(alpha_deg, beta_deg)`` of every positioner (home for free ones).
    n_targets : int
        Size of the field the assignment was made for.
    method : str
        Name of the assigner (``"manual"`` for :meth:`from_pairs`).
    """

    target_of: np.ndarray
    parity: np.ndarray
    poses: np.ndarray
    n_targets: int
    method: str = "manual"
    options: dict = field(default_factory=dict)

    @classmethod
    def from_pairs(cls, focal_plane: FocalPlane, targets: Targets,
                   pairs: Iterable[tuple[int, int]], parity=None,
                   method: str = "manual", options: dict | None = None) -> Assignment:
        """Build and check an assignment from ``(positioner, target)`` pairs.

        ``parity`` is one ±1 per pair (or None: :func:`default_parity`). Raises ValueError
        naming the pair at fault when a pair is unreachable with its parity, a positioner or
        a target appears twice, or an index is out of range.

        Examples
        --------
        >>> from models.focal_plane import hex_focal_plane
        >>> plane, field = hex_focal_plane(2), Targets([[0.0, 20.0]])
        >>> a = Assignment.from_pairs(plane, field, [(0, 0)])
        >>> a.target_of.tolist(), a.pairs
        ([0, -1], [(0, 0)])
        """
        pairs = [(int(p), int(t)) for p, t in pairs]
        n, m = focal_plane.n_positioners, len(targets)
        positioner = np.array([p for p, _ in pairs], dtype=np.int64)
        target = np.array([t for _, t in pairs], dtype=np.int64)
        for k, (p, t) in enumerate(pairs):
            if not 0 <= p < n:
                raise ValueError(f"pair {k} {(p, t)}: positioner {p} is not in 0..{n - 1}")
            if not 0 <= t < m:
                raise ValueError(f"pair {k} {(p, t)}: target {t} is not in 0..{m - 1}")
        for name, values in (("positioner", positioner), ("target", target)):
            unique, counts = np.unique(values, return_counts=True)
            if (counts > 1).any():
                twice = int(unique[np.argmax(counts > 1)])
                raise ValueError(f"{name} {twice} appears in more than one pair: not one-to-one")
        if parity is None:
            from models.geometry import reachable
            flags = reachable(focal_plane.spec, focal_plane.centers[positioner],
                              targets.xy[target]) if pairs else np.zeros(0, np.int8)
            for k, (p, t) in enumerate(pairs):
                if flags[k] == 0:
                    raise ValueError(f"pair {k} {(p, t)}: target {t} is not reachable by "
                                     f"positioner {p}")
            parity = default_parity(focal_plane, targets, positioner, target, flags)
        parity = np.asarray(parity, dtype=np.int64).reshape(-1)
        if parity.size != len(pairs):
            raise ValueError(f"parity must have one entry per pair ({len(pairs)}), got "
                             f"{parity.size}")
        for k, (p, t) in enumerate(pairs):
            if parity[k] not in (-1, 1):
                raise ValueError(f"pair {k} {(p, t)}: parity {parity[k]} is not +1 or -1")
        poses = target_poses(focal_plane, targets, positioner, target, parity)
        for k, (p, t) in enumerate(pairs):
            if np.isnan(poses[k]).any():
                raise ValueError(f"pair {k} {(p, t)}: target {t} is not reachable by "
                                 f"positioner {p} with parity {int(parity[k]):+d}")
        target_of = np.full(n, -1, dtype=np.int64)
        target_of[positioner] = target
        parity_of = np.full(n, -1, dtype=np.int8)
        parity_of[positioner] = parity
        all_poses = np.array(focal_plane.home_poses, dtype=float)
        all_poses[positioner] = poses
        return cls(_readonly(target_of), _readonly(parity_of), _readonly(all_poses), m, method,
                   dict(options or {}))

    @property
    def pairs(self) -> list[tuple[int, int]]:
        """``(positioner, target)`` pairs, by ascending positioner."""
        assigned = np.flatnonzero(self.target_of >= 0)
        return list(zip(assigned.tolist(), self.target_of[assigned].tolist()))

    @property
    def positioner_of(self) -> np.ndarray:
        """Positioner of each target, -1 where the target is unassigned."""
        out = np.full(self.n_targets, -1, dtype=np.int64)
        assigned = np.flatnonzero(self.target_of >= 0)
        out[self.target_of[assigned]] = assigned
        return out

    @property
    def n_assigned(self) -> int:
        return int(np.count_nonzero(self.target_of >= 0))

    @property
    def assigned(self) -> np.ndarray:
        """Boolean mask of the positioners that have a target."""
        return self.target_of >= 0

    def __repr__(self) -> str:
        return (f"Assignment(method={self.method!r}, {self.n_assigned} of {self.n_targets} "
                f"targets on {self.target_of.size} positioners)")
