"""A positioner among still neighbours: joint-space paths that are clear by polygons."""

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from models.automata import sweep_samples
from models.cspace import path_among_still
from models.focal_plane import hex_focal_plane
from models.geometry import arm_polygons, inverse_kinematics

POLYGON_SLACK_MM = 0.01   # the polygons are inscribed in the capsules


def _polygon_clear(plane, p, path, poses) -> bool:
    """Every pose along the path (0.05 mm apart) against every neighbour, by shapely."""
    spec = plane.spec
    arms = spec.colliding_arms
    for a, b in zip(path[:-1], path[1:]):
        for pose in sweep_samples(spec, a, b, 0.05):
            mine = arm_polygons(spec, plane.centers[p], *pose)
            for q in plane.neighbours_of(p).tolist():
                theirs = arm_polygons(spec, plane.centers[q], *poses[q])
                for x in arms:
                    for y in arms:
                        if shapely.distance(mine[x], theirs[y]) < \
                                2 * spec.safety_mm - POLYGON_SLACK_MM:
                            return False
    return True


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 10 ** 6))
def test_a_found_path_is_clear_by_polygons_and_joins_start_to_goal(seed):
    rng = np.random.default_rng(seed)
    plane = hex_focal_plane(7)
    poses = np.array(plane.home_poses, dtype=float)
    for q in range(1, 7):                      # the ring stands at random folded-side poses
        if rng.random() < 0.6:
            xy = plane.centers[q] + rng.uniform(-18, 18, 2)
            alpha, beta = inverse_kinematics(plane.spec, plane.centers[q], xy, -1)
            if not np.isnan(alpha):
                poses[q] = (float(alpha), float(beta))
    r = rng.uniform(10, 24)
    angle = rng.uniform(-np.pi, np.pi)
    alpha, beta = inverse_kinematics(plane.spec, plane.centers[0],
                                     r * np.array([np.cos(angle), np.sin(angle)]), -1)
    goal = np.array([float(alpha), float(beta)])
    path = path_among_still(plane, 0, poses[0], goal, poses)
    if path is not None:
        assert np.allclose(path[0], poses[0]) and np.allclose(path[-1], goal)
        assert _polygon_clear(plane, 0, path, poses)


def test_a_goal_inside_a_neighbour_has_no_path():
    plane = hex_focal_plane(2)
    poses = np.array(plane.home_poses, dtype=float)
    alpha, beta = inverse_kinematics(plane.spec, plane.centers[0], plane.centers[1], -1)
    assert path_among_still(plane, 0, poses[0], (float(alpha), float(beta)), poses) is None
