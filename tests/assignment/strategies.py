"""Hypothesis strategies: focal planes and target fields, small enough to check exhaustively."""

import numpy as np
from hypothesis import strategies as st

from models.focal_plane import FocalPlane, hex_focal_plane
from models.targets import Targets


@st.composite
def planes_and_fields(draw, max_positioners=19, max_targets=30):
    """A hexagonal or jittered plane and a field over its bounding box (some targets
    unreachable, some in dead zones), integer priorities 0..4 with many ties."""
    n = draw(st.integers(1, max_positioners))
    m = draw(st.integers(0, max_targets))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    plane = hex_focal_plane(n)
    if draw(st.booleans()):  # jitter the grid: irregular layouts, closer pairs
        plane = FocalPlane(plane.centers + rng.normal(0, 3.0, size=plane.centers.shape))
    low, high = plane.centers.min(0) - 28, plane.centers.max(0) + 28
    xy = rng.uniform(low, high, size=(m, 2))
    levels = draw(st.integers(1, 5))
    priority = rng.integers(0, levels, size=m)
    return plane, Targets(xy, priority)
