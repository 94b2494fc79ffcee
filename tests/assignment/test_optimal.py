"""The exact collision-aware assigner: brute force gives the same optimum, its final poses are
clear by an independent polygon model, it keeps at least what every repaired assigner keeps,
the time limit never raises, and bad input is named."""

import itertools

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from assignment import ASSIGNERS, assign, final_pose_collisions, resolve_final_collisions
from assignment.optimal import TRAVEL_UNIT_MM
from assignment.packing import SOLVERS
from models.focal_plane import FocalPlane, hex_focal_plane
from models.geometry import arm_polygons, collides, inverse_kinematics
from models.targets import Targets, clustered_targets, random_targets

pytest.importorskip("ortools")      # both backends are tested; ortools is a test dependency


@st.composite
def small_cases(draw):
    """A hexagonal patch of 1–7 positioners and a field of up to 12 targets, most of them in
    the workspaces (so that options compete), integer priorities 0..3."""
    n = draw(st.integers(1, 7))
    m = draw(st.integers(1, 12))
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    plane = hex_focal_plane(n)
    owner = rng.integers(0, n, size=m)
    r = np.sqrt(rng.uniform(8.0 ** 2, 26.0 ** 2, size=m))
    angle = rng.uniform(-np.pi, np.pi, size=m)
    xy = plane.centers[owner] + np.column_stack([r * np.cos(angle), r * np.sin(angle)])
    return plane, Targets(xy, rng.integers(0, 4, size=m))


def _brute_force(plane, field, parities):
    """Every one-to-one choice of (target, parity) per positioner, clear by ``collides`` on
    every pair of positioners (free ones at home); the best by (priority, count, travel in
    whole micrometres). Only the definition of the problem is shared
    with the code under test, not its conflict graph or solver."""
    spec, n = plane.spec, plane.n_positioners
    home = np.asarray(plane.home_poses)
    choices = []
    for p in range(n):
        mine = [None]
        for t in range(len(field)):
            poses = {}
            for sign in (-1, 1):
                alpha, beta = inverse_kinematics(spec, plane.centers[p], field.xy[t], sign)
                if np.isnan(alpha):
                    continue
                if parities == "home_side" and np.sign(beta) not in (0, np.sign(home[p, 1])):
                    continue
                poses[sign] = np.array([float(alpha), float(beta)])
            travel = round(float(np.hypot(*(plane.home_ferrules[p] - field.xy[t])))
                           / TRAVEL_UNIT_MM)
            for pose in poses.values():
                mine.append((t, pose, travel))
        choices.append(mine)
    best, best_key = None, None
    clash: dict = {}   # (p, option of p, q, option of q) -> collides: the search meets each
    # pair of choices many times

    def collide(p, i, q, j):
        if (p, i, q, j) not in clash:
            pose_p = home[p] if choices[p][i] is None else choices[p][i][1]
            pose_q = home[q] if choices[q][j] is None else choices[q][j][1]
            clash[(p, i, q, j)] = bool(collides(spec, plane.centers[p], pose_p,
                                                plane.centers[q], pose_q))
        return clash[(p, i, q, j)]

    def search(p, chosen, used):
        nonlocal best, best_key
        if p == n:
            key = (sum(int(field.priority[c[0]]) for c in chosen if c),
                   sum(1 for c in chosen if c),
                   -sum(c[2] for c in chosen if c))
            if best_key is None or key > best_key:
                best, best_key = list(chosen), key
            return
        for i, option in enumerate(choices[p]):
            if option is not None and option[0] in used:
                continue
            ok = True
            for q in range(p):           # earlier positioners are decided
                if option is None and chosen[q] is None:
                    continue             # two free positioners: home poses never matter
                if collide(p, i, q, picked[q]):
                    ok = False
                    break
            if ok:
                picked.append(i)
                search(p + 1, chosen + [option],
                       used | ({option[0]} if option is not None else set()))
                picked.pop()

    picked: list[int] = []   # the option index chosen for each decided positioner
    search(0, [], set())
    return best_key


def _key(plane, field, a):
    """(total priority, targets, minus the travel in whole micrometres) of an assignment."""
    travel = sum(round(float(np.hypot(*(plane.home_ferrules[p] - field.xy[t])))
                       / TRAVEL_UNIT_MM) for p, t in a.pairs)
    return (int(field.priority[a.target_of[a.assigned]].sum()), a.n_assigned, -travel)


@settings(max_examples=40, deadline=None)
@given(case=small_cases(), parities=st.sampled_from(["home_side", "any"]),
       solver=st.sampled_from(SOLVERS))
def test_the_optimum_equals_a_brute_force_enumeration(case, parities, solver):
    plane, field = case
    a = assign(plane, field, "optimal", solver=solver, parities=parities)
    want = _brute_force(plane, field, parities)
    got = _key(plane, field, a)
    assert got[:3] == want[:3]
    assert a.options["gap"] == 0.0
    assert a.options["components_proven"] == a.options["components"]


