"""Clearance in continuous time: a certified lower bound while two positioners move.

Frames are not enough: two arms can pass closer between two frames than at either. When a
positioner's pose moves along a straight joint-space segment from ``start`` to ``end``, no
point of its arms moves farther than ``L = alpha_reach · |Δalpha| + beta_reach · |Δbeta|``
(radians; :attr:`PositionerSpec.alpha_reach_mm
<models.geometry.PositionerSpec.alpha_reach_mm>` bounds the distance of any arm point from
the centre, ``beta_reach_mm`` from the elbow), and over a fraction ``1/m`` of the move no
farther than ``L/m``. The clearance of a pair changes no faster than its two displacements
together, so between samples ``k`` and ``k + 1`` of ``m`` it stays above
``(g_k + g_{k+1} − (L_a + L_b)/m) / 2``. :func:`swept_clearance` evaluates that bound and
halves the intervals whose bound is below the threshold (only those: the refinement follows
the closest approach) until every interval's bound is within :data:`SWEEP_TOLERANCE_MM` of
the threshold or above, a sample falls more than that below it, or :data:`MAX_DEPTH`
halvings are made.
"""

from __future__ import annotations

import numpy as np

from models.geometry import PositionerSpec, clearance

__all__ = ["MAX_DEPTH", "SWEEP_TOLERANCE_MM", "clear_throughout", "comes_below",
           "step_displacement_mm", "swept_clearance"]

SWEEP_TOLERANCE_MM = 1e-3
"""How far below the threshold the certified bound may stay (1 µm of a 1 mm margin): a pair
whose samples all clear the threshold and whose bound is within this of it is accepted. Without
it a pair that comes to rest exactly at the threshold could never be certified."""
MAX_DEPTH = 16
"""Halvings of one interval at most (65,536 sub-steps); an interval still undecided counts as
below the threshold."""
FIRST_SPLITS = 64
"""The finest first split of a step, before halving."""


def clear_throughout(spec: PositionerSpec, center_a, start_a, end_a, center_b, start_b, end_b,
                     distance_mm: float, ends) -> np.ndarray:
    """Whether each pair stays at least ``distance_mm`` apart for the whole step, both
    moving, certified without tolerance: a pair is certified ``SWEEP_TOLERANCE_MM`` above
    the distance (which bounds the halvings), and a pair that starts closer than that
    (final poses just clear of each other) at the distance itself. ``ends``: the
    clearances at the step's two ends. (Certified within the default tolerance, a planned
    path once passed 0.04 µm below the distance, which ``replay_plan``'s samples caught; with
    only the margin, two robots ending 0.43 µm above it could never move.)"""
    g0, g1 = (np.asarray(e, float).reshape(-1) for e in ends)
    ok = g1 >= distance_mm
    above = distance_mm + SWEEP_TOLERANCE_MM
    rows = tuple(np.asarray(r, float) for r in (start_a, end_a, start_b, end_b))
    spread = step_displacement_mm(spec, rows[0], rows[1]) + step_displacement_mm(
        spec, rows[2], rows[3])
    # the bound at the two ends settles most pairs: only the others are refined
    doubt = ok & ((np.minimum(g0, g1) < above) | ((g0 + g1 - spread) / 2 < distance_mm))
    if not doubt.any():
        return ok
    a, b = (np.broadcast_to(np.asarray(c, float), np.shape(r))[doubt]
            for c, r in ((center_a, start_a), (center_b, start_b)))
    ok[doubt] = _refined(spec, a, b, [r[doubt] for r in rows], g0[doubt], g1[doubt],
                         distance_mm)
    return ok


