"""Workspaces W and work safety zones B of one robot from a set A of positions (Figs. 9 and 11).

Fig. 9: for every admissible position of A (reachable, no singularity, no link intersection) the position
joins W and the cells of all its spherocylinders join B. Fig. 11: the same given another robot's zone C —
a position joins W, and its cells join B, only when none of its cells is in C.
This module holds the delta robot's set A and admissibility metrics and the generic Fig. 9/11 kernels over
link segments; the AUBO's joint-space enumeration lives in serial.py.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aliquot_planner.config import DeltaGeometry
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.zones._jit import njit
from aliquot_planner.zones.grid import Grid, cell_of
from aliquot_planner.zones.segments import links_intersect
from aliquot_planner.zones.spherocylinder import cap_cells_flat, max_cells, rasterise

#: Link pairs of the delta checked for intersection (ref. [26]): links of different chains (upper arm and
#: both rods of chain i against those of chain j) and the dosing head against every rod and upper arm.
#: Links meeting at a joint (arm-rods at B_i, rods-platform at C_i, platform-tool at P) always touch.


def _delta_pairs() -> np.ndarray:
    chain = {0: [0, 3, 4], 1: [1, 5, 6], 2: [2, 7, 8]}
    pairs = [(a, b) for i in range(3) for j in range(i + 1, 3) for a in chain[i] for b in chain[j]]
    pairs += [(k, 12) for k in range(9)]
    return np.array(pairs, dtype=np.int64)


DELTA_PAIRS = _delta_pairs()
#: A reference position well inside the workspace whose Jacobian sign defines "no singularity crossed".
DELTA_REFERENCE_P = np.array([0.0, 0.0, -0.9])


def delta_position_grid(g: DeltaGeometry, step: float) -> np.ndarray:
    """Set A for the delta (Fig. 9): positions (N, 3) [m] on a lattice k·step (it contains x = y = 0).

    The cylinder bounds every reachable platform position: |(x, y)| ≤ R - r + d + e, -(d + e) ≤ z ≤ d.
    """
    R, r = g.a / (2 * np.sqrt(3)), g.c / np.sqrt(3)
    reach = R - r + g.d + g.e
    n_xy = int(np.ceil(reach / step))
    xs = np.arange(-n_xy, n_xy + 1) * step
    zs = np.arange(-int(np.ceil((g.d + g.e) / step)), int(np.ceil(g.d / step)) + 1) * step
    X, Y, Z = np.meshgrid(xs, xs, zs, indexing="ij")
    p = np.stack([X, Y, Z], -1).reshape(-1, 3)
    # |P_xy| ≤ R - r + d + e along any one chain: the box's corners are out of reach (a fifth of the points)
    return p[p[:, 0] ** 2 + p[:, 1] ** 2 <= reach * reach + 1e-12]


def dosing_side(p: np.ndarray) -> np.ndarray:
    """Scenario 2's positions (x > 0, Section 4) of p (N, 3) [m], closed: x ≥ 0, mask (N,).

    The zone of the open half-space is the zone of its closure (the cells are closed sets), and only the
    closure is sampled the same by every lattice: with x > 0 the first layer sits at x = step, so halving
    the step moved the zone's face toward the AUBO by step/2 and the dosing entries by 11-20 %.
    """
    return np.asarray(p, float).reshape(-1, 3)[:, 0] >= 0.0


@dataclass
class DeltaSet:
    """Admissible delta positions: p (N, 3), drive angles theta (N, 3), link axes seg (N, 13, 2, 3), radii (13,)."""

    p: np.ndarray
    theta: np.ndarray
    seg: np.ndarray
    radii: np.ndarray


def parallelogram_skew(seg: np.ndarray) -> np.ndarray:
    """Largest skew [rad] of the three parallelograms, (...,): the angle between a rod and the plane normal to
    its ball studs' axis t_i (B_i1 - B_i2 = h t_i). The ball cups turn freely about the studs (the parallelogram
    swinging in the arm's plane); what their opening limits is this deflection, the same at both ends."""
    out = np.zeros(seg.shape[:-3])
    for a, b in ((3, 4), (5, 6), (7, 8)):
        t = seg[..., a, 0, :] - seg[..., b, 0, :]
        rod = seg[..., a, 1, :] - seg[..., a, 0, :]
        s = np.abs((rod * t).sum(-1)) / (np.linalg.norm(rod, axis=-1) * np.linalg.norm(t, axis=-1))
        out = np.maximum(out, np.arcsin(np.clip(s, 0.0, 1.0)))
    return out


