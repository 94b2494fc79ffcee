"""Target fields (models.targets)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.distance import cdist

from models.focal_plane import hex_focal_plane
from models.geometry import PAPER
from models.targets import Targets, random_targets


@given(st.integers(1, 40), st.integers(0, 200), st.integers(0, 2 ** 32 - 1))
def test_random_targets_lie_in_the_union_of_workspaces_and_are_seeded(n, m, seed):
    plane = hex_focal_plane(n)
    field = random_targets(plane, m, seed=seed)
    assert len(field) == m
    if m:
        d = cdist(field.xy, plane.centers)
        inside = (d >= PAPER.r_min_mm) & (d <= PAPER.r_max_mm)
        assert inside.any(axis=1).all()
        assert set(field.priority.tolist()) <= {1, 2, 3, 4, 5}
    again = random_targets(plane, m, seed=seed)
    assert np.array_equal(again.xy, field.xy) and np.array_equal(again.priority, field.priority)


def test_priority_distribution_follows_the_weights():
    field = random_targets(hex_focal_plane(37), 6000, seed=1, priorities=[0.0, 3.0, 1.0])
    counts = np.bincount(field.priority, minlength=4)
    assert counts[0] == 0 and counts[1] == 0
    assert counts[2] / counts[3] == pytest.approx(3.0, rel=0.15)


def test_density_is_uniform_over_the_union_of_workspaces():
    """Two equal squares inside the union (one covered by one annulus, one by three) get the
    same share of targets: the density is uniform in area, not per positioner."""
    plane = hex_focal_plane(7)
    field = random_targets(plane, 40000, seed=2)
    squares = {"centre": np.array([0.0, 0.0]), "outer": np.array([45.0, 0.0])}
    grid = np.stack(np.meshgrid(np.linspace(-2, 2, 9), np.linspace(-2, 2, 9)), -1).reshape(-1, 2)
    counts = {}
    for name, middle in squares.items():
        d = cdist(middle + grid, plane.centers)
        covering = ((d >= PAPER.r_min_mm) & (d <= PAPER.r_max_mm)).sum(axis=1)
        assert covering.min() >= 1                      # the square lies inside the union
        counts[name] = int(np.all(np.abs(field.xy - middle) <= 2, axis=1).sum())
    ratio = counts["centre"] / counts["outer"]
    assert 0.75 < ratio < 1.33, counts


@pytest.mark.parametrize("xy, priority, message", [
    ([[0, 0], [np.nan, 1]], None, "target 1 has non-finite"),
    ([[0, 0], [1, 1]], [1, -2], "target 1 has a negative priority"),
    ([[0, 0], [1, 1]], [1, 2.5], "target 1 has a non-integer priority"),
    ([[0, 0], [1, 1]], [1], "one entry per target"),
    ([[0, 0, 0]], None, r"\(m, 2\)"),
])
def test_bad_fields_raise_value_errors_naming_the_row(xy, priority, message):
    with pytest.raises(ValueError, match=message):
        Targets(xy, priority)


def test_targets_csv_round_trip_and_errors(tmp_path):
    field = random_targets(hex_focal_plane(7), 12, seed=4)
    path = tmp_path / "field.csv"
    field.to_csv(path)
    again = Targets.from_csv(path)
    assert np.array_equal(again.xy, field.xy) and np.array_equal(again.priority, field.priority)
    path.write_text("x_mm,y_mm,priority\n0,0,1\n1,1,high\n")
    with pytest.raises(ValueError, match=r"field\.csv:3: priority 'high'"):
        Targets.from_csv(path)
    path.write_text("x_mm,y_mm,priority\n0,0,1\n1,1,\n")
    with pytest.raises(ValueError, match=r"field\.csv:3: missing value in column 'priority'"):
        Targets.from_csv(path)
    path.write_text("ra,dec\n0,0\n")
    with pytest.raises(ValueError, match="missing columns"):
        Targets.from_csv(path)
    path.write_text("x,y\n3,4\n")
    assert Targets.from_csv(path).priority.tolist() == [1]
