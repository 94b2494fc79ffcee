"""Positioner automata, collision specifications and coordination supervisors."""

import dataclasses
import math
from unittest import mock

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from assignment import Assignment
from assignment.scenarios import fully_assigned
from models import FocalPlane, Targets, clearance, collisions, hex_focal_plane
from models.automata import (
    one_phase_abstraction,
    positioner_automaton,
    sweep_samples,
)
from models.collisions import (
    REFINE_FACTOR,
    REFINE_LEVELS,
    STANDING_LEVELS,
    collision_mask,
    collision_masks,
    collision_spec,
    obstacle_mask,
    obstacle_spec,
)
from models.coordination import Schedule, coordination_supervisor, replay
from models.geometry import arm_segments
from models.plans import replay_plan
from supervisor import (
    Automaton,
    is_controllable,
    is_nonblocking,
    language_equal,
    supcon,
    supreduce,
    sync,
)
from tests.models.strategies import assigned_planes

PAIR = FocalPlane([[0.0, 0.0], [25.0, 0.0]])


def pair_assignment(xy0, xy1):
    return Assignment.from_pairs(PAIR, Targets([xy0, xy1]), [(0, 0), (1, 1)])


# -- the two-phase path model --------------------------------------------------------------

def test_path_automaton_has_waypoints_and_two_phase_moves():
    plane = hex_focal_plane(7)
    p = positioner_automaton(plane, 3, (60.0, -90.0), resolution_deg=15)
    a = p.automaton
    k = 6                                   # max(|60 - 0|, |-90 + 180|) / 15
    assert (a.n_states, a.n_transitions) == (3 * k + 1, 4 * k)
    assert set(a.controllable_events) == {"fwd_3", "back_3"}
    assert a.uncontrollable_events == ("arrive_3",)
    assert a.init == 0 and np.flatnonzero(a.marked).tolist() == [k]
    assert np.allclose(p.waypoints[0], [0, -180]) and np.allclose(p.waypoints[-1], [60, -90])
    assert np.allclose(np.diff(p.waypoints, axis=0), [10.0, 15.0])


def test_sweep_samples_are_closer_than_the_step():
    p = positioner_automaton(hex_focal_plane(1), 0, (90.0, -30.0), resolution_deg=20)
    from models.geometry import forward_kinematics
    for region in range(p.waypoints.shape[0], p.n_regions):
        samples = p.region_samples(region)
        _, tips = forward_kinematics(p.spec, p.center_mm, samples[:, 0], samples[:, 1])
        assert np.hypot(*np.diff(tips, axis=0).T).max() <= p.step_mm + 1e-12
        assert p.step_mm < p.spec.safety_mm          # the tip moves less than the margin


@pytest.mark.parametrize("kwargs, message", [
    (dict(i=5), "positioner 5 is not in 0..1"),
    (dict(resolution_deg=0), "resolution_deg must be a positive"),
    (dict(resolution_deg=-5.0), "resolution_deg must be a positive"),
    (dict(resolution_deg=360.0), "no path could have an intermediate waypoint"),
    (dict(target_pose=(0.0, 170.0)), "beta 170.000° is outside the joint limits"),
    (dict(target_pose=(np.nan, 0.0)), "target pose must be finite"),
    (dict(model="spline"), "unknown positioner model"),
])
def test_bad_automaton_arguments_are_value_errors(kwargs, message):
    args = dict(i=0, target_pose=(30.0, -60.0), resolution_deg=15.0, model="path")
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        positioner_automaton(PAIR, args["i"], args["target_pose"], args["resolution_deg"],
                             args["model"])


def test_assignment_to_an_unreachable_target_is_refused():
    with pytest.raises(ValueError, match="not reachable"):
        pair_assignment([0.0, 3.0], [40.0, 0.0])          # dead zone of positioner 0


# -- two positioners whose paths cross -------------------------------------------------------

CROSSING = ([-3.38, -10.73], [14.52, -3.05], 18.73)
WIDE = FocalPlane(PAIR.centers, dataclasses.replace(PAIR.spec, safety_mm=0.65))
"""The pair with a 1.3 mm collision distance: CROSSING's home of positioner 0 and target of
positioner 1 are 1.198 mm apart (exact capsules), every other pair of waypoints 1.79 mm or
more."""


