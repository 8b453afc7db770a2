"""A literal implementation of Figs. 9 and 11 (Khalapyan et al. 2025): loops over positions, spherocylinders
and the cells of each range, as the paper describes. Slow on purpose; it is the reference the fast build
(aliquot_planner.zones) must match cell for cell on reduced problems (test_zones_literal.py, bench/zones.py).
"""
from __future__ import annotations

import math

import numpy as np

from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.zones.segments import segment_distance
from aliquot_planner.zones.serial import AUBO_PAIRS
from aliquot_planner.zones.workspace import DELTA_PAIRS, DELTA_REFERENCE_P


def eq18(m, delta):
    """S = [M / δ] (Eq. 18), rounding halves up."""
    return tuple(int(math.floor(v / delta + 0.5)) for v in m)


def spherocylinder_cells(p0, p1, r, delta):
    """Eqs. 20-22 literally: every S of the ranges whose distance d_s is not > 0.5·√3·δ + r."""
    out = []
    lo = [math.floor((min(p0[k], p1[k]) - r) / delta) for k in range(3)]
    hi = [math.ceil((max(p0[k], p1[k]) + r) / delta) for k in range(3)]
    v = [p1[k] - p0[k] for k in range(3)]
    vv = v[0] ** 2 + v[1] ** 2 + v[2] ** 2
    for sx in range(lo[0], hi[0] + 1):
        for sy in range(lo[1], hi[1] + 1):
            for sz in range(lo[2], hi[2] + 1):
                T = (sx * delta, sy * delta, sz * delta)
                w = [T[k] - p0[k] for k in range(3)]
                t = (v[0] * w[0] + v[1] * w[1] + v[2] * w[2]) / vv if vv > 0 else 0.0
                if t <= 0:
                    d2 = w[0] ** 2 + w[1] ** 2 + w[2] ** 2
                elif t >= 1:
                    d2 = sum((T[k] - p1[k]) ** 2 for k in range(3))
                else:
                    d2 = sum((w[k] - t * v[k]) ** 2 for k in range(3))
                thr = 0.5 * math.sqrt(3.0) * delta + r
                if not d2 > thr * thr:  # Eq. 22 not satisfied: the cell may touch the link
                    out.append((sx, sy, sz))
    return out


def _intersect(seg, radii, pairs, clearance):
    """True when any pair of links is closer than r_i + r_j + clearance (ref. [26])."""
    i, j = pairs[:, 0], pairs[:, 1]
    d = segment_distance(seg[i, 0], seg[i, 1], seg[j, 0], seg[j, 1])
    return bool(np.any(d < radii[i] + radii[j] + clearance))


def fig9_delta(A, g, delta, max_skew=None):
    """Fig. 9 for the delta: (W, B) as sets of cells for end-effector positions A (N, 3)."""
    th_ref, _ = dk.ik(DELTA_REFERENCE_P, g)
    ref_sign = dk.jacobian_det_sign(th_ref, DELTA_REFERENCE_P, g)
    W, B = set(), set()
    for p in np.asarray(A, float):
        if np.any(dk.radicand(p, g) < 0):
            continue  # unreachable (Eq. 1)
        theta, _ = dk.ik(p, g)
        if not dk.within_limits(theta, g):
            continue
        if dk.jacobian_det_sign(theta, p, g) != ref_sign:
            continue  # a singularity lies between this pose and the reference
        seg, radii = dk.link_segments(theta, p, g)
        if _intersect(seg, radii, DELTA_PAIRS, g.min_link_clearance):
            continue
        if max_skew is not None:   # each parallelogram's rod against its studs' axis t_i = (B_i1 - B_i2) / h
            skews = []
            for i in range(3):
                t_i = (seg[3 + 2 * i, 0] - seg[4 + 2 * i, 0]) / g.h
                for k in (3 + 2 * i, 4 + 2 * i):
                    rod = seg[k, 1] - seg[k, 0]
                    skews.append(math.asin(min(1.0, abs(float(rod @ t_i)) / float(np.linalg.norm(rod)))))
            if max(skews) > max_skew:
                continue
        W.add(eq18(p, delta))
        for j in range(len(radii)):
            B.update(spherocylinder_cells(seg[j, 0], seg[j, 1], radii[j], delta))
    return W, B


def fig11_aubo(configs, g, base, delta, C, mode=None, exempt=None):
    """Fig. 11 for the AUBO: (W, B) as sets of cells, given another robot's zone C (a set of cells).

    mode None | 'rack' | 'tube' is the orientation metric (Eqs. 16-17); exempt maps a link index to a set
    of cells it may touch (the base link standing on the table).
    """
    exempt = exempt or {}
    W, B = set(), set()
    radii = np.array([g.link_radius[k] for k in ak.LINK_NAMES])
    for q in np.asarray(configs, float):
        if not ak.within_limits(q, g):
            continue
        if not ak.orientation_ok(q, g, mode):
            continue
        seg, _ = ak.link_segments(q, g, base)
        if _intersect(seg, radii, AUBO_PAIRS, 0.0):
            continue
        D = set()
        clash = False
        for j in range(len(radii)):
            for S in spherocylinder_cells(seg[j, 0], seg[j, 1], radii[j], delta):
                if S in C and S not in exempt.get(j, ()):
                    clash = True
                    break
                D.add(S)
            if clash:
                break
        if clash:
            continue
        W.add(eq18(seg[-1, 1], delta))
        B |= D
    return W, B
