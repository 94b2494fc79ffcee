"""Kinematics, reach and collisions of one positioner (models.geometry)."""

import dataclasses
import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from models.geometry import (
    PAPER,
    PRESETS,
    SDSS_V,
    PositionerSpec,
    arm_polygons,
    clearance,
    collides,
    forward_kinematics,
    home_pose,
    inverse_kinematics,
    joint_speeds_deg_s,
    reachable,
    segment_distance,
)
from models.segments import closest_points
from tests.models.slopes import matches_a_slope

coordinate = st.floats(-100, 100, allow_nan=False)
alpha = st.floats(-179.0, 179.0)
beta_plus = st.floats(1.0, 149.0)
beta_minus = st.floats(-179.0, -1.0)


def test_paper_preset_matches_table_1_of_the_paper():
    assert (PAPER.l1_mm, PAPER.l2_mm, PAPER.w1_mm, PAPER.w2_mm) == (8.0, 17.0, 8.0, 4.0)
    assert (PAPER.ferrule_mm, PAPER.alpha_rpm, PAPER.beta_rpm, PAPER.dt_s) == (1.0, 30, 20, 0.01)
    assert PAPER.alpha_limits_deg == (-180, 180) and PAPER.beta_limits_deg == (-180, 150)
    assert (PAPER.safety_mm, PAPER.pitch_mm) == (0.5, 25.0)
    assert (PAPER.r_min_mm, PAPER.r_max_mm) == (9.0, 25.0)
    assert joint_speeds_deg_s(PAPER).tolist() == [180.0, 120.0]


def test_sdss_v_preset_lengths_pitch_and_buffer():
    assert (SDSS_V.l1_mm, SDSS_V.l2_mm, SDSS_V.pitch_mm, SDSS_V.safety_mm) == (7.4, 15.0, 22.4, 2)
    assert SDSS_V.colliding_arms == (1,)


@pytest.mark.parametrize("field, value", [("l1_mm", 0.0), ("w2_mm", -1.0),
                                          ("beta_limits_deg", (10.0, -10.0))])
def test_bad_spec_is_rejected_naming_the_field(field, value):
    kwargs = dict(l1_mm=8, l2_mm=17, w1_mm=8, w2_mm=4)
    kwargs[field] = value
    with pytest.raises(ValueError, match=field):
        PositionerSpec(**kwargs)


def test_home_pose_is_folded_inside_the_limits():
    assert home_pose(PAPER).tolist() == [0.0, -180.0]        # +180 is beyond the +150 limit
    assert home_pose(SDSS_V).tolist() == [0.0, 180.0]
    _, ferrule = forward_kinematics(PAPER, [0, 0], 0, -180)
    assert np.allclose(ferrule, [-9.0, 0.0])


@given(coordinate, coordinate, alpha, st.one_of(beta_plus, beta_minus))
def test_inverse_kinematics_inverts_forward_kinematics(x, y, a, b):
    center = np.array([x, y])
    _, ferrule = forward_kinematics(PAPER, center, a, b)
    got_a, got_b = inverse_kinematics(PAPER, center, ferrule, 1 if b > 0 else -1)
    assert got_a == pytest.approx(a, abs=1e-6) and got_b == pytest.approx(b, abs=1e-6)


@given(coordinate, coordinate, st.floats(0, 40), st.floats(-math.pi, math.pi),
       st.sampled_from([1, -1]))
def test_every_pose_found_puts_the_ferrule_on_the_point(x, y, r, angle, parity):
    center = np.array([x, y])
    point = center + r * np.array([math.cos(angle), math.sin(angle)])
    a, b = inverse_kinematics(PAPER, center, point, parity)
    reach = PAPER.r_min_mm <= r <= PAPER.r_max_mm
    # parity +1 is limited by beta <= 150°: the smallest radius it reaches
    r_plus = math.sqrt(8 ** 2 + 17 ** 2 + 2 * 8 * 17 * math.cos(math.radians(150)))
    expected = reach and (parity == -1 or r >= r_plus)
    if abs(r - PAPER.r_min_mm) < 1e-9 or abs(r - PAPER.r_max_mm) < 1e-9 or abs(r - r_plus) < 1e-6:
        return  # on a boundary either answer is within rounding
    assert (not np.isnan(a)) == expected
    if expected:
        assert -180 <= a <= 180 and -180 <= b <= 150 and np.sign(b) in (parity, 0)
        _, ferrule = forward_kinematics(PAPER, center, a, b)
        assert np.allclose(ferrule, point, atol=1e-9)