def test_crossing_pair_forbids_exactly_the_colliding_interleavings():
    """Each positioner has k = 2 steps: 7 states (waypoints 0, 1, 2; moving 3: 0→1, 4: 1→2,
    5: 1→0, 6: 2→1). Positioner 0 at or next to home (0, 3, 5) collides with positioner 1 at
    or next to its target (2, 4, 6): 9 of the 49 state pairs. Counted by hand: 40 states;
    A's 8 transitions with B in {0, 1, 3, 5} (32), and the 4 of them that stay out of
    {0, 3, 5} with B in {2, 4, 6} (12): 44, and as many of B's: 88. No arrival enters a
    forbidden pair from an allowed one, and from every allowed pair positioner 0 can reach
    waypoint 1 first: the supervisor is the whole specification."""
    xy0, xy1, resolution = CROSSING
    a = Assignment.from_pairs(WIDE, Targets([xy0, xy1]), [(0, 0), (1, 1)])
    p0 = positioner_automaton(WIDE, 0, a.poses[0], resolution)
    p1 = positioner_automaton(WIDE, 1, a.poses[1], resolution)
    assert p0.automaton.n_states == p1.automaton.n_states == 7
    mask = collision_mask(p0, p1)
    forbidden = sorted((r, s) for r in (0, 3, 5) for s in (2, 4, 6))
    assert sorted(map(tuple, np.argwhere(mask).tolist())) == forbidden
    spec = collision_spec(WIDE, 0, 1, p0, p1)
    assert (spec.n_states, spec.n_transitions) == (40, 88)
    result = coordination_supervisor(WIDE, a, resolution_deg=resolution)
    assert result.status == "ok" and (result.states, result.transitions) == (40, 88)
    sup = result.components[0].supervisor
    pairs = {tuple(t[:2]) for t in sup.state_tuples().tolist()}
    assert not pairs & set(forbidden)
    report = replay(WIDE, result.schedule())
    assert report.collisions == [] and report.at_target


def reachable_free_configurations(automata, masks):
    """Breadth-first search, in plain Python, of the product states reachable through
    collision-free states only (masks[(i, j)] is the collision matrix of automata i < j)."""
    keys = sorted(automata)
    start = tuple(automata[i].automaton.init for i in keys)
    successors = {i: {} for i in keys}
    for i in keys:
        a = automata[i].automaton
        for s, _, d in a.transitions():
            successors[i].setdefault(a.state_index(s) if not isinstance(s, int) else s,
                                     []).append(d)

    def free(state):
        return not any(masks[(keys[x], keys[y])][state[x], state[y]]
                       for x in range(len(keys)) for y in range(x + 1, len(keys))
                       if (keys[x], keys[y]) in masks)

    seen, frontier = {start}, [start]
    while frontier:
        nxt = []
        for state in frontier:
            for x, i in enumerate(keys):
                for d in successors[i].get(state[x], []):
                    new = state[:x] + (d,) + state[x + 1:]
                    if new not in seen and free(new):
                        seen.add(new)
                        nxt.append(new)
        frontier = nxt
    return seen


@settings(max_examples=25)
@given(st.integers(0, 10 ** 6), st.sampled_from([30.0, 40.0]))
def test_pair_supervisor_is_every_reachable_collision_free_configuration(seed, resolution):
    """With back moves, every configuration reached through collision-free states can undo its
    moves, so nothing reachable blocks: the supervisor is the reachable free product."""
    field, a = fully_assigned(PAIR, seed=seed)
    result = coordination_supervisor(PAIR, a, resolution_deg=resolution)
    if result.status != "ok" or len(result.components) != 1:
        return
    automata = result.automata
    masks = {(0, 1): collision_mask(automata[0], automata[1])}
    expected = reachable_free_configurations(automata, masks)
    sup = result.components[0].supervisor
    got = {tuple(t[:2]) for t in sup.state_tuples().tolist()}
    assert got == expected


# -- monolithic against components --------------------------------------------------------

@pytest.mark.parametrize("n, seed", [(2, 0), (3, 1), (4, 2), (5, 3), (6, 4), (7, 5), (7, 6)])
def test_monolithic_supervisor_equals_the_product_of_components(n, seed):
    plane = hex_focal_plane(n)
    field, a = fully_assigned(plane, seed=seed)
    resolution = 90.0 if n >= 6 else 40.0
    result = coordination_supervisor(plane, a, resolution_deg=resolution)
    automata = result.automata
    plants = [automata[i].automaton for i in sorted(automata)]
    specs = []
    for i, j in plane.neighbours.tolist():
        mask = collision_mask(automata[i], automata[j])
        if mask.any():
            specs.append(collision_spec(plane, i, j, automata[i], automata[j], mask))
    monolithic = supcon(plants, specs, max_states=5_000_000) if specs else sync(*plants)
    if result.status == "ok":
        assert (monolithic.n_states, monolithic.n_transitions) == (result.states,
                                                                    result.transitions)
        assert result.states == math.prod(c.states for c in result.components)
    else:
        assert result.status == "empty" and monolithic.n_states == 0


