"""Focal planes: where the positioners stand, who can touch whom, who reaches which target."""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

from models.geometry import PAPER, PositionerSpec, forward_kinematics, home_pose, reachable
from models.tables import read_xy_csv

if TYPE_CHECKING:
    from models.targets import Targets

__all__ = ["FocalPlane", "Reachability", "hex_focal_plane", "hex_spiral"]

PARITY_PLUS, PARITY_MINUS = np.int8(1), np.int8(2)  # bit flags of Reachability.parities


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


MAX_POSITIONERS = 100_000
"""The largest focal plane built (the largest instruments have 5,000 positioners): a bigger
count is a mistake, refused with a message before it takes the memory."""


def check_positioners(n, minimum: int = 1) -> int:
    """``n`` as a whole number of positioners in ``[minimum, MAX_POSITIONERS]``, or
    ``ValueError`` naming it."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise ValueError(f"the number of positioners must be a whole number, got {n!r}")
    if not minimum <= n <= MAX_POSITIONERS:
        raise ValueError(f"the number of positioners must be in [{minimum}, "
                         f"{MAX_POSITIONERS:,}], got {n:,}")
    return int(n)


def hex_spiral(n: int) -> np.ndarray:
    """Axial coordinates ``(q, r)`` of the first ``n`` cells of a hexagonal spiral.

    Cell 0 is the centre; ring k (6k cells) follows ring k - 1, so n = 1, 7, 19, 37, 61, …
    fill whole rings.
    """
    n = check_positioners(n, minimum=0)
    directions = [(1, 0), (1, -1), (0, -1), (-1, 0), (-1, 1), (0, 1)]
    cells = [(0, 0)]
    ring = 1
    while len(cells) < n:
        q, r = directions[4][0] * ring, directions[4][1] * ring  # the ring's first corner
        for dq, dr in directions:
            for _ in range(ring):
                cells.append((q, r))
                q, r = q + dq, r + dr
        ring += 1
    return np.array(cells[:n], dtype=np.int64).reshape(-1, 2)


@dataclass(frozen=True, eq=False)
class Reachability:
    """Which positioner reaches which target, with which parities.

    Attributes
    ----------
    positioner, target : ndarray of int32
        The reachable pairs, sorted by target then positioner.
    parities : ndarray of int8
        Bit flags per pair: 1 if parity +1 reaches, 2 if parity -1 reaches (never 0).
    distance_mm : ndarray of float
        Distance from the positioner's centre to the target.
    n_positioners, n_targets : int
    """

    positioner: np.ndarray
    target: np.ndarray
    parities: np.ndarray
    distance_mm: np.ndarray
    n_positioners: int
    n_targets: int

    @cached_property
    def target_offsets(self) -> np.ndarray:
        """CSR offsets: the pairs of target t are ``target_offsets[t]:target_offsets[t + 1]``."""
        offsets = np.zeros(self.n_targets + 1, dtype=np.int64)
        np.cumsum(np.bincount(self.target, minlength=self.n_targets), out=offsets[1:])
        return _readonly(offsets)

    @cached_property
    def _by_positioner(self) -> tuple[np.ndarray, np.ndarray]:
        order = np.argsort(self.positioner, kind="stable")
        offsets = np.zeros(self.n_positioners + 1, dtype=np.int64)
        np.cumsum(np.bincount(self.positioner, minlength=self.n_positioners), out=offsets[1:])
        return _readonly(order), _readonly(offsets)

    def positioners_of(self, target: int) -> np.ndarray:
        """Positioners reaching ``target`` (ascending)."""
        lo, hi = self.target_offsets[target], self.target_offsets[target + 1]
        return self.positioner[lo:hi]

    def pairs_of_positioner(self, positioner: int) -> np.ndarray:
        """Indices (into the pair arrays) of the pairs of ``positioner``, by ascending target."""
        order, offsets = self._by_positioner
        return order[offsets[positioner]:offsets[positioner + 1]]

    def targets_of(self, positioner: int) -> np.ndarray:
        """Targets reached by ``positioner`` (ascending)."""
        return self.target[self.pairs_of_positioner(positioner)]

    def pair_index(self, positioner: int, target: int) -> int:
        """Index of the pair ``(positioner, target)``, or -1 if it is not reachable."""
        lo, hi = self.target_offsets[target], self.target_offsets[target + 1]
        k = lo + int(np.searchsorted(self.positioner[lo:hi], positioner))
        return k if k < hi and self.positioner[k] == positioner else -1

    @property
    def n_pairs(self) -> int:
        return int(self.positioner.size)

    def reached_targets(self) -> np.ndarray:
        """Boolean mask of the targets at least one positioner reaches."""
        return np.diff(self.target_offsets) > 0


class FocalPlane:
    """Positioners of one spec standing at ``centers`` (an (n, 2) array in mm).

    ``alpha_offsets_deg`` gives each positioner's alpha orientation as assembled (its alpha
    limits and home alpha turn with it; default 0), ``limits_deg`` per-positioner joint
    limits (an (n, 2, 2) array ``[[alpha_low, alpha_high], [beta_low, beta_high]]``, kinematic,
    alpha relative to the orientation; default the spec's), and ``ids`` the instrument's own
    positioner numbers (default 0 … n − 1). Configuration files give them
    (:mod:`models.instrument`).

    Examples
    --------
    >>> plane = hex_focal_plane(7)
    >>> plane.n_positioners, len(plane.neighbours_of(0))
    (7, 6)
    """

    def __init__(self, centers, spec: PositionerSpec = PAPER, *, alpha_offsets_deg=None,
                 limits_deg=None, ids=None):
        centers = np.array(centers, dtype=float).reshape(-1, 2)
        bad = np.flatnonzero(~np.isfinite(centers).all(axis=1))
        if bad.size:
            raise ValueError(f"positioner {int(bad[0])} has a non-finite centre "
                             f"{centers[bad[0]].tolist()}")
        n = centers.shape[0]
        offsets = np.zeros(n) if alpha_offsets_deg is None else \
            np.array(alpha_offsets_deg, dtype=float).reshape(-1)
        if offsets.shape != (n,) or not np.isfinite(offsets).all():
            raise ValueError(f"alpha_offsets_deg must be {n} finite angles, one per positioner")
        limits = np.tile([spec.alpha_limits_deg, spec.beta_limits_deg], (n, 1, 1)) \
            if limits_deg is None else np.array(limits_deg, dtype=float)
        if limits.shape != (n, 2, 2) or not np.isfinite(limits).all():
            raise ValueError(f"limits_deg must be an ({n}, 2, 2) array of finite angles")
        narrow = np.flatnonzero(~(limits[:, :, 0] < limits[:, :, 1]).all(axis=1))
        if narrow.size:
            raise ValueError(f"positioner {int(narrow[0])}: joint limits "
                             f"{limits[narrow[0]].tolist()} must be (low, high) with low < high")
        numbers = np.arange(n) if ids is None else np.array(ids).reshape(-1)
        if numbers.shape != (n,) or not np.issubdtype(numbers.dtype, np.integer):
            raise ValueError(f"ids must be {n} integers, one per positioner")
        if np.unique(numbers).size != n:
            repeated = int(numbers[np.flatnonzero(np.diff(np.sort(numbers)) == 0)[0]])
            raise ValueError(f"positioner id {repeated} is given twice")
        self.centers = _readonly(centers)
        self.spec = spec
        self.alpha_offsets_deg = _readonly(offsets)
        self._relative_limits = _readonly(limits.copy())   # alpha before the offsets
        limits[:, 0, :] += offsets[:, None]
        self.joint_limits = _readonly(limits)
        """(n, 2, 2) kinematic joint limits of each positioner, alpha turned by its offset."""
        self.ids = _readonly(numbers.astype(np.int64))

    def index_of(self, positioner_id: int) -> int:
        """The index of the positioner the instrument numbers ``positioner_id``."""
        where = np.flatnonzero(self.ids == positioner_id)
        if not where.size:
            raise KeyError(f"no positioner has id {positioner_id}")
        return int(where[0])

    @property
    def alpha_limits(self) -> np.ndarray:
        """(n, 2) array of each positioner's kinematic alpha limits (degrees)."""
        return self.joint_limits[:, 0]

    @property
    def beta_limits(self) -> np.ndarray:
        """(n, 2) array of each positioner's kinematic beta limits (degrees)."""
        return self.joint_limits[:, 1]

    def __repr__(self) -> str:
        return f"FocalPlane({self.n_positioners} positioners, spec={self.spec.name or 'custom'})"

    def __len__(self) -> int:
        return self.n_positioners

    @property
    def n_positioners(self) -> int:
        return int(self.centers.shape[0])

    @classmethod
    def from_csv(cls, path: str | Path, spec: PositionerSpec = PAPER) -> FocalPlane:
        """Read positioner centres from a CSV file with columns ``x_mm, y_mm`` (or ``x, y``)."""
        xy, _ = read_xy_csv(path)
        return cls(xy, spec)

    @cached_property
    def _tree(self) -> cKDTree:
        return cKDTree(self.centers)

    @cached_property
    def neighbours(self) -> np.ndarray:
        """Pairs ``(i, j)``, i < j, whose buffered arms can touch for some poses: an (e, 2) array.

        Two positioners can touch when their centres are closer than twice the arm extent.
        """
        if self.n_positioners < 2:
            return _readonly(np.zeros((0, 2), dtype=np.int64))
        pairs = self._tree.query_pairs(2 * self.spec.extent_mm, output_type="ndarray")
        pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
        return _readonly(pairs.astype(np.int64))

    @cached_property
    def _neighbour_lists(self) -> tuple[np.ndarray, ...]:
        lists: list[list[int]] = [[] for _ in range(self.n_positioners)]
        for i, j in self.neighbours.tolist():
            lists[i].append(j)
            lists[j].append(i)
        return tuple(_readonly(np.array(sorted(x), dtype=np.int64)) for x in lists)

    def neighbours_of(self, i: int) -> np.ndarray:
        """Positioners that can touch positioner ``i`` (ascending)."""
        return self._neighbour_lists[i]

    @cached_property
    def home_poses(self) -> np.ndarray:
        """(n, 2) array of home poses ``(alpha_deg, beta_deg)``."""
        kinds, index = np.unique(self._relative_limits, axis=0, return_inverse=True)
        homes = [home_pose(self.spec if self.spec.home_deg is not None else
                           replace(self.spec, alpha_limits_deg=tuple(alpha),
                                   beta_limits_deg=tuple(beta)))
                 for alpha, beta in kinds.tolist()]
        poses = np.asarray(homes, dtype=float).reshape(-1, 2)[index.reshape(-1)]
        poses[:, 0] += self.alpha_offsets_deg
        return _readonly(poses)

    @cached_property
    def home_ferrules(self) -> np.ndarray:
        """(n, 2) array of the ferrule positions at home, mm."""
        _, ferrule = forward_kinematics(self.spec, self.centers, self.home_poses[:, 0],
                                        self.home_poses[:, 1])
        return _readonly(ferrule)

    def reachability(self, targets: Targets | np.ndarray) -> Reachability:
        """The table of reachable (positioner, target) pairs with their parities.

        Vectorized: a KD-tree finds the pairs within the outer reach, the inverse kinematics of
        both parities are evaluated on all of them at once.
        """
        xy = np.asarray(getattr(targets, "xy", targets), dtype=float).reshape(-1, 2)
        n_targets = xy.shape[0]
        if n_targets and self.n_positioners:
            near = cKDTree(xy).sparse_distance_matrix(self._tree, self.spec.r_max_mm + 1e-9,
                                                      output_type="ndarray")
            target, positioner = near["i"].astype(np.int64), near["j"].astype(np.int64)
        else:
            target = positioner = np.zeros(0, dtype=np.int64)
        flags = reachable(self.spec, self.centers[positioner], xy[target],
                          self.joint_limits[positioner])
        keep = flags > 0
        target, positioner, flags = target[keep], positioner[keep], flags[keep]
        order = np.lexsort((positioner, target))
        target, positioner, flags = target[order], positioner[order], flags[order]
        distance = np.hypot(*(xy[target] - self.centers[positioner]).T) if target.size else \
            np.zeros(0)
        return Reachability(
            positioner=_readonly(positioner.astype(np.int32)),
            target=_readonly(target.astype(np.int32)), parities=_readonly(flags),
            distance_mm=_readonly(np.asarray(distance, dtype=float)),
            n_positioners=self.n_positioners, n_targets=n_targets)


def hex_focal_plane(n: int, spec: PositionerSpec = PAPER) -> FocalPlane:
    """``n`` positioners on the first ``n`` cells of a hexagonal spiral at the spec's pitch.

    Examples
    --------
    >>> plane = hex_focal_plane(19)
    >>> round(float(np.hypot(*plane.centers[1])), 6)  # first ring at one pitch
    25.0
    """
    axial = hex_spiral(check_positioners(n)).astype(float)
    x = spec.pitch_mm * (axial[:, 0] + axial[:, 1] / 2)
    y = spec.pitch_mm * (np.sqrt(3) / 2) * axial[:, 1]
    return FocalPlane(np.column_stack([x, y]), spec)
