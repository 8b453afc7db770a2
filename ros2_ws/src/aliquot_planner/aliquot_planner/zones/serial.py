"""The AUBO-i5's workspaces and work safety zones by joint-space enumeration (Figs. 9 and 11, Section 4.5).

Set A is the lattice {k·step} of every joint within its limits (θ6 moves no anchor and is left out). The
enumeration is a tree: link k depends only on θ1..θ_k(its joints), so its cells are rasterised once per
prefix and a prefix whose links intersect (ref. [26]) prunes its whole subtree. One pass serves every
(orientation mode, context) pair of Table 1: a context is a set of obstacle bits (table, delta home zone,
delta dosing zone); a configuration is admitted in a context when none of its link cells carries one of
the context's bits (Fig. 11), and in a mode when α satisfies Eq. 16 ('rack') or Eq. 17 ('tube').
Outputs are bit grids: bit (mode·n_ctx + ctx) of W marks end-effector cells, of B link cells.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aliquot_planner.config import AuboGeometry
from aliquot_planner.zones._jit import njit, prange
from aliquot_planner.zones.grid import Grid
from aliquot_planner.zones.segments import seg_seg_dist2
from aliquot_planner.zones.spherocylinder import cap_cells_flat

MODES = ("none", "rack", "tube")
#: Obstacle bits of the context grid.
BIT_TABLE, BIT_HOME, BIT_DOSING = 1, 2, 4
#: Link pairs checked for self-intersection: every non-adjacent pair of the 8 links (anchors O..P).
AUBO_PAIRS = np.array([(i, j) for i in range(8) for j in range(i + 2, 8)], dtype=np.int64)
#: Links 0 (O -> D, vertical) and 1 (D -> E, horizontal at L0) stand on the table at heights no joint changes:
#: the table bit does not apply to them. (The table's cell layer, round(z_O/δ)·δ, can sit δ/2 above the base;
#: the shoulder's cell threshold would then "hit" it in every configuration.)
MOUNTED_LINKS = 2
MOUNTED_LINK_IGNORES = BIT_TABLE


def joint_lattice(lo: float, hi: float, step: float) -> np.ndarray:
    """Joint values k·step [rad] inside [lo, hi] (anchored at 0 so that 0, ±π/2 lie on it when step divides π/2)."""
    k0, k1 = math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9)
    return np.arange(k0, k1 + 1) * step


@dataclass
class SerialResult:
    """Bit grids W and B (flat uint16 over the grid), per-bit admitted counts and end-effector x range."""

    W: np.ndarray
    B: np.ndarray
    counts: np.ndarray
    x_range: np.ndarray  # (n_bits, 2) min/max of P.x relative to the base [m]
    n_configs: int
    outside: int


@njit
def _anchors(t1, t2, t3, t4, t5, L, O, out):
    s1, c1 = math.sin(t1), math.cos(t1)
    nx, ny = s1, -c1
    c2, s2 = math.cos(t2), math.sin(t2)
    c23, s23 = math.cos(t2 + t3), math.sin(t2 + t3)
    c234, s234 = math.cos(t2 + t3 + t4), math.sin(t2 + t3 + t4)
    c5, s5 = math.cos(t5), math.sin(t5)
    L0, L1, L2, L3, L3b, L4, L5, L6 = L[0], L[1], L[2], L[3], L[4], L[5], L[6], L[7]
    out[0, 0], out[0, 1], out[0, 2] = O[0], O[1], O[2]
    out[1, 0], out[1, 1], out[1, 2] = O[0], O[1], O[2] + L0
    out[2, 0], out[2, 1], out[2, 2] = out[1, 0] + L1 * nx, out[1, 1] + L1 * ny, out[1, 2]
    out[3, 0] = out[2, 0] + L2 * c1 * c2
    out[3, 1] = out[2, 1] + L2 * s1 * c2
    out[3, 2] = out[2, 2] + L2 * s2
    out[4, 0], out[4, 1], out[4, 2] = out[3, 0] - L3b * nx, out[3, 1] - L3b * ny, out[3, 2]
    out[5, 0] = out[4, 0] + L3 * c1 * c23
    out[5, 1] = out[4, 1] + L3 * s1 * c23
    out[5, 2] = out[4, 2] + L3 * s23
    out[6, 0], out[6, 1], out[6, 2] = out[5, 0] + L5 * nx, out[5, 1] + L5 * ny, out[5, 2]
    out[7, 0] = out[6, 0] + L4 * c1 * s234
    out[7, 1] = out[6, 1] + L4 * s1 * s234
    out[7, 2] = out[6, 2] - L4 * c234
    out[8, 0] = out[7, 0] + L6 * (c5 * nx - s5 * c1 * c234)
    out[8, 1] = out[7, 1] + L6 * (c5 * ny - s5 * s1 * c234)
    out[8, 2] = out[7, 2] - L6 * s5 * s234


@njit
def _link_hits(a, k, r, delta, lo, shape, ctx, buf, ignore):
    """Rasterise link k (anchors k -> k+1) into buf; returns (count, OR of its obstacle bits, outside)."""
    n, o = cap_cells_flat(a[k, 0], a[k, 1], a[k, 2], a[k + 1, 0], a[k + 1, 1], a[k + 1, 2],
                          r, delta, lo, shape, buf)
    bits = 0
    if ctx.shape[0] > 0:
        for i in range(min(n, buf.shape[0])):
            bits |= ctx[buf[i]]
    return n, bits & ~ignore, o


@njit
def _self_hit(a, k, upto, thr2):
    """True when link k is closer than r_k + r_j (+ clearance) to a non-adjacent link j < k - 1."""
    for j in range(0, k - 1):
        if j > upto:
            break
        d2 = seg_seg_dist2(a[j, 0], a[j, 1], a[j, 2], a[j + 1, 0], a[j + 1, 1], a[j + 1, 2],
                           a[k, 0], a[k, 1], a[k, 2], a[k + 1, 0], a[k + 1, 1], a[k + 1, 2])
        if d2 < thr2[j, k]:
            return True
    return False


@njit
def _ctx_ok(bits, ctx_bits):
    """Bitmask of contexts (bit c) whose obstacle bits are all absent from `bits`."""
    ok = 0
    for c in range(ctx_bits.shape[0]):
        if (bits & ctx_bits[c]) == 0:
            ok |= 1 << c
    return ok


@njit
def _spread(mode_ok, ctx_ok, n_ctx):
    """Output bits (mode·n_ctx + ctx) set for every admitted (mode, context) pair."""
    out = 0
    for m in range(3):
        if (mode_ok >> m) & 1:
            out |= ctx_ok << (m * n_ctx)
    return out


@njit
def _mark(buf, n, bits, out):
    for i in range(min(n, buf.shape[0])):
        out[buf[i]] |= bits


@njit(parallel=True)
def _enumerate(q1s, q2s, q3s, w4_kind, w4_val, q5opt, q4lo, q4hi, L, O, radii, thr2, delta, lo, shape, ctx,
               ctx_bits, modes, da, db, raster, n_threads, buf_len, W_out, B_out, counts_out, xr_out, out_cnt):
    n_ctx = ctx_bits.shape[0]
    n_bits = 3 * n_ctx
    nz = shape[2]
    ny = shape[1]
    inv = 1.0 / delta
    for th in prange(n_threads):
        a = np.empty((9, 3))
        bufs = np.empty((8, buf_len), np.int64)
        ns = np.zeros(8, np.int64)
        W = W_out[th]
        B = B_out[th]
        cnt = counts_out[th]
        xr = xr_out[th]
        outside = 0
        for i1 in range(th, q1s.shape[0], n_threads):
            _anchors(q1s[i1], 0.0, 0.0, 0.0, 0.0, L, O, a)
            h0 = 0
            h1 = 0
            if raster:
                ns[0], h0, o = _link_hits(a, 0, radii[0], delta, lo, shape, ctx, bufs[0], MOUNTED_LINK_IGNORES)
                outside += o
                ns[1], h1, o = _link_hits(a, 1, radii[1], delta, lo, shape, ctx, bufs[1], MOUNTED_LINK_IGNORES)
                outside += o
            acc1 = 0
            for i2 in range(q2s.shape[0]):
                _anchors(q1s[i1], q2s[i2], 0.0, 0.0, 0.0, L, O, a)
                if _self_hit(a, 2, 7, thr2) or _self_hit(a, 3, 7, thr2):
                    continue
                h23 = h0 | h1
                if raster:
                    ns[2], hb, o = _link_hits(a, 2, radii[2], delta, lo, shape, ctx, bufs[2], 0)
                    h23 |= hb
                    outside += o
                    ns[3], hb, o = _link_hits(a, 3, radii[3], delta, lo, shape, ctx, bufs[3], 0)
                    h23 |= hb
                    outside += o
                acc2 = 0
                for i3 in range(q3s.shape[0]):
                    _anchors(q1s[i1], q2s[i2], q3s[i3], 0.0, 0.0, L, O, a)
                    if _self_hit(a, 4, 7, thr2) or _self_hit(a, 5, 7, thr2):
                        continue
                    h45 = h23
                    if raster:
                        ns[4], hb, o = _link_hits(a, 4, radii[4], delta, lo, shape, ctx, bufs[4], 0)
                        h45 |= hb
                        outside += o
                        ns[5], hb, o = _link_hits(a, 5, radii[5], delta, lo, shape, ctx, bufs[5], 0)
                        h45 |= hb
                        outside += o
                    acc3 = 0
                    for i4 in range(w4_kind.shape[0]):
                        t4 = w4_val[i4]
                        if w4_kind[i4] == 1:
                            # θ2 + θ3 + θ4 = value: θ4 wrapped into [-π, π)
                            t4 = t4 - q2s[i2] - q3s[i3]
                            t4 = t4 - 2.0 * math.pi * math.floor((t4 + math.pi) / (2.0 * math.pi))
                        if t4 < q4lo or t4 > q4hi:
                            continue
                        _anchors(q1s[i1], q2s[i2], q3s[i3], t4, 0.0, L, O, a)
                        if _self_hit(a, 6, 7, thr2):
                            continue
                        h6 = h45
                        if raster:
                            ns[6], hb, o = _link_hits(a, 6, radii[6], delta, lo, shape, ctx, bufs[6], 0)
                            h6 |= hb
                            outside += o
                        acc4 = 0
                        for i5 in range(q5opt.shape[1]):
                            t5 = q5opt[i4, i5]
                            if math.isnan(t5):
                                break
                            _anchors(q1s[i1], q2s[i2], q3s[i3], t4, t5, L, O, a)
                            if _self_hit(a, 7, 7, thr2):
                                continue
                            cos_a = (a[7, 2] - a[8, 2]) / L[7]
                            cos_a = min(max(cos_a, -1.0), 1.0)
                            al = math.acos(cos_a)
                            mode_ok = modes & 1
                            if al <= da:
                                mode_ok |= modes & 2
                            if abs(al - 0.5 * math.pi) <= db:
                                mode_ok |= modes & 4
                            if mode_ok == 0:
                                continue
                            h7 = h6
                            if raster:
                                ns[7], hb, o = _link_hits(a, 7, radii[7], delta, lo, shape, ctx, bufs[7], 0)
                                h7 |= hb
                                outside += o
                            leaf = _spread(mode_ok, _ctx_ok(h7, ctx_bits), n_ctx)
                            if leaf == 0:
                                continue
                            px = a[8, 0] - O[0]
                            for b in range(n_bits):
                                if (leaf >> b) & 1:
                                    cnt[b] += 1
                                    if px < xr[b, 0]:
                                        xr[b, 0] = px
                                    if px > xr[b, 1]:
                                        xr[b, 1] = px
                            if raster:
                                jx = int(math.floor(a[8, 0] * inv + 0.5)) - lo[0]
                                jy = int(math.floor(a[8, 1] * inv + 0.5)) - lo[1]
                                jz = int(math.floor(a[8, 2] * inv + 0.5)) - lo[2]
                                if jx < 0 or jy < 0 or jz < 0 or jx >= shape[0] or jy >= ny or jz >= nz:
                                    outside += 1
                                else:
                                    W[(jx * ny + jy) * nz + jz] |= leaf
                                _mark(bufs[7], ns[7], leaf, B)
                            acc4 |= leaf
                        if raster and acc4:
                            _mark(bufs[6], ns[6], acc4, B)
                        acc3 |= acc4
                    if raster and acc3:
                        _mark(bufs[4], ns[4], acc3, B)
                        _mark(bufs[5], ns[5], acc3, B)
                    acc2 |= acc3
                if raster and acc2:
                    _mark(bufs[2], ns[2], acc2, B)
                    _mark(bufs[3], ns[3], acc2, B)
                acc1 |= acc2
            if raster and acc1:
                _mark(bufs[0], ns[0], acc1, B)
                _mark(bufs[1], ns[1], acc1, B)
            for k in range(8):
                if ns[k] > buf_len:
                    outside += 1_000_000_000
        out_cnt[th] = outside


def aubo_lengths(g: AuboGeometry) -> np.ndarray:
    """(L0, L1, L2, L3, L3b, L4, L5, L6) [m] in the kernel's order."""
    return np.array([g.L0, g.L1, g.L2, g.L3, g.L3b, g.L4, g.L5, g.L6], float)


