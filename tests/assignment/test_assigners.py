"""Every assigner: one-to-one, reachable, seeded; the known cases; the optimality bounds."""

import itertools

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assignment import ASSIGNERS, Assignment, assign, final_pose_collisions
from models.focal_plane import FocalPlane, hex_focal_plane
from models.geometry import forward_kinematics, inverse_kinematics
from models.targets import Targets, random_targets
from tests.assignment.strategies import planes_and_fields

METHODS = sorted(ASSIGNERS)
GREEDY_BY_PRIORITY = ("oas", "random")


def check_invariants(plane, field, a: Assignment):
    n = plane.n_positioners
    assert a.target_of.shape == (n,) and a.parity.shape == (n,) and a.poses.shape == (n, 2)
    assert set(np.unique(a.parity).tolist()) <= {-1, 1}
    assigned = np.flatnonzero(a.target_of >= 0)
    targets = a.target_of[assigned]
    assert len(set(targets.tolist())) == targets.size                 # one-to-one
    assert np.all(targets < len(field))
    for p, t in zip(assigned.tolist(), targets.tolist()):
        alpha, beta = inverse_kinematics(plane.spec, plane.centers[p], field.xy[t], a.parity[p])
        assert not np.isnan(alpha), f"pair {(p, t)} unreachable with parity {a.parity[p]}"
        assert np.allclose(a.poses[p], [alpha, beta])
        _, ferrule = forward_kinematics(plane.spec, plane.centers[p], *a.poses[p])
        assert np.allclose(ferrule, field.xy[t], atol=1e-9)
    free = a.target_of < 0
    assert np.allclose(a.poses[free], plane.home_poses[free])
    assert a.pairs == list(zip(assigned.tolist(), targets.tolist()))
    assert np.array_equal(a.positioner_of[targets], assigned)


def assign_any(plane, field, method, seed=None):
    """``assign``; on an empty field the exact method raises (checked here) and the others
    return an empty assignment, which stands in for it."""
    if method == "optimal" and len(field) == 0:
        with pytest.raises(ValueError, match="optimal: the target field is empty"):
            assign(plane, field, method, seed=seed)
        return assign(plane, field, "matching")
    return assign(plane, field, method, seed=seed)


def weight(field, a):
    return int(field.priority[a.target_of[a.assigned]].sum())


def max_cardinality(plane, field):
    table = plane.reachability(field)
    graph = nx.Graph()
    graph.add_nodes_from(("p", p) for p in range(plane.n_positioners))
    graph.add_edges_from((("p", int(p)), ("t", int(t))) for p, t in
                         zip(table.positioner, table.target))
    top = [("p", p) for p in range(plane.n_positioners)]
    return len(nx.bipartite.hopcroft_karp_matching(graph, top_nodes=top)) // 2


@settings(max_examples=40, deadline=None)
@pytest.mark.parametrize("method", METHODS)
@given(case=planes_and_fields(), seed=st.integers(0, 1000))
def test_assignment_is_one_to_one_reachable_and_seeded(method, case, seed):
    plane, field = case
    a = assign_any(plane, field, method, seed=seed)
    check_invariants(plane, field, a)
    again = assign_any(plane, field, method, seed=seed)
    assert np.array_equal(a.target_of, again.target_of)
    assert np.array_equal(a.parity, again.parity)


@settings(max_examples=60, deadline=None)
@given(case=planes_and_fields(), seed=st.integers(0, 1000))
def test_matching_weighs_at_least_as_much_as_every_method_and_flow_is_maximum(case, seed):
    plane, field = case
    results = {m: assign_any(plane, field, m, seed=seed) for m in METHODS}
    best = weight(field, results["matching"])
    for method, a in results.items():
        assert weight(field, a) <= best, method
    most = max_cardinality(plane, field)
    assert results["flow"].n_assigned == most
    for method, a in results.items():
        assert a.n_assigned <= most, method