def test_dead_zone_and_outside_reach_are_unreachable_for_both_parities():
    points = np.array([[0.0, 0.0], [8.9, 0.0], [0.0, 25.1], [30.0, 30.0]])
    assert reachable(PAPER, [0.0, 0.0], points).tolist() == [0, 0, 0, 0]
    assert reachable(PAPER, [0.0, 0.0], [[10.0, 0.0], [0.0, 20.0]]).tolist() == [2, 3]


def test_bad_parity_is_an_error():
    with pytest.raises(ValueError, match="parity"):
        inverse_kinematics(PAPER, [0, 0], [0, 20], 0)


segment = st.lists(st.floats(-20, 20).map(lambda v: round(v, 3)), min_size=8, max_size=8)


def _shape(a, b):
    """A shapely segment, or a point where the segment has collapsed (shapely: distance inf)."""
    return shapely.Point(a) if np.array_equal(a, b) else shapely.LineString([a, b])


@given(segment)
def test_segment_distance_matches_shapely(values):
    p0, p1, q0, q1 = np.array(values).reshape(4, 2)
    expected = shapely.distance(_shape(p0, p1), _shape(q0, q1))
    assert segment_distance(p0, p1, q0, q1) == pytest.approx(expected, abs=1e-9)


@settings(max_examples=200)
@given(st.integers(1, 6), st.integers(1, 6), st.integers(0, 2**32 - 1), st.sampled_from(
    ["general", "parallel", "touching", "points"]))
def test_segment_distance_is_the_distance_of_the_closest_points_bit_for_bit(u, v, seed, kind):
    """The in-place kernel of segment_distance gives the very bits of the closest points'
    distance, broadcast over (u, 1) by (1, v) pairs as the collision masks use it."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(3, u, 1, 2, 2)) * 10
    b = rng.normal(size=(3, 1, v, 2, 2)) * 10
    if kind == "parallel":
        b = np.broadcast_to(a[:, :1], (3, 1, 1, 2, 2)) + rng.normal(size=(3, 1, v, 1, 2))
    elif kind == "touching":
        b = b.copy()
        b[..., 0, :] = a[:, :1, :, 1, :]
    elif kind == "points":
        b = b.copy()
        b[..., 1, :] = b[..., 0, :]
    point_p, point_q = closest_points(a[..., 0, :], a[..., 1, :], b[..., 0, :], b[..., 1, :])
    expected = np.hypot(*np.moveaxis(point_p - point_q, -1, 0))
    got = segment_distance(a[..., 0, :], a[..., 1, :], b[..., 0, :], b[..., 1, :])
    assert got.shape == expected.shape == (3, u, v)
    assert np.array_equal(got, expected)


def test_segment_distance_of_parallel_and_degenerate_segments():
    assert segment_distance([0, 0], [4, 0], [1, 2], [3, 2]) == pytest.approx(2.0)
    assert segment_distance([0, 0], [0, 0], [3, 4], [3, 4]) == pytest.approx(5.0)
    assert segment_distance([0, 0], [4, 0], [6, 0], [9, 0]) == pytest.approx(2.0)


@settings(max_examples=200)
@given(st.floats(20, 45), st.floats(-1, 1), alpha, st.floats(-180, 150), alpha,
       st.floats(-180, 150))
def test_capsule_clearance_agrees_with_shapely_polygons(dx, dy, a1, b1, a2, b2):
    """Issue 6: the capsule distance agrees with shapely's polygon distance to 0.01 mm."""
    center_b = np.array([dx, dy * 10])
    gap = float(clearance(PAPER, [0, 0], (a1, b1), center_b, (a2, b2)))
    arms_a = arm_polygons(PAPER, [0, 0], a1, b1)
    arms_b = arm_polygons(PAPER, center_b, a2, b2)
    polygon_gap = min(shapely.distance(x, y) for x in arms_a for y in arms_b)
    # the polygons are inscribed in the capsules (0.005 mm at r = 4 mm): within 0.01 mm of
    # touching, they may or may not touch
    if gap > 0:
        assert polygon_gap == pytest.approx(gap, abs=0.01)
    elif gap < -0.01:
        assert polygon_gap == 0.0
    else:
        assert polygon_gap <= 0.01
    buffered_a = arm_polygons(PAPER, [0, 0], a1, b1, PAPER.safety_mm)
    buffered_b = arm_polygons(PAPER, center_b, a2, b2, PAPER.safety_mm)
    hit = any(shapely.intersects(x, y) for x in buffered_a for y in buffered_b)
    if abs(gap - 2 * PAPER.safety_mm) > 0.01:
        assert hit == bool(collides(PAPER, [0, 0], (a1, b1), center_b, (a2, b2)))