def delta_admissible(p: np.ndarray, g: DeltaGeometry, max_skew: float | None = None,
                     chunk: int = 200_000) -> tuple[np.ndarray, np.ndarray]:
    """Fig. 9's metrics for delta positions p (N, 3): (mask (N,), theta (N, 3)).

    A position is admissible when every radicand of Eq. 1 is ≥ 0 (reachable), the drive angles lie in the
    joint limits, the Jacobian sign equals the reference pose's (no singularity, Section 3), no
    parallelogram skews more than max_skew [rad] (the ball joints' opening; None = no limit) and no pair in
    DELTA_PAIRS is closer than r_i + r_j + min_link_clearance (ref. [26]).
    """
    p = np.asarray(p, float).reshape(-1, 3)
    th_ref, _ = dk.ik(DELTA_REFERENCE_P, g)
    ref_sign = dk.jacobian_det_sign(th_ref, DELTA_REFERENCE_P, g)
    mask = np.zeros(len(p), bool)
    theta = np.full((len(p), 3), np.nan)
    for s in range(0, len(p), chunk):
        pc = p[s:s + chunk]
        th, ok = dk.ik(pc, g)
        ok &= dk.within_limits(th, g)
        idx = np.flatnonzero(ok)
        if idx.size:
            sgn = dk.jacobian_det_sign(th[idx], pc[idx], g)
            idx = idx[sgn == ref_sign]
        if idx.size:
            seg, radii = dk.link_segments(th[idx], pc[idx], g)
            if max_skew is not None:   # the cheap filter first, before the pairwise test
                keep = parallelogram_skew(seg) <= max_skew
                idx, seg = idx[keep], seg[keep]
            keep = ~links_intersect(seg, radii, DELTA_PAIRS, g.min_link_clearance)
            idx = idx[keep]
        mask[s + idx] = True
        theta[s + idx] = th[idx]
    return mask, theta


def delta_set(p: np.ndarray, g: DeltaGeometry, max_skew: float | None = None) -> DeltaSet:
    """The admissible subset of positions p with their link axes."""
    mask, theta = delta_admissible(p, g, max_skew)
    pa, tha = p[mask], theta[mask]
    seg, radii = dk.link_segments(tha, pa, g)
    return DeltaSet(pa, tha, np.ascontiguousarray(seg), radii)


def workspace_cells(grid: Grid, points: np.ndarray) -> np.ndarray:
    """Boolean grid of the cells (Eq. 18) of end-effector positions points (N, 3): the workspace W."""
    out = grid.empty()
    cells = cell_of(points, grid.delta)
    if cells.size:
        if not np.all(grid.contains(cells)):
            raise ValueError("workspace points fall outside the zone grid")
        out.reshape(-1)[grid.flat(cells)] = True
    return out


def zone_fig9(grid: Grid, seg: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Work safety zone B (Fig. 9) of admissible positions with link axes seg (N, L, 2, 3)."""
    return rasterise(grid, seg, radii)


@njit
def _fig11_kernel(seg, radii, delta, lo, shape, other, out_b, admitted):
    buf = np.empty(max_cells(seg, radii, delta), np.int64)
    nl = seg.shape[1]
    # per-position scratch list of cells (set D of Fig. 11)
    dbuf = np.empty(buf.shape[0] * nl, np.int64)
    outside = 0
    for i in range(seg.shape[0]):
        nd = 0
        clash = False
        for j in range(nl):
            n, o = cap_cells_flat(seg[i, j, 0, 0], seg[i, j, 0, 1], seg[i, j, 0, 2],
                                  seg[i, j, 1, 0], seg[i, j, 1, 1], seg[i, j, 1, 2],
                                  radii[j], delta, lo, shape, buf)
            outside += o
            for k in range(n):
                if other[buf[k]]:
                    clash = True
                    break
                dbuf[nd] = buf[k]
                nd += 1
            if clash:
                break
        if not clash:
            admitted[i] = True
            for k in range(nd):
                out_b[dbuf[k]] = True
    return outside


def zone_fig11(grid: Grid, seg: np.ndarray, radii: np.ndarray, other: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fig. 11: (admitted (N,), zone B) of positions seg (N, L, 2, 3) given another robot's zone `other`."""
    seg = np.ascontiguousarray(np.asarray(seg, float))
    out = grid.empty()
    admitted = np.zeros(seg.shape[0], bool)
    if seg.shape[0]:
        outside = _fig11_kernel(seg, np.asarray(radii, float), grid.delta, np.asarray(grid.lo, np.int64),
                                np.asarray(grid.shape, np.int64), np.ascontiguousarray(other).reshape(-1),
                                out.reshape(-1), admitted)
        if outside:
            raise ValueError(f"{outside} link cells fall outside the zone grid")
    return admitted, out