@settings(max_examples=60, deadline=None)
@given(case=planes_and_fields(max_positioners=5, max_targets=6))
def test_matching_is_the_optimum_of_an_exhaustive_search(case):
    """Brute force over every one-to-one set of reachable pairs: largest total priority, then
    most pairs, then least ferrule travel."""
    plane, field = case
    table = plane.reachability(field)
    pairs = list(zip(table.positioner.tolist(), table.target.tolist()))
    travel = {pt: float(np.hypot(*(plane.home_ferrules[pt[0]] - field.xy[pt[1]])))
              for pt in pairs}
    best = (0, 0, 0.0)
    for size in range(1, min(len(pairs), plane.n_positioners, len(field)) + 1):
        for subset in itertools.combinations(pairs, size):
            if len({p for p, _ in subset}) < size or len({t for _, t in subset}) < size:
                continue
            key = (sum(int(field.priority[t]) for _, t in subset), size,
                   -sum(travel[pt] for pt in subset))
            best = max(best, key)
    a = assign(plane, field, "matching")
    got = (weight(field, a), a.n_assigned, -sum(travel[pt] for pt in a.pairs))
    assert got[:2] == best[:2]
    assert got[2] == pytest.approx(best[2], abs=1e-6)


@settings(max_examples=60, deadline=None)
@pytest.mark.parametrize("method", GREEDY_BY_PRIORITY)
@given(case=planes_and_fields(), seed=st.integers(0, 1000))
def test_greedy_methods_never_leave_a_higher_priority_target_for_a_lower_one(method, case, seed):
    """A target is left unassigned only if every positioner reaching it serves a target of at
    least its priority."""
    plane, field = case
    a = assign(plane, field, method, seed=seed)
    table = plane.reachability(field)
    unassigned = np.flatnonzero(a.positioner_of < 0)
    for t in unassigned.tolist():
        for p in table.positioners_of(t).tolist():
            assert a.target_of[p] >= 0
            assert field.priority[a.target_of[p]] >= field.priority[t]


@settings(max_examples=60, deadline=None)
@given(case=planes_and_fields(), seed=st.integers(0, 1000))
def test_target_based_final_poses_collide_with_nothing(case, seed):
    """Neither with an assigned neighbour nor with one parked at home."""
    plane, field = case
    a = assign(plane, field, "target_based", seed=seed)
    hits = final_pose_collisions(plane, a)
    assert not a.assigned[hits].any()


def test_target_based_avoids_neighbours_parked_at_home():
    """The case of the issue that found it: 6 parked neighbours were hit before."""
    plane = hex_focal_plane(37)
    field = random_targets(plane, 37, seed=5)
    a = assign(plane, field, "target_based", seed=0)
    hits = final_pose_collisions(plane, a)
    assert hits.shape[0] == 0


@pytest.mark.parametrize("method", METHODS)
def test_nothing_reachable_means_no_assignment(method):
    plane = FocalPlane([[0.0, 0.0], [100.0, 0.0], [200.0, 0.0]])
    field = Targets([[0.5, 0.0], [300.0, 300.0], [101.0, -2.0]], [5, 4, 3])  # dead zone, far
    a = assign(plane, field, method, seed=0)
    assert a.n_assigned == 0 and a.pairs == []
    check_invariants(plane, field, a)


@pytest.mark.parametrize("method", METHODS)
def test_single_positioner_target_in_its_dead_zone_stays_unassigned(method):
    plane = FocalPlane([[0.0, 0.0]])
    for r in (0.0, 4.0, 8.99):
        assert assign(plane, Targets([[r, 0.0]]), method, seed=1).n_assigned == 0
    assert assign(plane, Targets([[9.5, 0.0]]), method, seed=1).pairs == [(0, 0)]


@pytest.mark.parametrize("method", ["oas", "random", "drainage", "target_based"])
def test_empty_field_and_empty_plane(method):
    plane = hex_focal_plane(7)
    assert assign(plane, Targets(np.zeros((0, 2))), method, seed=0).n_assigned == 0
    empty = FocalPlane(np.zeros((0, 2)))
    assert assign(empty, Targets([[0.0, 10.0]]), method, seed=0).n_assigned == 0


def test_oas_first_target_goes_to_the_closer_of_two_positioners():
    """Two positioners sharing one target: Q is empty, the closer home ferrule wins."""
    plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    # home ferrules at (-9, 0) and (16, 0)
    field = Targets([[14.0, 1.0]])           # base distances 14.0 and 11.0: both pick 1
    assert assign(plane, field, "oas").pairs == [(1, 0)]
    assert assign(plane, field, "oas", numerator="base").pairs == [(1, 0)]
    field = Targets([[11.0, 5.0]])           # base distances 12.1 and 14.9: base picks 0
    assert assign(plane, field, "oas", numerator="base").pairs == [(0, 0)]
    assert assign(plane, field, "oas", numerator="ferrule").pairs == [(1, 0)]