def _refined(spec, center_a, center_b, rows, g0, g1, distance_mm) -> np.ndarray:
    """:func:`clear_throughout`'s verdict on the pairs the ends did not settle: refined 1 µm
    above the distance where they start that far, at the distance itself where not."""
    ok = np.ones(g0.size, bool)
    above = distance_mm + SWEEP_TOLERANCE_MM
    for part, threshold, tolerance in ((g0 >= above, above, SWEEP_TOLERANCE_MM),
                                       (g0 < above, distance_mm, 0.0)):
        if not part.any():
            continue
        sa, ea, sb, eb = (r[part] for r in rows)
        low = swept_clearance(spec, center_a[part], sa, ea, center_b[part], sb, eb,
                              threshold, ends=(g0[part], g1[part]), tolerance_mm=tolerance)
        ok[part] = ~comes_below(g1[part], low, threshold, tolerance)
    return ok


def comes_below(end_mm, swept_mm, threshold_mm: float,
                tolerance_mm: float = SWEEP_TOLERANCE_MM) -> np.ndarray:
    """Whether a pair comes below ``threshold_mm`` during a step: its exact clearance at the
    step's end, or the certified bound over the step (:func:`swept_clearance`, called with
    the same ``tolerance_mm``) more than ``tolerance_mm`` below."""
    return (np.asarray(end_mm) < threshold_mm) | (np.asarray(swept_mm)
                                                  < threshold_mm - tolerance_mm)


def step_displacement_mm(spec: PositionerSpec, start_deg, end_deg) -> np.ndarray:
    """The farthest any arm point moves along the joint-space segments ``start → end``
    (arrays ``(..., 2)`` of degrees).

    Examples
    --------
    >>> from models.geometry import PAPER
    >>> round(float(step_displacement_mm(PAPER, (0, 0), (1, 0))), 4)   # 27 mm × 1°
    0.4712
    """
    delta = np.radians(np.abs(np.asarray(end_deg, float) - np.asarray(start_deg, float)))
    return spec.alpha_reach_mm * delta[..., 0] + spec.beta_reach_mm * delta[..., 1]


