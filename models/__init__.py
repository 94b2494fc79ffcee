"""Positioner geometry, focal planes and target fields (positioner automata, collision specs
and coordination follow in their own modules)."""

from models.focal_plane import FocalPlane, Reachability, hex_focal_plane, hex_spiral
from models.geometry import (
    MOONS,
    PAPER,
    SDSS_V,
    PositionerSpec,
    arm_polygons,
    arm_segments,
    clearance,
    collides,
    forward_kinematics,
    home_pose,
    inverse_kinematics,
    joint_speeds_deg_s,
    reachable,
    segment_distance,
)
from models.targets import Targets, clustered_targets, random_targets

__all__ = [
    "FocalPlane", "MOONS", "PAPER", "PositionerSpec", "Reachability", "SDSS_V", "Targets",
    "arm_polygons", "arm_segments", "clearance", "clustered_targets", "collides",
    "forward_kinematics",
    "hex_focal_plane", "hex_spiral", "home_pose", "inverse_kinematics", "joint_speeds_deg_s",
    "random_targets", "reachable", "segment_distance",
]
