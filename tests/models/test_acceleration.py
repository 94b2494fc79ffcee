"""Acceleration limits: the moving average keeps speeds and bounds speed changes, the slowed
stretches keep every path, rest-to-rest times match the distance a profile covers, and
planned, retimed plans hold the limits and stay clear by polygons (tests/models/test_lattice.py
holds the plans to its independent polygon check)."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.bench_sdss import collision_free_poses, field_of
from models import MOONS, PAPER, SDSS_V, PositionerSpec, hex_focal_plane
from models.acceleration import (
    ACCEL_SLACK,
    _dilated,
    _slowed,
    box_average,
    limit_acceleration,
    max_acceleration,
)
from models.geometry import (
    joint_accelerations_deg_s2,
    joint_speeds_deg_s,
    move_seconds,
    rest_to_rest_seconds,
)
from models.hybrid import simulate
from models.lattice import plan_lattice
from tests.models.test_lattice import _check_plan

paths = st.lists(st.floats(-3, 3), min_size=1, max_size=60).map(
    lambda steps: np.cumsum(np.array([0.0] + steps)))


@settings(max_examples=200, deadline=None)
@given(paths, st.integers(0, 12))
def test_the_average_keeps_speeds_and_bounds_their_changes(path, half):
    width = 2 * half + 1
    averaged = box_average(path, width)
    speed = np.abs(np.diff(path)).max(initial=0.0)
    assert np.abs(np.diff(averaged)).max(initial=0.0) <= speed + 1e-9
    if len(path) >= 3:
        # a speed change over one frame is a difference of two speeds over the window
        assert np.abs(np.diff(averaged, 2)).max() <= 2 * speed / width + 1e-9


@settings(max_examples=100, deadline=None)
@given(paths, st.integers(0, 12))
def test_the_average_holds_still_ends(path, half):
    still = np.concatenate([np.full(half, path[0]), path, np.full(half, path[-1])])
    averaged = box_average(still, 2 * half + 1)
    assert averaged[0] == pytest.approx(still[0]) and averaged[-1] == pytest.approx(still[-1])


def test_an_even_window_is_refused():
    with pytest.raises(ValueError, match="odd"):
        box_average(np.zeros(5), 4)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(-20, 20), st.floats(-20, 20)), min_size=2, max_size=12),
       st.lists(st.integers(1, 5), min_size=11, max_size=11))
def test_slowed_steps_keep_the_path_and_its_frames(poses, factors):
    trajectory = np.array(poses)[:, None, :]               # one robot
    factors = np.array(factors[:len(poses) - 1])
    slowed, origin = _dilated(trajectory, factors)
    assert len(slowed) == factors.sum() + 1
    kept = np.concatenate([[0], np.cumsum(factors)])
    assert np.allclose(slowed[kept], trajectory)           # every planned frame is a frame
    for f, g in enumerate(origin):                          # the others on the planned steps
        a, b, p = trajectory[g, 0], trajectory[g + 1, 0], slowed[f, 0]
        share = (f - kept[g]) / factors[g]
        assert np.allclose(p, a + share * (b - a))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.sampled_from([1, 2, 4, 8, 16, 20]), min_size=1, max_size=60),
       st.data(), st.integers(1, 12))
def test_slowing_doubles_the_steps_near_each_hit_and_no_others(factors, data, reach):
    """Near a hit played ``f`` times slower: within ``reach // f²`` steps (at least 1);
    those steps are doubled (at most the slowest), the others kept, unless the steps near
    the hits were all slowest already: then every step is doubled."""
    factors, slowest = np.array(factors), 20
    hit = data.draw(st.lists(st.integers(0, len(factors) - 1), min_size=1, max_size=4))
    slowed = _slowed(factors, np.array(hit), reach, slowest)
    doubled = np.minimum(2 * factors, slowest)
    near = np.array([any(abs(g - h) <= max(1, reach // int(factors[h]) ** 2) for h in hit)
                     for g in range(len(factors))])
    everywhere = (factors[near] >= slowest).all()
    assert np.array_equal(slowed, doubled if everywhere else np.where(near, doubled, factors))


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 720.0), st.floats(1.0, 400.0), st.floats(10.0, 5000.0))
def test_rest_to_rest_covers_exactly_the_move(delta, speed, accel):
    rpm = speed * 60.0 / 360.0
    spec = dataclasses.replace(SDSS_V, alpha_rpm=rpm, beta_rpm=rpm, alpha_accel_deg_s2=accel,
                               beta_accel_deg_s2=accel)
    seconds = float(rest_to_rest_seconds(spec, (0.0, 0.0), (delta, 0.0)))
    # the distance the fastest profile of that length covers: cruising or a triangle
    ramp = speed / accel
    covered = speed * (seconds - ramp) if seconds >= 2 * ramp else accel * seconds ** 2 / 4
    assert covered == pytest.approx(delta, rel=1e-9, abs=1e-9)
    assert seconds >= float(move_seconds(spec, (0.0, 0.0), (delta, 0.0))) - 1e-12


def test_without_limits_rest_to_rest_is_the_speed_bound():
    spec = dataclasses.replace(PAPER, alpha_accel_deg_s2=None, beta_accel_deg_s2=None)
    assert joint_accelerations_deg_s2(spec) is None
    assert rest_to_rest_seconds(spec, (0.0, 0.0), (90.0, 30.0)) == \
        move_seconds(spec, (0.0, 0.0), (90.0, 30.0))
    one = dataclasses.replace(spec, beta_accel_deg_s2=500.0)
    assert joint_accelerations_deg_s2(one).tolist() == [np.inf, 500.0]


@pytest.mark.parametrize("field", ["alpha_accel_deg_s2", "beta_accel_deg_s2"])
@pytest.mark.parametrize("value", [0.0, -3.0, float("nan")])
def test_a_bad_acceleration_is_named(field, value):
    with pytest.raises(ValueError, match=f"PositionerSpec.{field}"):
        PositionerSpec(**(dataclasses.asdict(PAPER) | {field: value, "envelope": None}))


@pytest.mark.parametrize("spec", [PAPER, MOONS, SDSS_V])
def test_the_presets_ramp_to_top_speed_in_the_same_time(spec):
    ramp = joint_speeds_deg_s(spec) / joint_accelerations_deg_s2(spec)
    assert np.allclose(ramp, ramp[0])


def _within_limits(spec, trajectory):
    accel = joint_accelerations_deg_s2(spec)
    assert (max_acceleration(trajectory, spec.dt_s) <= accel * (1 + ACCEL_SLACK)).all()
    step = np.abs(np.diff(trajectory, axis=0)).max(axis=(0, 1), initial=0.0)
    assert (step <= joint_speeds_deg_s(spec) * spec.dt_s + 1e-9).all()


@settings(max_examples=4, deadline=None)    # up to 10 s an example (19 robots)
@given(st.sampled_from([SDSS_V, PAPER]), st.integers(2, 19), st.integers(0, 10**6),
       st.sampled_from([None, 300.0]))
def test_retimed_plans_hold_the_limits_and_stay_clear(spec, n, seed, accel):
    if accel is not None:     # a slow drive: averaging alone cuts corners into neighbours
        spec = dataclasses.replace(spec, alpha_accel_deg_s2=accel, beta_accel_deg_s2=accel)
    plane = hex_focal_plane(n, spec)
    targets = collision_free_poses(plane, np.random.default_rng(seed))
    plan = plan_lattice(plane, targets, seed=seed)
    _within_limits(spec, plan.trajectory)
    _check_plan(plane, targets, plan)


def test_a_slow_drive_slows_the_plan_where_averaging_meets_a_neighbour():
    """SDSS-V at 200°/s², 7 robots, seed 3: an averaged path meets a neighbour; stretches
    of the plan are played slower, and the plan still holds the limits and stays clear."""
    spec = dataclasses.replace(SDSS_V, alpha_accel_deg_s2=200.0, beta_accel_deg_s2=200.0)
    plane = hex_focal_plane(7, spec)
    targets = collision_free_poses(plane, np.random.default_rng(3))
    plain = plan_lattice(plane, targets, seed=3, acceleration=False)
    limited = limit_acceleration(plane, plain.trajectory, np.flatnonzero(plain.reached))
    assert limited.slowed and limited.slowed_s > 0
    _within_limits(spec, limited.trajectory)
    plan = plan_lattice(plane, targets, seed=3)
    assert plan.slowed_s == limited.slowed_s
    assert np.array_equal(plan.trajectory, limited.trajectory)
    _check_plan(plane, targets, plan)


def test_a_spec_without_limits_keeps_the_plan():
    spec = dataclasses.replace(SDSS_V, alpha_accel_deg_s2=None, beta_accel_deg_s2=None)
    plane = hex_focal_plane(7, spec)
    targets = collision_free_poses(plane, np.random.default_rng(0))
    plan = plan_lattice(plane, targets, seed=0)
    limited = limit_acceleration(plane, plan.trajectory, np.arange(7))
    assert np.array_equal(limited.trajectory, plan.trajectory) and limited.slowed_s == 0


def test_placed_robots_hold_the_limits_too():
    """PAPER, 7 robots, seed 0: the lattice leaves robots 2 and 4 home, the placement's
    stages bring them to their targets; the whole recorded plan holds the limits."""
    plane = hex_focal_plane(7, PAPER)
    poses = collision_free_poses(plane, np.random.default_rng(0))
    _, assignment = field_of(plane, poses)
    result = simulate(plane, assignment, direction="lattice", seed=0, record=True)
    assert result.placed.any() and result.converged.all()
    _within_limits(PAPER, result.trajectory)
