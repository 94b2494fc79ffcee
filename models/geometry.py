"""Geometry of one two-arm (alpha/beta) fiber positioner: kinematics with parity, arm shapes.

Conventions (millimetres and degrees at the interface, radians inside):

- ``alpha`` is the angle of the first arm from the focal plane's x axis; ``beta`` is the angle
  of the second arm relative to the first (``beta = 0``: arms extended, reach ``l1 + l2``;
  ``beta = ±180``: folded, reach ``|l2 - l1|``).
- The *parity* of a pose is the sign of ``beta`` (the elbow sign): +1 for ``beta > 0``, -1 for
  ``beta < 0``. A point of the workspace annulus has one pose per parity; joint limits may
  exclude one of them.
- The home pose is ``alpha = 0``, ``beta`` folded at the end of its range nearest ±180 (``-180``
  for the MOONS limits, since ``+180`` is beyond the ``+150`` limit).
- Each arm is a capsule: the segment between its joint and its end, thickened by half its
  width. Two positioners collide when an arm of one comes closer than ``2 * safety_mm`` to an
  arm of the other, i.e. when their arms intersect after each is buffered by the safety margin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

__all__ = [
    "PositionerSpec", "PAPER", "MOONS", "SDSS_V", "forward_kinematics", "inverse_kinematics",
    "reachable", "arm_segments", "arm_polygons", "segment_distance", "closest_points",
    "clearance", "clearance_gradient", "segments_clearance", "collides", "home_pose",
    "joint_speeds_deg_s",
    "move_seconds",
]

_QUAD_SEGS = 16  # arcs of a capsule polygon: 64 segments per circle, 0.005 mm error at r = 4 mm


@dataclass(frozen=True)
class PositionerSpec:
    """Dimensions and limits of one alpha/beta positioner.

    Attributes
    ----------
    l1_mm, l2_mm : float
        Lengths of the alpha (first) and beta (second) arms, joint to joint and joint to ferrule.
    w1_mm, w2_mm : float
        Widths of the arms (the capsule diameters); 0 for an arm that never collides.
    ferrule_mm : float
        Diameter of the fiber ferrule at the end of the beta arm.
    alpha_limits_deg, beta_limits_deg : tuple of float
        Joint ranges in degrees.
    alpha_rpm, beta_rpm : float
        Maximum joint speeds in revolutions per minute.
    dt_s : float
        Time step of control command generation, seconds.
    safety_mm : float
        Margin each arm is buffered by before intersection tests.
    pitch_mm : float
        Distance between neighbouring positioners on the hexagonal grid.
    alpha_arm_collides : bool
        False where the alpha arm lies below the beta arms and only the beta arms can touch.
    name : str
        Label of the preset.
    """

    l1_mm: float
    l2_mm: float
    w1_mm: float
    w2_mm: float
    ferrule_mm: float = 1.0
    alpha_limits_deg: tuple[float, float] = (-180.0, 180.0)
    beta_limits_deg: tuple[float, float] = (-180.0, 150.0)
    alpha_rpm: float = 30.0
    beta_rpm: float = 20.0
    dt_s: float = 0.01
    safety_mm: float = 0.5
    pitch_mm: float = 25.0
    alpha_arm_collides: bool = True
    name: str = ""

    def __post_init__(self):
        for field in ("l1_mm", "l2_mm"):
            if not getattr(self, field) > 0:
                raise ValueError(f"PositionerSpec.{field} must be positive")
        for field in ("w1_mm", "w2_mm", "ferrule_mm", "safety_mm"):
            if not getattr(self, field) >= 0:
                raise ValueError(f"PositionerSpec.{field} must be non-negative")
        for field in ("alpha_limits_deg", "beta_limits_deg"):
            low, high = getattr(self, field)
            if not low < high:
                raise ValueError(f"PositionerSpec.{field} must be (low, high) with low < high")

    @property
    def r_min_mm(self) -> float:
        """Inner radius of the workspace annulus (the dead zone is r < r_min_mm)."""
        return abs(self.l2_mm - self.l1_mm)

    @property
    def r_max_mm(self) -> float:
        """Outer radius of the workspace annulus."""
        return self.l1_mm + self.l2_mm

    @property
    def extent_mm(self) -> float:
        """Farthest any buffered arm reaches from the positioner's centre."""
        return max(self.l1_mm + self.w1_mm / 2, self.l1_mm + self.l2_mm + self.w2_mm / 2) \
            + self.safety_mm

    @property
    def colliding_arms(self) -> tuple[int, ...]:
        """Indices of the arms that take part in collisions (0 alpha, 1 beta)."""
        return (0, 1) if self.alpha_arm_collides else (1,)


