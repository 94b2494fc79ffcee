"""Hexagonal focal planes, neighbours and the reachability table (models.focal_plane)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import cdist

from models.focal_plane import FocalPlane, hex_focal_plane, hex_spiral
from models.geometry import PAPER, SDSS_V, reachable
from models.targets import Targets


def test_hex_spiral_fills_whole_rings_at_1_7_19_37():
    for n, rings in ((1, 0), (7, 1), (19, 2), (37, 3)):
        plane = hex_focal_plane(n)
        radius = np.hypot(*plane.centers.T)
        assert radius.max() <= rings * PAPER.pitch_mm + 1e-9
        if n > 1:  # every cell of the outer ring is present: 6 * rings cells beyond ring - 1
            assert np.count_nonzero(radius > (rings - 1) * PAPER.pitch_mm + 1e-6) == 6 * rings


@given(st.integers(1, 130))
def test_hex_spiral_cells_are_distinct_and_prefixes_of_larger_spirals(n):
    cells = hex_spiral(n)
    assert len({tuple(c) for c in cells.tolist()}) == n
    assert np.array_equal(hex_spiral(n + 5)[:n], cells)
    plane = hex_focal_plane(n)
    if n > 1:  # the nearest neighbour of every positioner is one pitch away
        d = cdist(plane.centers, plane.centers)
        np.fill_diagonal(d, np.inf)
        assert np.allclose(d.min(axis=1), PAPER.pitch_mm)


@given(st.integers(2, 60), st.sampled_from([PAPER, SDSS_V]))
def test_neighbours_are_the_pairs_closer_than_twice_the_extent(n, spec):
    plane = hex_focal_plane(n, spec)
    d = cdist(plane.centers, plane.centers)
    i, j = np.nonzero(np.triu(d <= 2 * spec.extent_mm, k=1))
    assert sorted(zip(i.tolist(), j.tolist())) == [tuple(p) for p in plane.neighbours.tolist()]
    for a in range(n):
        for b in plane.neighbours_of(a).tolist():
            assert a in plane.neighbours_of(b).tolist()


@settings(max_examples=60)
@given(st.integers(1, 20), st.integers(0, 60), st.integers(0, 2 ** 32 - 1))
def test_reachability_table_equals_a_brute_force_check_of_every_pair(n, m, seed):
    rng = np.random.default_rng(seed)
    plane = hex_focal_plane(n)
    low, high = plane.centers.min(0) - 30, plane.centers.max(0) + 30
    field = Targets(rng.uniform(low, high, size=(m, 2)))
    table = plane.reachability(field)
    expected = {}
    for p in range(n):
        for t in range(m):
            flags = int(reachable(PAPER, plane.centers[p], field.xy[t]))
            if flags:
                expected[(p, t)] = flags
    got = {(int(p), int(t)): int(f) for p, t, f in
           zip(table.positioner, table.target, table.parities)}
    assert got == expected
    for t in range(m):
        assert table.positioners_of(t).tolist() == sorted(p for p, u in expected if u == t)
    for p in range(n):
        assert table.targets_of(p).tolist() == sorted(u for q, u in expected if q == p)
        for t in range(m):
            k = table.pair_index(p, t)
            assert (k >= 0) == ((p, t) in expected)
            if k >= 0:
                assert (table.positioner[k], table.target[k]) == (p, t)


def test_reachability_scales_to_5000_positioners_and_20000_targets():
    from models.targets import random_targets
    plane = hex_focal_plane(5000)
    field = random_targets(plane, 20000, seed=0)
    table = plane.reachability(field)
    assert table.reached_targets().mean() > 0.99   # uniform over workspaces: all but limits
    assert table.n_pairs > 3 * 20000


def test_focal_plane_from_csv(tmp_path):
    path = tmp_path / "plane.csv"
    path.write_text("x_mm,y_mm\n0,0\n25,0\n12.5,21.65\n")
    plane = FocalPlane.from_csv(path)
    assert plane.n_positioners == 3 and plane.neighbours.shape == (3, 2)


def test_focal_plane_csv_errors_name_the_file_and_row(tmp_path):
    path = tmp_path / "plane.csv"
    path.write_text("x,z\n0,0\n")
    with pytest.raises(ValueError, match=r"plane\.csv: missing columns"):
        FocalPlane.from_csv(path)
    path.write_text("x,y\n0,0\n1,oops\n")
    with pytest.raises(ValueError, match=r"plane\.csv:3: bad coordinates"):
        FocalPlane.from_csv(path)


def test_non_finite_centre_is_rejected_naming_the_positioner():
    with pytest.raises(ValueError, match="positioner 1"):
        FocalPlane([[0, 0], [np.nan, 1]])