# -- what the two phases buy ------------------------------------------------------------------

def test_two_phase_model_forbids_what_the_one_phase_abstraction_lets_collide():
    """The one-phase abstraction (waypoints only, every move a single controllable event, the
    collision check on waypoint pairs) has a supervisor here, but its coordination sweeps an
    arm through the neighbour: replayed in continuous geometry, it collides. In the two-phase
    model a move is a state occupying its swept region and, once started (controllable
    ``fwd``/``back``), it completes on its own (uncontrollable ``arrive``): the supervisor must
    refuse to start a move whose sweep meets the neighbour, and here none remains — the
    two-phase supervisor is empty (smaller than the one-phase one), which is the truth."""
    a = pair_assignment([6.14, 16.97], [11.48, 7.75])
    result = coordination_supervisor(PAIR, a, resolution_deg=30)
    assert result.status == "empty"
    p0, p1 = (positioner_automaton(PAIR, i, a.poses[i], 30) for i in (0, 1))
    w0, w1 = p0.waypoints.shape[0], p1.waypoints.shape[0]
    at_waypoints = collision_mask(p0, p1)[:w0, :w1]
    one0, one1 = one_phase_abstraction(p0), one_phase_abstraction(p1)
    product = sync(one0, one1)
    pairs = product.state_tuples()
    spec = product.restrict(~at_waypoints[pairs[:, 0], pairs[:, 1]])
    one_phase = supcon([one0, one1], spec)
    assert one_phase.n_states > 0
    # its schedule, moves expanded into their two phases, collides when replayed
    from supervisor.reachability import shortest_accepted_string
    events = []
    for step in shortest_accepted_string(one_phase):
        kind, i = step.rsplit("_", 1)
        events += [("fwd_" if kind == "step_fwd" else "back_") + i, f"arrive_{i}"]
    report = replay(PAIR, Schedule(events, {0: p0, 1: p1}))
    assert report.at_target and report.collisions


def with_controllable_arrivals(automaton: Automaton) -> Automaton:
    return Automaton(automaton.n_states, automaton.events, np.ones(len(automaton.events), bool),
                     automaton.src, automaton.event, automaton.dst, automaton.marked,
                     automaton.init, presorted=True, check=False)


@settings(max_examples=20)
@given(st.integers(0, 10 ** 6))
def test_uncontrollable_arrivals_never_shrink_the_path_model_supervisor(seed):
    """Why the supervisor is the reachable free product (docs/coordination.md): a moving state
    occupies its whole sweep, so an arrival never enters a colliding state, and back moves
    let every reachable configuration retrace its way home; so no state is ever removed for
    controllability — making ``arrive`` controllable gives the same supervisor."""
    plane = hex_focal_plane(3)
    field, a = fully_assigned(plane, seed=seed)
    result = coordination_supervisor(plane, a, resolution_deg=40)
    automata = result.automata
    plants = [automata[i].automaton for i in sorted(automata)]
    specs = [collision_spec(plane, i, j, automata[i], automata[j])
             for i, j in plane.neighbours.tolist()]
    two_phase = supcon(plants, specs)
    relaxed = supcon([with_controllable_arrivals(p) for p in plants],
                     [with_controllable_arrivals(s) for s in specs])
    assert (two_phase.n_states, two_phase.n_transitions) == (relaxed.n_states,
                                                              relaxed.n_transitions)


# -- the properties on random planes ----------------------------------------------------------

def exact_state_clearance(plane, p, q, step_mm=0.1):
    """Minimum exact capsule clearance between every state of automaton p and of q."""
    spec = plane.spec
    out = np.empty((p.n_regions, q.n_regions))
    samples_p = [sweep_samples(spec, *(p.waypoints[list(p.segments[r - p.waypoints.shape[0]])]),
                               step_mm) if r >= p.waypoints.shape[0] else p.waypoints[r][None]
                 for r in range(p.n_regions)]
    samples_q = [sweep_samples(spec, *(q.waypoints[list(q.segments[r - q.waypoints.shape[0]])]),
                               step_mm) if r >= q.waypoints.shape[0] else q.waypoints[r][None]
                 for r in range(q.n_regions)]
    for r, sp in enumerate(samples_p):
        for s, sq in enumerate(samples_q):
            out[r, s] = np.min(clearance(spec, plane.centers[p.positioner], sp[:, None],
                                         plane.centers[q.positioner], sq[None, :]))
    return out[np.ix_(p.state_region, q.state_region)]