def _polygon_clear(plane, a) -> bool:
    """No two arms of different positioners closer than twice the margin, by shapely
    polygons of the arms (free positioners at home); pairs of free ones are not checked."""
    spec = plane.spec
    arms = [arm_polygons(spec, plane.centers[p], *a.poses[p]) for p in range(plane.n_positioners)]
    slack = 0.01                          # the polygons are inscribed in the capsules
    for i, j in itertools.combinations(range(plane.n_positioners), 2):
        if not (a.assigned[i] or a.assigned[j]):
            continue
        for x in spec.colliding_arms:
            for y in spec.colliding_arms:
                if shapely.distance(arms[i][x], arms[j][y]) < 2 * spec.safety_mm - slack:
                    return False
    return True


@settings(max_examples=25, deadline=None)
@given(n=st.sampled_from([7, 19, 37]), seed=st.integers(0, 10 ** 6),
       per=st.sampled_from([1, 2, 5]), parities=st.sampled_from(["home_side", "any"]))
def test_final_poses_are_clear_by_polygons(n, seed, per, parities):
    plane = hex_focal_plane(n)
    field = random_targets(plane, n * per, seed=seed)
    a = assign(plane, field, "optimal", parities=parities)
    assert _polygon_clear(plane, a)
    assert final_pose_collisions(plane, a).shape[0] == 0


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("per", [1, 2])
def test_it_keeps_at_least_what_every_repaired_assigner_keeps(seed, per):
    """By the lexicographic objective, with the same parity freedom (``any``): a repaired
    assignment is one of the candidates the exact assigner chooses from."""
    plane = hex_focal_plane(61)
    field = random_targets(plane, 61 * per, seed=seed)
    best = assign(plane, field, "optimal", parities="any")
    top = _key(plane, field, best)[:2]
    for method in ASSIGNERS:
        if method == "optimal":
            continue
        repaired = resolve_final_collisions(plane, field, assign(plane, field, method, seed=seed),
                                            parities="any")
        assert _key(plane, field, repaired)[:2] <= top, method


def test_the_backends_agree_on_a_dense_field():
    plane = hex_focal_plane(37)
    field = clustered_targets(plane, 37 * 5, seed=2)
    a, b = (assign(plane, field, "optimal", solver=s) for s in SOLVERS)
    assert _key(plane, field, a)[:3] == _key(plane, field, b)[:3]


def test_a_time_limit_returns_a_clear_assignment_and_its_gap():
    plane = hex_focal_plane(127)
    field = random_targets(plane, 127 * 5, seed=0)
    a = assign(plane, field, "optimal", time_limit_s=1e-3)
    assert final_pose_collisions(plane, a).shape[0] == 0
    record = a.options
    assert 0 <= record["priority"] <= record["priority_bound"]
    assert 0.0 <= record["gap"] <= 1.0
    assert record["components_proven"] <= record["components"]
    full = assign(plane, field, "optimal")
    assert full.options["gap"] == 0.0
    assert full.options["priority"] <= record["priority_bound"]


def test_two_targets_too_close_for_two_fibres_keep_the_higher_priority():
    plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    for high in (0, 1):
        priority = [1, 1]
        priority[high] = 2
        field = Targets([[12.5, 10.0], [13.5, 10.0]], priority=priority)
        a = assign(plane, field, "optimal")
        assert a.n_assigned == 1 and a.positioner_of[high] >= 0


def test_a_parked_neighbour_is_an_obstacle():
    """A target in the home pose's footprint of a neighbour that has nothing to do: the
    neighbour cannot move away, so the target cannot be taken."""
    plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    field = Targets([[24.0, -3.0]])          # over positioner 1's folded arms at home
    assert bool(collides(plane.spec, plane.centers[0],
                         inverse_kinematics(plane.spec, plane.centers[0], field.xy[0], -1),
                         plane.centers[1], plane.home_poses[1]))
    a = assign(plane, field, "optimal")
    assert a.pairs in ([], [(1, 0)])
    assert final_pose_collisions(plane, a).shape[0] == 0


@pytest.mark.parametrize("options, message", [
    (dict(time_limit_s=0), "time limit must be positive"),
    (dict(time_limit_s=-1.0), "time limit must be positive"),
    (dict(solver="gurobi"), "unknown solver 'gurobi'"),
    (dict(parities="left"), "parities must be one of"),
])
def test_bad_options_are_named(options, message):
    plane = hex_focal_plane(7)
    field = random_targets(plane, 7, seed=0)
    with pytest.raises(ValueError, match=message):
        assign(plane, field, "optimal", **options)


def test_an_empty_field_and_a_foreign_or_false_table_are_refused():
    plane = hex_focal_plane(7)
    with pytest.raises(ValueError, match="target field is empty"):
        assign(plane, Targets(np.zeros((0, 2))), "optimal")
    field = random_targets(plane, 7, seed=0)
    other = random_targets(plane, 9, seed=1)
    with pytest.raises(ValueError, match="reachability table is of 7 positioners and 9"):
        assign(plane, field, "optimal", reachability=plane.reachability(other))
    shifted = Targets(field.xy + 1000.0)           # nothing reachable there
    table = plane.reachability(field)
    with pytest.raises(ValueError, match=r"lists pair \(\d+, \d+\), but target \d+ is not "
                                         r"reachable by positioner \d+"):
        assign(plane, shifted, "optimal", reachability=table)
