"""Checking a clearance gradient against finite differences, kinks included."""


def matches_a_slope(grad: float, f, at: float) -> bool:
    """Whether ``grad`` is the central difference of ``f`` at 0 (a smooth point) or lies
    between its one-sided differences (a kink). At a tie of closest features (two arm
    pairs, or two parallel zone edges whose closest points form a segment) the clearance
    is a minimum of smooth distances; its generalized gradient is then any convex
    combination of theirs, so a slope between the two one-sided ones. At a smooth point
    the one-sided differences agree and the interval is a point."""
    h, h_side, tol = 1e-4, 1e-6, 1e-4
    central = float(f(h) - f(-h)) / (2 * h)
    forward = (float(f(h_side)) - at) / h_side
    backward = (at - float(f(-h_side))) / h_side
    low, high = min(forward, backward) - tol, max(forward, backward) + tol
    return abs(grad - central) < tol or low <= grad <= high
