"""Geometry of one two-arm (alpha/beta) fiber positioner: kinematics with parity, arm shapes.

Conventions (millimetres and degrees at the interface, radians inside):

- ``alpha`` is the angle of the first arm from the focal plane's x axis, counter-clockwise;
  ``beta`` is the angle of the second arm relative to the first (``beta = 0``: arms extended,
  reach ``l1 + l2``; ``beta = ±180``: folded, reach ``|l2 - l1|``). These *kinematic* angles
  are what every function takes. An instrument that measures beta from another datum (MOONS
  measures it from the folded arm) says so in ``PositionerSpec.beta_datum_deg``;
  :func:`to_instrument` and :func:`from_instrument` convert.
- The *parity* of a pose is the sign of ``sin(beta)`` (the elbow sign): +1 for beta in
  (0°, 180°) modulo 360°, the elbow to the right seen from the centre towards the fibre ("right
  armed"); -1 for the other side. A point of the workspace annulus has one pose per parity;
  joint limits may exclude one of them.
- The home pose is ``PositionerSpec.home_deg`` when given, else alpha 0 and beta folded
  (``±180`` within the limits, or the end of the range nearest to it).
- Each arm is a capsule: the segment between its joint and its end, thickened by half its
  width. Two positioners collide when an arm of one comes closer than ``2 * safety_mm`` to an
  arm of the other, i.e. when their arms intersect after each is buffered by the safety margin.
  A spec with an ``envelope`` (:class:`models.envelope.AvoidanceZones`) replaces the capsules
  by the beta arm's avoidance zones, with the same margin rule.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
import shapely

from models.envelope import AvoidanceZones, moons_zones
from models.segments import closest_points, segment_distance

__all__ = [
    "PositionerSpec", "PAPER", "MOONS", "SDSS_V", "forward_kinematics", "inverse_kinematics",
    "reachable", "arm_segments", "arm_polygons", "segment_distance", "closest_points",
    "clearance", "clearance_gradient", "segments_clearance", "collides", "home_pose",
    "joint_accelerations_deg_s2", "joint_speeds_deg_s", "move_seconds",
    "rest_to_rest_seconds", "segments_clear", "to_instrument", "from_instrument",
    "capsule_hull", "DEFAULT_TOLERANCE_MM", "PRESETS", "PRESET_RAMP_S", "preset",
]

DEFAULT_TOLERANCE_MM = 0.1
"""Positioning tolerance of a spec that does not give its own (the paper's runs)."""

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
    alpha_accel_deg_s2, beta_accel_deg_s2 : float, optional
        Maximum joint accelerations in degrees per second squared; ``None`` for a joint
        whose speed may change at once (the lattice planner's plans respect them, see
        :mod:`models.acceleration`).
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
    beta_datum_deg : float
        The kinematic beta of the instrument's beta zero: 0 when the instrument measures beta
        from the extended arm, 180 when from the folded arm (MOONS). Instrument beta =
        kinematic beta − ``beta_datum_deg``. The limits above are kinematic.
    home_deg : tuple of float, optional
        The kinematic home pose; default alpha 0, beta folded (see :func:`home_pose`).
    tolerance_mm : float
        Positioning tolerance: a fibre within this distance of its target has arrived.
    envelope : AvoidanceZones, optional
        The beta arm's avoidance zones; ``None`` for the capsule model.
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
    beta_datum_deg: float = 0.0
    home_deg: tuple[float, float] | None = None
    tolerance_mm: float = DEFAULT_TOLERANCE_MM
    envelope: AvoidanceZones | None = None
    alpha_accel_deg_s2: float | None = None
    beta_accel_deg_s2: float | None = None

    def __post_init__(self):
        for field in ("l1_mm", "l2_mm", "alpha_rpm", "beta_rpm", "dt_s", "tolerance_mm"):
            if not getattr(self, field) > 0:
                raise ValueError(f"PositionerSpec.{field} must be positive, got "
                                 f"{getattr(self, field)!r}")
        for field in ("w1_mm", "w2_mm", "ferrule_mm", "safety_mm"):
            if not getattr(self, field) >= 0:
                raise ValueError(f"PositionerSpec.{field} must be non-negative, got "
                                 f"{getattr(self, field)!r}")
        for field in ("alpha_accel_deg_s2", "beta_accel_deg_s2"):
            value = getattr(self, field)
            if value is not None and not value > 0:
                raise ValueError(f"PositionerSpec.{field} must be positive or None, got "
                                 f"{value!r}")
        if not np.isfinite(self.beta_datum_deg):
            raise ValueError("PositionerSpec.beta_datum_deg must be finite")
        if self.home_deg is not None:
            alpha, beta = self.home_deg
            for value, (low, high), joint in ((alpha, self.alpha_limits_deg, "alpha"),
                                              (beta, self.beta_limits_deg, "beta")):
                if not low <= value <= high:
                    raise ValueError(f"PositionerSpec.home_deg: {joint} {value} is outside "
                                     f"its limits [{low}, {high}]")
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
    def beta_reach_mm(self) -> float:
        """Farthest point of the beta arm's envelope (capsule or zones) from the beta joint."""
        if self.envelope is not None:
            return self.envelope.reach_mm
        return self.l2_mm + self.w2_mm / 2

    @property
    def alpha_reach_mm(self) -> float:
        """Farthest point of either arm's envelope from the positioner's centre (a bound)."""
        return max(self.l1_mm + self.w1_mm / 2, self.l1_mm + self.beta_reach_mm)

    @property
    def extent_mm(self) -> float:
        """Farthest any buffered arm reaches from the positioner's centre (a bound)."""
        return self.alpha_reach_mm + self.safety_mm

    @property
    def colliding_arms(self) -> tuple[int, ...]:
        """Indices of the arms that take part in collisions (0 alpha, 1 beta)."""
        return (0, 1) if self.alpha_arm_collides else (1,)


PRESET_RAMP_S = 0.1
"""Seconds a preset's joint takes from rest to its top speed, which sets the presets'
accelerations (1800°/s² at 30 rpm). No instrument we model publishes its acceleration: this
is our assumption, a stepper or brushless drive's usual ramp (docs/geometry.md)."""


def _ramp(rpm: float) -> float:
    """The acceleration (°/s²) that reaches ``rpm`` in :data:`PRESET_RAMP_S`."""
    return rpm * 360.0 / 60.0 / PRESET_RAMP_S


PAPER = PositionerSpec(l1_mm=8.0, l2_mm=17.0, w1_mm=8.0, w2_mm=4.0, ferrule_mm=1.0,
                       alpha_limits_deg=(-180.0, 180.0), beta_limits_deg=(-180.0, 150.0),
                       alpha_rpm=30.0, beta_rpm=20.0, dt_s=0.01, safety_mm=0.5, pitch_mm=25.0,
                       name="PAPER", alpha_accel_deg_s2=_ramp(30.0),
                       beta_accel_deg_s2=_ramp(20.0))
"""The paper's Table 1 (MOONS positioners): arms 8 and 17 mm long, 8 and 4 mm wide."""

MOONS = PositionerSpec(l1_mm=8.0, l2_mm=17.0, w1_mm=4.0, w2_mm=4.0, ferrule_mm=1.0,
                       alpha_limits_deg=(-180.0, 180.0), beta_limits_deg=(0.0, 330.0),
                       alpha_rpm=2.78, beta_rpm=3.75, dt_s=0.05, safety_mm=0.5,
                       pitch_mm=25.2587, alpha_arm_collides=False, name="MOONS",
                       beta_datum_deg=180.0, tolerance_mm=0.020, envelope=moons_zones(17.0),
                       alpha_accel_deg_s2=_ramp(2.78), beta_accel_deg_s2=_ramp(3.75))
"""MOONS as its fibre positioner configuration defines it: beta measured from the folded arm
(instrument limits −180° to +150°, kinematic 0° to 330°), both arms 4 mm wide, 2.78 / 3.75 rpm,
a 20 µm positioning tolerance, and the beta arm's avoidance zones (:func:`moons_zones`) in
place of capsules. The alpha arm lies below the beta arms' zones. Sources in
docs/geometry.md."""

SDSS_V = PositionerSpec(l1_mm=7.4, l2_mm=15.0, w1_mm=0.0, w2_mm=0.0, ferrule_mm=0.12,
                        alpha_limits_deg=(0.0, 360.0), beta_limits_deg=(0.0, 180.0),
                        alpha_rpm=30.0, beta_rpm=30.0, dt_s=0.01, safety_mm=2.0,
                        pitch_mm=22.4, alpha_arm_collides=False, name="SDSS_V",
                        alpha_accel_deg_s2=_ramp(30.0), beta_accel_deg_s2=_ramp(30.0))
"""SDSS-V robots, kaiju-style: the beta arm is a segment with a 2 mm collision buffer (a
capsule of radius 2 mm), the alpha arm lies below the beta arms and never collides. Lengths,
pitch and buffer are the published ones; joint ranges (alpha 0–360°, beta 0–180°), speeds and
ferrule size are our assumptions (see docs/geometry.md)."""


PRESETS = {"PAPER": PAPER, "MOONS": MOONS, "SDSS_V": SDSS_V}
"""The presets by name (what ``--spec`` takes)."""


def preset(name: str) -> PositionerSpec:
    """The preset called ``name`` (``ValueError`` listing the names otherwise)."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown positioner spec {name!r}; choose one of "
                         f"{', '.join(PRESETS)}") from None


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


def joint_accelerations_deg_s2(spec: PositionerSpec) -> np.ndarray | None:
    """Maximum joint accelerations ``(alpha, beta)`` in °/s² (``inf`` for a joint without a
    limit), or ``None`` where neither joint has one."""
    limits = (spec.alpha_accel_deg_s2, spec.beta_accel_deg_s2)
    if limits == (None, None):
        return None
    return np.array([np.inf if a is None else a for a in limits], dtype=float)


def rest_to_rest_seconds(spec: PositionerSpec, start_deg, end_deg) -> np.ndarray:
    """Seconds of moves ``start → end`` from rest to rest, each joint on its own fastest
    profile within its speed and acceleration limits (accelerate, cruise, brake; a triangle
    where the move is too short to reach top speed), the slower joint setting the time:
    :func:`move_seconds` for a spec without acceleration limits.

    Examples
    --------
    >>> float(rest_to_rest_seconds(PAPER, (0.0, -180.0), (90.0, -60.0)))   # + the 0.1 s ramp
    1.1
    """
    accel = joint_accelerations_deg_s2(spec)
    if accel is None:
        return move_seconds(spec, start_deg, end_deg)
    delta = np.abs(np.asarray(end_deg, dtype=float) - np.asarray(start_deg, dtype=float))
    speed = joint_speeds_deg_s(spec)
    cruising = delta / speed + speed / accel
    short = 2.0 * np.sqrt(delta / accel)
    return np.where(delta >= speed ** 2 / accel, cruising, short).max(axis=-1)


def home_pose(spec: PositionerSpec) -> np.ndarray:
    """The home pose ``(alpha, beta)`` in kinematic degrees: ``spec.home_deg`` when given,
    else alpha at 0 (or its nearest limit) and beta folded: ``180 + 360 k`` inside the limits
    (the one nearest 0 when several fit), or the end of the range nearest to a fold.

    Examples
    --------
    >>> home_pose(PAPER).tolist(), home_pose(MOONS).tolist()
    ([0.0, -180.0], [0.0, 180.0])
    """
    if spec.home_deg is not None:
        return np.array(spec.home_deg, dtype=float)
    alpha = float(np.clip(0.0, *spec.alpha_limits_deg))
    low, high = spec.beta_limits_deg
    folds = 180.0 + 360.0 * np.arange(np.floor((low - 180.0) / 360.0),
                                      np.ceil((high - 180.0) / 360.0) + 1)
    inside = folds[(folds >= low) & (folds <= high)]
    if inside.size:
        beta = float(inside[np.argmin(np.abs(inside))])
    else:
        def to_fold(angle):
            return abs(np.mod(angle, 360.0) - 180.0)
        beta = low if to_fold(low) <= to_fold(high) else high
    return np.array([alpha, beta])


def to_instrument(spec: PositionerSpec, pose_deg) -> np.ndarray:
    """Kinematic poses ``(..., 2)`` as the instrument reads them (beta from its datum).

    Examples
    --------
    >>> to_instrument(MOONS, [30.0, 180.0]).tolist()   # folded is the MOONS beta zero
    [30.0, 0.0]
    """
    pose = np.array(pose_deg, dtype=float)
    pose[..., 1] -= spec.beta_datum_deg
    return pose


def from_instrument(spec: PositionerSpec, pose_deg) -> np.ndarray:
    """Instrument poses ``(..., 2)`` (beta from the spec's datum) as kinematic poses."""
    pose = np.array(pose_deg, dtype=float)
    pose[..., 1] += spec.beta_datum_deg
    return pose


@lru_cache(maxsize=32)
def capsule_hull(spec: PositionerSpec) -> PositionerSpec:
    """The spec itself for the capsule model; for an avoidance-zone envelope, the capsule spec
    whose beta capsule covers every zone (a conservative stand-in for the models that sweep
    capsule polygons, such as the automata of :mod:`models.automata`)."""
    if spec.envelope is None:
        return spec
    width = 2 * spec.envelope.hull_radius(spec.l2_mm)
    return replace(spec, w2_mm=max(spec.w2_mm, width), envelope=None,
                   name=f"{spec.name or 'custom'} capsule hull")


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


def _wrap_into(angle_deg: np.ndarray, low, high) -> tuple[np.ndarray, np.ndarray]:
    """Shift angles by multiples of 360 into ``[low, high]`` (broadcast) where possible;
    (angles, inside)."""
    shifted = low + np.mod(angle_deg - low, 360.0)
    # an angle equal to ``low + 360`` counts as ``low`` (within rounding); keep it if allowed
    inside = shifted <= high + 1e-9
    return np.where(inside, np.minimum(shifted, high), angle_deg), inside


def inverse_kinematics(spec: PositionerSpec, center_mm, point_mm, parity, limits_deg=None):
    """Joint angles (degrees) that put the ferrule on ``point_mm``, for the given parity.

    Parameters
    ----------
    spec : PositionerSpec
    center_mm, point_mm : array_like, shape (..., 2)
        Positioner centres and target points in mm (broadcast together).
    parity : int or array_like of {+1, -1}
        Elbow sign: the sign of ``sin(beta)``.
    limits_deg : array_like, shape (..., 2, 2), optional
        Kinematic joint limits ``[[alpha_low, alpha_high], [beta_low, beta_high]]`` per point
        (as :attr:`FocalPlane.joint_limits <models.focal_plane.FocalPlane.joint_limits>` gives
        them for positioners turned as assembled); default the spec's.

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
    limits = np.asarray([spec.alpha_limits_deg, spec.beta_limits_deg] if limits_deg is None
                        else limits_deg, dtype=float)
    alpha_deg, alpha_ok = _wrap_into(np.degrees(alpha), limits[..., 0, 0], limits[..., 0, 1])
    beta_deg, beta_ok = _wrap_into(np.degrees(beta), limits[..., 1, 0], limits[..., 1, 1])
    ok = in_annulus & alpha_ok & beta_ok
    return np.where(ok, alpha_deg, np.nan), np.where(ok, beta_deg, np.nan)


def reachable(spec: PositionerSpec, center_mm, point_mm, limits_deg=None) -> np.ndarray:
    """Which parities reach each point: an int8 array of bit flags (1: parity +1, 2: parity -1).

    Zero means unreachable (dead zone, beyond the reach, or outside the joint limits).

    Examples
    --------
    >>> reachable(MOONS, [0, 0], [[24.9, 0], [9.5, 0]]).tolist()  # only right-armed near full reach
    [1, 3]
    """
    plus = ~np.isnan(inverse_kinematics(spec, center_mm, point_mm, 1, limits_deg)[0])
    minus = ~np.isnan(inverse_kinematics(spec, center_mm, point_mm, -1, limits_deg)[0])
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
    the radii: no direction is defined). Where closest features tie (two arm pairs, or two
    parallel zone edges whose closest points form a segment) the clearance has a kink and
    the gradient is one of its generalized gradients: a slope between the one-sided ones.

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
    """Clearance of arms given as segments (``(..., 2, 2, 2)``, as from
    :func:`arm_segments`), optionally with the gradient of :func:`clearance_gradient`: between
    the capsules, or between the meeting avoidance zones of ``spec.envelope``.

    For many pairs of few positioners, compute each positioner's segments once and pass them
    gathered by pair: the kinematics then run once per positioner, not once per pair.
    """
    if spec.envelope is not None:
        gap, pa, pb, touching = spec.envelope.clearance(arms_a, arms_b)
        if not gradient:
            return gap
        beta = np.ones(gap.shape, dtype=np.int64)
        return (gap, *_gradients(arms_a, arms_b, pa, pb, ~touching, beta, beta))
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
    arm_of_a = np.array([i for i, _ in combos])[best[..., 0]]
    arm_of_b = np.array([j for _, j in combos])[best[..., 0]]
    return (gap, *_gradients(arms_a, arms_b, pa, pb, np.ones(gap.shape, dtype=bool),
                             arm_of_a, arm_of_b))


def segments_clear(spec: PositionerSpec, arms_a: np.ndarray, arms_b: np.ndarray,
                   min_gap_mm: float) -> np.ndarray:
    """Whether :func:`segments_clearance` is at least ``min_gap_mm``, for many pairs.

    For an avoidance-zone envelope the capsule hull (:func:`capsule_hull`) is tested first:
    it holds every zone, so its clearance is a lower bound, and only the pairs it cannot clear
    go through the zone kernel. The answer is the zone kernel's.
    """
    if spec.envelope is None:
        return segments_clearance(spec, arms_a, arms_b) >= min_gap_mm
    arms_a, arms_b = np.broadcast_arrays(arms_a, arms_b)
    ok = segments_clearance(capsule_hull(spec), arms_a, arms_b) >= min_gap_mm
    doubt = ~ok
    if doubt.any():
        ok[doubt] = segments_clearance(spec, arms_a[doubt], arms_b[doubt]) >= min_gap_mm
    return ok


def _gradients(arms_a, arms_b, pa, pb, defined, arm_of_a, arm_of_b):
    """Gradients (mm per degree) of the distance between closest points ``pa`` (on arm
    ``arm_of_a`` of A) and ``pb`` with respect to both poses; zero where not ``defined``
    (overlapping zones) and where the points coincide (touching arms)."""
    between = pa - pb
    d = np.hypot(between[..., 0], between[..., 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(defined[..., None] & (d[..., None] > 1e-12), between / d[..., None],
                        0.0)
    rad = np.pi / 180.0
    center_a, elbow_a = arms_a[..., 0, 0, :], arms_a[..., 1, 0, :]
    center_b, elbow_b = arms_b[..., 0, 0, :], arms_b[..., 1, 0, :]

    def turning(point, center, elbow, arm):
        """d(unit · point)/d(alpha, beta) for a point on the given arm."""
        about_alpha = np.einsum("...i,...i", unit, _perp(point - center))
        about_beta = np.where(arm == 1, np.einsum("...i,...i", unit, _perp(point - elbow)),
                              0.0)
        return np.stack([about_alpha, about_beta], axis=-1) * rad

    return turning(pa, center_a, elbow_a, arm_of_a), -turning(pb, center_b, elbow_b, arm_of_b)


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
