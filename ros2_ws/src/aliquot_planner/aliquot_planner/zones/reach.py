"""The AUBO's workspaces W (Table 1) by a per-cell existence search: a point joins W when an admissible
configuration puts the end effector P exactly there; Table 1 counts the cells whose centre or one of whose
8 corners does (touching_workspace_bits), workspace_bits searches one point per cell.

Why: a joint-space lattice leaves gaps between the P of neighbouring configurations that shrink only with the
5-D lattice, so its volumes never converge in 30 s. Here P is fixed and only the arm's redundancy is sampled:
given θ5 and φ = θ2 + θ3 + θ4, the AUBO's inverse kinematics is closed-form (θ1 from P's distance to the
base axis and the lateral offset, θ2 and θ3 from the planar two-link arm L2, L3, θ4 = φ - θ2 - θ3) with
up to 4 branches. The orientation limits fix the redundancy: 'rack' (Eq. 16, α ≤ δα) is θ5 = φ = ±π/2 (α = 0)
and a few offsets inside the cone; 'tube' (Eq. 17, α = π/2) is θ5 ∈ {0} with φ free or φ ∈ {0, π} with θ5
free, a 1-D search; 'none' samples (θ5, φ) on a 2-D lattice. Every candidate passes the same tests as the
enumeration (serial.py): joint limits, self-intersection of non-adjacent links (ref. [26]), α, and the
context's obstacle bits in the link cells (Fig. 11). A point stops searching once every (mode, context) bit is
found.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import distance_transform_edt

from aliquot_planner.config import AuboGeometry
from aliquot_planner.zones._jit import njit, prange
from aliquot_planner.zones.grid import Grid
from aliquot_planner.zones.serial import (
    MOUNTED_LINK_IGNORES,
    MOUNTED_LINKS,
    _anchors,
    _ctx_ok,
    _link_hits,
    _self_hit,
    aubo_lengths,
    pair_thresholds,
)

#: Search families: (kind, value) — kind 0: θ5 = value, φ on the lattice; kind 1: φ = value, θ5 on the
#: lattice; kind 2: θ5 and φ both on the lattice; kind 3: θ5 = φ = value (rack).
_HALF = 0.5 * math.pi


@njit
def _wrap(a):
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


@njit
def _try(px, py, pz, t5, phi, branch, L, O, qlo, qhi, q):
    """Closed-form IK for P (relative to O) given θ5, φ and a branch (bit 0: sign of the radial coordinate,
    bit 1: elbow); fills q[0:5]; False when unreachable or outside the joint limits."""
    L0, L1, L2, L3, L3b, L4, L5, L6 = L[0], L[1], L[2], L[3], L[4], L[5], L[6], L[7]
    c5, s5 = math.cos(t5), math.sin(t5)
    o = L1 - L3b + L5 + L6 * c5
    r2 = px * px + py * py - o * o
    if r2 < 0.0:
        return False
    a = math.sqrt(r2)
    if branch & 1:
        a = -a
    t1 = _wrap(math.atan2(py, px) + math.atan2(o, a))
    if t1 < qlo[0] or t1 > qhi[0]:
        return False
    cp, sp = math.cos(phi), math.sin(phi)
    aw = a - L4 * sp + L6 * s5 * cp
    zw = (pz - L0) + L4 * cp + L6 * s5 * sp
    c3 = (aw * aw + zw * zw - L2 * L2 - L3 * L3) / (2.0 * L2 * L3)
    if c3 > 1.0 or c3 < -1.0:
        return False
    t3 = math.acos(c3)
    if branch & 2:
        t3 = -t3
    if t3 < qlo[2] or t3 > qhi[2]:
        return False
    t2 = _wrap(math.atan2(zw, aw) - math.atan2(L3 * math.sin(t3), L2 + L3 * c3))
    if t2 < qlo[1] or t2 > qhi[1]:
        return False
    t4 = _wrap(phi - t2 - t3)
    if t4 < qlo[3] or t4 > qhi[3]:
        return False
    if t5 < qlo[4] or t5 > qhi[4]:
        return False
    q[0], q[1], q[2], q[3], q[4] = t1, t2, t3, t4, t5
    return True


@njit
def _link_bits_fast(a, k, r, delta, lo, shape, ctx, edt, buf, ignore):
    """Obstacle bits of link k's cells (as _link_hits) decided from the per-bit distance fields where they
    are conclusive: dist(axis, obstacle centres) is bounded by the field at samples ≤ δ apart (± the cell's
    half diagonal and half the sample spacing); only an inconclusive link is rasterised exactly."""
    hd = 0.5 * math.sqrt(3.0) * delta
    thr = hd + r
    x0, y0, z0 = a[k, 0], a[k, 1], a[k, 2]
    vx, vy, vz = a[k + 1, 0] - x0, a[k + 1, 1] - y0, a[k + 1, 2] - z0
    ln = math.sqrt(vx * vx + vy * vy + vz * vz)
    ns = int(math.ceil(ln / delta)) + 1
    sp = ln / (ns - 1) if ns > 1 else 0.0
    inv = 1.0 / delta
    l0 = l1 = l2 = np.inf
    u0 = u1 = u2 = np.inf
    for i in range(ns):
        t = i / (ns - 1) if ns > 1 else 0.0
        jx = int(math.floor((x0 + t * vx) * inv + 0.5)) - lo[0]
        jy = int(math.floor((y0 + t * vy) * inv + 0.5)) - lo[1]
        jz = int(math.floor((z0 + t * vz) * inv + 0.5)) - lo[2]
        if jx < 0 or jy < 0 or jz < 0 or jx >= shape[0] or jy >= shape[1] or jz >= shape[2]:
            n, hb, o = _link_hits(a, k, r, delta, lo, shape, ctx, buf, ignore)
            return hb
        f = (jx * shape[1] + jy) * shape[2] + jz
        e0, e1, e2 = edt[0, f], edt[1, f], edt[2, f]
        l0, u0 = min(l0, e0 - hd), min(u0, e0 + hd)
        l1, u1 = min(l1, e1 - hd), min(u1, e1 + hd)
        l2, u2 = min(l2, e2 - hd), min(u2, e2 + hd)
    bits = 0
    hi, lo_t = thr - 1e-9, thr + 1e-9 + 0.5 * sp
    for b in range(3):
        if (1 << b) & ignore:
            continue
        u = u0 if b == 0 else (u1 if b == 1 else u2)
        lw = l0 if b == 0 else (l1 if b == 1 else l2)
        if u <= hi:
            bits |= 1 << b
        elif lw <= lo_t:
            n, hb, o = _link_hits(a, k, r, delta, lo, shape, ctx, buf, ignore)
            return hb
    return bits


@njit
def _admit(q, L, O, radii, thr2, delta, lo, shape, ctx, edt, ctx_bits, mode_mask, da, db, found, a, buf):
    """Output bits (mode·n_ctx + ctx) that configuration q newly admits (0 when none)."""
    n_ctx = ctx_bits.shape[0]
    _anchors(q[0], q[1], q[2], q[3], q[4], L, O, a)
    cos_a = min(max((a[7, 2] - a[8, 2]) / L[7], -1.0), 1.0)
    al = math.acos(cos_a)
    mode_ok = mode_mask & 1
    if al <= da:
        mode_ok |= mode_mask & 2
    if abs(al - _HALF) <= db:
        mode_ok |= mode_mask & 4
    want = 0
    for m in range(3):
        if (mode_ok >> m) & 1:
            want |= ((1 << n_ctx) - 1) << (m * n_ctx)
    if (want & ~found) == 0:
        return 0
    # contexts still worth testing: some wanted mode lacks them (the obstacle test runs before the
    # self-intersection test: in the cells that search longest, most candidates fail on an obstacle, and
    # both tests only filter, so their order does not change the result)
    open_ctx = 0
    for m in range(3):
        if (mode_ok >> m) & 1:
            open_ctx |= (~found >> (m * n_ctx)) & ((1 << n_ctx) - 1)
    h = 0
    if ctx.shape[0] > 0:
        for kk in range(8):
            k = 7 - kk  # the links nearest P first: P lies next to the obstacles in the cells that search long
            h |= _link_bits_fast(a, k, radii[k], delta, lo, shape, ctx, edt, buf,
                                 MOUNTED_LINK_IGNORES if k < MOUNTED_LINKS else 0)
            if (_ctx_ok(h, ctx_bits) & open_ctx) == 0:
                return 0
    for k in range(2, 8):
        if _self_hit(a, k, 7, thr2):
            return 0
    ok = _ctx_ok(h, ctx_bits)
    out = 0
    for m in range(3):
        if (mode_ok >> m) & 1:
            out |= ok << (m * n_ctx)
    return out & want & ~found


@njit
def _try_branches(px, py, pz, t5, phi, mode_mask, L, O, qlo, qhi, radii, thr2, delta, lo, shape, ctx, edt,
                  ctx_bits, da, db, found, a, buf, q, witness, ci):
    """Every IK branch of P at (θ5, φ): the bits they newly admit in modes mode_mask, ORed into found (the last
    admitting configuration is the cell's witness)."""
    for br in range(4):
        if _try(px, py, pz, t5, phi, br, L, O, qlo, qhi, q):
            nb = _admit(q, L, O, radii, thr2, delta, lo, shape, ctx, edt, ctx_bits, mode_mask, da, db, found, a, buf)
            if nb:
                found |= nb
                for k in range(5):
                    witness[ci, k] = q[k]
    return found


@njit(parallel=True)
def _search(cells, L, O, qlo, qhi, radii, thr2, delta, lo, shape, ctx, edt, ctx_bits, da, db, lat5, latphi,
            reach2, n_threads, buf_len, init, off, rack_cone, out, witness):
    n_ctx = ctx_bits.shape[0]
    full = (1 << (3 * n_ctx)) - 1
    nyz = shape[1] * shape[2]
    nz = shape[2]
    n = cells.shape[0]
    thr7 = 0.5 * math.sqrt(3.0) * delta + radii[7] - 1e-9
    # P = the cell's centre + off (|off| ≤ half the cell's diagonal): the distance fields are exact at the
    # centre, so they bound P's distance to an obstacle centre from above by |off| more
    offn = math.sqrt(off[0] * off[0] + off[1] * off[1] + off[2] * off[2])
    for th in prange(n_threads):
        q = np.zeros(5)
        a = np.empty((9, 3))
        buf = np.empty(buf_len, np.int64)
        for ci in range(th, n, n_threads):
            f = cells[ci]
            ix, iy, iz = f // nyz, (f // nz) % shape[1], f % nz
            px = (ix + lo[0]) * delta + off[0] - O[0]
            py = (iy + lo[1]) * delta + off[1] - O[1]
            pz = (iz + lo[2]) * delta + off[2] - O[2]
            dz = pz - L[0]
            if px * px + py * py + dz * dz > reach2:
                continue
            # a context whose obstacle covers P's own cell is impossible (the flange link holds P)
            # ... and so is one with an obstacle centre within the flange link's cell threshold of P (P is a
            # cell centre, so the distance field is exact there)
            pbits = 0
            if ctx.shape[0] > 0:
                pbits = ctx[f]
                for b in range(3):
                    if edt[b, f] + offn <= thr7:
                        pbits |= 1 << b
            blocked = 0
            for c in range(n_ctx):
                if pbits & ctx_bits[c]:
                    blocked |= 1 << c
            imp = 0
            for m in range(3):
                imp |= blocked << (m * n_ctx)
            found = imp | (init[ci] & full)     # bits already found (by a coarser pass) are not searched again
            # rack (Eq. 16): θ5 = φ = ±π/2 (α = 0), then the samples of the cone α ≤ δα around it
            rack_all = ((1 << n_ctx) - 1) << n_ctx
            for j in range(rack_cone.shape[0]):
                if j > 0 and (found & rack_all) == rack_all:
                    break
                for s in range(2):
                    v = _HALF if s == 0 else -_HALF
                    found = _try_branches(px, py, pz, v + rack_cone[j, 0], v + rack_cone[j, 1], 3, L, O, qlo, qhi, radii, thr2, delta, lo, shape,
                                          ctx, edt, ctx_bits, da, db, found, a, buf, q, witness, ci)
            # tube (Eq. 17): θ5 = 0 with φ free, or φ ∈ {0, π} with θ5 free
            tube_all = (((1 << n_ctx) - 1) << (2 * n_ctx)) | ((1 << n_ctx) - 1)
            for fam in range(3):
                if (found & tube_all) == tube_all:
                    break
                nl = latphi.shape[0] if fam == 0 else lat5.shape[0]
                for i in range(nl):
                    if (found & tube_all) == tube_all:
                        break
                    if fam == 0:
                        t5, phi = 0.0, latphi[i]
                    else:
                        t5, phi = lat5[i], (0.0 if fam == 1 else math.pi)
                    found = _try_branches(px, py, pz, t5, phi, 5, L, O, qlo, qhi, radii, thr2, delta, lo, shape,
                                          ctx, edt, ctx_bits, da, db, found, a, buf, q, witness, ci)
            # none: (θ5, φ) on the 2-D lattice
            none_all = (1 << n_ctx) - 1
            if (found & none_all) != none_all:
                for i in range(lat5.shape[0]):
                    if (found & none_all) == none_all:
                        break
                    for j in range(latphi.shape[0]):
                        if (found & none_all) == none_all:
                            break
                        found = _try_branches(px, py, pz, lat5[i], latphi[j], 1, L, O, qlo, qhi, radii, thr2, delta, lo, shape,
                                              ctx, edt, ctx_bits, da, db, found, a, buf, q, witness, ci)
            out[ci] = (found & ~imp) & full


def rack_cone_offsets(delta_alpha: float, ring: int) -> np.ndarray:
    """(θ5, φ) offsets [rad] from ±π/2 for 'rack': (0, 0) (α = 0) first, then `ring` points on a circle of
    radius 0.999·δα and ring // 2 on one of δα / 2, all inside Eq. 16's cone (α = arccos(cos a · cos b) ≤ δα
    when a² + b² ≤ δα²)."""
    rows = [np.zeros((1, 2))]
    # the inner ring is turned by half its spacing, so its points fall between the rim's
    for n, rho, phase in ((ring, 0.999 * delta_alpha, 0.0), (ring // 2, 0.5 * delta_alpha, 0.5)):
        if n:
            t = 2.0 * math.pi * (np.arange(n) + phase) / n
            rows.append(np.c_[rho * np.cos(t), rho * np.sin(t)])
    return np.ascontiguousarray(np.concatenate(rows), float)


def redundancy_lattices(g: AuboGeometry, step: float) -> tuple[np.ndarray, np.ndarray]:
    """θ5 values inside its limits and φ values over [-π, π), both k·step [rad]."""
    k0, k1 = math.ceil(g.joint_min[4] / step - 1e-9), math.floor(g.joint_max[4] / step + 1e-9)
    lat5 = np.arange(k0, k1 + 1) * step
    n = int(round(2 * math.pi / step))
    latphi = -math.pi + np.arange(n) * (2 * math.pi / n)
    return van_der_corput(lat5), van_der_corput(latphi)


def distance_fields(ctx: np.ndarray, grid: Grid) -> np.ndarray:
    """(3, N) distance [m] from every cell centre to the nearest cell carrying obstacle bit 1, 2, 4 (inf when
    that bit is absent): exact Euclidean distance transforms, for the conclusive link tests."""
    out = np.full((3, grid.size), np.inf, np.float32)
    if ctx.size == 0:
        return out
    c = ctx.reshape(grid.shape)
    for b in range(3):
        m = (c & (1 << b)) != 0
        if m.any():
            out[b] = distance_transform_edt(~m).reshape(-1) * grid.delta
    return out


def van_der_corput(values: np.ndarray) -> np.ndarray:
    """The values reordered coarse-to-fine (bit-reversed index order), so an early exit finds spread samples."""
    n = len(values)
    bits = max(1, int(math.ceil(math.log2(max(n, 2)))))
    order = sorted(range(n), key=lambda i: int(format(i, f"0{bits}b")[::-1], 2))
    return np.asarray(values)[order]


def reach_bound(g: AuboGeometry) -> float:
    """Upper bound [m] on |P - D|: P - D = (L1 - L3b + L5 + L6 c5) n + (L2 u2 + L3 u23 + L4 w - L6 s5 u234) with
    n normal to the arm's plane and w ⊥ u234 in it, so |P - D|² ≤ (|L1 - L3b + L5| + L6)² + (L2 + L3 +
    √(L4² + L6²))² (0.98 m for the i5, against 1.39 m for the sum of the lengths: a third of the cells)."""
    lateral = abs(g.L1 - g.L3b + g.L5) + g.L6
    planar = g.L2 + g.L3 + math.hypot(g.L4, g.L6)
    return math.hypot(lateral, planar)


def candidate_cells(g: AuboGeometry, base: np.ndarray, grid: Grid, offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Flat indices of the grid cells whose centre + offset [m] lies within the reach bound of the shoulder D."""
    D = np.asarray(base, float) + np.array([0.0, 0.0, g.L0]) - np.asarray(offset, float)
    axes = [(np.arange(grid.shape[k]) + grid.lo[k]) * grid.delta - D[k] for k in range(3)]
    d2 = axes[0][:, None, None] ** 2 + axes[1][None, :, None] ** 2 + axes[2][None, None, :] ** 2
    return np.flatnonzero(d2.reshape(-1) <= reach_bound(g) ** 2)


def _face_neighbours_or(Wg: np.ndarray) -> np.ndarray:
    """OR of the bits of the 6 face neighbours of every cell of a (nx, ny, nz) bit grid."""
    out = np.zeros_like(Wg)
    out[1:] |= Wg[:-1]
    out[:-1] |= Wg[1:]
    out[:, 1:] |= Wg[:, :-1]
    out[:, :-1] |= Wg[:, 1:]
    out[:, :, 1:] |= Wg[:, :, :-1]
    out[:, :, :-1] |= Wg[:, :, 1:]
    return out


def workspace_bits(g: AuboGeometry, base: np.ndarray, grid: Grid, ctx_grid: np.ndarray | None,
                   ctx_bits: np.ndarray, step: float, n_threads: int = 2, cells: np.ndarray | None = None,
                   coarse_step: float | None = None, offset=(0.0, 0.0, 0.0),
                   init: np.ndarray | None = None, rack_cone_ring: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """W bits per cell (flat uint16 over the grid; bit mode·n_ctx + ctx) and a witness configuration (N, 5)
    per searched cell (NaN where none). cells: flat indices to search (default: every cell of the grid).

    coarse_step: search every cell on this coarser redundancy lattice (and 'rack' at α = 0 only) first, then
    search on `step` (and the whole rack cone) only the cells that lack a bit some face neighbour has,
    repeated until nothing changes (the boundary of each workspace). Every bit found is a true witness either
    way; what the fine pass skips are cells whose whole neighbourhood lacks the bit on the coarse lattice
    (test_zones_reach compares it with the full search).
    offset [m]: search the points centre + offset instead of the centres (|offset| ≤ half the cell's diagonal).
    init: bits per searched cell not to search for (they are reported as found).
    rack_cone_ring: 'rack' tries α = 0, then this many (θ5, φ) offsets on the rim of Eq. 16's cone and half
    as many inside it (0: α = 0 only, exact for δα = 0).
    """
    radii = np.array([g.link_radius[k] for k in ("base", "shoulder", "upper_arm", "elbow", "forearm",
                                                  "wrist1", "wrist2", "flange")], float)
    lo, shape, delta = np.asarray(grid.lo, np.int64), np.asarray(grid.shape, np.int64), grid.delta
    if cells is None:
        cells = np.arange(grid.size, dtype=np.int64)
    cells = np.ascontiguousarray(cells, np.int64)
    lengths = aubo_lengths(g)
    longest = max(lengths[2], lengths[3]) + 2 * (radii.max() + 2 * delta)
    buf_len = int(np.ceil(longest / delta + 1) ** 3)
    ctx = (np.zeros(0, np.uint8) if ctx_grid is None
           else np.ascontiguousarray(ctx_grid, np.uint8).reshape(-1))
    edt = distance_fields(ctx, grid)
    reach2 = (reach_bound(g) + 1e-9) ** 2
    n_bits = 3 * len(ctx_bits)
    full = (1 << n_bits) - 1
    off = np.asarray(offset, float).reshape(3)
    fine_cone = rack_cone_offsets(g.delta_alpha, rack_cone_ring)
    if np.linalg.norm(off) > 0.5 * math.sqrt(3.0) * delta + 1e-12:
        raise ValueError("offset beyond the cell's half diagonal")

    def run(sel: np.ndarray, lat_step: float, init: np.ndarray, cone: np.ndarray = fine_cone):
        lat5, latphi = redundancy_lattices(g, lat_step)
        out = np.zeros(len(sel), np.int64)
        wit = np.full((len(sel), 5), np.nan)
        _search(np.ascontiguousarray(sel, np.int64), lengths, np.asarray(base, float),
                np.asarray(g.joint_min, float), np.asarray(g.joint_max, float), radii, pair_thresholds(radii),
                float(delta), lo, shape, ctx, edt, np.asarray(ctx_bits, np.int64), float(g.delta_alpha),
                float(g.delta_beta), lat5, latphi, reach2, int(n_threads), buf_len,
                np.ascontiguousarray(init, np.int64), off, cone, out, wit)
        return out, wit

    W = np.zeros(grid.size, np.uint16)
    init = np.zeros(len(cells), np.int64) if init is None else np.asarray(init, np.int64) & full
    if coarse_step is None:
        out, witness = run(cells, step, init)
        W[cells] = out.astype(np.uint16)
        return W, witness
    out, witness = run(cells, coarse_step, init, rack_cone_offsets(g.delta_alpha, 0))   # α = 0 only
    W[cells] = out.astype(np.uint16)
    slot = np.full(grid.size, -1, np.int64)
    slot[cells] = np.arange(len(cells))
    is_cand = slot >= 0
    done = np.zeros(grid.size, bool)           # searched on the fine lattice already (for all its bits)
    while True:
        nb = _face_neighbours_or(W.reshape(grid.shape)).reshape(-1)
        todo = np.flatnonzero(is_cand & ~done & ((nb & ~W & full) != 0))
        if todo.size == 0:
            break
        done[todo] = True
        o2, w2 = run(todo, step, W[todo].astype(np.int64))
        gained = (o2 & ~W[todo].astype(np.int64)) != 0
        W[todo] = o2.astype(np.uint16)
        witness[slot[todo[gained]]] = w2[gained]
    return W, witness


def touching_bits(centre_bits: np.ndarray, corner_bits: np.ndarray) -> np.ndarray:
    """Bits of the cells that touch the workspace: a cell's own (centre) bits OR those of its 8 corners.

    centre_bits and corner_bits are (nx, ny, nz) grids; corner_bits[c] holds the bits of the point
    (c + lo + ½)·δ, so cell i's corners are the corner indices i - 1 and i on each axis."""
    out = centre_bits.copy()
    for sx in (0, 1):
        for sy in (0, 1):
            for sz in (0, 1):
                # cell i takes corner i - s: shift the corner grid up by s along each axis
                n = corner_bits.shape
                out[sx:, sy:, sz:] |= corner_bits[:n[0] - sx, :n[1] - sy, :n[2] - sz]
    return out


def _adjacent_or_and(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OR and AND of the bits of the 8 cells around every corner point: corner c touches cells c and c + 1 on
    each axis (cells beyond the grid count as empty)."""
    Tp = np.pad(T, ((0, 1), (0, 1), (0, 1)))
    n = T.shape
    o = np.zeros_like(T)
    a = np.full_like(T, -1)
    for sx in (0, 1):
        for sy in (0, 1):
            for sz in (0, 1):
                v = Tp[sx:sx + n[0], sy:sy + n[1], sz:sz + n[2]]
                o |= v
                a &= v
    return o, a


def touching_workspace_bits(g: AuboGeometry, base: np.ndarray, grid: Grid, ctx_grid: np.ndarray | None,
                            ctx_bits: np.ndarray, step: float, n_threads: int = 2,
                            coarse_step: float | None = None, prune: bool = True,
                            rack_cone_ring: int = 0) -> np.ndarray:
    """W bits (flat uint16) of the cells that touch each workspace: a cell's centre or one of its 8 corners is
    admissible (the converged form of the paper's W, whose cells hold some P of a joint lattice, Eq. 18).

    The centres come from workspace_bits. prune: a corner is searched only for the bits that some but not all
    of its 8 cells have (inside a workspace and far from it a corner changes nothing), then, as cells gain
    bits, for those that a face neighbour on the corner lattice has, until nothing changes; False searches
    every corner for every bit (the reference for the tests).
    """
    full = (1 << (3 * len(ctx_bits))) - 1
    kw = {"rack_cone_ring": rack_cone_ring}
    centre, _ = workspace_bits(g, base, grid, ctx_grid, ctx_bits, step, n_threads,
                               candidate_cells(g, base, grid), coarse_step, **kw)
    half = np.full(3, 0.5 * grid.delta)
    corner_cand = candidate_cells(g, base, grid, half)
    Wc = centre.reshape(grid.shape).astype(np.int64)
    if not prune:
        K, _ = workspace_bits(g, base, grid, ctx_grid, ctx_bits, step, n_threads, corner_cand, coarse_step,
                              offset=half, **kw)
        return touching_bits(Wc, K.reshape(grid.shape).astype(np.int64)).reshape(-1).astype(np.uint16)
    is_cand = np.zeros(grid.size, bool)
    is_cand[corner_cand] = True
    K = np.zeros(grid.size, np.int64)
    searched = np.zeros(grid.size, np.int64)
    T = Wc
    first = True
    while True:
        o, a = _adjacent_or_and(T)
        want = (o & ~a & full).reshape(-1) & ~searched
        if not first:
            # later passes: only where a face neighbour on the corner lattice was admitted (the boundary rule
            # of workspace_bits' fine passes; a cell's diagonal corners are not face neighbours)
            want &= _face_neighbours_or(K.reshape(grid.shape)).reshape(-1) & ~K
        first = False
        want[~is_cand] = 0
        todo = np.flatnonzero(want)
        if todo.size == 0:
            break
        got, _ = workspace_bits(g, base, grid, ctx_grid, ctx_bits, step, n_threads, todo, offset=half,
                                init=~want[todo] & full, **kw)
        K[todo] |= got[todo].astype(np.int64) & want[todo]
        searched[todo] |= want[todo]
        T = touching_bits(Wc, K.reshape(grid.shape))
    return T.reshape(-1).astype(np.uint16)
