"""Hybrid coordination (models.hybrid): convergence, priorities, no collisions, the counters."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assignment import Assignment, assign, resolve_final_collisions
from assignment.scenarios import fully_assigned
from models import FocalPlane, Targets, hex_focal_plane, joint_speeds_deg_s, random_targets
from models.geometry import clearance, forward_kinematics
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
    (dict(dt=0.0), "dt must be a positive finite number"),
    (dict(t_max=-1.0), "t_max must be a positive finite number"),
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


def _replay_is_a_valid_plan(plane, a, result, dt):
    """A recorded forward trajectory: starts exactly home, obeys the joint speeds, never
    brings neighbours closer than the collision distance, and ends with the converged
    positioners on their targets and the others home."""
    trajectory = result.trajectory
    home = np.asarray(plane.home_poses)
    assert np.array_equal(trajectory[0], home)
    steps = np.abs(np.diff(trajectory, axis=0)).max(axis=(0, 1)) if len(trajectory) > 1 \
        else np.zeros(2)
    assert (steps <= joint_speeds_deg_s(plane.spec) * dt + 1e-6).all()
    pairs = plane.neighbours
    if pairs.size:
        i, j = pairs[:, 0], pairs[:, 1]
        frames = trajectory.shape[0]
        gap = clearance(plane.spec, np.tile(plane.centers[i], (frames, 1, 1)),
                        trajectory[:, i], np.tile(plane.centers[j], (frames, 1, 1)),
                        trajectory[:, j])
        assert gap.min() >= 2 * plane.spec.safety_mm
    final = trajectory[-1]
    assert np.allclose(final[result.converged], a.poses[result.converged])
    assert np.allclose(final[~result.converged], home[~result.converged], atol=1e-3)


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 7), st.integers(0, 10 ** 6), st.sampled_from(["oas", "random"]))
def test_a_reverse_plan_replays_without_collision_and_converges_whom_it_keeps(n, seed,
                                                                           method):
    plane = hex_focal_plane(n)
    field = random_targets(plane, n, seed=seed)
    a = resolve_final_collisions(plane, field, assign(plane, field, method, seed=seed))
    result = simulate(plane, a, t_max=6.0, seed=seed, direction="reverse", record=True)
    assert result.collisions == 0 and 0.0 <= result.convergence_rate <= 1.0
    assert (result.converged | result.dropped == a.assigned).all()
    assert not (result.converged & result.dropped).any()
    _replay_is_a_valid_plan(plane, a, result, plane.spec.dt_s)
    # the forward arrival times are frames at which the replay enters each target: the first
    # entry in the plan, the last one for a positioner that made way for a neighbour after
    _, ferrule = forward_kinematics(plane.spec, plane.centers, result.trajectory[..., 0],
                                    result.trajectory[..., 1])
    _, goal = forward_kinematics(plane.spec, plane.centers, a.poses[:, 0], a.poses[:, 1])
    for p in np.flatnonzero(result.converged).tolist():
        there = np.hypot(*(ferrule[:, p] - goal[p]).T) <= 0.1
        arrival = int(round(result.time_to_converge[p] / plane.spec.dt_s))
        assert there[arrival] and not there[arrival - 1] and there[-1]


def test_reverse_planning_converges_a_crossing_pair_that_forward_cannot_order():
    a = Assignment.from_pairs(PAIR, Targets([[10.0, -4.0], [10.0, 8.0]]), [(0, 0), (1, 1)])
    result = simulate(PAIR, a, t_max=10.0, seed=0, direction="reverse", record=True)
    assert result.converged.all() and result.collisions == 0 and result.rounds == 1
    _replay_is_a_valid_plan(PAIR, a, result, PAIR.spec.dt_s)


def test_free_positioners_that_yield_move_aside_and_are_never_converged():
    plane = hex_focal_plane(7)
    field = random_targets(plane, 7, seed=4)
    a = assign(plane, field, "oas", seed=4)
    moving = simulate(plane, a, t_max=4.0, seed=4, record=True)
    fixed = simulate(plane, a, t_max=4.0, seed=4, free_positioners="fixed", record=True)
    free = ~a.assigned
    home = np.asarray(plane.home_poses)
    assert (fixed.trajectory[:, free] == home[free]).all()
    assert not moving.converged[free].any() and moving.collisions == 0


@pytest.mark.parametrize("kwargs, message", [
    (dict(direction="sideways"), "direction must be one of"),
    (dict(approach="spiral"), "approach must be one of"),
    (dict(free_positioners="float"), "free_positioners must be one of"),
])
def test_unknown_options_are_value_errors(kwargs, message):
    a = Assignment.from_pairs(PAIR, Targets([[0.0, 20.0]]), [(0, 0)])
    with pytest.raises(ValueError, match=message):
        simulate(PAIR, a, **kwargs)


@pytest.mark.parametrize("n, seed", [(19, 17), (37, 1)])
def test_given_up_positioners_are_placed_after_the_plan_and_the_rest_reported(n, seed):
    """Fields where the reverse field gets positioners stuck: held at their targets and
    placed before the plan, or given up and placed after it (by a joint search, a coupled
    search of two or a route supervisor among still neighbours), the plan still valid; what
    stays home is named with its blocking neighbours."""
    plane = hex_focal_plane(n)
    field = random_targets(plane, n, seed=seed)
    a = assign(plane, field, "optimal")
    result = simulate(plane, a, t_max=6.0, seed=seed, direction="reverse", record=True)
    assert (result.placed.any() or result.held.any()) and result.collisions == 0
    assert not (result.held & ~result.converged).any()
    assert (result.converged == (a.assigned & ~result.dropped)).all()
    assert set(result.blocked) == set(np.flatnonzero(result.dropped).tolist())
    for p, blockers in result.blocked.items():
        assert blockers and set(blockers) <= set(plane.neighbours_of(p).tolist())
    _replay_is_a_valid_plan(plane, a, result, plane.spec.dt_s)


@settings(max_examples=5, deadline=None)
@given(st.integers(7, 12), st.integers(0, 10 ** 6))
def test_reverse_planning_of_colliding_final_poses_plans_what_it_can(n, seed):
    """The paper's protocol keeps colliding final poses: the reverse planner no longer
    refuses them; what it cannot place is reported with its blocking neighbours."""
    plane = hex_focal_plane(n)
    field = random_targets(plane, n, seed=seed)
    a = assign(plane, field, "oas", seed=seed)
    result = simulate(plane, a, t_max=6.0, seed=seed, direction="reverse", record=True)
    assert result.collisions == 0
    assert (result.converged | result.dropped == a.assigned).all()
    assert set(result.blocked) == set(np.flatnonzero(result.dropped).tolist())
    _replay_is_a_valid_plan(plane, a, result, plane.spec.dt_s)


def _rounds_seen(plane, a, record=True):
    seen = []
    result = simulate(plane, a, seed=0, direction="reverse", record=record,
                      on_round=lambda k, home, poses: seen.append((k, home.copy(), poses)))
    return result, seen


def test_each_reverse_round_is_observed_with_who_it_brought_home():
    """7 positioners, seed 13: the reverse planner needs two rounds. Each is observed once,
    in order; the last brings home every kept positioner not held; a round's poses take
    whom it brought from home to their targets."""
    plane = hex_focal_plane(7)
    _, a = fully_assigned(plane, seed=13)
    result, seen = _rounds_seen(plane, a)
    assert result.rounds == 2 and [k for k, _, _ in seen] == [1, 2]
    assert np.array_equal(seen[-1][1], result.converged & ~result.held & ~result.placed)
    assert not seen[0][1].all()
    home = np.asarray(plane.home_poses, float)
    for _, brought, poses in seen:
        assert poses.ndim == 3 and poses.shape[1:] == (7, 2)
        assert np.allclose(poses[0, brought], home[brought], atol=0.01)   # (1 µm of the ferrule)
        assert np.array_equal(poses[-1, brought], np.asarray(a.poses, float)[brought])
    _, unrecorded = _rounds_seen(plane, a, record=False)
    assert [p for _, _, p in unrecorded] == [None, None]
    assert all(np.array_equal(x[1], y[1]) for x, y in zip(seen, unrecorded))


def test_an_error_of_the_round_observer_stops_the_planner():
    plane = hex_focal_plane(7)
    _, a = fully_assigned(plane, seed=13)
    calls = []

    def stop(k, home, poses):
        calls.append(k)
        raise LookupError("enough")

    with pytest.raises(LookupError, match="enough"):
        simulate(plane, a, direction="reverse", on_round=stop)
    assert calls == [1]
    with pytest.raises(ValueError, match="on_round observes the rounds of direction='reverse'"):
        simulate(plane, a, on_round=stop)
