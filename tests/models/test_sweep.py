"""Clearance in continuous time (models.sweep) and the hybrid planners between frames, against
shapely polygons at sub-steps."""

import numpy as np
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from assignment import assign, resolve_final_collisions
from models import MOONS, PAPER, SDSS_V, hex_focal_plane, random_targets
from models.geometry import arm_polygons, clearance
from models.hybrid import simulate
from models.sweep import SWEEP_TOLERANCE_MM, step_displacement_mm, swept_clearance

poses = st.tuples(st.floats(-180, 180), st.floats(-180, 150))


@settings(max_examples=150, deadline=None)
@given(poses, poses, poses, poses, st.floats(15, 45), st.floats(0.5, 3.0))
def test_the_bound_is_sound_and_certifies_only_what_holds(a0, a1, b0, b1, distance, threshold):
    start_a, end_a = np.array([a0]), np.array([a1])
    start_b, end_b = np.array([b0]), np.array([b1])
    low = swept_clearance(PAPER, [[0.0, 0.0]], start_a, end_a, [[distance, 0.0]], start_b,
                          end_b, threshold)[0]
    t = np.linspace(0.0, 1.0, 4001)[:, None]
    dense = clearance(PAPER, [0.0, 0.0], start_a + t * (end_a - start_a), [distance, 0.0],
                      start_b + t * (end_b - start_b))
    # 4001 samples miss at most L / 4000 (each arm point moves that far between them)
    slack = float(step_displacement_mm(PAPER, a0, a1) + step_displacement_mm(PAPER, b0, b1)) \
        / 4000
    if low >= threshold - SWEEP_TOLERANCE_MM:   # certified: it holds
        assert dense.min() >= threshold - SWEEP_TOLERANCE_MM - slack
    else:                                        # refused: the pair does come that close
        assert dense.min() < threshold + slack


@settings(max_examples=100, deadline=None)
@given(poses, poses, poses, st.floats(15, 45), st.floats(1e-5, 9e-4))
def test_a_dip_just_beyond_the_tolerance_is_not_certified(a0, a1, b, distance, dip):
    """The threshold set so that A's closest approach to B (standing still) is ``dip`` more
    than the tolerance below it: refinement samples then fall between the threshold and
    the tolerance below it, and none of them may end the search as a verdict."""
    start_a, end_a, still = np.array([a0]), np.array([a1]), np.array([b])
    t = np.linspace(0.0, 1.0, 4001)[:, None]
    dense = clearance(PAPER, [0.0, 0.0], start_a + t * (end_a - start_a), [distance, 0.0],
                      still)
    threshold = float(dense.min()) + SWEEP_TOLERANCE_MM + dip   # the true minimum is lower
    assume(min(dense[0], dense[-1]) >= threshold)     # the closest approach inside the move
    low = swept_clearance(PAPER, [[0.0, 0.0]], start_a, end_a, [[distance, 0.0]], still,
                          still, threshold)[0]
    assert low < threshold - SWEEP_TOLERANCE_MM


def _arm_shapes(spec, centers, frame):
    """Each positioner's colliding arms as one shapely geometry grown by the safety margin
    (capsule polygons; the zone polygons for a zone envelope)."""
    if spec.envelope is None:
        arms = arm_polygons(spec, centers, frame[:, 0], frame[:, 1], spec.safety_mm)
        return [shapely.union_all(arms[p, list(spec.colliding_arms)])
                for p in range(centers.shape[0])]
    raise AssertionError("capsule specs only here")


def _between_frames_hits(plane, trajectory, parts=(0.25, 0.5, 0.75)) -> int:
    hits = 0
    pairs = plane.neighbours
    for k in range(trajectory.shape[0] - 1):
        moving = np.abs(trajectory[k + 1] - trajectory[k]).max(axis=1) > 0
        for s in parts:
            frame = trajectory[k] + s * (trajectory[k + 1] - trajectory[k])
            shapes = _arm_shapes(plane.spec, plane.centers, frame)
            for i, j in pairs.tolist():
                if (moving[i] or moving[j]) and shapes[i].intersects(shapes[j]):
                    hits += 1
    return hits


def test_forward_runs_with_long_steps_stay_clear_between_frames():
    """50 ms steps (alpha turns up to 9° a step): the brake checks the sweep, not the frames."""
    for seed in (0, 1):
        plane = hex_focal_plane(7, PAPER)
        field = random_targets(plane, 7, seed=seed)
        a = resolve_final_collisions(plane, field, assign(plane, field, "oas", seed=seed))
        result = simulate(plane, a, dt=0.05, t_max=4.0, seed=seed, record=True)
        assert result.collisions == 0
        # polygons are inscribed 0.005 mm inside the capsules: with the 1 µm tolerance, a hit
        # would be a real overlap
        assert _between_frames_hits(plane, result.trajectory) == 0


def test_sdss_reverse_plans_stay_clear_between_frames():
    plane = hex_focal_plane(19, SDSS_V)
    field = random_targets(plane, 19, seed=3)
    a = resolve_final_collisions(plane, field, assign(plane, field, "oas", seed=3))
    result = simulate(plane, a, direction="reverse", t_max=10.0, seed=3, record=True)
    assert result.collisions == 0
    assert _between_frames_hits(plane, result.trajectory, parts=(0.5,)) == 0


