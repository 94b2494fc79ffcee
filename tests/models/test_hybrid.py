"""Hybrid coordination (models.hybrid): convergence, priorities, no collisions, the counters."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assignment import Assignment, assign
from models import FocalPlane, Targets, hex_focal_plane, joint_speeds_deg_s, random_targets
from models.hybrid import simulate

PAIR = FocalPlane([[0.0, 0.0], [25.0, 0.0]])


@settings(max_examples=25)
@given(st.floats(9.5, 24.5), st.floats(-math.pi, math.pi))
def test_lone_positioner_converges_within_twice_a_straight_max_speed_move(r, angle):
    plane = FocalPlane([[0.0, 0.0]])
    field = Targets([[r * math.cos(angle), r * math.sin(angle)]])
    a = Assignment.from_pairs(plane, field, [(0, 0)])
    straight = float(np.max(np.abs(a.poses[0] - plane.home_poses[0])
                            / joint_speeds_deg_s(plane.spec)))
    result = simulate(plane, a, t_max=5.0)
    assert result.converged[0] and result.collisions == 0
    assert result.time_to_converge[0] <= max(2 * straight, 0.05)


def test_crossing_pair_does_not_collide_and_the_higher_priority_goes_first():
    a = Assignment.from_pairs(PAIR, Targets([[10.0, -4.0], [10.0, 8.0]]), [(0, 0), (1, 1)])
    for first in (0, 1):
        priorities = np.array([1.0, 1.0])
        priorities[first] = 2.0
        result = simulate(PAIR, a, t_max=10.0, priorities=priorities, seed=0)
        assert result.collisions == 0 and result.converged.any()
        assert result.converged[first]
        other = 1 - first
        if result.converged[other]:
            assert result.time_to_converge[first] <= result.time_to_converge[other]


def test_the_collision_counter_counts_when_every_protection_is_off():
    """Repulsion, priority layer and brake off: the crossing arms meet, and it is counted."""
    a = Assignment.from_pairs(PAIR, Targets([[10.0, -4.0], [10.0, 8.0]]), [(0, 0), (1, 1)])
    result = simulate(PAIR, a, t_max=5.0, priority_layer=False, safety_brake=False,
                      repulsion_gain=0.0)
    assert result.collisions > 0 and result.collision_pairs[0][1:] == (0, 1)
    safe = simulate(PAIR, a, t_max=5.0)
    assert safe.collisions == 0


@settings(max_examples=12)
@given(st.integers(2, 4), st.integers(0, 10 ** 6), st.sampled_from(["oas", "random"]))
def test_random_small_planes_never_collide_and_the_rate_is_a_fraction(n, seed, method):
    plane = hex_focal_plane(n)
    field = random_targets(plane, n, seed=seed)
    a = assign(plane, field, method, seed=seed)
    result = simulate(plane, a, t_max=3.0, seed=seed)
    assert result.collisions == 0
    assert 0.0 <= result.convergence_rate <= 1.0
    assert not result.converged[a.target_of < 0].any()
    assert result.deadlocks >= 0


@pytest.mark.parametrize("kwargs, message", [
    (dict(dt=0.0), "dt must be positive"),
    (dict(t_max=-1.0), "t_max must be positive"),
    (dict(priorities=[1.0]), "priorities must be 2 finite numbers"),
])
def test_bad_arguments_are_value_errors(kwargs, message):
    a = Assignment.from_pairs(PAIR, Targets([[0.0, 20.0]]), [(0, 0)])
    with pytest.raises(ValueError, match=message):
        simulate(PAIR, a, **kwargs)


def test_an_assignment_of_another_plane_is_refused():
    a = Assignment.from_pairs(PAIR, Targets([[0.0, 20.0]]), [(0, 0)])
    with pytest.raises(ValueError, match="another focal plane"):
        simulate(hex_focal_plane(3), a)


def test_coincident_arms_stop_the_run_naming_the_positioners():
    plane = FocalPlane([[0.0, 0.0], [0.0, 0.0]])          # two positioners on one centre
    a = Assignment.from_pairs(plane, Targets([[0.0, 20.0], [0.0, -20.0]]), [(0, 0), (1, 1)])
    with pytest.raises(ValueError, match=r"positioners \[0, 1\]"):
        simulate(plane, a, t_max=1.0, safety_brake=False)
