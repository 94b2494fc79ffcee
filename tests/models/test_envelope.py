"""Avoidance-zone envelopes (MOONS) against an independent shapely model, instrument datums,
per-positioner orientations."""

import math

import numpy as np
import pytest
import shapely
from hypothesis import example, given, settings
from hypothesis import strategies as st
from shapely import affinity

from assignment.conflicts import on_home_side
from models import MOONS, PAPER, SDSS_V, FocalPlane, PositionerSpec, hex_focal_plane
from models.envelope import AvoidanceZones, Zone, moons_zones
from models.geometry import (
    arm_segments,
    capsule_hull,
    clearance,
    clearance_gradient,
    collides,
    forward_kinematics,
    from_instrument,
    home_pose,
    inverse_kinematics,
    reachable,
    segments_clear,
    segments_clearance,
    to_instrument,
)
from tests.models.slopes import matches_a_slope

angles = st.floats(-180.0, 180.0)
betas = st.floats(*MOONS.beta_limits_deg)


def _shapes(spec, center, pose):
    """Each zone of ``spec.envelope`` as a bare shapely geometry placed by our own rotation
    (independent of the kernel's frames), with its radius."""
    alpha, beta = pose
    elbow = np.asarray(center, float) + spec.l1_mm * np.array(
        [math.cos(math.radians(alpha)), math.sin(math.radians(alpha))])
    out = {}
    for zone in spec.envelope.zones:
        local = zone.vertices
        base = (shapely.Polygon(local) if len(local) >= 3 else
                shapely.LineString(local) if len(local) == 2 else shapely.Point(local[0]))
        turned = affinity.rotate(base, alpha + beta, origin=(0, 0))
        out[zone.name] = (affinity.translate(turned, *elbow), zone.radius_mm)
    return out


def _independent_clearance(spec, center_a, pose_a, center_b, pose_b) -> float:
    a, b = _shapes(spec, center_a, pose_a), _shapes(spec, center_b, pose_b)
    best = math.inf
    for first, second in spec.envelope.meets:
        for x, y in ((first, second), (second, first)):
            (shape_a, ra), (shape_b, rb) = a[x], b[y]
            best = min(best, shape_a.distance(shape_b) - ra - rb)
    return best


@settings(max_examples=300, deadline=None)
@given(a=angles, b=betas, c=angles, d=betas, r=st.floats(10.0, 50.0), t=angles)
def test_zone_clearance_matches_an_independent_polygon_model(a, b, c, d, r, t):
    other = [r * math.cos(math.radians(t)), r * math.sin(math.radians(t))]
    got = float(clearance(MOONS, [0, 0], (a, b), other, (c, d)))
    want = _independent_clearance(MOONS, [0, 0], (a, b), other, (c, d))
    assert got == pytest.approx(want, abs=1e-7)
    if abs(want - 2 * MOONS.safety_mm) > 1e-7:   # (at the collision distance itself, the
        # two models' rounding decides; hypothesis found 0.999999999999999 against 1)
        assert bool(collides(MOONS, [0, 0], (a, b), other, (c, d))) == \
            (want < 2 * MOONS.safety_mm)


@settings(max_examples=100, deadline=None)
@given(a=angles, b=betas, c=angles, d=betas, r=st.floats(12.0, 45.0), t=angles)
@example(a=99.0, b=261.0, c=0.0, d=180.0, r=12.0, t=85.0)  # parallel zone edges: a tie
def test_zone_gradient_matches_finite_differences(a, b, c, d, r, t):
    other = [r * math.cos(math.radians(t)), r * math.sin(math.radians(t))]
    gap, grad_a, grad_b = clearance_gradient(MOONS, [0, 0], (a, b), other, (c, d))
    if not gap > 0.05:  # the gradient is one-sided at ties and zero in overlaps
        return
    for k in range(2):
        step = np.zeros(2)
        step[k] = 1.0
        for grad, moved in ((grad_a[k], lambda x: clearance(MOONS, [0, 0], np.array([a, b])
                                                             + x * step, other, (c, d))),
                            (grad_b[k], lambda x: clearance(MOONS, [0, 0], (a, b), other,
                                                             np.array([c, d]) + x * step))):
            assert matches_a_slope(grad, moved, float(gap))


@settings(max_examples=200, deadline=None)
@given(a=angles, b=betas, c=angles, d=betas, r=st.floats(10.0, 50.0), t=angles)
def test_the_capsule_hull_covers_the_zones(a, b, c, d, r, t):
    other = [r * math.cos(math.radians(t)), r * math.sin(math.radians(t))]
    hull = capsule_hull(MOONS)
    assert hull.envelope is None and hull.w2_mm > MOONS.w2_mm
    if collides(MOONS, [0, 0], (a, b), other, (c, d)):
        assert collides(hull, [0, 0], (a, b), other, (c, d))


def test_moons_zones_meet_only_their_own_kind():
    # both extended, tips head on: fibres 4.5 mm apart break the 4 + 2 × 0.5 mm fibre rule,
    # 6 mm apart nothing meets
    assert collides(MOONS, [0, 0], (0, 0), [54.5, 0], (180, 0))
    assert not collides(MOONS, [0, 0], (0, 0), [56.0, 0], (180, 0))
    # side by side, the middle of the beta arms (the same level) 4.8 mm apart, centre lines
    # 0.8 mm beyond the 4 mm arm width: inside the 1 mm margins; at 5.2 mm, clear
    assert collides(MOONS, [0, 0], (0, 0), [25.0, 4.8], (180, 0))
    assert not collides(MOONS, [0, 0], (0, 0), [25.0, 5.2], (180, 0))