def pair_thresholds(radii: np.ndarray, clearance: float = 0.0) -> np.ndarray:
    """(8, 8) squared distance thresholds (r_i + r_j + clearance)² for the self-intersection test."""
    t = radii[:, None] + radii[None, :] + clearance
    return t * t


def lattices(g: AuboGeometry, step: float) -> list[np.ndarray]:
    """Joint lattices θ1..θ5 (θ6 moves no link anchor)."""
    return [joint_lattice(g.joint_min[i], g.joint_max[i], step) for i in range(5)]


@dataclass
class Family:
    """A subset of set A: lattices of θ1..θ3 and wrist options (θ4 rule and value, θ5 values), for some modes.

    kind 0: θ4 = value; kind 1: θ2 + θ3 + θ4 = value (an orientation sub-manifold sampled exactly).
    """

    q1: np.ndarray
    q2: np.ndarray
    q3: np.ndarray
    w4_kind: np.ndarray
    w4_val: np.ndarray
    q5opt: np.ndarray  # (K4, M5), NaN-padded
    modes: int         # bit 0 none, 1 rack, 2 tube

    def configs(self, g: AuboGeometry) -> np.ndarray:
        """Every configuration (N, 6) of the family inside the joint limits, θ6 = 0 (for tests and the literal)."""
        out = []
        for t1 in self.q1:
            for t2 in self.q2:
                for t3 in self.q3:
                    for k in range(len(self.w4_kind)):
                        t4 = self.w4_val[k]
                        if self.w4_kind[k] == 1:
                            t4 = t4 - t2 - t3
                            t4 = t4 - 2.0 * math.pi * math.floor((t4 + math.pi) / (2.0 * math.pi))
                        if t4 < g.joint_min[3] or t4 > g.joint_max[3]:
                            continue
                        for t5 in self.q5opt[k]:
                            if np.isnan(t5):
                                break
                            out.append((t1, t2, t3, t4, t5, 0.0))
        return np.array(out, float).reshape(-1, 6)

    @property
    def size(self) -> int:
        """Upper bound on the number of configurations (before the θ4 limits)."""
        return len(self.q1) * len(self.q2) * len(self.q3) * int(np.sum(~np.isnan(self.q5opt)))