def test_moons_zone_bound_is_sound():
    rng = np.random.default_rng(7)
    start_a = np.column_stack([rng.uniform(-180, 180, 40), rng.uniform(0, 330, 40)])
    end_a = start_a + rng.uniform(-20, 20, (40, 2))
    start_b = np.column_stack([rng.uniform(-180, 180, 40), rng.uniform(0, 330, 40)])
    end_b = start_b + rng.uniform(-20, 20, (40, 2))
    other = np.tile([25.0, 5.0], (40, 1))
    low = swept_clearance(MOONS, np.zeros((40, 2)), start_a, end_a, other, start_b, end_b, 1.0)
    t = np.linspace(0, 1, 2001)[None, :, None]
    along_a = start_a[:, None] + t * (end_a - start_a)[:, None]
    along_b = start_b[:, None] + t * (end_b - start_b)[:, None]
    dense = clearance(MOONS, np.zeros((40, 1, 2)), along_a, other[:, None], along_b).min(axis=1)
    slack = 0.02        # 2001 samples of moves of at most 2 × 20° at 27 mm reach
    certified = low >= 1.0 - SWEEP_TOLERANCE_MM
    assert (dense[certified] >= 1.0 - SWEEP_TOLERANCE_MM - slack).all()
    assert (dense[~certified] < 1.0 + slack).all()


def test_replay_plan_catches_a_swing_between_its_samples():
    from models import FocalPlane
    from models.plans import Plan, replay_plan

    plane = FocalPlane([[0.0, 0.0], [40.0, 0.0]], PAPER)
    swing = np.array([[0.0, 60.0, 0.0], [1.0, -60.0, 0.0]])   # A's extended arm sweeps past
    still = np.array([[0.0, 180.0, 0.0], [1.0, 180.0, 0.0]])  # B points back at A
    plan = Plan({0: swing, 1: still}, duration_s=1.0, lower_bound_s=1.0, sequential_s=1.0)
    coarse = replay_plan(plane, plan, step_mm=1000.0)           # samples at the two ends only
    assert coarse.samples == 2 and coarse.min_clearance_mm > 2 * PAPER.safety_mm
    assert coarse.collisions and coarse.collisions[0][1:3] == (0, 1)
    assert replay_plan(plane, plan).collisions                 # and the fine replay agrees


@settings(max_examples=150, deadline=None)
@given(poses, poses, poses, poses, st.floats(15, 45), st.floats(0.5, 3.0))
def test_clear_throughout_holds_the_distance_itself(a0, a1, b0, b1, distance, threshold):
    """Certified without tolerance: where it says clear, dense samples stay at the distance
    (within what the samples can miss); where it refuses, they come within 1 µm of it."""
    from models.sweep import clear_throughout

    start_a, end_a = np.array([a0]), np.array([a1])
    start_b, end_b = np.array([b0]), np.array([b1])
    ends = [clearance(PAPER, [0.0, 0.0], p, [distance, 0.0], q)
            for p, q in ((start_a, start_b), (end_a, end_b))]
    ok = clear_throughout(PAPER, [[0.0, 0.0]], start_a, end_a, [[distance, 0.0]], start_b,
                          end_b, threshold, ends)[0]
    t = np.linspace(0.0, 1.0, 4001)[:, None]
    dense = clearance(PAPER, [0.0, 0.0], start_a + t * (end_a - start_a), [distance, 0.0],
                      start_b + t * (end_b - start_b))
    slack = float(step_displacement_mm(PAPER, a0, a1) + step_displacement_mm(PAPER, b0, b1)) \
        / 4000
    if ok:
        assert dense.min() >= threshold - slack
    else:
        assert dense.min() < threshold + SWEEP_TOLERANCE_MM + slack


def test_a_pair_starting_just_clear_can_move_apart():
    """Two SDSS-V arms 0.43 µm above the collision distance (the 547-robot plane's robots
    433 and 508): a move that opens the gap is certified."""
    from models.sweep import clear_throughout

    plane = hex_focal_plane(547, SDSS_V)
    from benchmarks.bench_sdss import collision_free_poses
    targets = collision_free_poses(plane, np.random.default_rng(0))
    c, a, b = plane.centers, targets[433], targets[508]
    d_c = 2 * SDSS_V.safety_mm
    g0 = clearance(SDSS_V, c[433], a, c[508], b)
    assert d_c <= g0 < d_c + SWEEP_TOLERANCE_MM
    for step in ([5.4, 0.0], [-5.4, 0.0], [0.0, 5.4], [0.0, -5.4]):
        moved = np.clip(a + step, [0, 0], [360, 180])
        g1 = clearance(SDSS_V, c[433], moved, c[508], b)
        if g1 > g0 + 0.1:
            break
    assert clear_throughout(SDSS_V, c[[433]], a[None], moved[None], c[[508]], b[None],
                            b[None], d_c, (np.array([g0]), np.array([g1])))[0]