def scenarios():
    return assigned_planes(4, ["oas", "random", "target_based"], [30.0, 40.0, 50.0])


@settings(max_examples=30)
@given(scenarios())
def test_supervisor_is_controllable_nonblocking_collision_free_and_replays_clean(case):
    plane, a, resolution = case
    result = coordination_supervisor(plane, a, resolution_deg=resolution)
    assert result.status in ("ok", "empty")
    if result.status != "ok":
        assert result.reason
        return
    automata = result.automata
    for component in result.components:
        group, sup = component.positioners, component.supervisor
        plant = [automata[i].automaton for i in group]
        assert is_controllable(plant, sup) and is_nonblocking(sup)
        states = sup.state_tuples()[:, :len(group)]
        for x, i in enumerate(group):
            for y, j in enumerate(group):
                if i < j and j in plane.neighbours_of(i):
                    gap = exact_state_clearance(plane, automata[i], automata[j])
                    assert gap[states[:, x], states[:, y]].min() >= 2 * plane.spec.safety_mm
    report = replay(plane, result.schedule())
    assert report.collisions == [] and report.at_target


# -- statuses ---------------------------------------------------------------------------------

def test_target_pose_colliding_with_a_static_neighbour_gives_empty_with_the_reason():
    field = Targets([[20.0, 1.0]])          # positioner 0's ferrule over positioner 1's body
    a = Assignment.from_pairs(PAIR, field, [(0, 0)])
    result = coordination_supervisor(PAIR, a, resolution_deg=15)
    assert result.status == "empty" and result.states == 0
    assert "target pose of positioner 0 collides with static neighbour 1" in result.reason
    with pytest.raises(ValueError, match="no schedule"):
        result.schedule()


def test_colliding_target_poses_give_empty_with_the_reason():
    a = pair_assignment([12.0, 0.5], [13.0, -0.5])
    result = coordination_supervisor(PAIR, a, resolution_deg=15)
    assert result.status == "empty"
    assert "target poses of positioners 0 and 1 collide" in result.reason


def test_over_the_state_limit_is_a_status_naming_the_component():
    xy0, xy1, resolution = CROSSING
    a = Assignment.from_pairs(WIDE, Targets([xy0, xy1]), [(0, 0), (1, 1)])
    result = coordination_supervisor(WIDE, a, resolution_deg=resolution, max_states=10,
                                     witness=False)
    assert result.status == "over_limit" and "component of positioners [0, 1]" in result.reason
    assert result.components[0].status == "over_limit"
    # with the witness search (the default), the same limit answers "nonempty", and the
    # witness is a schedule of the exact supervisor that replays clean
    found = coordination_supervisor(WIDE, a, resolution_deg=resolution, max_states=10)
    exact = coordination_supervisor(WIDE, a, resolution_deg=resolution)
    assert (found.status, found.states, exact.status) == ("nonempty", 0, "ok")
    assert "max_states=10" in found.reason and "size is unknown" in found.reason
    assert exact.components[0].supervisor.accepts(found.schedule().events)
    assert replay(WIDE, found.schedule()).collisions == []


def test_unassigned_plane_has_the_one_state_supervisor():
    a = Assignment.from_pairs(PAIR, Targets(np.zeros((0, 2))), [])
    result = coordination_supervisor(PAIR, a)
    assert (result.status, result.states, result.transitions) == ("ok", 1, 0)
    assert list(result.schedule()) == []


def test_grid_model_supervisor_is_controllable_and_replays_clean():
    xy0, xy1, _ = CROSSING
    a = pair_assignment(xy0, xy1)
    result = coordination_supervisor(PAIR, a, resolution_deg=30, model="grid")
    assert result.status == "ok"
    sup = result.components[0].supervisor
    plant = [result.automata[i].automaton for i in (0, 1)]
    assert is_controllable(plant, sup) and is_nonblocking(sup)
    report = replay(PAIR, result.schedule())
    assert report.collisions == [] and report.at_target


def test_obstacle_spec_keeps_the_states_clear_of_the_static_neighbour():
    a = Assignment.from_pairs(PAIR, Targets([[12.0, 3.0]]), [(0, 0)])
    p0 = positioner_automaton(PAIR, 0, a.poses[0], 10)
    spec = obstacle_spec(PAIR, 0, p0, [1])
    assert 0 < spec.n_states <= p0.automaton.n_states


