"""Routes from the reverse planner for pairs that block on the default routes."""

from unittest import mock

import numpy as np
import pytest

from assignment.scenarios import fully_assigned
from models import hex_focal_plane
from models.coordination import coordination_supervisor
from models.planned_routes import planned_routes, with_planned_routes
from models.plans import replay_plan

pytest.importorskip("dd.cudd")


def test_a_pair_blocked_on_every_default_route_is_coordinated_by_the_planned_routes():
    plane = hex_focal_plane(7)
    _, a = fully_assigned(plane, seed=17)
    default = coordination_supervisor(plane, a, resolution_deg=30, model="routes",
                                      engine="auto")
    assert default.status == "empty" and default.blocking_pairs == [(4, 5)]
    planned = coordination_supervisor(plane, a, resolution_deg=30, model="routes",
                                      engine="auto", routes="planned")
    assert planned.status == "ok" and planned.blocking_pairs == []
    assert planned.states > 0
    # one positioner of the pair has a route more (5: its planned route alone frees the
    # pair, 4's does not); the others have their three at most
    events = {i: {e for e in au.automaton.events if e.startswith("fwd_")}
              for i, au in planned.automata.items()}
    assert [i for i in events if len(events[i]) == 4] == [5]
    assert all(len(events[i]) <= 3 for i in events if i != 5)
    paths = planned_routes(plane, a, positioners=[4, 5])
    for given, status in (([4], "empty"), ([4, 5], "ok")):
        other = coordination_supervisor(plane, a, resolution_deg=30, model="routes",
                                        engine="auto", routes=with_planned_routes(paths, given))
        assert other.status == status
    assert other.states > planned.states           # a route more, more states
    plan = planned.plan()
    report = replay_plan(plane, plan, a.poses)
    assert report.collisions == [] and report.at_target


def test_a_planned_route_joins_home_to_the_target_close_to_the_planners_path():
    plane = hex_focal_plane(7)
    _, a = fully_assigned(plane, seed=17)
    routes = planned_routes(plane, a)
    assert routes
    low, high = np.array(plane.spec.alpha_limits_deg), np.array(plane.spec.beta_limits_deg)
    for i, points in routes.items():
        assert np.allclose(points[0], plane.home_poses[i])
        assert np.allclose(points[-1], a.poses[i])
        assert (points[:, 0] >= low[0] - 1e-9).all() and (points[:, 0] <= low[1] + 1e-9).all()
        assert (points[:, 1] >= high[0] - 1e-9).all() and (points[:, 1] <= high[1] + 1e-9).all()
    with pytest.raises(ValueError, match="tolerance_deg"):
        planned_routes(plane, a, tolerance_deg=0.0)


@pytest.mark.parametrize(("options", "message"), [
    (dict(model="routes", routes="best"), "'planned'"),
    (dict(model="path", routes="planned"), "needs model='routes'"),
    (dict(model="routes", routes="planned", still_poses=np.zeros((7, 2))), "still_poses"),
])
def test_planned_routes_refuse_what_they_cannot_do(options, message):
    plane = hex_focal_plane(7)
    _, a = fully_assigned(plane, seed=0)
    with pytest.raises(ValueError, match=message):
        coordination_supervisor(plane, a, **options)


def test_the_planner_is_run_again_until_it_brings_the_wanted_positioners_once_each():
    """19 positioners, seed 42: the planner's tie order of seed 0 leaves positioner 18 at
    home (seeds 0 and 1 bring 18 of 19; seed 2 brings all). Runs kept across calls are made
    once, and give what fresh runs give."""
    plane = hex_focal_plane(19)
    _, a = fully_assigned(plane, seed=42)
    from models import planned_routes as module
    runs: dict = {}
    with mock.patch.object(module, "_planned_run", wraps=module._planned_run) as made:
        once = planned_routes(plane, a, positioners=[1, 18], attempts=1, runs=runs)
        again = planned_routes(plane, a, positioners=[1, 18], runs=runs)
    assert 1 in once and 18 not in once
    assert {1, 18} <= set(again) and np.allclose(again[18][-1], a.poses[18])
    assert made.call_count == 3 and sorted(runs) == [0, 1, 2]
    fresh = planned_routes(plane, a, positioners=[1, 18])
    assert sorted(fresh) == sorted(again)
    assert all(np.array_equal(again[i], fresh[i]) for i in fresh)
    with pytest.raises(ValueError, match="attempts"):
        planned_routes(plane, a, attempts=0)


