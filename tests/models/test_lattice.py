"""The lattice planner: plans from home to the targets that hold joint speeds and limits, are
clear by shapely arm polygons between frames (not the clearance kernel the planner uses), and
report what they leave home."""

import numpy as np
import pytest
import shapely
from hypothesis import example, given, settings
from hypothesis import strategies as st

from assignment import Assignment
from benchmarks.bench_sdss import collision_free_poses, field_of
from models import PAPER, SDSS_V, FocalPlane, hex_focal_plane
from models.geometry import arm_polygons, collides, joint_speeds_deg_s
from models.hybrid import simulate
from models.lattice import plan_lattice
from models.plans import replay_plan

SAMPLES_PER_FRAME = 3      # polygons at each frame and two points between frames


def _polygon_hits(plane, trajectory) -> int:
    """Samples at which the colliding arms of two neighbours, grown by the safety margin,
    intersect: every frame and points between frames, joints interpolated linearly."""
    spec, pairs = plane.spec, plane.neighbours
    colliding = [0, 1] if spec.alpha_arm_collides else [1]
    hits = 0
    for a, b in zip(trajectory[:-1], trajectory[1:]):
        for s in np.arange(SAMPLES_PER_FRAME) / SAMPLES_PER_FRAME:
            now = a + s * (b - a)
            arms = arm_polygons(spec, plane.centers, now[:, 0], now[:, 1], spec.safety_mm)
            shapes = shapely.union_all(arms[:, colliding], axis=1)
            hits += int(shapely.intersects(shapes[pairs[:, 0]], shapes[pairs[:, 1]]).sum())
    return hits


def _check_plan(plane, targets, plan):
    trajectory = plan.trajectory
    assert np.allclose(trajectory[0], plane.home_poses)
    reached = plan.reached
    assert np.allclose(trajectory[-1][reached], targets[reached])
    assert np.allclose(trajectory[-1][~reached], plane.home_poses[~reached])
    step = np.abs(np.diff(trajectory, axis=0)).max(axis=(0, 1), initial=0.0)
    assert (step <= joint_speeds_deg_s(plane.spec) * plane.spec.dt_s + 1e-9).all()
    limits = plane.joint_limits
    assert (trajectory >= limits[None, :, :, 0] - 1e-9).all()
    assert (trajectory <= limits[None, :, :, 1] + 1e-9).all()
    assert plan.duration_s >= plan.lower_bound_s - plane.spec.dt_s
    assert _polygon_hits(plane, trajectory) == 0


@settings(max_examples=5, deadline=None)
@given(st.sampled_from([SDSS_V, PAPER]), st.integers(2, 12), st.integers(0, 10**6))
@example(spec=PAPER, n=8, seed=2539)   # a step certified while it passed 0.17 µm too close
def test_plans_hold_speeds_and_limits_and_are_clear_by_polygons(spec, n, seed):
    plane = hex_focal_plane(n, spec)
    targets = collision_free_poses(plane, np.random.default_rng(seed))
    plan = plan_lattice(plane, targets, seed=seed)
    _check_plan(plane, targets, plan)
    assert set(plan.blocked) == set(np.flatnonzero(~plan.reached).tolist())
    replay = replay_plan(plane, plan.plan(), targets)
    assert replay.collisions == [] and replay.at_target


def test_every_robot_of_a_kaiju_field_gets_home():
    """SDSS-V, 127 robots, a field of the kaiju comparison: every robot planned."""
    plane = hex_focal_plane(127, SDSS_V)
    targets = collision_free_poses(plane, np.random.default_rng(3))
    plan = plan_lattice(plane, targets, seed=3)
    assert plan.reached.all() and plan.blocked == {}
    assert plan.duration_s < 1.5 * plan.lower_bound_s


def test_colliding_final_poses_leave_the_lower_ranked_home_named():
    plane = hex_focal_plane(2, SDSS_V)
    # robot 0 half open towards 1 (clear of 1 at home), robot 1 stretched out over 0
    direction = np.degrees(np.arctan2(*(plane.centers[1] - plane.centers[0])[::-1]))
    targets = np.array([[direction % 360, 30.0], [(direction + 180) % 360, 0.0]])
    c = plane.centers
    assert collides(SDSS_V, c[0], targets[0], c[1], targets[1])
    assert not collides(SDSS_V, c[0], targets[0], c[1], plane.home_poses[1])
    plan = plan_lattice(plane, targets, priorities=[1.0, 0.0])
    assert plan.reached.tolist() == [True, False]
    assert plan.blocked == {1: [0]}
    _check_plan(plane, targets, plan)


def test_inactive_robots_stay_home_and_are_not_reported():
    plane = hex_focal_plane(7, SDSS_V)
    targets = collision_free_poses(plane, np.random.default_rng(0))
    active = np.arange(7) % 2 == 0
    plan = plan_lattice(plane, targets, active=active)
    assert np.allclose(plan.trajectory[:, ~active], plane.home_poses[~active])
    assert not plan.reached[~active].any()
    # an active robot is planned, or its target meets a neighbour left home
    assert set(plan.blocked) == set(np.flatnonzero(active & ~plan.reached).tolist())
    for i, others in plan.blocked.items():
        assert any(collides(SDSS_V, plane.centers[i], targets[i], plane.centers[j],
                            plane.home_poses[j]) for j in others)
    assert plan.reached.any()