def _capsules(p, subdivide=1, regions=None):
    """Every region's capsules (or those of ``regions``) with its sweep's samples subdivided
    ``subdivide`` times (built from the waypoints, not by the automaton): segments, radii,
    labels."""
    spec, w = p.spec, p.waypoints.shape[0]
    poses, pads, labels = [], [], []
    for r in (range(p.n_regions) if regions is None else np.unique(regions).tolist()):
        if r < w:
            poses.append(p.waypoints[r][None])
            pads.append(0.0)
        else:
            start, end = p.waypoints[list(p.segments[r - w])]
            n = p.region_samples(r).shape[0] - 1
            poses.append(start + np.linspace(0, 1, n * subdivide + 1)[:, None] * (end - start))
            pads.append(p.step_mm / subdivide / 2)
        labels.append(np.full(poses[-1].shape[0], r))
    if not poses:
        return np.zeros((0, 2, 2)), np.zeros(0), np.zeros(0, dtype=np.int64)
    counts = [q.shape[0] for q in poses]
    pose = np.concatenate(poses)
    arms = list(spec.colliding_arms)
    segments = arm_segments(spec, p.center_mm, pose[:, 0], pose[:, 1])[:, arms]
    width = np.array([spec.w1_mm, spec.w2_mm])[arms] / 2 + spec.safety_mm
    radius = width[None, :] + np.repeat(pads, counts)[:, None]
    return (segments.reshape(-1, 2, 2), radius.reshape(-1),
            np.repeat(np.concatenate(labels), len(arms)))


def _all_pairs_hits(capsules_a, capsules_b, shape):
    """Region hits of every capsule pair closer than their radii add up to, by GEOS's
    distance (shapely ``dwithin``: no segment kernel of ours, no bounds), one STRtree query
    per pair of radii."""
    (sa, ra, la), (sb, rb, lb) = capsules_a, capsules_b
    lines_a, lines_b = shapely.linestrings(sa), shapely.linestrings(sb)
    hits = np.zeros(shape, dtype=bool)
    for radius_b in np.unique(rb):
        in_b = np.flatnonzero(rb == radius_b)
        tree = shapely.STRtree(lines_b[in_b])
        for radius_a in np.unique(ra):
            in_a = np.flatnonzero(ra == radius_a)
            a, b = tree.query(lines_a[in_a], predicate="dwithin", distance=radius_a + radius_b)
            hits[la[in_a[a]], lb[in_b[b]]] = True
    return hits


def _all_pairs_mask(p0, p1):
    """The collision mask from every capsule pair at the automata's sampling."""
    hits = _all_pairs_hits(_capsules(p0), _capsules(p1), (p0.n_regions, p1.n_regions))
    return hits[np.ix_(p0.state_region, p1.state_region)]


def _region_arms(capsules):
    """Each (region, arm) as one GEOS MultiLineString of its centre lines, its radius (one
    per group) and its region."""
    segments, radius, labels = capsules
    key = labels * 2 + np.arange(labels.size) % 2
    order = np.argsort(key, kind="stable")
    keys, starts = np.unique(key[order], return_index=True)
    parts = np.split(order, starts[1:])
    lines = np.array([shapely.MultiLineString(list(segments[p])) for p in parts], dtype=object)
    return lines, np.array([radius[p[0]] for p in parts]), keys // 2


def _fine_mask_where(p0, p1, candidates, subdivide):
    """The collision mask with the sweeps subdivided ``subdivide`` times, by GEOS distances
    between (region, arm) groups, for the region pairs ``candidates`` (False elsewhere)."""
    # the coarse samples are fine samples: those meeting at the fine padding are fine hits
    hits = _all_pairs_hits(_padded(p0, subdivide), _padded(p1, subdivide), candidates.shape)
    hits &= candidates
    rows, columns = np.nonzero(candidates & ~hits)
    if rows.size == 0:
        return hits[np.ix_(p0.state_region, p1.state_region)]
    lines_a, radius_a, region_a = _region_arms(_capsules(p0, subdivide, rows))
    lines_b, radius_b, region_b = _region_arms(_capsules(p1, subdivide, columns))
    a, b = np.nonzero((candidates & ~hits)[region_a][:, region_b])
    near = shapely.distance(lines_a[a], lines_b[b]) < radius_a[a] + radius_b[b]
    hits[region_a[a[near]], region_b[b[near]]] = True
    return hits[np.ix_(p0.state_region, p1.state_region)]


def _padded(p, subdivide):
    """The coarse capsules, sweeps padded as at ``subdivide`` times finer sampling."""
    segments, radius, labels = _capsules(p)
    swept = labels >= p.waypoints.shape[0]
    return segments, radius - swept * p.step_mm / 2 * (1 - 1 / subdivide), labels