def test_neighbours_at_home_do_not_collide_and_extended_tips_do():
    for angle in np.radians([0, 60, 120, 180]):
        center = 25.0 * np.array([np.cos(angle), np.sin(angle)])
        assert not collides(PAPER, [0, 0], home_pose(PAPER), center, home_pose(PAPER))
    toward = np.degrees(np.arctan2(21.65, 12.5))
    assert collides(PAPER, [0, 0], (toward, 0), [12.5, 21.65], (toward - 180, -90))


def test_sdss_v_alpha_arms_never_collide():
    # alpha arms 2 mm apart (inside the 4 mm of two buffers), beta arms 11 mm apart
    pose_a, center_b, pose_b = (0, 270), [3.7, 2.0], (180, 270)
    assert not collides(SDSS_V, [0, 0], pose_a, center_b, pose_b)
    with_alpha = dataclasses.replace(SDSS_V, alpha_arm_collides=True)
    assert collides(with_alpha, [0, 0], pose_a, center_b, pose_b)


def test_collides_broadcasts_over_pose_arrays():
    poses = np.array([[0.0, -180.0], [0.0, 0.0]])
    hits = collides(PAPER, [0, 0], poses, [25, 0], np.array([[180.0, 0.0], [180.0, 0.0]]))
    assert hits.tolist() == [True, True]
    hits = collides(PAPER, [0, 0], poses, [25, 0], np.array([[0.0, -180.0], [0.0, -180.0]]))
    assert hits.tolist() == [False, True]


@settings(max_examples=100)
@given(st.floats(20, 45), st.floats(-1, 1), alpha, st.floats(-180, 150), alpha,
       st.floats(-180, 150))
def test_clearance_gradient_matches_central_differences(dx, dy, a1, b1, a2, b2):
    from models.geometry import clearance_gradient
    center_b = np.array([dx, dy * 10])
    pose_a, pose_b = np.array([a1, b1]), np.array([a2, b2])
    gap, grad_a, grad_b = clearance_gradient(PAPER, [0, 0], pose_a, center_b, pose_b)
    assert gap == pytest.approx(float(clearance(PAPER, [0, 0], pose_a, center_b, pose_b)))
    if gap <= 0:
        return  # arms touching or overlapping: the closest points are not unique
    # a smooth point matches the central difference; a tie of closest arm pairs (a kink)
    # has a slope between the one-sided ones
    for k in range(2):
        step = np.zeros(2)
        step[k] = 1.0
        assert matches_a_slope(grad_a[k], lambda x: clearance(
            PAPER, [0, 0], pose_a + x * step, center_b, pose_b), float(gap))
        assert matches_a_slope(grad_b[k], lambda x: clearance(
            PAPER, [0, 0], pose_a, center_b, pose_b + x * step), float(gap))


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_no_pairs_give_no_clearances(name):
    """An empty batch of neighbours (a positioner with none left to check) for every preset:
    the zone kernel used to fail reshaping it."""
    spec = PRESETS[name]
    assert collides(spec, np.zeros(2), np.zeros(2), np.zeros((0, 2)), np.zeros((0, 2))).shape \
        == (0,)
