"""The coupled search of two positioners among still neighbours, checked with shapely arm
polygons at dense samples of the path (not the clearance kernel the search uses)."""

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.bench_sdss import collision_free_poses
from models import SDSS_V, hex_focal_plane
from models.cspace import path_among_still
from models.geometry import arm_polygons, collides
from models.pair_search import pair_path_among_still

SAMPLES_PER_KNOT = 12


def _polygon_hits(plane, p, q, path, poses) -> int:
    """Samples of the path at which an arm of p or q (grown by the safety margin) meets an
    arm of a neighbour, or each other's."""
    spec = plane.spec
    colliding = [0, 1] if spec.alpha_arm_collides else [1]
    hits = 0
    for a, b in zip(path[:-1], path[1:]):
        for s in np.linspace(0.0, 1.0, SAMPLES_PER_KNOT):
            now = np.array(poses, dtype=float)
            now[[p, q]] = a + s * (b - a)
            arms = arm_polygons(spec, plane.centers, now[:, 0], now[:, 1], spec.safety_mm)
            for r in (p, q):
                for other in plane.neighbours_of(r).tolist():
                    if r == q and other == p:
                        continue
                    mine = shapely.union_all(arms[r, colliding])
                    theirs = shapely.union_all(arms[other, colliding])
                    hits += bool(shapely.intersects(mine, theirs))
    return hits


def _check(plane, p, q, starts, goals, poses, path):
    assert np.allclose(path[0], starts) and np.allclose(path[-1], goals)
    assert _polygon_hits(plane, p, q, path, poses) == 0


def test_a_pair_that_cannot_go_one_after_the_other_goes_together():
    """SDSS-V, 127 robots (the kaiju benchmark's seed 3): robot 5's target pose lies over
    robot 0's home, and with 0 and every other neighbour at its target 5 has no way in;
    moving 0 out of the way and back while 5 goes in does it."""
    plane = hex_focal_plane(127, SDSS_V)
    target = collision_free_poses(plane, np.random.default_rng(3))
    p, q = 5, 0
    still = target.copy()
    still[p] = plane.home_poses[p]
    assert bool(collides(SDSS_V, plane.centers[p], target[p], plane.centers[q],
                         plane.home_poses[q]))                 # 5 cannot go before 0
    assert path_among_still(plane, p, still[p], target[p], still) is None   # nor after it
    path = pair_path_among_still(plane, p, q, still[[p, q]], [target[p], target[q]], still)
    assert path is not None
    _check(plane, p, q, still[[p, q]], [target[p], target[q]], still, path)


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10 ** 6))
def test_every_path_found_is_clear_by_polygons(seed):
    rng = np.random.default_rng(seed)
    plane = hex_focal_plane(7, SDSS_V)
    poses = collision_free_poses(plane, rng)
    home = np.asarray(plane.home_poses, dtype=float)
    p, q = 0, int(rng.integers(1, 7))
    still = poses.copy()
    still[[p, q]] = home[[p, q]]
    if collides(SDSS_V, plane.centers[[p, q]], home[[p, q]], plane.centers[[q, p]],
                still[[q, p]]).any():
        return                                     # a start in collision: nothing to plan
    path = pair_path_among_still(plane, p, q, home[[p, q]], poses[[p, q]], still)
    if path is not None:
        _check(plane, p, q, home[[p, q]], poses[[p, q]], still, path)