def _opts(kinds, vals, q5lists) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    m = max(len(q) for q in q5lists)
    q5 = np.full((len(kinds), m), np.nan)
    for i, q in enumerate(q5lists):
        q5[i, :len(q)] = q
    return np.asarray(kinds, np.int64), np.asarray(vals, float), q5


def families(g: AuboGeometry, step_none: float, step_tube: float, step_rack: float) -> list[Family]:
    """Set A of each orientation mode (Section 4.5), each on its own lattice k·step:

    none: the full lattice of θ1..θ5. rack (Eq. 16, α ≤ δα): α = 0 exactly, i.e. θ5 = ±π/2 with
    θ2 + θ3 + θ4 = ±π/2 (the 3-D sub-manifold, sampled finely). tube (Eq. 17, α = π/2 ± δβ): α = π/2 exactly,
    i.e. θ5 = 0 (θ4 free) or θ2 + θ3 + θ4 ∈ {0, π} (θ5 free). Sampling the sub-manifolds directly is what
    makes the orientation-limited volumes converge; every configuration still passes the α test in the kernel.
    """
    def lat(i, s):
        return joint_lattice(g.joint_min[i], g.joint_max[i], s)

    fams = []
    q4, q5 = lat(3, step_none), lat(4, step_none)
    k, v, o = _opts([0] * len(q4), q4, [q5] * len(q4))
    fams.append(Family(lat(0, step_none), lat(1, step_none), lat(2, step_none), k, v, o, 1))
    q4t, q5t = lat(3, step_tube), lat(4, step_tube)
    zero5 = [x for x in [0.0] if g.joint_min[4] <= x <= g.joint_max[4]]
    k, v, o = _opts([0] * len(q4t) + [1, 1], np.r_[q4t, 0.0, math.pi], [zero5] * len(q4t) + [q5t, q5t])
    fams.append(Family(lat(0, step_tube), lat(1, step_tube), lat(2, step_tube), k, v, o, 4))
    half = math.pi / 2
    k, v, o = _opts([1, 1], [half, -half], [[half], [-half]])
    fams.append(Family(lat(0, step_rack), lat(1, step_rack), lat(2, step_rack), k, v, o, 2))
    return fams