@pytest.mark.parametrize("kwargs, message", [
    (dict(targets_deg=np.zeros((3, 2))), r"shape \(7, 2\)"),
    (dict(targets_deg=np.full((7, 2), 500.0)), "positioner 0: target pose"),
    (dict(step_s=0.0), "step_s"),
    (dict(active=[True]), "one flag per positioner"),
    (dict(priorities=[1.0, np.nan, 0, 0, 0, 0, 0]), "priorities"),
])
def test_bad_input_is_named(kwargs, message):
    plane = hex_focal_plane(7, SDSS_V)
    arguments = dict(targets_deg=plane.home_poses) | kwargs
    with pytest.raises(ValueError, match=message):
        plan_lattice(plane, **arguments)


def test_simulate_plays_the_lattice_plan():
    plane = hex_focal_plane(37, SDSS_V)
    poses = collision_free_poses(plane, np.random.default_rng(1))
    _, assignment = field_of(plane, poses)
    result = simulate(plane, assignment, direction="lattice", seed=1, record=True)
    assert result.converged.all() and result.convergence_rate == 1.0
    assert np.nanmax(result.time_to_converge) == pytest.approx(result.time_s)
    assert (result.fibre_error_mm < 1e-9).all()
    assert result.trajectory.shape == (result.steps + 1, 37, 2)
    with pytest.raises(ValueError, match="approach"):
        simulate(plane, assignment, direction="lattice", approach="fold")


def test_free_positioners_stay_home_under_simulate():
    plane = hex_focal_plane(7, SDSS_V)
    poses = collision_free_poses(plane, np.random.default_rng(2))
    targets, full = field_of(plane, poses)
    half = Assignment.from_pairs(plane, targets, [(p, p) for p in range(0, 7, 2)],
                                 parity=full.parity[::2])
    result = simulate(plane, half, direction="lattice", record=True)
    free = half.target_of < 0
    assert np.allclose(result.trajectory[:, free], plane.home_poses[free])
    assert not result.converged[free].any() and result.converged.any()
    assert set(result.blocked) == set(np.flatnonzero(~free & ~result.converged).tolist())


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=2, max_size=40),
       st.floats(0.01, 5.0))
def test_simplified_knots_keep_every_frame_within_the_tolerance(steps, tolerance):
    from models.smoothing import simplified_knots

    path = np.cumsum(np.array(steps), axis=0)
    keep = simplified_knots(path, tolerance)
    assert keep[0] == 0 and keep[-1] == len(path) - 1
    frames = np.arange(len(path))
    line = np.column_stack([np.interp(frames, keep, path[keep, k]) for k in (0, 1)])
    assert np.abs(line - path).max() <= tolerance + 1e-9


@settings(max_examples=8, deadline=None)
@given(st.integers(7, 37), st.integers(0, 10**6))
def test_simplified_plans_keep_their_times_and_stay_clear_by_polygons(n, seed):
    plane = hex_focal_plane(n, SDSS_V)
    targets = collision_free_poses(plane, np.random.default_rng(seed))
    # the speed-limited plans: retimed for the acceleration limits, both get curved
    plain = plan_lattice(plane, targets, seed=seed, acceleration=False)
    simple = plan_lattice(plane, targets, seed=seed, simplify=True, acceleration=False)
    assert simple.trajectory.shape == plain.trajectory.shape
    assert simple.duration_s == plain.duration_s
    assert sum(map(len, simple.plan().knots.values())) <= sum(
        map(len, plain.plan().knots.values()))
    _check_plan(plane, targets, simple)


def test_a_simplified_plan_never_dips_below_the_collision_distance():
    """SDSS-V, 127 robots, seed 4: a simplified path once passed 0.04 µm below the collision
    distance (inside the bound's default 1 µm tolerance), which the replay's samples
    caught; moves are now certified with no tolerance."""
    plane = hex_focal_plane(127, SDSS_V)
    targets = collision_free_poses(plane, np.random.default_rng(4))
    plan = plan_lattice(plane, targets, seed=4, simplify=True)
    replay = replay_plan(plane, plan.plan(), targets)
    assert replay.collisions == [] and replay.min_clearance_mm >= 2 * SDSS_V.safety_mm


def test_final_poses_just_clear_of_each_other_still_get_home():
    """SDSS-V, 547 robots, seed 0: robots 433 and 508 end 0.43 µm above the collision
    distance; certified with a margin above it, neither could ever move. Retimed for the
    acceleration limits, no averaging of their approach stays clear, however slow: they keep
    their planned paths where the plan is slowest, within the limits. (Planned here with
    the robots within two pitches of either, at their targets of the 547-robot field.)"""
    from models.acceleration import ACCEL_SLACK, max_acceleration
    from models.geometry import clearance, joint_accelerations_deg_s2

    field = hex_focal_plane(547, SDSS_V)
    every_target = collision_free_poses(field, np.random.default_rng(0))
    c = field.centers
    near = np.minimum(np.hypot(*(c - c[433]).T), np.hypot(*(c - c[508]).T))
    kept = np.flatnonzero(near < 2.1 * SDSS_V.pitch_mm)
    plane, targets = FocalPlane(c[kept], SDSS_V), every_target[kept]
    pair = np.searchsorted(kept, [433, 508])
    gap = clearance(SDSS_V, c[433], every_target[433], c[508], every_target[508])
    assert 0 < gap - 2 * SDSS_V.safety_mm < 1e-3     # the premise: under 1 µm clear
    plan = plan_lattice(plane, targets, seed=0)
    assert plan.reached[pair].all()
    limit = joint_accelerations_deg_s2(SDSS_V) * (1 + ACCEL_SLACK)
    assert (max_acceleration(plan.trajectory, SDSS_V.dt_s) <= limit).all()
    assert 0 < plan.slowed_s < plan.duration_s
    replay = replay_plan(plane, plan.plan(), targets)
    assert replay.collisions == [] and replay.at_target