def test_a_run_stops_at_the_first_round_that_brings_the_wanted_positioners():
    """7 positioners, seed 13: the planner's run of seed 0 takes two rounds. Wanting one
    that the first round brings, the run stops there with that round's path; wanting one
    that only the second brings, it is made again up to that round, and gives what a fresh
    call gives."""
    from models import planned_routes as module
    from models.hybrid import simulate
    plane = hex_focal_plane(7)
    _, a = fully_assigned(plane, seed=13)
    rounds = []
    simulate(plane, a, seed=0, direction="reverse", record=True,
             on_round=lambda k, home, poses: rounds.append((set(np.flatnonzero(home).tolist()),
                                                            poses)))
    (first, poses), (second, _) = rounds
    early, late = min(first), min(second - first)
    runs: dict = {}
    stopped = planned_routes(plane, a, positioners=[early], runs=runs)
    assert runs[0][1:] == (first, False)
    home = np.asarray(plane.home_poses, float)
    assert stopped.keys() == module._routes(poses, first, home, a, 1.0).keys()
    assert np.array_equal(stopped[early], module._routes(poses, {early}, home, a, 1.0)[early])
    both = planned_routes(plane, a, positioners=[early, late], runs=runs)
    assert runs[0][1:] == (second, False) and {early, late} <= set(both)
    fresh = planned_routes(plane, a, positioners=[early, late])
    assert both.keys() == fresh.keys()
    assert all(np.array_equal(both[i], fresh[i]) for i in fresh)


def test_a_planned_route_once_given_stays_in_the_later_passes():
    """19 positioners, seed 5, 30°: the first planned pass gives 6 its route, the second
    plans others. Were the planner to find 6 another path then (a run made again up to a
    later round can), 6 keeps the route it was given, and the new ones take theirs."""
    from models import coordination
    plane = hex_focal_plane(19)
    _, a = fully_assigned(plane, seed=5)
    real = coordination.planned_routes
    asked: list[list[int]] = []

    def replanned(*args, **kwargs):
        asked.append(sorted(kwargs["positioners"]))
        found = real(*args, **kwargs)
        if len(asked) > 1:     # the later call's paths differ for everyone it brings
            found = {i: np.array([route[0], route[-1]]) for i, route in found.items()}
        return found

    passes = []
    recorded = coordination._coordination

    def record(*args, **kwargs):
        passes.append(args[2])
        return recorded(*args, **kwargs)

    with mock.patch.object(coordination, "planned_routes", replanned), \
            mock.patch.object(coordination, "_coordination", record):
        coordination_supervisor(plane, a, resolution_deg=30, model="routes", engine="auto",
                                routes="planned")
    assert len(asked) >= 2 and 6 not in asked[1] and len(passes) == len(asked) + 1
    home = np.asarray(plane.home_poses, float)

    def routes_of(routes, i):
        return routes(i, home[i], np.asarray(a.poses[i], float))

    first = routes_of(passes[1], 6)[-1]          # (its three default routes, then this)
    assert len(first) > 2 and np.array_equal(routes_of(passes[-1], 6)[-1], first)
    later = [i for i in asked[1] if len(routes_of(passes[2], i)) == 4]
    assert later and all(len(routes_of(passes[2], i)[-1]) == 2 for i in later)


