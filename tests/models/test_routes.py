"""The route model: several routes per positioner, chosen by the supervisor."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assignment import Assignment
from models import FocalPlane, Targets, hex_focal_plane
from models.automata import default_routes, positioner_automaton
from models.coordination import coordination_supervisor, replay
from supervisor import language_included, sync
from tests.models.strategies import assigned_planes


def _straight(i, home, target):
    return [np.array([home, target])]


def _whole(result):
    """The supervisor of the whole plane: the product of its components' (disjoint
    alphabets)."""
    automata = [c.supervisor for c in result.components]
    whole = automata[0]
    for other in automata[1:]:
        whole = sync(whole, other)
    return whole


@settings(max_examples=25, deadline=None)
@given(case=assigned_planes(4, ("oas", "target_based", "optimal"), (30.0, 45.0)))
def test_the_straight_route_alone_is_the_path_model(case):
    plane, a, resolution = case
    path = coordination_supervisor(plane, a, resolution_deg=resolution, model="path")
    routes = coordination_supervisor(plane, a, resolution_deg=resolution, model="routes",
                                     routes=_straight)
    assert (routes.status, routes.states, routes.transitions) == \
        (path.status, path.states, path.transitions)
    for i, p in path.automata.items():
        r = routes.automata[i].automaton
        assert (r.n_states, r.n_transitions) == (p.automaton.n_states, p.automaton.n_transitions)


@settings(max_examples=20, deadline=None)
@given(case=assigned_planes(3, ("oas", "optimal"), (45.0,)))
def test_adding_routes_never_removes_a_complete_coordination(case):
    """The path supervisor's language (route 0's events are the path model's) is included in
    the routes supervisor's: a route more is a choice more, never a constraint."""
    plane, a, resolution = case
    path = coordination_supervisor(plane, a, resolution_deg=resolution, model="path",
                                   pair_check=False)
    routes = coordination_supervisor(plane, a, resolution_deg=resolution, model="routes",
                                     pair_check=False)
    if path.status == "ok":
        assert routes.status == "ok"
        assert language_included(_whole(path), _whole(routes))
        assert routes.states >= path.states


@settings(max_examples=15, deadline=None)
@given(case=assigned_planes(3, ("oas", "optimal"), (45.0,)))
def test_symbolic_and_explicit_engines_agree_on_routes(case):
    plane, a, resolution = case
    explicit = coordination_supervisor(plane, a, resolution_deg=resolution, model="routes",
                                       engine="explicit")
    symbolic = coordination_supervisor(plane, a, resolution_deg=resolution, model="routes",
                                       engine="symbolic")
    assert (symbolic.status, symbolic.states, symbolic.transitions) == \
        (explicit.status, explicit.states, explicit.transitions)


def test_a_pair_that_blocks_on_its_lines_is_coordinated_by_routes():
    """Both positioners reach into the gap between them: on the straight joint lines each
    one's sweep crosses the other's final pose; with routes the supervisor finds an order."""
    plane = FocalPlane([[0.0, 0.0], [25.0, 0.0]])
    found = None
    rng = np.random.default_rng(3)
    for _ in range(200):
        xy = np.array([[12.5, 0.0], [12.5, 0.0]]) + rng.normal(0, 5.0, (2, 2))
        try:
            a = Assignment.from_pairs(plane, Targets(xy), [(0, 0), (1, 1)], parity=[-1, -1])
        except ValueError:
            continue
        path = coordination_supervisor(plane, a, resolution_deg=30, model="path")
        if path.status == "empty" and "block each other" in path.reason:
            routes = coordination_supervisor(plane, a, resolution_deg=30, model="routes")
            if routes.status == "ok":
                found = (a, routes)
                break
    assert found is not None, "no pair that routes unblock in 200 draws"
    a, routes = found
    report = replay(plane, routes.schedule())
    assert report.collisions == [] and report.at_target


def test_the_supervisor_chooses_a_route_by_its_first_event():
    plane = hex_focal_plane(2)
    p = positioner_automaton(plane, 1, (60.0, -90.0), 15.0, model="routes")
    home = p.home_state
    row = slice(p.automaton.offsets[home], p.automaton.offsets[home + 1])
    first = sorted(p.automaton.events[e] for e in p.automaton.event[row].tolist())
    assert first == ["fwd_1", "fwd_1_1", "fwd_1_2"]
    assert all(p.automaton.controllable[p.automaton.event_index(e)] for e in first)
    assert len(default_routes([0.0, -180.0], [60.0, -90.0])) == 3


def test_duplicate_and_degenerate_routes_collapse():
    """A target at home alpha: the alpha-first route is the beta-first one."""
    plane = hex_focal_plane(2)
    p = positioner_automaton(plane, 0, (0.0, -90.0), 15.0, model="routes")
    q = positioner_automaton(plane, 0, (0.0, -90.0), 15.0, model="path")
    assert p.automaton.n_states == q.automaton.n_states


@pytest.mark.parametrize("routes, message", [
    ([[]], "positioner 0, route 0: the route is empty"),
    ([[[10.0, -180.0], [60.0, -90.0]]], "positioner 0, route 0: starts at"),
    ([[[0.0, -180.0], [60.0, -80.0]]], "positioner 0, route 0: ends at"),
    ([[[0.0, -180.0], [0.0, 170.0], [60.0, -90.0]]], "route 0: waypoint 1 has beta 170.000"),
    ([[[0.0, -180.0], [60.0, -90.0]], [[0.0, -180.0], [float("nan"), 0.0], [60.0, -90.0]]],
     "positioner 0, route 1: waypoints must be finite"),
])
def test_bad_routes_are_named(routes, message):
    plane = hex_focal_plane(2)
    with pytest.raises(ValueError, match=message):
        positioner_automaton(plane, 0, (60.0, -90.0), 15.0, model="routes", routes=routes)


def test_routes_need_the_routes_model():
    with pytest.raises(ValueError, match="routes are given but the model is 'path'"):
        positioner_automaton(hex_focal_plane(2), 0, (60.0, -90.0), 15.0, model="path",
                             routes=[[[0.0, -180.0], [60.0, -90.0]]])


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 10 ** 6))
def test_route_schedules_replay_without_collision(seed):
    from assignment.scenarios import fully_assigned

    plane = hex_focal_plane(3)
    _, a = fully_assigned(plane, seed=seed)
    result = coordination_supervisor(plane, a, resolution_deg=30, model="routes")
    if result.status == "ok":
        report = replay(plane, result.schedule())
        assert report.collisions == [] and report.at_target
