"""Assignment metrics, checked by hand on a two-positioner plane (assignment.metrics)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings

from assignment import Assignment, assign, assignment_metrics, final_pose_collisions
from models.focal_plane import FocalPlane
from models.geometry import collides
from models.targets import Targets
from tests.assignment.strategies import planes_and_fields


def test_metrics_of_a_hand_made_assignment():
    plane = FocalPlane([[0.0, 0.0], [25.0, 0.0], [100.0, 0.0]])
    field = Targets([[0.0, 20.0], [25.0, -20.0], [500.0, 0.0]], priority=[3, 1, 4])
    a = Assignment.from_pairs(plane, field, [(0, 0), (1, 1)], parity=[-1, -1])
    m = assignment_metrics(plane, field, a)
    assert (m.n_assigned, m.n_unreachable) == (2, 1)
    assert m.completeness == pytest.approx(2 / 3)
    assert m.weighted_completeness == pytest.approx(4 / 8)
    assert m.positioners_used == pytest.approx(2 / 3)
    travel_0 = math.dist((-9.0, 0.0), (0.0, 20.0))
    travel_1 = math.dist((16.0, 0.0), (25.0, -20.0))
    assert m.total_travel_mm == pytest.approx(travel_0 + travel_1)
    assert m.mean_travel_mm == pytest.approx((travel_0 + travel_1) / 2)
    joint = np.abs(a.poses[:2] - plane.home_poses[:2]).sum()
    assert m.total_travel_deg == pytest.approx(joint)
    assert m.spread_mm == pytest.approx(25.0)
    assert m.final_collisions == 0 and m.final_collisions_assigned == 0


def test_final_collisions_are_counted_per_neighbour_pair():
    plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    field = Targets([[12.0, 0.5], [13.0, -0.5]])          # ferrules 1.1 mm apart
    a = Assignment.from_pairs(plane, field, [(0, 0), (1, 1)])
    assert final_pose_collisions(plane, a).tolist() == [[0, 1]]
    m = assignment_metrics(plane, field, a)
    assert m.final_collisions == 1 and m.final_collisions_assigned == 1
    alone = Assignment.from_pairs(plane, field, [(0, 0)])   # 1 stays home at (25, 0)
    m = assignment_metrics(plane, field, alone)
    assert m.final_collisions == int(final_pose_collisions(plane, alone).shape[0])
    assert m.final_collisions_assigned == 0


@settings(max_examples=40, deadline=None)
@given(case=planes_and_fields())
def test_final_collisions_agree_with_pairwise_collides(case):
    plane, field = case
    a = assign(plane, field, "oas", seed=0)
    expected = [(i, j) for i, j in plane.neighbours.tolist()
                if collides(plane.spec, plane.centers[i], a.poses[i], plane.centers[j],
                            a.poses[j])]
    assert [tuple(p) for p in final_pose_collisions(plane, a).tolist()] == expected
    m = assignment_metrics(plane, field, a)
    assert 0.0 <= m.completeness <= 1.0 and 0.0 <= m.weighted_completeness <= 1.0
    assert m.n_assigned + m.n_unreachable <= len(field)


def test_the_proven_gap_is_reported_for_exact_solves_only():
    from assignment import assign, resolve_final_collisions
    from models.focal_plane import hex_focal_plane
    from models.targets import random_targets

    plane = hex_focal_plane(19)
    field = random_targets(plane, 38, seed=4)
    exact = assign(plane, field, "optimal")
    assert assignment_metrics(plane, field, exact).optimality_gap == 0.0
    greedy = assign(plane, field, "oas", seed=0)
    assert assignment_metrics(plane, field, greedy).optimality_gap is None
    repaired = resolve_final_collisions(plane, field, greedy)
    assert assignment_metrics(plane, field, repaired).optimality_gap == 0.0
