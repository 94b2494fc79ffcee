"""Closest points and distances of 2-D segments, vectorized: the kernel of every clearance."""

from __future__ import annotations

import numpy as np

__all__ = ["closest_points", "segment_distance"]

_TINY = 1e-12  # squared lengths below this are points


def segment_distance(p0, p1, q0, q1) -> np.ndarray:
    """Distance between segments ``p0-p1`` and ``q0-q1`` (arrays of shape ``(..., 2)``).

    Vectorized closest-point computation (clamped parameters on both segments), exact for
    degenerate segments too.

    Examples
    --------
    >>> float(segment_distance([0, 0], [1, 0], [0, 1], [1, 2]))
    1.0
    """
    p0, p1, q0, q1 = (np.asarray(x, dtype=float) for x in (p0, p1, q0, q1))
    d1, d2 = p1 - p0, q1 - q0
    a = d1[..., 0] * d1[..., 0] + d1[..., 1] * d1[..., 1]
    e = d2[..., 0] * d2[..., 0] + d2[..., 1] * d2[..., 1]
    product = a * e
    if np.ndim(product) == 0 or np.any(a <= _TINY) or np.any(e <= _TINY):
        # one pair (nothing to gain in place), or some segments are points
        point_p, point_q = closest_points(p0, p1, q0, q1)
        gap = point_p - point_q
        return np.hypot(gap[..., 0], gap[..., 1])
    return _proper_distance(p0, q0, d1, d2, a, e, product)


def _proper_distance(p0, q0, d1, d2, a, e, product) -> np.ndarray:
    """:func:`segment_distance` where no segment is a point: the arithmetic of
    :func:`closest_points`, operation for operation (the same bits: only the order of
    the operands of ``+`` and ``*`` differs), on one coordinate at a time and in place,
    without the closest points themselves. On the collision masks' fine capsule pairs it
    takes half the time. ``product``: ``a * e``."""
    d1x, d1y, d2x, d2y = d1[..., 0], d1[..., 1], d2[..., 0], d2[..., 1]
    rx, ry = p0[..., 0] - q0[..., 0], p0[..., 1] - q0[..., 1]
    f = d2x * rx
    f += d2y * ry
    c = d1x * rx
    c += d1y * ry
    b = d1x * d2x
    b += d1y * d2y
    limit = np.maximum(product, _TINY)
    limit *= _TINY
    denominator = product - b * b
    parallel = ~(denominator > limit)                   # (NaN too, as in closest_points)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = b * f
        s -= c * e
        s /= denominator
        np.clip(s, 0.0, 1.0, out=s)
        s[parallel] = 0.0
        t = b * s
        t += f
        t /= e
        clamped = np.clip(t, 0.0, 1.0)
        again = t != clamped
        if again.any():
            s_again = b * clamped
            s_again -= c
            s_again /= a
            s = np.where(again, np.clip(s_again, 0.0, 1.0, out=s_again), s)
    gap_x = d1x * s
    gap_x += p0[..., 0]
    gap_x -= q0[..., 0] + d2x * clamped
    gap_y = d1y * s
    gap_y += p0[..., 1]
    gap_y -= q0[..., 1] + d2y * clamped
    return np.hypot(gap_x, gap_y)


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
    tiny = _TINY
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