def test_the_planned_pass_reuses_only_what_did_not_change():
    plane = hex_focal_plane(7)
    _, a = fully_assigned(plane, seed=17)
    planned = coordination_supervisor(plane, a, resolution_deg=30, model="routes",
                                      engine="auto", routes="planned")
    routes = with_planned_routes(planned_routes(plane, a, positioners=[4, 5]), [5])
    fresh = coordination_supervisor(plane, a, resolution_deg=30, model="routes",
                                    engine="auto", routes=routes)
    assert (planned.status, planned.states, planned.transitions) == \
        (fresh.status, fresh.states, fresh.transitions)
    assert sorted(planned.collision_masks) == sorted(fresh.collision_masks)
    for pair, mask in fresh.collision_masks.items():
        assert np.array_equal(planned.collision_masks[pair], mask)
    # the second pass measures again only the pairs with the positioner given a planned
    # route (after the trials of the blocking pair with 4's, then 5's planned route alone)
    from models import collisions, coordination
    pairs = [tuple(p) for p in plane.neighbours.tolist()]
    with mock.patch.object(collisions, "collision_mask",     # (one thread: exact counts)
                           wraps=collisions.collision_mask) as measured, \
            mock.patch.object(collisions, "MASK_THREADS", 1):
        coordination_supervisor(plane, a, resolution_deg=30, model="routes", engine="auto",
                                routes="planned")
    touched = [p for p in pairs if 5 in p]
    assert measured.call_count == len(pairs) + 2 + len(touched)
    # and checks again only the conflicting pairs with that positioner (the pair check)
    passes = []
    real = coordination._coordination

    def recorded(*args, **kwargs):
        passes.append(real(*args, **kwargs))
        return passes[-1]

    with mock.patch.object(coordination, "_coordination", recorded), \
            mock.patch.object(coordination, "supcon", wraps=coordination.supcon) as checked:
        coordination_supervisor(plane, a, resolution_deg=30, model="routes", engine="auto",
                                routes="planned")
    first, second = passes
    assert first.blocking_pairs and not second.blocking_pairs
    again = [p for p in second.conflict_pairs if 5 in p]
    assert checked.call_count == len(first.conflict_pairs) + 2 + len(again)
    assert second._clear_pairs == set(second.conflict_pairs)


def _empty_component(positioners, unreached=()):
    from models.coordination import ComponentResult
    return ComponentResult(tuple(positioners), 1, 0, 0, 0.0, "empty", unreached=unreached)


@pytest.mark.parametrize("members, unreached, wanted", [
    (set(), (2,), {1, 2, 3}),            # who never arrives, and its conflicting neighbours
    ({1, 2, 3}, (2,), {0, 1, 2, 3, 4}),  # those planned already: the whole component
    (set(), (), {0, 1, 2, 3, 4}),        # nobody in particular: the whole component
    (set(), (0, 4), {0, 1, 3, 4}),
])
def test_an_empty_component_plans_who_never_arrives_first(members, unreached, wanted):
    from models.coordination import CoordinationResult, _blocked_positioners
    ring = [(0, 1), (1, 2), (2, 3), (3, 4), (0, 4)]
    result = CoordinationResult("empty", "", 0, 0, [_empty_component(range(5), unreached)],
                                {}, conflict_pairs=ring)
    assert _blocked_positioners(result, members) == wanted


def test_a_blocking_pair_is_planned_whatever_the_components():
    from models.coordination import CoordinationResult, _blocked_positioners
    result = CoordinationResult("empty", "", 0, 0, [], {}, blocking_pairs=[(5, 6)],
                                conflict_pairs=[(5, 6)])
    assert _blocked_positioners(result, set()) == {5, 6}


def test_a_blocking_neighbourhood_plans_who_never_arrives_in_it():
    from models.coordination import BlockingGroup, CoordinationResult, _blocked_positioners
    ring = [(0, 1), (1, 2), (2, 3), (3, 4), (0, 4), (4, 5)]
    group = BlockingGroup((0, 1, 4), unreached=(4,))   # 4's neighbours outside it: not its
    result = CoordinationResult("empty", "", 0, 0, [], {}, conflict_pairs=ring,
                                blocking_groups=[group])
    assert _blocked_positioners(result, set()) == {0, 4}
    assert _blocked_positioners(result, {0, 4}) == {0, 1, 4}