def _polygon_mask(p0, p1):
    """Region hits by shapely polygon intersection (the independent model)."""
    (pa, la), (pb, lb) = p0.region_parts, p1.region_parts
    hits = np.zeros((p0.n_regions, p1.n_regions), dtype=bool)
    a, b = shapely.STRtree(pb).query(pa, predicate="intersects")
    hits[la[a], lb[b]] = True
    return hits[np.ix_(p0.state_region, p1.state_region)]


# the grid at 30° costs 8 s an example (51 x 149 regions, every oracle pair): only at 45°
MASK_CASES = [("grid", 45.0), ("path", 30.0), ("path", 45.0), ("routes", 30.0),
              ("routes", 45.0)]


@settings(max_examples=8, deadline=None)
@given(st.floats(-170, 170), st.floats(-170, 140), st.floats(-170, 170), st.floats(-170, 140),
       st.sampled_from(MASK_CASES))
def test_collision_mask_equals_every_capsule_pair_at_the_finer_sampling(a0, b0, a1, b1, case):
    model, resolution = case
    p0 = positioner_automaton(PAIR, 0, (a0, b0), resolution, model=model)
    p1 = positioner_automaton(PAIR, 1, (a1, b1), resolution, model=model)
    with mock.patch.multiple(collisions, REFINE_LEVELS=1, STANDING_LEVELS=1):
        mask = collision_mask(p0, p1)
    hits = _all_pairs_hits(_capsules(p0), _capsules(p1), (p0.n_regions, p1.n_regions))
    coarse = hits[np.ix_(p0.state_region, p1.state_region)]
    assert not (mask & ~coarse).any()
    # fine capsules lie inside coarse ones (test_finer_capsules_lie_inside_their_coarse_one):
    # the fine test can only hit where the coarse one does
    assert (mask == _fine_mask_where(p0, p1, hits, REFINE_FACTOR)).all()
    # the polygons are inscribed in the capsules (at most 0.005 mm inside): every polygon hit
    # is a coarse capsule hit
    assert not (_polygon_mask(p0, p1) & ~coarse).any()


def _swept(p):
    """Which regions of automaton ``p`` are sweeps."""
    return np.arange(p.n_regions) >= p.waypoints.shape[0]


@settings(max_examples=8, deadline=None)    # the fine oracles cost seconds an example
@given(st.floats(-170, 170), st.floats(-170, 140), st.floats(-170, 170), st.floats(-170, 140))
def test_every_level_of_the_mask_equals_its_sampling(a0, b0, a1, b1):
    """The levels give the answer of sampling REFINE_FACTOR ** REFINE_LEVELS times finer
    where both regions are sweeps, REFINE_FACTOR ** STANDING_LEVELS times where one stands
    (path model at 45°: few regions, since the oracle compares every fine segment)."""
    p0 = positioner_automaton(PAIR, 0, (a0, b0), 45.0, model="path")
    p1 = positioner_automaton(PAIR, 1, (a1, b1), 45.0, model="path")
    hits = _all_pairs_hits(_capsules(p0), _capsules(p1), (p0.n_regions, p1.n_regions))
    both = _swept(p0)[:, None] & _swept(p1)[None, :]
    moving = _fine_mask_where(p0, p1, hits & both, REFINE_FACTOR ** REFINE_LEVELS)
    standing = _fine_mask_where(p0, p1, hits & ~both, REFINE_FACTOR ** STANDING_LEVELS)
    assert (collision_mask(p0, p1) == (moving | standing)).all()


@settings(max_examples=6, deadline=None)
@given(st.floats(-170, 170), st.floats(-170, 140), st.floats(-170, 170), st.floats(-170, 140),
       st.integers(1, 40))
def test_the_levels_in_small_chunks_give_the_same_mask(a0, b0, a1, b1, chunk):
    """The fine levels go depth first, ``_CHUNK`` capsule pairs at a time (bounded memory):
    any chunk size gives the same mask."""
    p0 = positioner_automaton(PAIR, 0, (a0, b0), 45.0, model="routes")
    p1 = positioner_automaton(PAIR, 1, (a1, b1), 45.0, model="routes")
    whole = collision_mask(p0, p1)
    with mock.patch.object(collisions, "_CHUNK", chunk):
        assert np.array_equal(collision_mask(p0, p1), whole)


@settings(max_examples=5, deadline=None)
@given(st.integers(0, 2**16), st.integers(1, 4))
def test_masks_measured_by_threads_are_each_the_mask_alone(seed, threads):
    """A plane's masks measured together, by any number of threads sharing the automata,
    are the masks measured one at a time, in the pairs' order."""
    plane = hex_focal_plane(7)
    _, a = fully_assigned(plane, seed=seed)
    automata = [positioner_automaton(plane, i, a.poses[i], 30.0, model="routes")
                for i in range(7)]
    pairs = [(automata[i], automata[j]) for i, j in plane.neighbours.tolist()]
    alone = [collision_mask(p, q) for p, q in pairs]
    together = collision_masks(pairs, threads=threads)
    assert len(together) == len(alone)
    assert all(np.array_equal(x, y) for x, y in zip(together, alone))