PAPER = PositionerSpec(l1_mm=8.0, l2_mm=17.0, w1_mm=8.0, w2_mm=4.0, ferrule_mm=1.0,
                       alpha_limits_deg=(-180.0, 180.0), beta_limits_deg=(-180.0, 150.0),
                       alpha_rpm=30.0, beta_rpm=20.0, dt_s=0.01, safety_mm=0.5, pitch_mm=25.0,
                       name="PAPER")
"""The paper's Table 1 (MOONS positioners): arms 8 and 17 mm long, 8 and 4 mm wide."""

MOONS = PAPER

SDSS_V = PositionerSpec(l1_mm=7.4, l2_mm=15.0, w1_mm=0.0, w2_mm=0.0, ferrule_mm=0.12,
                        alpha_limits_deg=(0.0, 360.0), beta_limits_deg=(0.0, 180.0),
                        alpha_rpm=30.0, beta_rpm=30.0, dt_s=0.01, safety_mm=2.0,
                        pitch_mm=22.4, alpha_arm_collides=False, name="SDSS_V")
"""SDSS-V robots, kaiju-style: the beta arm is a segment with a 2 mm collision buffer (a
capsule of radius 2 mm), the alpha arm lies below the beta arms and never collides. Lengths,
pitch and buffer are the published ones; joint ranges (alpha 0–360°, beta 0–180°), speeds and
ferrule size are our assumptions (see docs/geometry.md)."""


def joint_speeds_deg_s(spec: PositionerSpec) -> np.ndarray:
    """Maximum joint speeds ``(alpha, beta)`` in degrees per second."""
    return np.array([spec.alpha_rpm, spec.beta_rpm]) * 360.0 / 60.0


def move_seconds(spec: PositionerSpec, start_deg, end_deg) -> np.ndarray:
    """Seconds of straight joint moves ``start → end`` (arrays ``(..., 2)`` of degrees): both
    joints interpolated linearly, the slower one at its top speed.

    Examples
    --------
    >>> float(move_seconds(PAPER, (0.0, -180.0), (90.0, -60.0)))   # beta's 120° at 120°/s
    1.0
    """
    delta = np.abs(np.asarray(end_deg, dtype=float) - np.asarray(start_deg, dtype=float))
    return (delta / joint_speeds_deg_s(spec)).max(axis=-1)


def home_pose(spec: PositionerSpec) -> np.ndarray:
    """The folded home pose ``(alpha, beta)`` in degrees: alpha at 0 (or its nearest limit),
    beta at the end of its range nearest to ±180."""
    alpha = float(np.clip(0.0, *spec.alpha_limits_deg))
    low, high = spec.beta_limits_deg
    beta = low if abs(abs(low) - 180.0) <= abs(abs(high) - 180.0) else high
    return np.array([alpha, beta])


def forward_kinematics(spec: PositionerSpec, center_mm, alpha_deg, beta_deg):
    """Elbow and ferrule positions (mm) of poses given in degrees.

    ``center_mm`` has shape ``(..., 2)``; the angles broadcast against its leading shape.

    Examples
    --------
    >>> elbow, ferrule = forward_kinematics(PAPER, [0.0, 0.0], 0.0, 0.0)
    >>> ferrule.round(6).tolist()
    [25.0, 0.0]
    """
    center = np.asarray(center_mm, dtype=float)
    alpha = np.radians(np.asarray(alpha_deg, dtype=float))
    total = alpha + np.radians(np.asarray(beta_deg, dtype=float))
    elbow = center + spec.l1_mm * np.stack([np.cos(alpha), np.sin(alpha)], axis=-1)
    ferrule = elbow + spec.l2_mm * np.stack([np.cos(total), np.sin(total)], axis=-1)
    return elbow, ferrule


