"""Target fields: points on the focal plane (mm) with integer observation priorities."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np
from scipy.spatial import cKDTree

from models.tables import read_xy_csv

if TYPE_CHECKING:
    from models.focal_plane import FocalPlane

__all__ = ["Targets", "random_targets"]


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
    def from_csv(cls, path: str | Path) -> "Targets":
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


def random_targets(focal_plane: "FocalPlane", n: int, seed=None,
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
    if n < 0:
        raise ValueError(f"n must be non-negative, got {n}")
    rng = np.random.default_rng(seed)
    spec = focal_plane.spec
    if focal_plane.n_positioners == 0 and n:
        raise ValueError("a focal plane without positioners has no workspace to draw from")
    if isinstance(priorities, (int, np.integer)):
        if priorities < 1:
            raise ValueError(f"priorities must be at least 1, got {priorities}")
        weights = np.ones(int(priorities))
    else:
        weights = np.asarray(priorities, dtype=float)
        if weights.ndim != 1 or weights.size == 0 or (weights < 0).any() or weights.sum() <= 0:
            raise ValueError("priorities must be a positive int or non-negative weights "
                             "with a positive sum")
    centers = focal_plane.centers
    low = centers.min(axis=0) - spec.r_max_mm
    high = centers.max(axis=0) + spec.r_max_mm
    tree = cKDTree(centers)
    points = np.zeros((0, 2))
    while points.shape[0] < n:  # rejection sampling from the bounding box, in batches
        batch = rng.uniform(low, high, size=(max(2 * (n - points.shape[0]), 64), 2))
        near = cKDTree(batch).sparse_distance_matrix(tree, spec.r_max_mm,
                                                     output_type="ndarray")
        inside = np.zeros(batch.shape[0], dtype=bool)  # in the annulus of some positioner
        inside[near["i"][near["v"] >= spec.r_min_mm]] = True
        keep = np.flatnonzero(inside)
        points = np.concatenate([points, batch[keep]])
    points = points[:n]
    priority = rng.choice(np.arange(1, weights.size + 1), size=n, p=weights / weights.sum())
    return Targets(points, priority.astype(np.int64))
