"""Resolving final-pose collisions (assignment.feasibility): clear, a subset, nothing to give
back, unchanged when already clear."""

import numpy as np
import pytest
from hypothesis import given, settings

from assignment import (
    ASSIGNERS,
    Assignment,
    assign,
    final_pose_collisions,
    resolve_final_collisions,
)
from assignment.result import target_poses
from models.focal_plane import FocalPlane, hex_focal_plane
from models.geometry import clearance
from models.targets import Targets
from tests.assignment.strategies import planes_and_fields


def _assigned_hits(plane, a):
    """Final-pose collisions with at least one assigned positioner."""
    hits = final_pose_collisions(plane, a)
    return hits[a.assigned[hits].any(axis=1)] if hits.size else hits


def _restorable(plane, field, before, after, parities):
    """Dropped targets whose pose, with their parity or an allowed other one, collides with
    nothing in ``after``."""
    found = []
    poses = np.array(after.poses)
    home_side = np.sign(np.asarray(plane.home_poses)[:, 1])
    for p in np.flatnonzero(before.assigned & ~after.assigned).tolist():
        neighbours = plane.neighbours_of(p)
        for sign in (-1, 1):
            pose = target_poses(plane, field, [p], [before.target_of[p]], [sign])[0]
            if np.isnan(pose).any() or neighbours.size == 0:
                continue
            if sign != before.parity[p] and parities == "home_side" and \
                    np.sign(pose[1]) not in (0.0, home_side[p]):
                continue
            gap = clearance(plane.spec, plane.centers[[p] * neighbours.size],
                            np.repeat(pose[None], neighbours.size, axis=0),
                            plane.centers[neighbours], poses[neighbours])
            if (gap >= 2 * plane.spec.safety_mm).all():
                found.append(p)
    return found


@settings(max_examples=60, deadline=None)
@given(planes_and_fields(max_positioners=19, max_targets=30))
def test_resolved_assignments_are_clear_subsets_with_nothing_to_give_back(plane_field):
    plane, field = plane_field
    for method, parities in (("oas", "home_side"), ("random", "any"), ("matching", "home_side"),
                             ("target_based", "any")):
        before = assign(plane, field, method, seed=0)
        after = resolve_final_collisions(plane, field, before, seed=0, parities=parities)
        assert _assigned_hits(plane, after).size == 0
        kept = after.assigned
        assert not (kept & ~before.assigned).any()
        assert (after.target_of[kept] == before.target_of[kept]).all()
        assert after.options["dropped"] == before.n_assigned - after.n_assigned
        assert _restorable(plane, field, before, after, parities) == []
        if parities == "home_side":   # no pose is moved across beta = 0
            moved = kept & (after.parity != before.parity)
            assert (np.sign(after.poses[moved, 1]) != 1).all()
        again = resolve_final_collisions(plane, field, before, seed=0, parities=parities)
        assert again.pairs == after.pairs and (again.parity == after.parity).all()


@settings(max_examples=30, deadline=None)
@given(planes_and_fields(max_positioners=12, max_targets=20))
def test_an_assignment_already_clear_comes_back_unchanged(plane_field):
    plane, field = plane_field
    a = assign(plane, field, "target_based", seed=1)
    if _assigned_hits(plane, a).size:
        a = resolve_final_collisions(plane, field, a, seed=1)
    b = resolve_final_collisions(plane, field, a, seed=5)
    assert b.pairs == a.pairs and (b.parity == a.parity).all()
    assert (b.options["flipped"], b.options["dropped"]) == (0, 0)


def test_a_parity_flip_is_preferred_to_a_drop():
    plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    field = Targets([[7.2, -14.4], [6.5, 6.3]])
    collide = {}
    for parity in ((-1, -1), (1, -1), (-1, 1)):
        a = Assignment.from_pairs(plane, field, [(0, 0), (1, 1)], parity=list(parity))
        collide[parity] = final_pose_collisions(plane, a).size > 0
    assert collide == {(-1, -1): True, (1, -1): False, (-1, 1): True}
    a = Assignment.from_pairs(plane, field, [(0, 0), (1, 1)], parity=[-1, -1])
    b = resolve_final_collisions(plane, field, a, parities="any")
    assert b.n_assigned == 2 and (b.options["final_collisions"], b.options["flipped"],
                                  b.options["dropped"]) == ("resolved", 1, 0)
    assert b.options["repair"]["gap"] == 0.0
    assert b.parity.tolist() == [1, -1]
    # +1 puts beta above 0, across from the folded home: not allowed by default
    assert a.poses[0, 1] < 0 < b.poses[0, 1]
    c = resolve_final_collisions(plane, field, a)
    assert c.n_assigned == 1 and c.options["flipped"] == 0


def test_the_lower_priority_target_is_the_one_dropped():
    plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    for high in (0, 1):
        priority = [1, 1]
        priority[high] = 3
        field = Targets([[12.5, 10.0], [13.5, 10.0]], priority=priority)
        a = Assignment.from_pairs(plane, field, [(0, 0), (1, 1)])
        b = resolve_final_collisions(plane, field, a)
        assert b.pairs == [(high, high)]


def test_an_assignment_of_another_plane_or_an_unknown_option_is_refused():
    field = Targets([[0.0, 20.0]])
    a = Assignment.from_pairs(hex_focal_plane(2), field, [(0, 0)])
    with pytest.raises(ValueError, match="another focal plane"):
        resolve_final_collisions(hex_focal_plane(3), field, a)
    with pytest.raises(ValueError, match="parities must be one of"):
        resolve_final_collisions(hex_focal_plane(2), field, a, parities="left")


def test_every_registered_assigner_can_be_resolved():
    plane = hex_focal_plane(37)
    field = Targets(np.random.default_rng(3).uniform(-120, 120, (60, 2)))
    for method in ASSIGNERS:
        b = resolve_final_collisions(plane, field, assign(plane, field, method, seed=3))
        assert final_pose_collisions(plane, b).size == 0 and b.method == method
