"""Target fields: points on the focal plane (mm) with integer observation priorities."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

from models.tables import read_xy_csv

if TYPE_CHECKING:
    from models.focal_plane import FocalPlane

__all__ = ["Targets", "clustered_targets", "random_targets"]


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


class Targets:
    """A field of ``m`` targets: ``xy`` an (m, 2) array in mm, ``priority`` m non-negative
    integers (larger = more important; default all 1).

    Examples
    --------
    >>> field = Targets([[0.0, 20.0], [5.0, -12.0]], priority=[3, 1])
    >>> len(field), field.priority.tolist()
    (2, [3, 1])
    """

    def __init__(self, xy, priority=None):
        xy = np.array(xy, dtype=float)
        if xy.size == 0:
            xy = xy.reshape(0, 2)
        if xy.ndim != 2 or xy.shape[1] != 2:
            raise ValueError(f"target coordinates must be an (m, 2) array, got shape {xy.shape}")
        bad = np.flatnonzero(~np.isfinite(xy).all(axis=1))
        if bad.size:
            raise ValueError(f"target {int(bad[0])} has non-finite coordinates "
                             f"{xy[bad[0]].tolist()}")
        if priority is None:
            priority = np.ones(xy.shape[0], dtype=np.int64)
        raw = np.asarray(priority)
        if raw.shape != (xy.shape[0],):
            raise ValueError(f"priority must have one entry per target ({xy.shape[0]}), got "
                             f"shape {raw.shape}")
        values = raw.astype(float) if raw.dtype.kind in "fiub" else None
        if values is None:
            raise ValueError(f"priorities must be integers, got dtype {raw.dtype}")
        bad = np.flatnonzero(~np.isfinite(values) | (values != np.round(values)))
        if bad.size:
            raise ValueError(f"target {int(bad[0])} has a non-integer priority {raw[bad[0]]!r}")
        bad = np.flatnonzero(values < 0)
        if bad.size:
            raise ValueError(f"target {int(bad[0])} has a negative priority {raw[bad[0]]!r}")
        self.xy = _readonly(xy)
        self.priority = _readonly(values.astype(np.int64))

    def __len__(self) -> int:
        return int(self.xy.shape[0])

    def __repr__(self) -> str:
        return f"Targets({len(self)} targets)"

    @classmethod
    def from_csv(cls, path: str | Path) -> Targets:
        """Read a field from CSV: columns ``x_mm, y_mm`` (or ``x, y``) and optional ``priority``.

        A malformed value raises ValueError naming the file and row.
        """
        xy, extra = read_xy_csv(path, extra=("priority",))
        if "priority" not in extra:
            return cls(xy)
        priority = []
        for row_number, text in enumerate(extra["priority"], start=2):
            try:
                value = float(text)
            except ValueError:
                raise ValueError(f"{path}:{row_number}: priority {text!r} is not a number") \
                    from None
            if value != round(value) or value < 0:
                raise ValueError(f"{path}:{row_number}: priority {text!r} is not a "
                                 "non-negative integer")
            priority.append(int(value))
        return cls(xy, np.array(priority, dtype=np.int64))

    def to_csv(self, path: str | Path) -> None:
        """Write the field as ``x_mm, y_mm, priority``."""
        lines = ["x_mm,y_mm,priority"] + [f"{x!r},{y!r},{p}" for (x, y), p in
                                          zip(self.xy.tolist(), self.priority.tolist())]
        Path(path).write_text("\n".join(lines) + "\n")


def _priority_weights(priorities) -> np.ndarray:
    """Probabilities of priorities 1..k from an int ``k`` (uniform) or a sequence of weights."""
    if isinstance(priorities, (int, np.integer)):
        if priorities < 1:
            raise ValueError(f"priorities must be at least 1, got {priorities}")
        return np.full(int(priorities), 1.0 / int(priorities))
    weights = np.asarray(priorities, dtype=float)
    if weights.ndim != 1 or weights.size == 0 or (weights < 0).any() or weights.sum() <= 0:
        raise ValueError("priorities must be a positive int or non-negative weights "
                         "with a positive sum")
    return weights / weights.sum()


MAX_TARGETS = 10_000_000
"""The largest field drawn (a survey field holds thousands): a bigger count is a mistake,
refused before it takes the memory."""


def _check_count(n, name: str = "n") -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise ValueError(f"{name} must be a whole number of targets, got {n!r}")
    if not 0 <= n <= MAX_TARGETS:
        raise ValueError(f"{name} must be in [0, {MAX_TARGETS:,}] targets, got {n:,}")
    return int(n)


def _in_workspace(spec, centers: cKDTree, points: np.ndarray) -> np.ndarray:
    """Boolean mask of the points inside some positioner's workspace annulus (``centers``: a
    tree of the positioner centres)."""
    near = cKDTree(points).sparse_distance_matrix(centers, spec.r_max_mm,
                                                  output_type="ndarray")
    inside = np.zeros(points.shape[0], dtype=bool)
    inside[near["i"][near["v"] >= spec.r_min_mm]] = True
    return inside


def _sample(focal_plane: FocalPlane, n: int, draw) -> np.ndarray:
    """``n`` points from ``draw(size)`` (an (size, 2) sampler), keeping those in a
    workspace: rejection sampling in batches."""
    points = np.zeros((0, 2))
    centers = cKDTree(focal_plane.centers)            # once for every batch
    while points.shape[0] < n:
        batch = draw(max(2 * (n - points.shape[0]), 64))
        points = np.concatenate([points, batch[_in_workspace(focal_plane.spec, centers,
                                                             batch)]])
    return points[:n]


def random_targets(focal_plane: FocalPlane, n: int, seed=None,
                   priorities: int | Sequence[float] = 5) -> Targets:
    """A seeded field of ``n`` targets, uniform over the union of the positioners' workspaces.

    Parameters
    ----------
    focal_plane : FocalPlane
    n : int
        Number of targets.
    seed : int or numpy Generator, optional
    priorities : int or sequence of float
        An int ``k``: priorities uniform over 1..k. A sequence ``w``: priority ``j + 1`` with
        probability proportional to ``w[j]``.

    Every point lies in some workspace annulus (``r_min <= r <= r_max`` from a centre), so it
    is reachable by at least one positioner in some parity unless joint limits exclude it.

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> field = random_targets(hex_focal_plane(7), 10, seed=1)
    >>> len(field), int(field.priority.min()) >= 1
    (10, True)
    """
    n = _check_count(n)
    rng = np.random.default_rng(seed)
    if focal_plane.n_positioners == 0 and n:
        raise ValueError("a focal plane without positioners has no workspace to draw from")
    weights = _priority_weights(priorities)
    low, high = _bounding_box(focal_plane)
    points = _sample(focal_plane, n, lambda size: rng.uniform(low, high, size=(size, 2)))
    priority = rng.choice(np.arange(1, weights.size + 1), size=n, p=weights)
    return Targets(points, priority.astype(np.int64))


def _bounding_box(focal_plane: FocalPlane) -> tuple[np.ndarray, np.ndarray]:
    reach = focal_plane.spec.r_max_mm
    return focal_plane.centers.min(axis=0) - reach, focal_plane.centers.max(axis=0) + reach


CLUSTER_SIGMA_MM = 12.0
"""Default spread of a cluster: half a MOONS pitch, so a cluster crowds a few positioners."""


def clustered_targets(focal_plane: FocalPlane, n: int, seed=None, *,
                      clusters: int | None = None, cluster_fraction: float = 0.6,
                      sigma_mm: float = CLUSTER_SIGMA_MM,
                      priorities: int | Sequence[float] = 5) -> Targets:
    """A seeded field of ``n`` targets: Gaussian clusters over a uniform background.

    A fraction ``cluster_fraction`` of the targets is drawn from ``clusters`` isotropic
    Gaussians of standard deviation ``sigma_mm`` (centres uniform over the workspaces,
    targets spread evenly over them, as galaxy groups crowd a few positioners), the rest
    uniformly over the workspaces (:func:`random_targets`). Points outside every workspace
    are redrawn, so every target lies in some annulus. Priorities as in
    :func:`random_targets`.

    Parameters
    ----------
    clusters : int, optional
        Default: one per 10 positioners (at least 1).

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> field = clustered_targets(hex_focal_plane(37), 100, seed=0)
    >>> len(field), int(field.priority.max()) <= 5
    (100, True)
    """
    n = _check_count(n)
    if focal_plane.n_positioners == 0 and n:
        raise ValueError("a focal plane without positioners has no workspace to draw from")
    clusters = max(1, focal_plane.n_positioners // 10) if clusters is None else \
        _check_count(clusters, "clusters")
    if clusters < 1:
        raise ValueError(f"clusters must be at least 1, got {clusters}")
    if not 0.0 <= cluster_fraction <= 1.0:
        raise ValueError(f"cluster_fraction must be in [0, 1], got {cluster_fraction!r}")
    if not sigma_mm > 0 or not np.isfinite(sigma_mm):
        raise ValueError(f"sigma_mm must be a positive number of mm, got {sigma_mm!r}")
    weights = _priority_weights(priorities)
    rng = np.random.default_rng(seed)
    low, high = _bounding_box(focal_plane)
    centres = _sample(focal_plane, clusters, lambda size: rng.uniform(low, high, (size, 2)))
    in_clusters = int(round(cluster_fraction * n))
    member = np.arange(in_clusters) % clusters

    def around(size: int) -> np.ndarray:
        which = member[rng.integers(0, max(in_clusters, 1), size=size)] if in_clusters else \
            np.zeros(size, dtype=np.int64)
        return centres[which] + rng.normal(0.0, sigma_mm, size=(size, 2))

    points = np.concatenate([
        _sample(focal_plane, in_clusters, around),
        _sample(focal_plane, n - in_clusters, lambda size: rng.uniform(low, high, (size, 2)))])
    points = points[rng.permutation(n)]
    priority = rng.choice(np.arange(1, weights.size + 1), size=n, p=weights)
    return Targets(points, priority.astype(np.int64))