def enumerate_aubo(g: AuboGeometry, fam: Family, base: np.ndarray, grid: Grid | None,
                   ctx_grid: np.ndarray | None, ctx_bits: np.ndarray, clearance: float = 0.0,
                   n_threads: int = 2) -> SerialResult:
    """Run the enumeration of one family. grid None: no cells, only counts and x ranges (Section 4.2).

    ctx_bits (n_ctx,): the obstacle bits of each context; ctx_grid: the obstacle bits of each cell.
    """
    radii = np.array([g.link_radius[k] for k in ("base", "shoulder", "upper_arm", "elbow", "forearm",
                                                  "wrist1", "wrist2", "flange")], float)
    n_ctx = len(ctx_bits)
    n_bits = 3 * n_ctx
    raster = grid is not None
    if raster:
        lo, shape, delta = np.asarray(grid.lo, np.int64), np.asarray(grid.shape, np.int64), grid.delta
        size = grid.size
        lengths = aubo_lengths(g)
        longest = max(lengths[2], lengths[3]) + 2 * (radii.max() + 2 * delta)
        buf_len = int(np.ceil(longest / delta + 1) ** 3)
        ctx = np.ascontiguousarray(ctx_grid, np.uint8).reshape(-1)
    else:
        lo, shape, delta, size, buf_len = np.zeros(3, np.int64), np.ones(3, np.int64), 1.0, 1, 1
        ctx = np.zeros(0, np.uint8)
    W = np.zeros((n_threads, size), np.uint16)
    B = np.zeros((n_threads, size), np.uint16)
    counts = np.zeros((n_threads, n_bits), np.int64)
    xr = np.empty((n_threads, n_bits, 2))
    xr[..., 0], xr[..., 1] = np.inf, -np.inf
    out_cnt = np.zeros(n_threads, np.int64)
    _enumerate(np.asarray(fam.q1, float), np.asarray(fam.q2, float), np.asarray(fam.q3, float),
               fam.w4_kind, fam.w4_val, fam.q5opt, float(g.joint_min[3]), float(g.joint_max[3]),
               aubo_lengths(g), np.asarray(base, float), radii, pair_thresholds(radii, clearance), float(delta),
               lo, shape, ctx, np.asarray(ctx_bits, np.int64), int(fam.modes), g.delta_alpha, g.delta_beta,
               raster, n_threads, buf_len, W, B, counts, xr, out_cnt)
    x_range = np.stack([xr[..., 0].min(0), xr[..., 1].max(0)], -1)
    return SerialResult(np.bitwise_or.reduce(W, 0), np.bitwise_or.reduce(B, 0), counts.sum(0), x_range,
                        fam.size, int(out_cnt.sum()))


def subfamily(fam: Family, i1: slice) -> Family:
    """The same family restricted to a slice of θ1 (for progress and memory)."""
    return Family(fam.q1[i1], fam.q2, fam.q3, fam.w4_kind, fam.w4_val, fam.q5opt, fam.modes)


def bit(mode: str, ctx: int, n_ctx: int) -> int:
    """Output bit index of (mode, context)."""
    return MODES.index(mode) * n_ctx + ctx
