"""Minimum distance between two segments (the link-intersection test of ref. [26], Behera et al. 2021).

Two links (spherocylinders of radii r_i, r_j around segments) intersect when the distance between their
axes is below r_i + r_j (+ a clearance). Closest points by clamped projection (Ericson, RTCD §5.1.9).
"""
from __future__ import annotations

import numpy as np

from aliquot_planner.zones._jit import HAVE_NUMBA, njit

#: Squared length [m²] below which a segment counts as a point (1 pm): a degenerate segment is then replaced by
#: its first end, an error below 1e-12 m. (1e-12 m² = 1 µm let a 5 nm segment that touches the other one
#: report 5 nm, over-estimating the distance: the unsafe direction.)
_EPS = 1e-24


@njit
def seg_seg_dist2(p1x, p1y, p1z, q1x, q1y, q1z, p2x, p2y, p2z, q2x, q2y, q2z):
    """Squared minimum distance [m²] between segments p1q1 and p2q2 (scalars, for the compiled kernels)."""
    d1x, d1y, d1z = q1x - p1x, q1y - p1y, q1z - p1z
    d2x, d2y, d2z = q2x - p2x, q2y - p2y, q2z - p2z
    rx, ry, rz = p1x - p2x, p1y - p2y, p1z - p2z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    if a <= _EPS and e <= _EPS:
        s = 0.0
        t = 0.0
    elif a <= _EPS:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= _EPS:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            den = a * e - b * b
            s = min(max((b * f - c * e) / den, 0.0), 1.0) if den > _EPS else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    dx = (p1x + d1x * s) - (p2x + d2x * t)
    dy = (p1y + d1y * s) - (p2y + d2y * t)
    dz = (p1z + d1z * s) - (p2z + d2z * t)
    return dx * dx + dy * dy + dz * dz


def segment_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Minimum distance [m] between segments p1q1 and p2q2, vectorised over leading axes (..., 3)."""
    p1, q1, p2, q2 = (np.asarray(v, dtype=float) for v in (p1, q1, p2, q2))
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.sum(d1 * d1, -1)
    e = np.sum(d2 * d2, -1)
    f = np.sum(d2 * r, -1)
    c = np.sum(d1 * r, -1)
    b = np.sum(d1 * d2, -1)
    den = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(den > _EPS, np.clip((b * f - c * e) / den, 0.0, 1.0), 0.0)
        t = np.where(e > _EPS, (b * s + f) / e, 0.0)
        s_lo = np.where(a > _EPS, np.clip(-c / a, 0.0, 1.0), 0.0)
        s_hi = np.where(a > _EPS, np.clip((b - c) / a, 0.0, 1.0), 0.0)
    s = np.where(t < 0.0, s_lo, np.where(t > 1.0, s_hi, s))
    t = np.clip(t, 0.0, 1.0)
    # degenerate first segment (a point): project it onto the second
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(a <= _EPS, np.where(e > _EPS, np.clip(f / e, 0.0, 1.0), 0.0), t)
    s = np.where(a <= _EPS, 0.0, np.where(e <= _EPS, s_lo, s))
    diff = (p1 + d1 * s[..., None]) - (p2 + d2 * t[..., None])
    return np.sqrt(np.sum(diff * diff, -1))


@njit
def _links_intersect_kernel(seg, radii, pairs, clearance, out):
    # per position, the pairs in order until the first that intersects (the vectorised path checks them all)
    for n in range(seg.shape[0]):
        for k in range(pairs.shape[0]):
            i, j = pairs[k, 0], pairs[k, 1]
            d2 = seg_seg_dist2(seg[n, i, 0, 0], seg[n, i, 0, 1], seg[n, i, 0, 2],
                               seg[n, i, 1, 0], seg[n, i, 1, 1], seg[n, i, 1, 2],
                               seg[n, j, 0, 0], seg[n, j, 0, 1], seg[n, j, 0, 2],
                               seg[n, j, 1, 0], seg[n, j, 1, 1], seg[n, j, 1, 2])
            if np.sqrt(d2) < radii[i] + radii[j] + clearance:
                out[n] = True
                break


def links_intersect(seg: np.ndarray, radii: np.ndarray, pairs: np.ndarray, clearance: float = 0.0) -> np.ndarray:
    """True where any listed pair of links (seg (..., L, 2, 3), pairs (K, 2)) is closer than r_i + r_j + clearance."""
    seg = np.asarray(seg, dtype=float)
    pairs = np.asarray(pairs, dtype=int).reshape(-1, 2)
    if pairs.size == 0:
        return np.zeros(seg.shape[:-3], dtype=bool)
    if HAVE_NUMBA and seg.ndim == 4:
        out = np.zeros(seg.shape[0], bool)
        _links_intersect_kernel(np.ascontiguousarray(seg), np.asarray(radii, float),
                                np.ascontiguousarray(pairs, np.int64), float(clearance), out)
        return out
    i, j = pairs[:, 0], pairs[:, 1]
    dist = segment_distance(seg[..., i, 0, :], seg[..., i, 1, :], seg[..., j, 0, :], seg[..., j, 1, :])
    return np.any(dist < radii[i] + radii[j] + clearance, axis=-1)
