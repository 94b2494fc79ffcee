"""An independent model of the MOONS avoidance zones: shapely polygons placed by their own
rotations, not the kernel's frames, for checking trajectories (the instruments benchmark and
the plan tests)."""

from __future__ import annotations

import numpy as np
import shapely

from models.geometry import forward_kinematics

__all__ = ["polygon_collisions", "zone_polygons"]

QUAD_SEGS = 32   # 0.0012 mm inside a 4 mm disc: a hit is a real overlap


def zone_polygons(spec, centers, poses) -> dict[str, np.ndarray]:
    """Every zone of every positioner in ``poses`` (frames × positioners × 2), placed by this
    module's own rotation of the zone's vertices (not the kernel's frames) and grown by its
    radius plus the safety margin."""
    elbow, ferrule = forward_kinematics(spec, centers, poses[..., 0], poses[..., 1])
    angle = np.arctan2(ferrule[..., 1] - elbow[..., 1], ferrule[..., 0] - elbow[..., 0])
    cos, sin = np.cos(angle)[..., None], np.sin(angle)[..., None]
    out = {}
    for zone in spec.envelope.zones:
        u, v = np.asarray(zone.vertices, float).T
        x = elbow[..., 0, None] + u * cos - v * sin
        y = elbow[..., 1, None] + u * sin + v * cos
        corners = np.stack([x, y], axis=-1).reshape(-1, u.size, 2)
        shapes = (shapely.polygons(corners) if u.size >= 3 else shapely.points(corners[:, 0]))
        grown = shapely.buffer(shapes, zone.radius_mm + spec.safety_mm, quad_segs=QUAD_SEGS)
        out[zone.name] = grown.reshape(poses.shape[:-1])
    return out


def polygon_collisions(plane, trajectory, chunk: int = 400) -> int:
    """Frames and midpoints at which some meeting zones of neighbours intersect."""
    spec, pairs = plane.spec, plane.neighbours
    if trajectory is None or not pairs.size:
        return 0
    middles = (trajectory[1:] + trajectory[:-1]) / 2
    everything = np.concatenate([trajectory, middles])
    hits = 0
    for start in range(0, everything.shape[0], chunk):
        frames = everything[start:start + chunk]
        zones = zone_polygons(spec, plane.centers, frames)
        touching = np.zeros((frames.shape[0], pairs.shape[0]), dtype=bool)
        for a, b in spec.envelope.meets:
            for x, y in ((a, b), (b, a)):
                touching |= shapely.intersects(zones[x][:, pairs[:, 0]],
                                               zones[y][:, pairs[:, 1]])
        hits += int(touching.any(axis=1).sum())
    return hits
