"""OAS against a plain reference written from the paper's algorithm box (loops, no numpy)."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from assignment import assign
from assignment.ordering import tie_ranks
from models.geometry import PAPER
from tests.assignment.strategies import planes_and_fields


def reference_oas(centers, home_ferrules, xy, priority, rank, numerator, criterion):
    """The algorithm box, literally: targets by descending priority (seeded ties), each to the
    free reaching positioner of least ||q_i - q_t|| / ||q_i - mean(Q)|| (or / sum of distances
    for the exact criterion), with our documented decisions for the first target, a zero
    denominator and ties."""
    origin = home_ferrules if numerator == "ferrule" else centers
    order = sorted(range(len(xy)), key=lambda t: (-priority[t], rank[t]))
    free = set(range(len(centers)))
    allocated, pairs = [], []
    for t in order:
        candidates = [i for i in sorted(free)
                      if PAPER.r_min_mm <= math.dist(centers[i], xy[t]) <= PAPER.r_max_mm]
        if not candidates:
            continue

        def cost(i):
            near = math.hypot(origin[i][0] - xy[t][0], origin[i][1] - xy[t][1])
            if not allocated or len(candidates) == 1:
                return near
            if criterion == "bound":
                sx = sy = 0.0
                for j in allocated:
                    sx += centers[j][0]
                    sy += centers[j][1]
                mean = (sx / len(allocated), sy / len(allocated))
                spread = math.hypot(centers[i][0] - mean[0], centers[i][1] - mean[1])
            else:
                spread = 0.0
                for j in allocated:
                    spread += math.hypot(centers[i][0] - centers[j][0],
                                         centers[i][1] - centers[j][1])
            return near / spread if spread > 0 else math.inf

        def near(i):
            return math.hypot(origin[i][0] - xy[t][0], origin[i][1] - xy[t][1])

        best = min(candidates, key=lambda i: (cost(i), near(i), i))
        free.remove(best)
        allocated.append(best)
        pairs.append((best, t))
    return sorted(pairs)


@settings(max_examples=150, deadline=None)
@given(case=planes_and_fields(max_positioners=19, max_targets=40),
       seed=st.integers(0, 10 ** 6), numerator=st.sampled_from(["ferrule", "base"]),
       criterion=st.sampled_from(["bound", "exact"]))
def test_oas_equals_the_plain_reference(case, seed, numerator, criterion):
    plane, field = case
    rank = tie_ranks(len(field), np.random.default_rng(seed)).tolist()
    expected = reference_oas(plane.centers.tolist(), plane.home_ferrules.tolist(),
                             field.xy.tolist(), field.priority.tolist(), rank, numerator,
                             criterion)
    got = assign(plane, field, "oas", seed=seed, numerator=numerator, criterion=criterion)
    assert got.pairs == expected