def test_masks_need_a_thread():
    with pytest.raises(ValueError, match="threads must be at least 1, got 0"):
        collision_masks([], threads=0)


@settings(max_examples=40, deadline=None)
@given(st.floats(-170, 170), st.floats(-170, 140), st.sampled_from(["grid", "routes"]),
       st.sampled_from([20.0, 45.0]), st.sampled_from([1, 3, 5, 7]), st.integers(0, 2**32 - 1))
def test_finer_capsules_lie_inside_their_coarse_one(a0, b0, model, resolution, subdivide,
                                                    seed):
    p0 = positioner_automaton(PAIR, 0, (a0, b0), resolution, model=model)
    segments, radius, _ = p0.region_capsules
    index = np.random.default_rng(seed).choice(radius.size, min(radius.size, 200),
                                               replace=False)
    fine, fine_radius = p0.finer_capsules(index, subdivide)
    coarse = shapely.linestrings(segments[index])
    # a capsule lies inside another iff its segment's ends lie within the radii's difference
    for end in (0, 1):
        points = shapely.points(fine[:, :, end])
        gap = shapely.distance(points, coarse[:, None])
        assert (gap <= (radius[index] - fine_radius)[:, None] + 1e-9).all()
    assert (fine_radius <= radius[index]).all()
    # a level further: around fine offset o, the offsets 3 o - 1 … 3 o + 1 of a 3 × finer one
    offsets = np.repeat(np.arange(-(subdivide // 2), subdivide // 2 + 1), index.size)
    finer, finer_radius = p0.finer_capsules(np.tile(index, subdivide), 3 * subdivide,
                                            (offsets * 3)[:, None] + np.arange(-1, 2))
    parent = shapely.linestrings(fine.transpose(1, 0, 2, 3).reshape(-1, 2, 2))
    for end in (0, 1):
        gap = shapely.distance(shapely.points(finer[:, :, end]), parent[:, None])
        assert (gap <= (np.tile(fine_radius, subdivide) - finer_radius)[:, None] + 1e-9).all()


@settings(max_examples=6, deadline=None)
@given(st.floats(-170, 170), st.floats(-170, 140), st.sampled_from(["grid", "routes"]),
       st.sampled_from([30.0, 45.0]))
def test_obstacle_mask_equals_every_capsule_pair_at_the_finer_sampling(a0, b0, model,
                                                                       resolution):
    p0 = positioner_automaton(PAIR, 0, (a0, b0), resolution, model=model)
    home = positioner_automaton(PAIR, 1, PAIR.home_poses[1], resolution)   # one waypoint
    segments, radius, _ = _capsules(home)
    static = (segments, radius, np.zeros(radius.size, dtype=np.int64))
    coarse = _all_pairs_hits(_capsules(p0), static, (p0.n_regions, 1))
    finest = REFINE_FACTOR ** STANDING_LEVELS     # a sweep against a standing neighbour
    hits = _all_pairs_hits(_capsules(p0, finest, np.flatnonzero(coarse[:, 0])), static,
                           (p0.n_regions, 1))
    assert (obstacle_mask(PAIR, p0, [1]) == hits[p0.state_region, 0]).all()


def test_finer_capsules_need_an_odd_subdivision():
    p0 = positioner_automaton(PAIR, 0, (30.0, 60.0), 20.0, model="path")
    with pytest.raises(ValueError, match="odd"):
        p0.finer_capsules(np.arange(2), 4)


# -- reduced supervisors ----------------------------------------------------------------------

@pytest.mark.parametrize("n, seed", [(3, 1), (4, 2), (5, 3)])
def test_reduced_component_supervisors_control_the_same_closed_loop(n, seed):
    plane = hex_focal_plane(n)
    field, a = fully_assigned(plane, seed=seed)
    result = coordination_supervisor(plane, a, resolution_deg=60.0)
    if result.status != "ok":
        assert result.reduced_states() is None
        return
    reduced = result.reduced_states()
    assert reduced is not None and 0 < reduced <= result.modular_states
    assert result.reduced_states(up_to=0) is None          # too large: not reduced
    for c in result.components:
        plants = [result.automata[i].automaton for i in c.positioners]
        small = supreduce(plants, c.supervisor)
        assert language_equal(sync(*plants, small), c.supervisor)


def test_a_pair_blocked_only_by_the_coarse_sweep_padding_is_coordinated():
    # two neighbours of a fully assigned 37-positioner plane (seed 0, positioners 7 and 8)
    # whose targets are 1.12 mm apart: at the automata's sampling (half the safety margin)
    # a sweep's padding makes the pair touch near its targets, at the finer one it has a
    # coordination
    plane = FocalPlane([[-25.0, 43.30127018922193], [0.0, 43.30127018922193]])
    field = Targets([[-18.850434772292225, 36.33003438849519],
                     [-18.42284444510778, 46.04589330155737]])
    a = Assignment.from_pairs(plane, field, [(0, 0), (1, 1)])
    p, q = (positioner_automaton(plane, i, a.poses[i], 15.0, "routes") for i in (0, 1))
    coarse = _all_pairs_mask(p, q)
    assert supcon([p.automaton, q.automaton], [], exclusions=[(0, 1, coarse)]).n_states == 0
    result = coordination_supervisor(plane, a, model="routes")
    assert result.status == "ok" and result.blocking_pairs == []
    allowed = ~result.collision_masks[(0, 1)]        # still conservative, by exact capsules
    assert exact_state_clearance(plane, p, q)[allowed].min() >= \
        2 * plane.spec.safety_mm
    assert replay(plane, result.schedule()).collisions == []
    timed = result.plan()
    assert replay_plan(plane, timed, a.poses).collisions == []


def test_an_arrival_next_to_a_standing_neighbour_is_decided_finer():
    # two neighbours of a fully assigned 19-positioner plane (seed 44, positioners 1 and 2)
    # whose targets are 0.0026 mm clear of the collision distance: as sampled 25 times finer
    # (padding 0.005 mm) the last arrival touches the neighbour standing at its target, on
    # every route; STANDING_LEVELS decides a sweep against a waypoint 625 times finer
    plane = FocalPlane([[-12.5, 21.650635094610966], [12.5, 21.650635094610966]])
    field = Targets([[-5.661323671134223, 10.56329395565116],
                     [-1.2585951332954313, 23.569265072495956]])
    a = Assignment.from_pairs(plane, field, [(0, 0), (1, 1)])
    gap = clearance(plane.spec, plane.centers[0], a.poses[0], plane.centers[1], a.poses[1])
    assert 0 < gap - 2 * plane.spec.safety_mm < 0.005
    with mock.patch.object(collisions, "STANDING_LEVELS", REFINE_LEVELS):
        coarse = coordination_supervisor(plane, a, model="routes")
    assert coarse.status == "empty" and coarse.blocking_pairs == [(0, 1)]
    result = coordination_supervisor(plane, a, model="routes")
    assert result.status == "ok" and result.states > 0
    p, q = (result.automata[i] for i in (0, 1))
    allowed = ~result.collision_masks[(0, 1)]
    assert exact_state_clearance(plane, p, q)[allowed].min() >= \
        2 * plane.spec.safety_mm
    timed = result.plan()
    assert replay_plan(plane, timed, a.poses).collisions == []


@settings(max_examples=60, deadline=None)
@given(st.floats(-170, 170), st.floats(-170, 140), st.floats(-170, 170),
       st.floats(1e-6, 1e-3), st.sampled_from([-1.0, 1.0]))
def test_two_poses_collide_in_the_mask_exactly_as_the_geometry_says(a0, b0, a1, size, sign):
    """Waypoint against waypoint, the mask is the exact test (no tolerance), also a
    micrometre from contact: positioner 1's beta is moved until the clearance is
    2·safety_mm plus ``slack`` (exact contact itself is a rounding tie)."""
    slack = sign * size
    from scipy.optimize import brentq

    from models.geometry import collides
    spec = PAIR.spec
    gap = lambda b1: float(clearance(spec, PAIR.centers[0], (a0, b0), PAIR.centers[1],  # noqa: E731
                                     (a1, b1))) - 2 * spec.safety_mm - slack
    betas = np.linspace(*spec.beta_limits_deg, 200)
    values = np.array([gap(b) for b in betas])
    change = np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))
    b1 = brentq(gap, betas[change[0]], betas[change[0] + 1], xtol=1e-12) if change.size \
        else float(betas[0])
    p0 = positioner_automaton(PAIR, 0, (a0, b0), 45.0)
    p1 = positioner_automaton(PAIR, 1, (a1, b1), 45.0)
    truth = bool(collides(spec, PAIR.centers[0], (a0, b0), PAIR.centers[1], (a1, b1)))
    assert collision_mask(p0, p1)[p0.target_state, p1.target_state] == truth
