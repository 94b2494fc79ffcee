"""The order in which greedy assigners visit targets: priority first, seeded ties."""

from __future__ import annotations

import numpy as np

__all__ = ["priority_order", "tie_ranks"]


def tie_ranks(n: int, rng: np.random.Generator) -> np.ndarray:
    """A seeded random rank 0..n-1 per item: the tie-breaker when everything else is equal."""
    ranks = np.empty(n, dtype=np.int64)
    ranks[rng.permutation(n)] = np.arange(n)
    return ranks


def priority_order(priority: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Target indices by descending priority; equal priorities in a seeded random order.

    Examples
    --------
    >>> priority_order(np.array([1, 3, 2]), np.random.default_rng(0)).tolist()
    [1, 2, 0]
    """
    ranks = tie_ranks(priority.size, rng)
    return np.lexsort((ranks, -np.asarray(priority)))