def _wrap_into(angle_deg: np.ndarray, limits: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Shift angles by multiples of 360 into ``limits`` where possible; (angles, inside)."""
    low, high = limits
    shifted = low + np.mod(angle_deg - low, 360.0)
    # an angle equal to ``low + 360`` counts as ``low`` (within rounding); keep it if allowed
    inside = shifted <= high + 1e-9
    return np.where(inside, np.minimum(shifted, high), angle_deg), inside


def inverse_kinematics(spec: PositionerSpec, center_mm, point_mm, parity):
    """Joint angles (degrees) that put the ferrule on ``point_mm``, for the given parity.

    Parameters
    ----------
    spec : PositionerSpec
    center_mm, point_mm : array_like, shape (..., 2)
        Positioner centres and target points in mm (broadcast together).
    parity : int or array_like of {+1, -1}
        Elbow sign: the sign of beta.

    Returns
    -------
    alpha_deg, beta_deg : ndarray
        The pose; NaN where the point is unreachable with that parity (in the dead zone
        ``r < |l2 - l1|``, beyond ``l1 + l2``, or outside the joint limits).

    Examples
    --------
    >>> alpha, beta = inverse_kinematics(PAPER, [0.0, 0.0], [0.0, 25.0], -1)
    >>> round(float(alpha), 6), round(float(beta), 6)
    (90.0, 0.0)
    >>> bool(np.isnan(inverse_kinematics(PAPER, [0, 0], [5.0, 0.0], 1)[0]))  # dead zone
    True
    """
    center = np.asarray(center_mm, dtype=float)
    point = np.asarray(point_mm, dtype=float)
    parity = np.asarray(parity)
    if not np.all(np.isin(parity, (-1, 1))):
        raise ValueError("parity must be +1 or -1")
    offset = point - center
    r = np.hypot(offset[..., 0], offset[..., 1])
    l1, l2 = spec.l1_mm, spec.l2_mm
    in_annulus = (r >= spec.r_min_mm) & (r <= spec.r_max_mm)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_beta = np.clip((r * r - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, 1.0)
    beta = parity * np.arccos(cos_beta)
    alpha = np.arctan2(offset[..., 1], offset[..., 0]) - np.arctan2(
        l2 * np.sin(beta), l1 + l2 * np.cos(beta))
    alpha_deg, alpha_ok = _wrap_into(np.degrees(alpha), spec.alpha_limits_deg)
    beta_deg, beta_ok = _wrap_into(np.degrees(beta), spec.beta_limits_deg)
    ok = in_annulus & alpha_ok & beta_ok
    return np.where(ok, alpha_deg, np.nan), np.where(ok, beta_deg, np.nan)


def reachable(spec: PositionerSpec, center_mm, point_mm) -> np.ndarray:
    """Which parities reach each point: an int8 array of bit flags (1: parity +1, 2: parity -1).

    Zero means unreachable (dead zone, beyond the reach, or outside the joint limits).
    """
    plus = ~np.isnan(inverse_kinematics(spec, center_mm, point_mm, 1)[0])
    minus = ~np.isnan(inverse_kinematics(spec, center_mm, point_mm, -1)[0])
    return (plus.astype(np.int8) | (minus.astype(np.int8) << 1)).astype(np.int8)


def arm_segments(spec: PositionerSpec, center_mm, alpha_deg, beta_deg) -> np.ndarray:
    """The arms' centre lines: shape ``(..., 2 arms, 2 ends, 2 coordinates)`` in mm.

    Arm 0 (alpha) runs from the centre to the elbow, arm 1 (beta) from the elbow to the ferrule.
    """
    center = np.broadcast_to(np.asarray(center_mm, dtype=float),
                             np.broadcast_shapes(np.shape(center_mm),
                                                 np.shape(alpha_deg) + (2,),
                                                 np.shape(beta_deg) + (2,)))
    elbow, ferrule = forward_kinematics(spec, center, alpha_deg, beta_deg)
    alpha_arm = np.stack([center, elbow], axis=-2)
    beta_arm = np.stack([elbow, ferrule], axis=-2)
    return np.stack([alpha_arm, beta_arm], axis=-3)


def arm_polygons(spec: PositionerSpec, center_mm, alpha_deg, beta_deg,
                 margin_mm: float = 0.0) -> np.ndarray:
    """Shapely polygons of the arms: an object array of shape ``(..., 2)`` (alpha, beta).

    Each arm is its centre segment buffered by half its width plus ``margin_mm``; an arm of
    zero width and zero margin is the bare segment (a LineString).

    Examples
    --------
    >>> arms = arm_polygons(PAPER, [0.0, 0.0], 0.0, 0.0)
    >>> round(float(arms[1].length), 1)  # perimeter of a 17 x 4 mm capsule
    46.6
    """
    segments = arm_segments(spec, center_mm, alpha_deg, beta_deg)
    lines = shapely.linestrings(segments.reshape(-1, 2, 2)).reshape(segments.shape[:-2])
    radius = np.array([spec.w1_mm / 2, spec.w2_mm / 2]) + margin_mm
    radius = np.broadcast_to(radius, lines.shape)
    return np.where(radius > 0, shapely.buffer(lines, radius, quad_segs=_QUAD_SEGS), lines)


def segment_distance(p0, p1, q0, q1) -> np.ndarray:
    """Distance between segments ``p0-p1`` and ``q0-q1`` (arrays of shape ``(..., 2)``).

    Vectorized closest-point computation (clamped parameters on both segments), exact for
    degenerate segments too.

    Examples
    --------
    >>> float(segment_distance([0, 0], [1, 0], [0, 1], [1, 2]))
    1.0
    """
    point_p, point_q = closest_points(p0, p1, q0, q1)
    gap = point_p - point_q
    return np.hypot(gap[..., 0], gap[..., 1])


def closest_points(p0, p1, q0, q1) -> tuple[np.ndarray, np.ndarray]:
    """The closest points of segments ``p0-p1`` and ``q0-q1`` (one on each)."""
    p0, p1, q0, q1 = (np.asarray(x, dtype=float) for x in (p0, p1, q0, q1))
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    # dot products written out: faster than einsum on a last axis of two
    a = d1[..., 0] * d1[..., 0] + d1[..., 1] * d1[..., 1]
    e = d2[..., 0] * d2[..., 0] + d2[..., 1] * d2[..., 1]
    f = d2[..., 0] * r[..., 0] + d2[..., 1] * r[..., 1]
    c = d1[..., 0] * r[..., 0] + d1[..., 1] * r[..., 1]
    b = d1[..., 0] * d2[..., 0] + d1[..., 1] * d2[..., 1]
    tiny = 1e-12
    denominator = a * e - b * b
    degenerate = bool(np.any(a <= tiny) or np.any(e <= tiny))
    with np.errstate(invalid="ignore", divide="ignore"):
        # general case: closest points of the carrier lines, s clamped to [0, 1]
        s = np.where(denominator > tiny * np.maximum(a * e, tiny),
                     np.clip((b * f - c * e) / denominator, 0.0, 1.0), 0.0)
        t = (b * s + f) / (np.where(e > tiny, e, 1.0) if degenerate else e)
        # t outside [0, 1]: clamp it and take the closest s for the clamped t
        t_clamped = np.clip(t, 0.0, 1.0)
        s = np.where(t != t_clamped, np.clip((b * t_clamped - c) / np.where(a > tiny, a, 1.0),
                                             0.0, 1.0), s)
        t = t_clamped
        if degenerate:  # segments reduced to points
            t = np.where(e > tiny, t, 0.0)
            point_q = (e <= tiny) & (a > tiny)
            s = np.where(point_q, np.clip(-c / np.where(a > tiny, a, 1.0), 0.0, 1.0), s)
            t = np.where(point_q, 0.0, t)
            point_p = a <= tiny
            s = np.where(point_p, 0.0, s)
            t = np.where(point_p, np.where(e > tiny,
                                           np.clip(f / np.where(e > tiny, e, 1.0), 0, 1), 0.0),
                         t)
    return p0 + d1 * s[..., None], q0 + d2 * t[..., None]


def clearance(spec: PositionerSpec, center_a, pose_a, center_b, pose_b) -> np.ndarray:
    """Smallest distance (mm) between the arm capsules of two positioners (before the safety
    margin); negative values are overlaps. Poses are ``(..., 2)`` arrays of degrees.

    Only the spec's colliding arms count. Collision is ``clearance < 2 * spec.safety_mm``.
    """
    pose_a, pose_b = np.asarray(pose_a, dtype=float), np.asarray(pose_b, dtype=float)
    arms_a = arm_segments(spec, center_a, pose_a[..., 0], pose_a[..., 1])
    arms_b = arm_segments(spec, center_b, pose_b[..., 0], pose_b[..., 1])
    arms_a, arms_b = np.broadcast_arrays(arms_a, arms_b)
    return segments_clearance(spec, arms_a, arms_b)


def _perp(v: np.ndarray) -> np.ndarray:
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def clearance_gradient(spec: PositionerSpec, center_a, pose_a, center_b, pose_b):
    """:func:`clearance` and its gradient with respect to both poses (mm per degree).

    Returns ``(gap, grad_a, grad_b)``, the gradients of shape ``(..., 2)`` (alpha, beta). The
    gradient is that of the closest arm pair's distance (envelope theorem): the unit vector
    between the closest points dotted with how each closest point moves when a joint turns
    (``perp(point − joint)`` in radians). It is zero where the arms touch (``gap`` at minus
    the radii: no direction is defined) and one-sided where two arm pairs tie.

    Examples
    --------
    >>> gap, ga, gb = clearance_gradient(PAPER, [0, 0], (0, 0), [55, 0], (180, 0))
    >>> round(float(gap), 3)               # tips 5 mm apart, beta arm radii 2 + 2
    1.0
    >>> gap, ga, gb = clearance_gradient(PAPER, [0, 0], (0, 0), [55, 0], (180, 10))
    >>> bool((ga > 0).all() and (gb > 0).all())   # turning any joint further opens the gap
    True
    """
    pose_a, pose_b = np.asarray(pose_a, dtype=float), np.asarray(pose_b, dtype=float)
    arms_a = arm_segments(spec, center_a, pose_a[..., 0], pose_a[..., 1])
    arms_b = arm_segments(spec, center_b, pose_b[..., 0], pose_b[..., 1])
    arms_a, arms_b = np.broadcast_arrays(arms_a, arms_b)
    return segments_clearance(spec, arms_a, arms_b, gradient=True)


def segments_clearance(spec: PositionerSpec, arms_a: np.ndarray, arms_b: np.ndarray,
                       gradient: bool = False):
    """Capsule clearance of arms given as segments (``(..., 2, 2, 2)``, as from
    :func:`arm_segments`), optionally with the gradient of :func:`clearance_gradient`.

    For many pairs of few positioners, compute each positioner's segments once and pass them
    gathered by pair: the kinematics then run once per positioner, not once per pair.
    """
    radius = np.array([spec.w1_mm, spec.w2_mm]) / 2
    arms = spec.colliding_arms
    combos = [(i, j) for i in arms for j in arms]
    first = arms_a[..., [i for i, _ in combos], :, :]
    second = arms_b[..., [j for _, j in combos], :, :]
    point_a, point_b = closest_points(first[..., 0, :], first[..., 1, :], second[..., 0, :],
                                      second[..., 1, :])
    between = point_a - point_b
    distance = np.hypot(between[..., 0], between[..., 1])
    gaps = distance - np.array([radius[i] + radius[j] for i, j in combos])
    if not gradient:
        return gaps.min(axis=-1)
    best = np.argmin(gaps, axis=-1)[..., None]
    gap = np.take_along_axis(gaps, best, axis=-1)[..., 0]
    pick = best[..., None]
    pa = np.take_along_axis(point_a, pick, axis=-2)[..., 0, :]
    pb = np.take_along_axis(point_b, pick, axis=-2)[..., 0, :]
    d = np.take_along_axis(distance, best, axis=-1)[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(d[..., None] > 1e-12, (pa - pb) / d[..., None], 0.0)
    arm_of_a = np.array([i for i, _ in combos])[best[..., 0]]
    arm_of_b = np.array([j for _, j in combos])[best[..., 0]]
    rad = np.pi / 180.0
    center_a, elbow_a = arms_a[..., 0, 0, :], arms_a[..., 1, 0, :]
    center_b, elbow_b = arms_b[..., 0, 0, :], arms_b[..., 1, 0, :]

    def turning(point, center, elbow, arm):
        """d(unit · point)/d(alpha, beta) for a point on the given arm."""
        about_alpha = np.einsum("...i,...i", unit, _perp(point - center))
        about_beta = np.where(arm == 1, np.einsum("...i,...i", unit, _perp(point - elbow)),
                              0.0)
        return np.stack([about_alpha, about_beta], axis=-1) * rad

    return gap, turning(pa, center_a, elbow_a, arm_of_a), -turning(pb, center_b, elbow_b,
                                                                    arm_of_b)


def collides(spec: PositionerSpec, center_a, pose_a, center_b, pose_b) -> np.ndarray:
    """Whether positioner A in ``pose_a`` and positioner B in ``pose_b`` collide.

    Poses are ``(alpha_deg, beta_deg)`` pairs (or arrays of shape ``(..., 2)``, broadcast
    together). Arms of one positioner never collide with each other; the test is any arm of A
    against any arm of B, both buffered by ``spec.safety_mm``: the capsules' clearance is
    below ``2 * spec.safety_mm``. (The same test as intersecting :func:`arm_polygons` with
    ``margin_mm=spec.safety_mm``, computed exactly on the capsules.)

    Examples
    --------
    >>> bool(collides(PAPER, [0, 0], (0, 0), [25, 0], (180, 0)))   # both fully extended, tip to tip
    True
    >>> bool(collides(PAPER, [0, 0], (0, -180), [25, 0], (0, -180)))  # both at home
    False
    """
    return clearance(spec, center_a, pose_a, center_b, pose_b) < 2 * spec.safety_mm
