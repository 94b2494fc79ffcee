"""Concurrent timed plans from a supervisor: safe in continuous geometry, as short as the
order of conflicting neighbours allows, bounded by the longest solo move."""

import numpy as np
import pytest
from hypothesis import given, settings

from models.automata import positioner_automaton
from models.coordination import coordination_supervisor
from models.focal_plane import hex_focal_plane
from models.geometry import joint_speeds_deg_s
from models.plans import replay_plan, timed_plan
from tests.models.strategies import assigned_planes


@settings(max_examples=6, deadline=None)
@given(case=assigned_planes(5, ("oas", "target_based", "optimal"), (30.0, 45.0)))
def test_plans_replay_without_collision_and_end_at_the_targets(case):
    # engine "auto": explicit for the small components, symbolic for the large (the explicit
    # engine alone takes up to 20 s on a clear 4-positioner plane of routes at 30°)
    plane, a, resolution = case
    for model in ("path", "routes"):
        result = coordination_supervisor(plane, a, resolution_deg=resolution, model=model,
                                         engine="auto")
        if result.status != "ok":
            continue
        plan = result.plan()
        report = replay_plan(plane, plan, a.poses)
        assert report.collisions == [] and report.at_target
        assert plan.lower_bound_s - 1e-9 <= plan.duration_s <= plan.sequential_s + 1e-9
        # waiting for colliding states only is never slower than waiting for every event
        # of a conflicting neighbour
        coarse = timed_plan(result.schedule().events, result.automata, result.conflict_pairs)
        assert plan.duration_s <= coarse.duration_s + 1e-9


def test_independent_positioners_move_at_once_and_conflicting_ones_keep_their_order():
    plane = hex_focal_plane(7)
    automata = {i: positioner_automaton(plane, i, (40.0, -120.0), 30.0) for i in (1, 4)}
    events = ["fwd_1", "arrive_1", "fwd_1", "arrive_1", "fwd_4", "arrive_4", "fwd_4",
              "arrive_4"]
    together = timed_plan(events, automata, conflicts=[])
    ordered = timed_plan(events, automata, conflicts=[(1, 4)])
    move = 1.0 * 40.0 / 2 / joint_speeds_deg_s(plane.spec)[0]   # half of alpha's 40°
    move = max(move, 60.0 / 2 / joint_speeds_deg_s(plane.spec)[1])
    assert together.duration_s == pytest.approx(2 * move)
    assert ordered.duration_s == pytest.approx(4 * move)
    assert together.lower_bound_s == ordered.lower_bound_s == pytest.approx(2 * move)
    # positioner 4 starts only when 1 has arrived, in the ordered plan
    assert ordered.knots[4][1, 0] == pytest.approx(2 * move)
    assert np.allclose(ordered.poses_at(ordered.duration_s)[4], (40.0, -120.0))


def test_masks_order_moves_only_where_states_collide():
    plane = hex_focal_plane(7)
    automata = {i: positioner_automaton(plane, i, (40.0, -120.0), 30.0) for i in (1, 4)}
    events = ["fwd_1", "arrive_1", "fwd_1", "arrive_1", "fwd_4", "arrive_4", "fwd_4",
              "arrive_4"]
    shape = (automata[1].automaton.n_states, automata[4].automaton.n_states)
    together = timed_plan(events, automata, conflicts=[])
    ordered = timed_plan(events, automata, conflicts=[(1, 4)])
    nothing = timed_plan(events, automata, [(1, 4)], {(1, 4): np.zeros(shape, dtype=bool)})
    everything = timed_plan(events, automata, [(1, 4)], {(1, 4): np.ones(shape, dtype=bool)})
    assert nothing.duration_s == pytest.approx(together.duration_s)
    assert everything.duration_s == pytest.approx(ordered.duration_s)
    # 4's first move collides with 1's first waypoint only (state 1, left half-way through
    # 1's plan): 4 starts then, not when 1 has arrived
    mask = np.zeros(shape, dtype=bool)
    first_move_of_4 = automata[4].automaton.dst[automata[4].automaton.offsets[0]]
    mask[1, first_move_of_4] = True
    halfway = timed_plan(events, automata, [(1, 4)], {(1, 4): mask})
    move = together.duration_s / 2
    assert halfway.knots[4][1:3, 0] == pytest.approx([move, 2 * move])
    assert halfway.duration_s == pytest.approx(3 * move)


def test_an_impossible_event_is_named():
    plane = hex_focal_plane(2)
    automata = {0: positioner_automaton(plane, 0, (40.0, -120.0), 30.0)}
    with pytest.raises(ValueError, match="event 0 'arrive_0' is not possible"):
        timed_plan(["arrive_0"], automata, [])
    with pytest.raises(ValueError, match="event 0 'fwd_9' belongs to no positioner"):
        timed_plan(["fwd_9"], automata, [])