def test_oas_prefers_the_positioner_far_from_the_allocated_ones():
    """The paper's Fig. 1: positioner 2 (left) is allocated first; the shared target is nearer
    to positioner 0 but goes to positioner 1, farther from the allocated centroid."""
    plane = FocalPlane([[0.0, 0.0], [25.0, 0.0], [-25.0, 0.0]])
    field = Targets([[-45.0, 0.0], [7.0, 10.0]], priority=[9, 1])
    shared = field.xy[1]
    near = np.hypot(*(plane.centers[:2] - shared).T)            # 12.2 and 20.6 mm
    spread = np.hypot(*(plane.centers[:2] - plane.centers[2]).T)  # 25 and 50 mm
    assert np.argmin(near) == 0 and np.argmin(near / spread) == 1
    a = assign(plane, field, "oas", numerator="base", seed=0)
    assert a.pairs == [(1, 1), (2, 0)]


def test_drainage_serves_the_positioner_with_fewest_targets_first():
    plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    # target 0 reachable by both, target 1 only by positioner 0: drainage gives positioner 1
    # (one target) target 0, positioner 0 target 1
    field = Targets([[12.5, 3.0], [-15.0, 0.0]], [5, 1])
    assert assign(plane, field, "drainage", seed=0).pairs == [(0, 1), (1, 0)]


def test_flow_prefers_priority_among_maximum_flows():
    plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    # targets 0 and 1 both reachable by both positioners; target 2 only by positioner 0
    field = Targets([[12.5, 3.0], [12.5, -3.0], [-15.0, 0.0]], [1, 3, 2])
    a = assign(plane, field, "flow")
    assert a.n_assigned == 2 and sorted(a.target_of.tolist()) == [1, 2]


def test_matching_takes_one_heavy_target_over_two_light_ones():
    plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    # target 0 (priority 5) is reachable by both; 1 only by 0; 2 only by 1: weight 5+? wins
    field = Targets([[12.5, 3.0], [-15.0, 0.0], [40.0, 0.0]], [5, 1, 1])
    a = assign(plane, field, "matching")
    assert a.n_assigned == 2 and 0 in a.target_of.tolist()


def test_unknown_method_and_bad_options_are_value_errors():
    plane, field = hex_focal_plane(7), random_targets(hex_focal_plane(7), 7, seed=0)
    with pytest.raises(ValueError, match="unknown assignment method 'greedy'"):
        assign(plane, field, "greedy")
    with pytest.raises(ValueError, match="numerator"):
        assign(plane, field, "oas", numerator="tip")
    with pytest.raises(ValueError, match="criterion"):
        assign(plane, field, "oas", criterion="best")


@pytest.mark.parametrize("pairs, parity, message", [
    ([(0, 0), (0, 1)], None, "positioner 0 appears in more than one pair"),
    ([(0, 0), (1, 0)], None, "target 0 appears in more than one pair"),
    ([(0, 2)], None, r"pair 0 \(0, 2\): target 2 is not reachable by positioner 0"),
    ([(5, 0)], None, "positioner 5 is not in 0..1"),
    ([(0, 9)], None, "target 9 is not in 0..2"),
    ([(0, 1)], [1], r"parity \+1"),          # r = 10 mm: only parity -1 reaches
    ([(0, 0)], [0], "parity 0 is not"),
])
def test_from_pairs_rejects_bad_assignments_naming_the_pair(pairs, parity, message):
    plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    field = Targets([[0.0, 20.0], [10.0, 0.0], [-100.0, 0.0]])
    with pytest.raises(ValueError, match=message):
        Assignment.from_pairs(plane, field, pairs, parity)


def test_from_pairs_accepts_a_published_assignment_with_its_parities():
    plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    field = Targets([[0.0, 20.0], [30.0, 12.0]])
    a = Assignment.from_pairs(plane, field, [(1, 1), (0, 0)], parity=[1, -1])
    assert a.target_of.tolist() == [0, 1] and a.parity.tolist() == [-1, 1]
    check_invariants(plane, field, a)