def swept_clearance(spec: PositionerSpec, center_a, start_a, end_a, center_b, start_b, end_b,
                    threshold_mm: float, ends=None,
                    tolerance_mm: float = SWEEP_TOLERANCE_MM) -> np.ndarray:
    """The smallest clearance of each pair while A moves ``start_a → end_a`` and B moves
    ``start_b → end_b`` in the same time, as far as it matters for ``threshold_mm``.

    Arrays of ``(m, 2)`` poses and centres, one row per pair. Where the result is at least
    ``threshold_mm − SWEEP_TOLERANCE_MM`` the pair provably stays that far apart during the
    whole move; below, either a sampled pose is below ``threshold_mm − tolerance_mm`` (the
    value is that sample's clearance) or the bound could not be lifted within
    :data:`MAX_DEPTH` halvings (the value is the bound). A sample between the two is no
    verdict: the intervals beside it are halved on. ``ends`` may pass the clearances at the
    two ends.
    ``tolerance_mm`` (:data:`SWEEP_TOLERANCE_MM` by default) is how far below the
    threshold a certified pair may come; 0 certifies the threshold itself (a pair starting
    just above it then needs more halvings near that end).

    Examples
    --------
    >>> from models.geometry import PAPER
    >>> # A's extended arm swings through B's, which points back at A: clear at both ends
    >>> a0, a1 = np.array([[60.0, 0.0]]), np.array([[-60.0, 0.0]])
    >>> b = np.array([[180.0, 0.0]])
    >>> ends = [clearance(PAPER, [0, 0], p, [40, 0], b) for p in (a0, a1)]
    >>> bool(min(ends) > 1.0)
    True
    >>> bool(swept_clearance(PAPER, [[0, 0]], a0, a1, [[40, 0]], b, b, 1.0)[0] < 1.0)
    True
    """
    start_a, end_a = np.asarray(start_a, float), np.asarray(end_a, float)
    start_b, end_b = np.asarray(start_b, float), np.asarray(end_b, float)
    center_a = np.broadcast_to(np.asarray(center_a, float), start_a.shape)
    center_b = np.broadcast_to(np.asarray(center_b, float), start_b.shape)
    if ends is None:
        ends = (clearance(spec, center_a, start_a, center_b, start_b),
                clearance(spec, center_a, end_a, center_b, end_b))
    g0, g1 = (np.asarray(e, float).reshape(-1) for e in ends)
    spread = step_displacement_mm(spec, start_a, end_a) + step_displacement_mm(spec, start_b,
                                                                              end_b)
    accept = threshold_mm - tolerance_mm
    low = np.minimum(np.minimum(g0, g1), (g0 + g1 - spread) / 2)
    # open intervals: pair, start and end times, clearances at both ends. A first uniform
    # split per pair, as fine as its margin at the ends asks (one batch instead of many
    # halvings), then halvings where the bound still falls short
    pair = np.flatnonzero((low < accept) & (np.minimum(g0, g1) >= threshold_mm))
    margin = np.maximum(np.minimum(g0[pair], g1[pair]) - accept, 1e-12)
    first = np.clip(np.ceil(spread[pair] / (2 * margin)), 1, FIRST_SPLITS).astype(np.int64)
    pair = np.repeat(pair, first)
    offset = np.arange(pair.size) - np.repeat(np.cumsum(first) - first, first)
    step = 1.0 / np.repeat(first, first)
    t0, t1 = offset * step, (offset + 1) * step
    inner = t0 > 0
    g_start = g0[pair].copy()
    if inner.any():
        u = pair[inner]
        g_start[inner] = clearance(spec, center_a[u], start_a[u] + t0[inner, None]
                                   * (end_a[u] - start_a[u]), center_b[u], start_b[u]
                                   + t0[inner, None] * (end_b[u] - start_b[u]))
    last = np.r_[t0[1:] == 0, True] if pair.size else np.zeros(0, bool)
    g_end = np.where(last, g1[pair], np.r_[g_start[1:], 0.0] if pair.size else g_start)
    ga, gb = g_start, g_end
    low[np.unique(pair)] = np.inf            # rebuilt from the intervals that close
    failed = np.zeros(low.size, dtype=bool)
    # a sample counts against the pair only below ``accept``: one between ``accept`` and the
    # threshold proves nothing about the points beside it, so its intervals are refined on
    below = ga < accept                      # a sample of the first split is already below
    np.minimum.at(low, pair[below], ga[below])
    failed[pair[below]] = True
    bound = (ga + gb - spread[pair] * (t1 - t0)) / 2
    done = bound >= accept
    np.minimum.at(low, pair[done], np.minimum(bound[done], np.minimum(ga, gb)[done]))
    keep = ~done & ~failed[pair]
    pair, t0, t1, ga, gb = pair[keep], t0[keep], t1[keep], ga[keep], gb[keep]
    for _ in range(MAX_DEPTH):
        if not pair.size:
            break
        middle = (t0 + t1) / 2
        gm = clearance(spec, center_a[pair], start_a[pair] + middle[:, None]
                       * (end_a[pair] - start_a[pair]), center_b[pair],
                       start_b[pair] + middle[:, None] * (end_b[pair] - start_b[pair]))
        below = gm < accept
        np.minimum.at(low, pair[below], gm[below])
        failed[pair[below]] = True
        # two halves per interval; a half is closed when its bound reaches ``accept``
        pair = np.concatenate([pair, pair])
        t_lo, t_hi = np.concatenate([t0, middle]), np.concatenate([middle, t1])
        g_lo, g_hi = np.concatenate([ga, gm]), np.concatenate([gm, gb])
        bound = (g_lo + g_hi - spread[pair] * (t_hi - t_lo)) / 2
        done = bound >= accept
        np.minimum.at(low, pair[done], np.minimum(bound[done], np.minimum(g_lo, g_hi)[done]))
        keep = ~done & ~failed[pair]
        pair, t0, t1, ga, gb = pair[keep], t_lo[keep], t_hi[keep], g_lo[keep], g_hi[keep]
    if pair.size:                 # undecided after MAX_DEPTH halvings: the bound stands
        bound = (ga + gb - spread[pair] * (t1 - t0)) / 2
        np.minimum.at(low, pair, bound)
    return low
