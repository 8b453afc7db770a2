"""ZoneGuard: the one check every motion passes before the wire (both drivers call it last).

Zone semantics (per scenario; arrays of zones.npz, all over the artifact's grid, frame `cell`):
* delta, keep-IN: every spherocylinder cell (Eqs. 19-22) of every link of every sample must lie inside
  the scenario's zone — home: the cells of P_h's links inflated by the servo tolerance (zones.home_tolerance_m);
  dosing: the work safety zone of the delta's dosing work at the layout's sites (zones/dosing_work.py);
  interaction: the work safety zone of every position clear of the table.
* AUBO, keep-OUT: no spherocylinder cell of any link of any sample, its payload's included (the gripper, and
  the tube or rack it carries: kinematics/payload.py), may lie in the scenario's delta zone — home: the delta's
  home zone; dosing: its dosing work zone; interaction: none (the drivers keep the robots apart there,
  docs/protocols.md). When carrying, every sample must also meet the orientation limit: Eq. 16 ('rack', α ≤ δα) or
  Eq. 17 ('tube', |α - π/2| ≤ δβ).
* Both robots, the table and the fixtures (zones/obstacles.py): every link keeps table.clearance_m from them,
  by the exact distance from its capsule to the box, in every scenario. The AUBO's base O→D and shoulder D→E
  stand on the table at heights no joint changes and are exempt.
A path (M, n_joints) [rad] is interpolated linearly in joint space so that no link point moves more than δ/2
between checked samples; NaN/inf, wrong shapes and joint-limit violations are refused before any geometry.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aliquot_planner.config import CellConfig, zone_inputs
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.kinematics import payload as pl
from aliquot_planner.zones import artifact as art
from aliquot_planner.zones import obstacles
from aliquot_planner.zones._jit import njit
from aliquot_planner.zones.artifact import ZoneArtifactError
from aliquot_planner.zones.grid import Grid
from aliquot_planner.zones.scenarios import CARRYING, GUARD_ZONES, ROBOTS, SCENARIOS
from aliquot_planner.zones.serial import MOUNTED_LINKS
from aliquot_planner.zones.spherocylinder import HALF_DIAG, _d2

__all__ = ["GuardResult", "ZoneGuard", "ZoneArtifactError"]

#: Upper bound on the interpolation substeps of one path segment (a guard against absurd inputs).
MAX_SAMPLES = 200_000


@dataclass(frozen=True)
class GuardResult:
    """Outcome of a check: ok, a reason, and for a violation the first sample, link and cell.

    sample_index indexes the checked (subdivided / thinned) samples and path_param is the same place as a
    fractional index into q_path; cell is the violating integer cell (Eq. 18, frame `cell`); margin_m is 0.0
    for a cell violation (the link's Eq. 22 cells reach the refused cell) and None when not computed.
    """

    ok: bool
    reason: str
    sample_index: int | None = None
    link: str | None = None
    cell: tuple[int, int, int] | None = None
    margin_m: float | None = None
    path_param: float | None = None
    n_samples: int = 0


@njit
def _check_segments(seg, radii, delta, lo, shape, zone, keep_in):
    """First (sample, link, ix, iy, iz) whose spherocylinder cell violates the zone; sample -1 when none.

    keep_in: a cell must be set in zone (cells outside the grid violate). Otherwise a set cell violates.
    The cells are those of spherocylinder.cap_cells_flat (Eqs. 20-22, walked column by column).
    """
    nx, ny, nz = shape[0], shape[1], shape[2]
    inv = 1.0 / delta
    for i in range(seg.shape[0]):
        for j in range(seg.shape[1]):
            p0x, p0y, p0z = seg[i, j, 0, 0], seg[i, j, 0, 1], seg[i, j, 0, 2]
            p1x, p1y, p1z = seg[i, j, 1, 0], seg[i, j, 1, 1], seg[i, j, 1, 2]
            r = radii[j]
            x0 = int(math.floor((min(p0x, p1x) - r) * inv))
            x1 = int(math.ceil((max(p0x, p1x) + r) * inv))
            y0 = int(math.floor((min(p0y, p1y) - r) * inv))
            y1 = int(math.ceil((max(p0y, p1y) + r) * inv))
            z0 = int(math.floor((min(p0z, p1z) - r) * inv))
            z1 = int(math.ceil((max(p0z, p1z) + r) * inv))
            vx, vy, vz = p1x - p0x, p1y - p0y, p1z - p0z
            vv = vx * vx + vy * vy + vz * vz
            vxy = vx * vx + vy * vy
            thr = HALF_DIAG * delta + r
            thr2 = thr * thr
            for ix in range(x0, x1 + 1):
                jx = ix - lo[0]
                wx = ix * delta - p0x
                for iy in range(y0, y1 + 1):
                    jy = iy - lo[1]
                    wy = iy * delta - p0y
                    if vxy > 0.0:
                        s = min(max((wx * vx + wy * vy) / vxy, 0.0), 1.0)
                    else:
                        s = 0.5
                    ex, ey = wx - s * vx, wy - s * vy
                    if ex * ex + ey * ey > thr2:
                        continue
                    ka = min(max(int(math.floor((p0z + s * vz) * inv)), z0), z1)
                    kb = ka + 1 if ka < z1 else ka
                    if _d2(wx, wy, ka * delta - p0z, vx, vy, vz, vv) <= thr2:
                        k_start = ka
                    elif _d2(wx, wy, kb * delta - p0z, vx, vy, vz, vv) <= thr2:
                        k_start = kb
                    else:
                        continue
                    lo_k = k_start
                    while lo_k - 1 >= z0 and _d2(wx, wy, (lo_k - 1) * delta - p0z, vx, vy, vz, vv) <= thr2:
                        lo_k -= 1
                    hi_k = k_start
                    while hi_k + 1 <= z1 and _d2(wx, wy, (hi_k + 1) * delta - p0z, vx, vy, vz, vv) <= thr2:
                        hi_k += 1
                    col_in = jx >= 0 and jy >= 0 and jx < nx and jy < ny
                    for iz in range(lo_k, hi_k + 1):
                        jz = iz - lo[2]
                        set_ = False
                        if col_in and jz >= 0 and jz < nz:
                            set_ = zone[(jx * ny + jy) * nz + jz]
                        if set_ != keep_in:
                            return i, j, ix, iy, iz
    return -1, -1, 0, 0, 0


@njit
def _check_fast(seg, radii, delta, lo, shape, zone, keep_in, clear):
    """_check_segments with a conclusive shortcut: clear (flat, [m]) is the distance from each cell centre to
    the nearest violating cell centre; a link whose axis samples (≤ δ/2 apart) each lie farther from every
    violating centre (clear at the sample's cell less the sample's distance to that centre) than its cell
    threshold (Eq. 22) plus half the sample spacing cannot touch a violating cell and is skipped; any other
    link is walked exactly. Same answers as _check_segments."""
    nx, ny, nz = shape[0], shape[1], shape[2]
    inv = 1.0 / delta
    for i in range(seg.shape[0]):
        for j in range(seg.shape[1]):
            p0x, p0y, p0z = seg[i, j, 0, 0], seg[i, j, 0, 1], seg[i, j, 0, 2]
            vx, vy, vz = seg[i, j, 1, 0] - p0x, seg[i, j, 1, 1] - p0y, seg[i, j, 1, 2] - p0z
            ln = math.sqrt(vx * vx + vy * vy + vz * vz)
            ns = int(math.ceil(2.0 * ln * inv)) + 1
            sp = ln / (ns - 1) if ns > 1 else 0.0
            need = HALF_DIAG * delta + radii[j] + 0.5 * sp + 1e-9
            safe = True
            for k in range(ns):
                t = k / (ns - 1) if ns > 1 else 0.0
                px, py, pz = p0x + t * vx, p0y + t * vy, p0z + t * vz
                cx = math.floor(px * inv + 0.5)
                cy = math.floor(py * inv + 0.5)
                cz = math.floor(pz * inv + 0.5)
                jx, jy, jz = int(cx) - lo[0], int(cy) - lo[1], int(cz) - lo[2]
                if jx < 0 or jy < 0 or jz < 0 or jx >= nx or jy >= ny or jz >= nz:
                    safe = False
                    break
                # triangle inequality: the sample is at least clear - |sample - centre| from any violating centre
                off = math.sqrt((px - cx * delta) ** 2 + (py - cy * delta) ** 2 + (pz - cz * delta) ** 2)
                if clear[(jx * ny + jy) * nz + jz] - off <= need:
                    safe = False
                    break
            if safe:
                continue
            a, b, ix, iy, iz = _check_segments(seg[i:i + 1, j:j + 1], radii[j:j + 1], delta, lo, shape, zone,
                                               keep_in)
            if a >= 0:
                return i, j, ix, iy, iz
    return -1, -1, 0, 0, 0


def clearance_field(zone: np.ndarray, keep_in: bool, delta: float) -> np.ndarray:
    """Flat float [m]: distance from each cell centre to the nearest violating cell centre (a set cell for
    keep-out; an unset or out-of-grid cell for keep-in; inf when there is none), for _check_fast."""
    from scipy.ndimage import distance_transform_edt

    bad = ~zone if keep_in else zone.copy()
    if keep_in:
        bad = np.pad(bad, 1, constant_values=True)   # the nearest out-of-grid cell lies in this layer
    if not bad.any():
        out = np.full(bad.shape, np.inf)
    else:
        out = distance_transform_edt(~bad) * delta
    if keep_in:
        out = out[1:-1, 1:-1, 1:-1]
    return np.ascontiguousarray(out.reshape(-1))


@njit
def _travel_kernel(seg, radii):
    """Per step: max over links of (endpoint travel + r · turn angle of the axis) [m]; inf on NaN."""
    k, nl = seg.shape[0], seg.shape[1]
    out = np.zeros(max(k - 1, 0))
    for i in range(k - 1):
        best = 0.0
        for j in range(nl):
            d = 0.0
            for e in range(2):
                dx = seg[i + 1, j, e, 0] - seg[i, j, e, 0]
                dy = seg[i + 1, j, e, 1] - seg[i, j, e, 1]
                dz = seg[i + 1, j, e, 2] - seg[i, j, e, 2]
                d = max(d, math.sqrt(dx * dx + dy * dy + dz * dz))
            # scalars, not lists: a list per link and step was most of a check's time
            ax0 = seg[i, j, 1, 0] - seg[i, j, 0, 0]
            ax1 = seg[i, j, 1, 1] - seg[i, j, 0, 1]
            ax2 = seg[i, j, 1, 2] - seg[i, j, 0, 2]
            bx0 = seg[i + 1, j, 1, 0] - seg[i + 1, j, 0, 0]
            bx1 = seg[i + 1, j, 1, 1] - seg[i + 1, j, 0, 1]
            bx2 = seg[i + 1, j, 1, 2] - seg[i + 1, j, 0, 2]
            na = math.sqrt(ax0 ** 2 + ax1 ** 2 + ax2 ** 2)
            nb = math.sqrt(bx0 ** 2 + bx1 ** 2 + bx2 ** 2)
            ang = 0.0
            if na > 0.0 and nb > 0.0:
                c = (ax0 * bx0 + ax1 * bx1 + ax2 * bx2) / (na * nb)
                ang = math.acos(min(max(c, -1.0), 1.0))
            t = d + radii[j] * ang
            if not (t == t):  # NaN
                t = math.inf
            best = max(best, t)
        out[i] = best
    return out


@njit
def _thin_kernel(travel, step):
    keep = np.zeros(travel.shape[0] + 1, np.bool_)
    keep[0] = True
    acc = 0.0
    for i in range(travel.shape[0]):
        if acc + travel[i] > step:
            keep[i] = True
            acc = 0.0
        acc += travel[i]
    keep[travel.shape[0]] = True
    return np.flatnonzero(keep)


def _thin(travel: np.ndarray, step: float) -> np.ndarray:
    """Indices of the samples to keep so that the summed travel between kept neighbours stays ≤ step."""
    return _thin_kernel(np.asarray(travel, float), float(step))


class ZoneGuard:
    """Checks robot paths against the zones of one artifact (see the module docstring for the semantics)."""

    def __init__(self, grid: Grid, zones: dict[str, np.ndarray], cell: CellConfig, meta: dict):
        self.grid = grid
        self.cell = cell
        self.meta = meta
        try:
            self.base = np.asarray(meta["placement_O_m"], float)
            table_z = float(meta["table_surface_z_m"])
            self.clearance_m = float(meta["guard"]["table_clearance_m"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ZoneArtifactError(f"zones.json lacks or garbles {exc}; rebuild the artifact") from exc
        self.obstacles = obstacles.static_obstacles(cell, table_z)
        self._zones = {}
        for key, (name, mode) in GUARD_ZONES.items():
            if name not in zones:
                raise ZoneArtifactError(f"zones artifact lacks {name}; rebuild it")
            self._zones[key] = (np.ascontiguousarray(zones[name], dtype=np.bool_).reshape(-1), mode == "in")
        # the AUBO's base and shoulder links stand on the table at heights no joint changes (O to D vertical,
        # D to E horizontal L0 above the table): check them against the delta's zone only (serial.MOUNTED_LINKS)
        self._aubo_base_zone = {s: np.ascontiguousarray(zones[f"guard_aubo_{s}"]).reshape(-1) for s in SCENARIOS}
        # distance-to-violation fields: most links are cleared by a few lookups (_check_fast)
        self.fast = True
        self._clear = {k: clearance_field(z.reshape(grid.shape), kin, grid.delta)
                       for k, (z, kin) in self._zones.items()}
        self._aubo_base_clear = {s: clearance_field(z.reshape(grid.shape), False, grid.delta)
                                 for s, z in self._aubo_base_zone.items()}
        self._lo = np.asarray(grid.lo, np.int64)
        self._shape = np.asarray(grid.shape, np.int64)
        self.delta_radii = dk.link_segments(np.zeros(3), np.array([0.0, 0.0, -1.0]), cell.delta)[1]
        self.aubo_radii = {c: pl.all_segments(np.zeros(6), cell.aubo, self.base, c)[1] for c in pl.CARRYING}
        self.aubo_names = {c: pl.all_segments(np.zeros(6), cell.aubo, self.base, c)[2] for c in pl.CARRYING}
        self.step_m = grid.delta / 2.0
        self._warm_up()

    def _warm_up(self) -> None:
        """Run every compiled kernel once (both robots, multi-sample paths, an orientation limit).

        A first check that compiles takes seconds and holds the GIL: done here, a driver's or the sequencer's
        first real motion is not the one that stalls its process (numba caches on disk after the first time).
        """
        qd = dk.ik(np.array([[0.0, 0.0, -0.9], [0.01, 0.0, -0.9]]), self.cell.delta)[0]
        if np.isfinite(qd).all():
            self.check_path("delta", qd, "interaction")
        qa = np.zeros((2, 6))
        qa[1, 0] = 0.05
        self.check_path("aubo", qa, "interaction")
        self.check_path("aubo", qa, "home", carrying="tube")

    @classmethod
    def load(cls, artifact_dir: str | Path, cell: CellConfig) -> ZoneGuard:
        """Load an artifact built from this cell config (ZoneArtifactError when missing or stale)."""
        a = art.load(artifact_dir, expect_sha256=cell.sha256, expect_inputs=zone_inputs(cell.raw))
        return cls(a.grid, a.arrays, cell, a.meta)

    # ------------------------------------------------------------------------------------------------
    def _segments(self, robot: str, q: np.ndarray, carrying: str = "none") -> tuple[np.ndarray, np.ndarray]:
        if robot == "delta":
            p, ok = dk.fk(q, self.cell.delta)
            seg, _ = dk.link_segments(q, p, self.cell.delta)
            return seg, ok
        seg, _, _ = pl.all_segments(q, self.cell.aubo, self.base, carrying)
        return seg, np.ones(len(q), bool)

    def _radii(self, robot: str, carrying: str = "none") -> np.ndarray:
        return self.delta_radii if robot == "delta" else self.aubo_radii[carrying]

    def _travel(self, robot: str, seg: np.ndarray, carrying: str = "none") -> np.ndarray:
        """Bound [m] on how far any point of any link moves between consecutive samples (K-1,)."""
        return _travel_kernel(np.ascontiguousarray(seg), self._radii(robot, carrying))

    def _densify(self, robot: str, q: np.ndarray,
                 carrying: str = "none") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Samples (K, n), their parameter along q_path (K,), link axes and assembly flags, such that no link
        point moves more than δ/2 between consecutive samples: long steps are subdivided (linearly in joint
        space), and runs of short steps are thinned to the samples that keep that bound (first and last kept).
        """
        q_s, prm = q, np.arange(len(q), dtype=float)
        seg, ok = self._segments(robot, q_s, carrying)
        for _ in range(6):
            if len(q_s) < 2:
                return q_s, prm, seg, ok
            travel = self._travel(robot, seg, carrying)
            if np.all(travel <= self.step_m):
                break
            n_sub = np.maximum(np.ceil(np.minimum(travel / self.step_m, MAX_SAMPLES)).astype(int), 1)
            if n_sub.sum() > MAX_SAMPLES:
                raise ValueError(f"path too long to check (more than {MAX_SAMPLES} samples)")
            fr = np.concatenate([np.arange(n) / n for n in n_sub])
            idx = np.repeat(np.arange(len(q_s) - 1), n_sub)
            q_s = np.vstack([q_s[idx] + fr[:, None] * (q_s[idx + 1] - q_s[idx]), q_s[-1:]])
            prm = np.concatenate([prm[idx] + fr * (prm[idx + 1] - prm[idx]), prm[-1:]])
            seg, ok = self._segments(robot, q_s, carrying)
        else:
            travel = self._travel(robot, seg, carrying)
            if not np.all(travel <= self.step_m):
                raise ValueError("path could not be sampled finer than δ/2 (joint motion too irregular)")
        keep = _thin(travel, self.step_m)
        return q_s[keep], prm[keep], seg[keep], ok[keep]

    def check_path(self, robot: str, q_path: np.ndarray, scenario: str, carrying: str | None = None) -> GuardResult:
        """Check a path (M, n_joints) [rad] of `robot` in `scenario`; the first violation, or ok."""
        if robot not in ROBOTS:
            return GuardResult(False, f"unknown robot {robot!r}; expected one of {ROBOTS}")
        if scenario not in SCENARIOS:
            return GuardResult(False, f"unknown scenario {scenario!r}; expected one of {SCENARIOS}")
        if carrying not in CARRYING and carrying != "none":
            return GuardResult(False, f"unknown carrying {carrying!r}; expected None, 'none', 'rack' or 'tube'")
        if robot == "delta" and carrying not in (None, "none"):
            return GuardResult(False, "the delta carries nothing that has an orientation limit")
        carrying = None if carrying == "none" else carrying
        load = "none" if carrying is None else carrying
        n = 3 if robot == "delta" else 6
        try:
            q = np.array(q_path, dtype=float)
        except (TypeError, ValueError):
            return GuardResult(False, "path is not numeric")
        if q.ndim == 1 and q.shape[0] == n:
            q = q[None, :]
        if q.ndim != 2 or q.shape[1] != n or q.shape[0] < 1:
            return GuardResult(False, f"path must have shape (M >= 1, {n}) for the {robot}, got {np.shape(q_path)}")
        bad = ~np.isfinite(q)
        if bad.any():
            i = int(np.argwhere(bad)[0, 0])
            return GuardResult(False, f"non-finite joint value at sample {i}", sample_index=i, path_param=float(i))
        geo = self.cell.delta if robot == "delta" else self.cell.aubo
        lim = dk.within_limits(q, geo) if robot == "delta" else ak.within_limits(q, geo)
        if not lim.all():
            i = int(np.flatnonzero(~lim)[0])
            return GuardResult(False, f"joint limit violated at sample {i}", sample_index=i, path_param=float(i))
        try:
            qs, prm, seg, ok = self._densify(robot, q, load)
        except ValueError as exc:
            return GuardResult(False, str(exc))
        if robot == "delta":
            if not ok.all():
                i = int(np.flatnonzero(~ok)[0])
                return GuardResult(False, "delta pose cannot be assembled (forward kinematics)", sample_index=i,
                                   path_param=float(prm[i]), n_samples=len(qs))
            lim = dk.within_limits(qs, geo)
        else:
            lim = ak.within_limits(qs, geo)
            if carrying not in (None, "none"):
                o0 = ak.orientation_ok(q, geo, carrying)          # every given waypoint ...
                o = ak.orientation_ok(qs, geo, carrying)          # ... and every checked sample
                if not o0.all():
                    i0 = int(np.flatnonzero(~o0)[0])
                    o = o & (prm < i0)
                    o[np.searchsorted(prm, i0, side="left"):] = False
                if not o.all():
                    i = int(np.flatnonzero(~o)[0])
                    eq = "Eq. 16" if carrying == "rack" else "Eq. 17"
                    return GuardResult(False, f"orientation limit for carrying a {carrying} ({eq}) violated",
                                       sample_index=i, path_param=float(prm[i]), n_samples=len(qs))
        if not lim.all():
            i = int(np.flatnonzero(~lim)[0])
            return GuardResult(False, "joint limit violated between samples", sample_index=i,
                               path_param=float(prm[i]), n_samples=len(qs))
        zone, keep_in = self._zones[(robot, scenario)]
        radii = self._radii(robot, load)
        names = dk.LINK_NAMES if robot == "delta" else self.aubo_names[load]
        seg = np.ascontiguousarray(seg)
        d, lo, sh = self.grid.delta, self._lo, self._shape
        if self.fast:
            def run(sg, rr, zz, kin, cl):
                return _check_fast(sg, rr, d, lo, sh, zz, kin, cl)
        else:
            def run(sg, rr, zz, kin, cl):
                return _check_segments(sg, rr, d, lo, sh, zz, kin)
        if robot == "aubo":
            m = MOUNTED_LINKS
            i, j, ix, iy, iz = run(np.ascontiguousarray(seg[:, :m]), radii[:m], self._aubo_base_zone[scenario],
                                   False, self._aubo_base_clear[scenario])
            if i < 0:
                i, j, ix, iy, iz = run(np.ascontiguousarray(seg[:, m:]), radii[m:], zone, False,
                                       self._clear[(robot, scenario)])
                j = j + m if i >= 0 else j
        else:
            i, j, ix, iy, iz = run(seg, radii, zone, keep_in, self._clear[(robot, scenario)])
        if i >= 0:
            what = "leaves" if keep_in else "enters"
            return GuardResult(False, f"{robot} link {names[j]} {what} the {scenario} zone at cell ({ix}, {iy}, {iz})",
                               sample_index=int(i), link=names[j], cell=(int(ix), int(iy), int(iz)),
                               path_param=float(prm[i]), n_samples=len(qs), margin_m=0.0)
        # the table and the fixtures, by exact distance (the AUBO's mounted links stand on the table)
        m = MOUNTED_LINKS if robot == "aubo" else 0
        hit = obstacles.first_violation(seg[:, m:], radii[m:], self.obstacles, self.clearance_m)
        if hit is not None:
            i, j, box, gap = hit
            return GuardResult(False, f"{robot} link {names[j + m]} comes {gap * 1e3:.1f} mm from the {box} "
                               f"(clearance {self.clearance_m * 1e3:.0f} mm)", sample_index=i, link=names[j + m],
                               path_param=float(prm[i]), n_samples=len(qs), margin_m=gap - self.clearance_m)
        return GuardResult(True, "ok", n_samples=len(qs))
