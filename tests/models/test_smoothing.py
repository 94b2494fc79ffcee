"""Checking changed paths against a certified plan: :class:`models.smoothing.CertifiedPaths`
against the exact per-robot check and against polygons (independent of the kernels)."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.bench_sdss import collision_free_poses
from models import MOONS, PAPER, SDSS_V, hex_focal_plane
from models.acceleration import box_average
from models.geometry import arm_polygons
from models.lattice import plan_lattice
from models.smoothing import CertifiedPaths, blocked_steps

SUB_SAMPLES = 4            # polygons at each frame and three points before the next


def _plan(spec, n, seed):
    plane = hex_focal_plane(n, spec)
    targets = collision_free_poses(plane, np.random.default_rng(seed))
    return plane, plan_lattice(plane, targets, seed=seed, acceleration=False).trajectory


def _changed(planned, seed, width):
    """Every robot's path moved off the planned one: averaged over ``width`` frames (the
    retiming's change) plus a seeded wobble of up to a degree."""
    rng = np.random.default_rng(seed)
    wobble = rng.uniform(-1.0, 1.0, planned.shape) * np.sin(
        np.linspace(0, np.pi, len(planned)))[:, None, None]
    return box_average(planned, width) + wobble


def _polygon_hits(plane, trajectory, i, steps) -> list[int]:
    """The ``steps`` in which robot ``i``'s colliding arms, grown by the safety margin,
    meet a neighbour's at a sample (joints interpolated linearly)."""
    spec = plane.spec
    colliding = [0, 1] if spec.alpha_arm_collides else [1]
    robots = np.r_[i, plane.neighbours_of(i)]
    hits = []
    for s in steps:
        for u in np.arange(SUB_SAMPLES) / SUB_SAMPLES:
            now = (trajectory[s] + u * (trajectory[s + 1] - trajectory[s]))[robots]
            arms = arm_polygons(spec, plane.centers[robots], now[:, 0], now[:, 1],
                                spec.safety_mm)
            shapes = shapely.union_all(arms[:, colliding], axis=1)
            if shapely.intersects(shapes[0], shapes[1:]).any():
                hits.append(int(s))
                break
    return hits


@settings(max_examples=6, deadline=None)
@given(st.sampled_from([SDSS_V, PAPER]), st.integers(2, 7), st.integers(0, 10**6),
       st.sampled_from([3, 9, 21]))
def test_certified_steps_are_clear_by_polygons_and_within_the_exact_check(spec, n, seed,
                                                                           width):
    plane, planned = _plan(spec, n, seed)
    paths = CertifiedPaths(plane, planned)
    changed = _changed(planned, seed, width)
    for i in range(n):
        blocked = set(paths.blocked(i, changed[:, i]).tolist())
        exact = set(blocked_steps(plane, planned, i, changed[:, i]).tolist())
        assert blocked <= exact
        clear = [s for s in range(len(planned) - 1) if s not in blocked]
        with_i = planned.copy()
        with_i[:, i] = changed[:, i]
        assert _polygon_hits(plane, with_i, i, clear) == []


@settings(max_examples=6, deadline=None)
@given(st.sampled_from([SDSS_V, PAPER, MOONS]), st.integers(2, 12), st.integers(0, 10**6),
       st.sampled_from([3, 9, 21]), st.booleans())
def test_keeping_in_one_batch_is_keeping_one_after_the_other(spec, n, seed, width, shuffle):
    plane, planned = _plan(spec, n, seed)
    changed = _changed(planned, seed, width)
    robots = list(range(n))
    if shuffle:
        robots = np.random.default_rng(seed).permutation(n)[:max(1, n - 1)].tolist()
    batch, one_by_one = CertifiedPaths(plane, planned), CertifiedPaths(plane, planned)
    stuck = batch.keep_in_order(robots, changed[:, robots])
    expected = {}
    for i in robots:
        steps = one_by_one.keep(i, changed[:, i])
        if steps.size:
            expected[i] = steps.tolist()
    assert {i: s.tolist() for i, s in stuck.items()} == expected
    assert np.array_equal(batch.out, one_by_one.out)
    assert np.array_equal(batch.arms, one_by_one.arms)
