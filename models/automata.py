"""Positioner automata: a positioner's motion from home to its target as a discrete-event system.

The "path" model: the joint-space straight line from the home pose to the target
pose is cut into ``k`` equal steps (``k = ceil(max(|Δα|, |Δβ|) / resolution_deg)``), giving
waypoints ``w_0 = home, …, w_k = target`` (a move shorter than the resolution is one step).
Moves have two phases, so that controllability is
real: at a waypoint the supervisor may start a move forward (``fwd_i``) or
back (``back_i``), both controllable; the move then completes on its own
(``arrive_i``, uncontrollable). A moving state occupies the region the arms sweep between its
two waypoints. States: waypoint ``j`` is state ``j``; moving forward from ``j`` is state
``k + 1 + j``; moving back from ``j + 1`` is state ``2k + 1 + j``. Initial state: home;
marked: the target.

The "grid" model (small studies): waypoints on the grid of the joint-space box between home
and target, moves along either joint (``afwd_i``, ``aback_i``, ``bfwd_i``, ``bback_i``, all
controllable, then ``arrive_i``).

The "routes" model: several joint-space polylines from home to the target (by default the
straight line, alpha first with beta folded, and beta first: :func:`default_routes`), each
cut at the resolution like the path and sharing only home and the target. Route 0 moves with
``fwd_i`` / ``back_i`` (the path model's events), route r ≥ 1 with ``fwd_i_r`` / ``back_i_r``;
all complete with ``arrive_i``. So the supervisor chooses a route by the controllable event
that enters it at home, and with the straight route alone the automaton is the path model's.

Event names carry the positioner index, so automata of different positioners share no event.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely

from models.focal_plane import FocalPlane
from models.geometry import _QUAD_SEGS, PositionerSpec, arm_segments, capsule_hull
from supervisor import Automaton

__all__ = ["MODELS", "PositionerAutomaton", "default_routes",
           "one_phase_abstraction", "outside_limits", "positioner_automaton",
           "sweep_samples"]

MODELS = ("path", "grid", "routes")
_SAME_POSE_DEG = 1e-9
"""Two waypoints closer than this (in both joints) are the same pose."""


def max_displacement_mm(spec: PositionerSpec, delta_deg) -> float:
    """Bound on how far any point of the arms moves for a joint change ``delta_deg``."""
    d_alpha, d_beta = np.radians(np.abs(np.asarray(delta_deg, dtype=float)))
    return float(spec.alpha_reach_mm * d_alpha + spec.beta_reach_mm * d_beta)


def sweep_samples(spec: PositionerSpec, start_deg, end_deg, step_mm: float) -> np.ndarray:
    """Poses along the joint-space segment ``start → end`` (both included), close enough that
    no point of the arms moves more than ``step_mm`` between consecutive samples."""
    start, end = np.asarray(start_deg, dtype=float), np.asarray(end_deg, dtype=float)
    n = max(1, math.ceil(max_displacement_mm(spec, end - start) / step_mm))
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    return start + t * (end - start)


@dataclass(frozen=True, eq=False)
class PositionerAutomaton:
    """A positioner's automaton with the geometry of each of its states.

    Attributes
    ----------
    positioner : int
        Index of the positioner in its focal plane.
    model : str
        ``"path"`` or ``"grid"``.
    automaton : Automaton
        The discrete-event model (initial state home, marked state the target).
    waypoints : ndarray, shape (w, 2)
        Waypoint poses ``(alpha_deg, beta_deg)``; waypoint ``r`` is region ``r``.
    segments : ndarray, shape (s, 2)
        Waypoint pairs joined by a move; segment ``g`` is region ``w + g``.
    state_region : ndarray, shape (n_states,)
        Region occupied by each state (its waypoint, or the segment it moves along).
    move_of_state : ndarray, shape (n_states, 2)
        For a moving state, its (from, to) waypoints; ``(-1, -1)`` for waypoint states.
    center_mm : ndarray, shape (2,)
    spec : PositionerSpec
    step_mm : float
        Largest displacement of any arm point between two samples of a sweep.
    """

    positioner: int
    model: str
    automaton: Automaton
    waypoints: np.ndarray
    segments: np.ndarray
    state_region: np.ndarray
    move_of_state: np.ndarray
    center_mm: np.ndarray
    spec: PositionerSpec
    step_mm: float

    @property
    def n_regions(self) -> int:
        return int(self.waypoints.shape[0] + self.segments.shape[0])

    @property
    def home_state(self) -> int:
        return int(self.automaton.init)

    @property
    def target_state(self) -> int:
        return int(np.flatnonzero(self.automaton.marked)[0])

    def region_samples(self, region: int) -> np.ndarray:
        """Poses covering a region: the waypoint itself, or the samples of the segment's sweep."""
        w = self.waypoints.shape[0]
        if region < w:
            return self.waypoints[region][None, :]
        a, b = self.segments[region - w]
        return sweep_samples(self.spec, self.waypoints[a], self.waypoints[b], self.step_mm)

    @cached_property
    def region_capsules(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The collision geometry of every region as capsules: ``(segments, radii, labels)``,
        an ``(m, 2, 2)`` array of arm centre lines, their radii and their region labels.

        A waypoint region is its arms; a sweep is the arms at every sample of the move. Arms
        are buffered by the safety margin, and sweep samples by half a sample step more, so
        their union covers every pose between samples. Two regions of neighbours intersect
        (some capsule of one meets some capsule of the other) when their arms may come
        closer than ``2 * safety_mm`` — exactly for two waypoints (the capsules are the arms:
        the test is :func:`models.geometry.collides`'s), conservative by at most a sample
        step for sweeps.
        """
        w = self.waypoints.shape[0]
        arms = list(self.spec.colliding_arms)
        margin = self.spec.safety_mm
        poses = [self.waypoints] + [self.region_samples(w + g)
                                    for g in range(self.segments.shape[0])]
        counts = np.concatenate([np.ones(w, dtype=np.int64),
                                 [p.shape[0] for p in poses[1:]]]).astype(np.int64)
        label = np.repeat(np.arange(self.n_regions), counts)
        everything = np.concatenate(poses)
        extra = np.where(label < w, 0.0, self.step_mm / 2)
        radius = (np.array([self.spec.w1_mm, self.spec.w2_mm]) / 2)[None, :] + margin \
            + extra[:, None]
        segments = arm_segments(self.spec, self.center_mm, everything[:, 0], everything[:, 1])
        out = (np.ascontiguousarray(segments[:, arms].reshape(-1, 2, 2)),
               np.ascontiguousarray(radius[:, arms].reshape(-1)), np.repeat(label, len(arms)))
        for array in out:
            array.setflags(write=False)
        return out

    def finer_capsules(self, index: np.ndarray, subdivide: int, offsets=None
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Capsules of a sampling ``subdivide`` times finer than :attr:`step_mm`, around the
        capsules ``index`` of :attr:`region_capsules`: for a sweep's capsule at sample ``k``,
        the arm at fine samples ``k * subdivide + offsets`` (clipped at the sweep's ends),
        each padded by half a fine step; a waypoint's capsule stays as it is. ``offsets``:
        one row per capsule, default the ``subdivide`` fine samples nearest to ``k``
        (``-(subdivide // 2) … subdivide // 2``; ``subdivide`` odd).

        Returns ``(segments, radii)`` of shapes ``(len(index), offsets, 2, 2)`` and
        ``(len(index),)``. With the default offsets each fine capsule lies inside the coarse
        one it comes from (its arm is at most ``(subdivide // 2) / subdivide`` of a step from
        the coarse sample's, and its padding is ``1 / (2 subdivide)`` of a step: together at
        most half a step, the coarse padding), so two fine capsules meet only where their
        coarse ones do; the same holds level to level (a capsule of ``m * subdivide`` around
        fine offset ``o``, offsets ``m * o - m // 2 … m * o + m // 2``, lies inside it).
        """
        if subdivide < 1 or subdivide % 2 == 0:
            raise ValueError(f"subdivide must be an odd positive number, got {subdivide}")
        index = np.asarray(index, dtype=np.int64)
        if offsets is None:
            offsets = np.broadcast_to(np.arange(-(subdivide // 2), subdivide // 2 + 1),
                                      (index.size, subdivide))
        labels = self.region_capsules[2]
        arms = np.asarray(self.spec.colliding_arms)
        sample_labels = labels[::arms.size]
        first = np.searchsorted(sample_labels, np.arange(self.n_regions))
        steps = np.bincount(sample_labels, minlength=self.n_regions) - 1   # 0 at a waypoint
        region = labels[index]
        k = index // arms.size - first[region]
        w = self.waypoints.shape[0]
        joined = self.segments if self.segments.size else np.zeros((1, 2), dtype=np.int64)
        ends = np.where(region[:, None] < w, region[:, None],
                        joined[np.maximum(region - w, 0)])
        start, end = self.waypoints[ends[:, 0]], self.waypoints[ends[:, 1]]
        span = np.maximum(steps[region], 1)[:, None] * subdivide
        t = np.clip(k[:, None] * subdivide + offsets, 0, span) / span
        poses = start[:, None] + t[..., None] * (end - start)[:, None]
        segments = arm_segments(self.spec, self.center_mm, poses[..., 0], poses[..., 1])
        arm = np.broadcast_to(arms[index % arms.size][:, None], t.shape)
        segments = np.take_along_axis(segments, arm[..., None, None, None], axis=2)[:, :, 0]
        return np.ascontiguousarray(segments), self.fine_radius(index, subdivide)

    def fine_radius(self, index: np.ndarray, subdivide: int) -> np.ndarray:
        """The radii of capsules ``index`` of :attr:`region_capsules` with a sweep's padding
        that of a sampling ``subdivide`` times finer (half a fine step; waypoints keep
        theirs)."""
        _, radius, labels = self.region_capsules
        swept = labels[index] >= self.waypoints.shape[0]
        return radius[index] - swept * (self.step_mm / 2) * (1 - 1 / subdivide)

    @cached_property
    def twin(self) -> np.ndarray | None:
        """For each moving state, the moving state that undoes it: from its end back to its
        start over the same region (``-1`` for waypoint states); None when the automaton is
        not made of two-phase moves that can all be undone this way.

        Two-phase moves: every controllable transition starts a move at its waypoint (enters
        a moving state that leaves from there), and every moving state has one transition,
        uncontrollable, to the end of its move. The path, grid and routes models are made so
        (:func:`models.coordination.coordination_supervisor` relies on it, and checks it
        here).
        """
        a, move = self.automaton, self.move_of_state
        moving = move[:, 0] >= 0
        starts = ~moving[a.src]
        if not (np.array_equal(a.controllable[a.event], starts)
                and np.array_equal(np.bincount(a.src[~starts], minlength=a.n_states) == 1,
                                   moving)
                and np.array_equal(a.dst[~starts], move[a.src[~starts], 1])
                and moving[a.dst[starts]].all()
                and np.array_equal(move[a.dst[starts], 0], a.src[starts])):
            return None
        entered = {(int(move[m, 0]), int(move[m, 1]), int(self.state_region[m])): int(m)
                   for m in a.dst[starts].tolist()}
        twin = np.full(a.n_states, -1, dtype=np.int64)
        for m in np.flatnonzero(moving).tolist():
            back = entered.get((int(move[m, 1]), int(move[m, 0]), int(self.state_region[m])))
            if back is None:
                return None
            twin[m] = back
        return twin

    @cached_property
    def region_parts(self) -> tuple[np.ndarray, np.ndarray]:
        """The capsules of :attr:`region_capsules` as shapely polygons (for drawing and the
        independent checks) with their region labels. The polygons are kept apart, not
        united: a union would cost ten times more than building them."""
        segments, radius, labels = self.region_capsules
        lines = shapely.linestrings(segments)
        parts = np.where(radius > 0, shapely.buffer(lines, radius, quad_segs=_QUAD_SEGS), lines)
        parts.setflags(write=False)
        return parts, labels

    @cached_property
    def regions(self) -> np.ndarray:
        """Each region as one shapely geometry (the union of its parts), for drawing."""
        parts, labels = self.region_parts
        out = np.empty(self.n_regions, dtype=object)
        for r in range(self.n_regions):
            out[r] = shapely.union_all(parts[labels == r])
        out.setflags(write=False)
        return out

    def state_pose(self, state: int) -> np.ndarray | None:
        """The pose of a waypoint state (None for a moving state)."""
        region = int(self.state_region[state])
        return self.waypoints[region] if region < self.waypoints.shape[0] else None


def outside_limits(focal_plane: FocalPlane, i: int,
                    pose) -> tuple[str, float, float, float] | None:
    """The first joint of positioner ``i``'s ``pose`` outside its limits (``joint, value, low,
    high``), or None."""
    alpha_limits, beta_limits = focal_plane.joint_limits[i].tolist()
    for value, (low, high), joint in ((pose[0], alpha_limits, "alpha"),
                                      (pose[1], beta_limits, "beta")):
        if not low - _SAME_POSE_DEG <= value <= high + _SAME_POSE_DEG:
            return joint, float(value), low, high
    return None


def _validate(focal_plane: FocalPlane, i: int, target_pose, resolution_deg: float,
              model: str) -> np.ndarray:
    if model not in MODELS:
        raise ValueError(f"unknown positioner model {model!r}; choose one of {MODELS}")
    if not 0 <= int(i) < focal_plane.n_positioners:
        raise ValueError(f"positioner {i} is not in 0..{focal_plane.n_positioners - 1}")
    if not (isinstance(resolution_deg, (int, float, np.floating, np.integer))
            and math.isfinite(resolution_deg) and resolution_deg > 0):
        raise ValueError(f"resolution_deg must be a positive number of degrees, got "
                         f"{resolution_deg!r}")
    span = max(np.diff(focal_plane.spec.alpha_limits_deg)[0],
               np.diff(focal_plane.spec.beta_limits_deg)[0])
    if resolution_deg >= span:
        raise ValueError(f"resolution_deg {resolution_deg} is at least the widest joint range "
                         f"({span}°): no path could have an intermediate waypoint")
    target = np.asarray(target_pose, dtype=float).reshape(-1)
    if target.size != 2 or not np.isfinite(target).all():
        raise ValueError(f"positioner {i}: target pose must be finite (alpha_deg, beta_deg), "
                         f"got {target_pose!r}")
    outside = outside_limits(focal_plane, int(i), target)
    if outside:
        joint, value, low, high = outside
        raise ValueError(f"positioner {i}: target {joint} {value:.3f}° is outside the "
                         f"joint limits [{low}, {high}] (unreachable target)")
    return target


def _path_automaton(i: int, home: np.ndarray, target: np.ndarray, resolution_deg: float):
    delta = target - home
    k = math.ceil(float(np.abs(delta).max()) / resolution_deg - 1e-9)
    if k == 0:  # already at the target: one state, nothing to coordinate
        waypoints = home[None, :]
        automaton = Automaton.from_transitions([], 0, [0], controllable=[f"fwd_{i}",
                                                                         f"back_{i}"],
                                               uncontrollable=[f"arrive_{i}"],
                                               states=[0], name=f"P{i}")
        return automaton, waypoints, np.zeros((0, 2), np.int64), np.zeros(1, np.int64), \
            np.full((1, 2), -1, np.int64)
    waypoints = home + np.linspace(0.0, 1.0, k + 1)[:, None] * delta
    segments = np.column_stack([np.arange(k), np.arange(1, k + 1)])
    fwd, back, arrive = f"fwd_{i}", f"back_{i}", f"arrive_{i}"
    triples = []
    for j in range(k):
        forward, backward = k + 1 + j, 2 * k + 1 + j
        triples += [(j, fwd, forward), (forward, arrive, j + 1),
                    (j + 1, back, backward), (backward, arrive, j)]
    n = 3 * k + 1
    automaton = Automaton.from_transitions(triples, 0, [k], controllable=[fwd, back],
                                           uncontrollable=[arrive], states=range(n),
                                           name=f"P{i}")
    state_region = np.concatenate([np.arange(k + 1), k + 1 + np.arange(k),
                                   k + 1 + np.arange(k)])
    move = np.full((n, 2), -1, dtype=np.int64)
    move[k + 1:2 * k + 1] = segments
    move[2 * k + 1:] = segments[:, ::-1]
    return automaton, waypoints, segments, state_region, move


def _grid_automaton(i: int, home: np.ndarray, target: np.ndarray, resolution_deg: float):
    delta = target - home
    steps = [math.ceil(abs(float(d)) / resolution_deg - 1e-9) for d in delta]
    if max(steps) == 0:
        return _path_automaton(i, home, target, resolution_deg)
    ka, kb = steps
    a_values = home[0] + np.linspace(0, 1, ka + 1) * delta[0]
    b_values = home[1] + np.linspace(0, 1, kb + 1) * delta[1]

    def waypoint(a, b):
        return a * (kb + 1) + b

    waypoints = np.array([(x, y) for x in a_values for y in b_values], dtype=float)
    pairs: list[tuple[int, int]] = []
    labels: list[str] = []
    for a in range(ka + 1):
        for b in range(kb + 1):
            if a < ka:
                pairs.append((waypoint(a, b), waypoint(a + 1, b)))
                labels.append("a")
            if b < kb:
                pairs.append((waypoint(a, b), waypoint(a, b + 1)))
                labels.append("b")
    segments = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    w, s = waypoints.shape[0], segments.shape[0]
    arrive = f"arrive_{i}"
    triples, state_region, move = [], list(range(w)), [(-1, -1)] * w
    for g, ((u, v), joint) in enumerate(zip(segments.tolist(), labels)):
        forward, backward = w + 2 * g, w + 2 * g + 1
        triples += [(u, f"{joint}fwd_{i}", forward), (forward, arrive, v),
                    (v, f"{joint}back_{i}", backward), (backward, arrive, u)]
        state_region += [w + g, w + g]
        move += [(u, v), (v, u)]
    controllable = [f"afwd_{i}", f"aback_{i}", f"bfwd_{i}", f"bback_{i}"]
    automaton = Automaton.from_transitions(triples, 0, [w - 1], controllable=controllable,
                                           uncontrollable=[arrive], states=range(w + 2 * s),
                                           name=f"P{i}")
    return automaton, waypoints, segments, np.array(state_region, np.int64), \
        np.array(move, np.int64)


def default_routes(home, target) -> list[np.ndarray]:
    """The three routes of the ``routes`` model, as waypoint sequences from home to target:
    the straight joint line; alpha first with beta held folded, then beta
    (retract–rotate–extend, the reverse planner's scheme: at home beta is folded already);
    beta first, then alpha.

    Examples
    --------
    >>> for route in default_routes([0.0, -180.0], [60.0, -90.0]):
    ...     print(route.tolist())
    [[0.0, -180.0], [60.0, -90.0]]
    [[0.0, -180.0], [60.0, -180.0], [60.0, -90.0]]
    [[0.0, -180.0], [0.0, -90.0], [60.0, -90.0]]
    """
    home, target = np.asarray(home, dtype=float), np.asarray(target, dtype=float)
    return [np.array([home, target]),
            np.array([home, [target[0], home[1]], target]),
            np.array([home, [home[0], target[1]], target])]


def _check_routes(focal_plane: FocalPlane, i: int, home, target,
                  routes) -> list[np.ndarray]:
    """The routes as float arrays without repeated waypoints or duplicate routes; a
    ValueError names the positioner and route of anything malformed."""
    checked: list[np.ndarray] = []
    for r, route in enumerate(routes):
        points = np.asarray(route, dtype=float)
        if points.size == 0:
            raise ValueError(f"positioner {i}, route {r}: the route is empty")
        if points.ndim != 2 or points.shape[1] != 2 or not np.isfinite(points).all():
            raise ValueError(f"positioner {i}, route {r}: waypoints must be finite "
                             f"(alpha_deg, beta_deg) pairs, got shape {points.shape}")
        if np.abs(points[0] - home).max() > _SAME_POSE_DEG:
            raise ValueError(f"positioner {i}, route {r}: starts at {points[0].tolist()}, not "
                             f"at the home pose {home.tolist()}")
        if np.abs(points[-1] - target).max() > _SAME_POSE_DEG:
            raise ValueError(f"positioner {i}, route {r}: ends at {points[-1].tolist()}, not "
                             f"at the target pose {target.tolist()}")
        for k, pose in enumerate(points):
            outside = outside_limits(focal_plane, i, pose)
            if outside:
                joint, value, low, high = outside
                raise ValueError(f"positioner {i}, route {r}: waypoint {k} has {joint} "
                                 f"{value:.3f}°, outside the joint limits [{low}, {high}]")
        keep = np.concatenate([[True], np.abs(np.diff(points, axis=0)).max(axis=1)
                               > _SAME_POSE_DEG])
        points = points[keep]
        if points.shape[0] == 1:                     # home is the target: one pose
            points = np.array([home, target])
        if not any(p.shape == points.shape and np.abs(p - points).max() <= _SAME_POSE_DEG
                   for p in checked):
            checked.append(points)
    if not checked:
        raise ValueError(f"positioner {i}: no route given")
    return checked


def _routes_automaton(i: int, home: np.ndarray, target: np.ndarray, resolution_deg: float,
                      routes: list[np.ndarray]):
    """Waypoints 0 (home) … W-1 (target), each route's interior waypoints in between; states
    are the waypoints, then a forward and a backward moving state per segment."""
    if np.abs(target - home).max() <= _SAME_POSE_DEG:
        return _path_automaton(i, home, target, resolution_deg)
    interior: list = []
    chains: list = []
    for route in routes:
        legs = []
        for a, b in zip(route[:-1], route[1:]):
            k = max(1, math.ceil(float(np.abs(b - a).max()) / resolution_deg - 1e-9))
            legs.append(a + np.linspace(0.0, 1.0, k + 1)[1:, None] * (b - a))
        points = np.concatenate(legs)[:-1]          # without home and target
        chains.append(np.arange(len(interior) + 1, len(interior) + 1 + points.shape[0]))
        interior.extend(points)
    w = len(interior) + 2
    waypoints = np.array([home, *interior, target]).reshape(-1, 2)
    segments, owners = [], []
    for r, chain in enumerate(chains):
        path = [0, *chain.tolist(), w - 1]
        segments += list(zip(path[:-1], path[1:]))
        owners += [r] * (len(path) - 1)
    arrive = f"arrive_{i}"
    names = [(f"fwd_{i}", f"back_{i}")] + [(f"fwd_{i}_{r}", f"back_{i}_{r}")
                                           for r in range(1, len(routes))]
    triples, move = [], [(-1, -1)] * w
    for g, ((u, v), r) in enumerate(zip(segments, owners)):
        forward, backward = w + 2 * g, w + 2 * g + 1
        triples += [(u, names[r][0], forward), (forward, arrive, v),
                    (v, names[r][1], backward), (backward, arrive, u)]
        move += [(u, v), (v, u)]
    s = len(segments)
    automaton = Automaton.from_transitions(
        triples, 0, [w - 1], controllable=[e for pair in names for e in pair],
        uncontrollable=[arrive], states=range(w + 2 * s), name=f"P{i}")
    state_region = np.concatenate([np.arange(w), w + np.repeat(np.arange(s), 2)])
    return automaton, waypoints, np.array(segments, np.int64).reshape(-1, 2), \
        state_region.astype(np.int64), np.array(move, np.int64)


def positioner_automaton(focal_plane: FocalPlane, i: int, target_pose, resolution_deg: float,
                         model: str = "path", step_mm: float | None = None,
                         routes=None) -> PositionerAutomaton:
    """The automaton of positioner ``i`` moving from home to ``target_pose``.

    Parameters
    ----------
    focal_plane : FocalPlane
    i : int
        Positioner index.
    target_pose : (alpha_deg, beta_deg)
        Final pose, inside the joint limits (e.g. ``assignment.poses[i]``).
    resolution_deg : float
        Largest joint step between waypoints, degrees.
    model : {"path", "grid", "routes"}
    step_mm : float, optional
        Sampling of sweeps: no arm point moves more than this between samples (default half
        the safety margin, so the tip moves less than the margin).
    routes : list of (m, 2) arrays, optional
        ``model="routes"``: the waypoint sequences, each from the home pose to the target
        pose (default :func:`default_routes`). Repeated waypoints and duplicate routes are
        dropped; route 0 keeps the path model's event names.

    Raises
    ------
    ValueError
        For a positioner index out of range, a target pose outside the joint limits, a
        resolution that is not positive, or one so coarse (at least the widest joint range)
        that no path could have an intermediate waypoint; for a route that is empty, does
        not start at home or end at the target, or leaves the joint limits (naming the
        positioner and the route); for ``routes`` with another model.

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> plane = hex_focal_plane(7)
    >>> p = positioner_automaton(plane, 0, (60.0, -90.0), resolution_deg=15)
    >>> p.automaton.n_states, p.automaton.n_transitions   # k = 6 steps: 19 states
    (19, 24)
    """
    target = _validate(focal_plane, i, target_pose, resolution_deg, model)
    home = np.asarray(focal_plane.home_poses[int(i)], dtype=float)
    if routes is not None and model != "routes":
        raise ValueError(f"positioner {i}: routes are given but the model is {model!r}; use "
                         "model='routes'")
    if model == "routes":
        chosen = _check_routes(focal_plane, int(i), home, target,
                               default_routes(home, target) if routes is None else routes)
        built = _routes_automaton(int(i), home, target, float(resolution_deg), chosen)
    else:
        build = _path_automaton if model == "path" else _grid_automaton
        built = build(int(i), home, target, float(resolution_deg))
    automaton, waypoints, segments, state_region, move = built
    spec = capsule_hull(focal_plane.spec)   # the regions are swept capsule polygons
    step = spec.safety_mm / 2 if step_mm is None else float(step_mm)
    if not step > 0:
        raise ValueError(f"step_mm must be positive, got {step_mm!r}")
    for array in (waypoints, segments, state_region, move):
        array.setflags(write=False)
    return PositionerAutomaton(int(i), model, automaton, waypoints, segments, state_region,
                               move, np.array(focal_plane.centers[int(i)]), spec, step)


def one_phase_abstraction(p: PositionerAutomaton) -> Automaton:
    """The waypoint graph of a path-model positioner automaton: each move one controllable
    step (``step_fwd_i``, ``step_back_i``), no moving state. It is the abstraction the
    two-phase model refines, and unsafe: it misses the sweeps between waypoints
    (docs/coordination.md). Its states are the waypoints, numbered as in ``p``.

    Examples
    --------
    >>> from models.focal_plane import hex_focal_plane
    >>> p = positioner_automaton(hex_focal_plane(7), 0, (60.0, -90.0), resolution_deg=15)
    >>> one_phase_abstraction(p).n_states == p.waypoints.shape[0]
    True
    """
    i, k = p.positioner, p.waypoints.shape[0] - 1
    steps = [(j, f"step_fwd_{i}", j + 1) for j in range(k)] + \
            [(j + 1, f"step_back_{i}", j) for j in range(k)]
    return Automaton.from_transitions(steps, 0, [k], controllable=[f"step_fwd_{i}",
                                                                   f"step_back_{i}"],
                                      states=range(k + 1))
