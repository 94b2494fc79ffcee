"""Hypothesis strategies for assigned focal planes."""

from __future__ import annotations

from hypothesis import strategies as st

from assignment import assign
from assignment.scenarios import fully_assigned
from models import hex_focal_plane, random_targets


@st.composite
def assigned_planes(draw, max_positioners: int, assigners, resolutions):
    """``(plane, assignment, resolution)``: a hexagonal patch of 2..max_positioners, either
    fully assigned with clear final poses or a random field assigned by one of
    ``assigners``, and one of ``resolutions`` (degrees)."""
    n = draw(st.integers(2, max_positioners))
    seed = draw(st.integers(0, 10 ** 6))
    plane = hex_focal_plane(n)
    if draw(st.booleans()):
        _, a = fully_assigned(plane, seed=seed)
    else:
        field = random_targets(plane, n, seed=seed)
        a = assign(plane, field, draw(st.sampled_from(list(assigners))), seed=seed)
    return plane, a, draw(st.sampled_from(list(resolutions)))