def test_zone_validation_names_the_zone():
    with pytest.raises(ValueError, match="zone 'bow'.*convex"):
        Zone("bow", ((0, 0), (1, 1), (2, 0), (1, 0.2)))
    with pytest.raises(ValueError, match="zone 'cw'.*counter-clockwise"):
        Zone("cw", ((0, 0), (0, 1), (1, 0)))
    with pytest.raises(ValueError, match="unknown zone 'tip'"):
        AvoidanceZones((Zone("fibre", ((17, 0),), 2.0),), (("fibre", "tip"),))
    with pytest.raises(ValueError, match="safe part"):
        moons_zones(safe_length_mm=12.0)


def test_moons_datum_home_and_reach():
    assert home_pose(MOONS).tolist() == [0.0, 180.0]
    assert home_pose(PAPER).tolist() == [0.0, -180.0]
    assert home_pose(SDSS_V).tolist() == [0.0, 180.0]
    # the example: beta limits 0..330 from the extended arm fold at 180
    spec = PositionerSpec(l1_mm=8, l2_mm=17, w1_mm=8, w2_mm=4, beta_limits_deg=(0.0, 330.0))
    assert home_pose(spec).tolist() == [0.0, 180.0]
    assert reachable(MOONS, [0, 0], [[24.9, 0], [9.5, 0]]).tolist() == [1, 3]
    assert to_instrument(MOONS, home_pose(MOONS)).tolist() == [0.0, 0.0]
    with pytest.raises(ValueError, match="home_deg: beta 200"):
        PositionerSpec(l1_mm=8, l2_mm=17, w1_mm=8, w2_mm=4, home_deg=(0.0, 200.0))


@given(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3))
def test_instrument_angles_round_trip(alpha, beta):
    for spec in (MOONS, PAPER):
        back = from_instrument(spec, to_instrument(spec, [alpha, beta]))
        assert back == pytest.approx([alpha, beta], abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(offset=st.floats(-180, 180), r=st.floats(9.2, 24.0), t=angles,
       parity=st.sampled_from([1, -1]))
def test_alpha_offsets_turn_the_limits(offset, r, t, parity):
    point = [r * math.cos(math.radians(t)), r * math.sin(math.radians(t))]
    plane = FocalPlane([[0, 0]], MOONS, alpha_offsets_deg=[offset])
    alpha, beta = inverse_kinematics(MOONS, [0, 0], point, parity, plane.joint_limits[0])
    assert not np.isnan(alpha)
    low, high = MOONS.alpha_limits_deg
    assert low + offset - 1e-9 <= alpha <= high + offset + 1e-9
    _, ferrule = forward_kinematics(MOONS, [0, 0], alpha, beta)
    assert ferrule == pytest.approx(point, abs=1e-9)
    assert np.sign(math.sin(math.radians(float(beta)))) == parity


def test_focal_plane_offsets_and_ids():
    plane = FocalPlane([[0, 0], [30, 0]], MOONS, alpha_offsets_deg=[0.0, 90.0], ids=[14, 15])
    assert plane.home_poses.tolist() == [[0.0, 180.0], [90.0, 180.0]]
    assert plane.index_of(15) == 1
    assert plane.alpha_limits[1].tolist() == [-90.0, 270.0]
    narrow = FocalPlane([[0, 0]], MOONS, limits_deg=[[[-90, 90], [90, 300]]])
    assert narrow.home_poses.tolist() == [[0.0, 180.0]]
    assert narrow.reachability(np.array([[0.0, -20.0], [-20.0, 0.0]])).n_pairs == 1
    with pytest.raises(KeyError, match="no positioner has id 3"):
        plane.index_of(3)
    with pytest.raises(ValueError, match="positioner id 7 is given twice"):
        FocalPlane([[0, 0], [30, 0]], MOONS, ids=[7, 7])
    with pytest.raises(ValueError, match="alpha_offsets_deg must be 2"):
        FocalPlane([[0, 0], [30, 0]], MOONS, alpha_offsets_deg=[1.0])


def test_home_side_follows_the_fold():
    paper, moons = hex_focal_plane(1), hex_focal_plane(1, MOONS)
    poses = np.array([[0, 20.0], [0, -20.0]])
    assert on_home_side(paper, [0, 0], poses).tolist() == [False, True]
    # from the MOONS fold at 180 no pose inside 0..330 passes an extension
    assert on_home_side(moons, [0, 0, 0], np.array([[0, 20.0], [0, 300.0], [0, 0.0]])).all()


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 3.0))
def test_the_hull_filter_gives_the_zone_kernel_answer(seed, min_gap):
    rng = np.random.default_rng(seed)
    poses = np.column_stack([rng.uniform(-180, 180, (200, 2))[:, 0],
                             rng.uniform(*MOONS.beta_limits_deg, 200)])
    others = np.column_stack([rng.uniform(-180, 180, 200), rng.uniform(0, 330, 200)])
    arms_a = arm_segments(MOONS, [0, 0], poses[:, 0], poses[:, 1])
    arms_b = arm_segments(MOONS, [25.0, 8.0], others[:, 0], others[:, 1])
    exact = segments_clearance(MOONS, arms_a, arms_b) >= min_gap
    assert (segments_clear(MOONS, arms_a, arms_b, min_gap) == exact).all()
