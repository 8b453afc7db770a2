"""Lattice-independent extremes for the placement (Eqs. 23-26): refined by bisection on the admissibility
boundary, so O and P_h do not move with the position lattice's step or the AUBO's joint step.

The lattice gives each extreme to within one step; the boundary between the last admissible and the first
inadmissible sample is then bisected to `tol`. All values in metres.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from aliquot_planner.config import AuboGeometry, DeltaGeometry
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.zones import workspace
from aliquot_planner.zones.segments import links_intersect
from aliquot_planner.zones.serial import AUBO_PAIRS


@dataclass(frozen=True)
class DeltaExtremes:
    """x_max: the largest admissible platform x [m] (over all y); z_at_x_max: its height [m]; z_top: the highest
    admissible point of the axis x = y = 0 [m]; z_widest_low: the lowest height whose section still reaches
    x_max (within the band tolerance) [m], where Eq. 25 puts the table."""

    x_max: float
    z_at_x_max: float
    z_top: float
    z_widest_low: float


def _ok(p: np.ndarray, g: DeltaGeometry, tilt: float | None) -> np.ndarray:
    return workspace.delta_admissible(np.atleast_2d(p), g, tilt)[0]


def _bisect_up(f_ok, a: float, b: float, tol: float) -> float:
    """Largest s in [a, b] with f_ok(s), given f_ok(a) and not f_ok(b) (one crossing assumed)."""
    while b - a > tol:
        m = 0.5 * (a + b)
        if f_ok(m):
            a = m
        else:
            b = m
    return a


def _column_max(y: np.ndarray, z: np.ndarray, x_lo: float, x_hi: float, h: float, g: DeltaGeometry,
                tilt: float | None, tol: float) -> np.ndarray:
    """Largest admissible x in [x_lo, x_hi] for each column (y_i, z_i): sampled every h, then the boundary
    after the last admissible sample bisected to tol, all columns at once (-inf where none is admissible)."""
    xs = np.arange(x_lo, x_hi + h / 2, h)
    P = np.stack(np.broadcast_arrays(xs[None, :], y[:, None], z[:, None]), -1).reshape(-1, 3)
    ok = _ok(P, g, tilt).reshape(len(y), len(xs))
    has = ok.any(1)
    k = np.where(has, len(xs) - 1 - np.argmax(ok[:, ::-1], axis=1), 0)
    a = np.where(has, xs[k], -np.inf)
    b = np.where(k < len(xs) - 1, xs[np.minimum(k + 1, len(xs) - 1)], xs[-1])
    act = has & (k < len(xs) - 1)
    while act.any() and float(np.max((b - a)[act])) > tol:
        m = 0.5 * (a + b)
        okm = _ok(np.stack([m, y, z], -1)[act], g, tilt)
        idx = np.flatnonzero(act)
        a[idx[okm]] = m[idx[okm]]
        b[idx[~okm]] = m[idx[~okm]]
        act &= (b - a) > tol
    return a


def delta_extremes(p_lattice: np.ndarray, g: DeltaGeometry, step: float, max_skew: float | None,
                   tol: float = 1e-5, band_tol: float = 1e-3) -> DeltaExtremes:
    """Refine the lattice's extremes (admissible points p_lattice (N, 3), lattice step `step`).

    x_max: the largest admissible x over (y, z) columns around the lattice's widest points, searched on
    nested column grids of 20, 4, 0.8 and 0.2 mm (the extreme can be a ridge off the plane y = 0 where the
    ball-joint limit meets a drive limit, or a flat band of heights, so no smooth optimiser applies); the boundary in x is bisected in
    every column. z_top: the axis boundary above the lattice's top, bisected. z_widest_low: the bottom of the
    band of heights whose sections reach within band_tol [m] of x_max (_widest_band_bottom).
    """
    p = np.asarray(p_lattice, float)
    x_lat = float(p[:, 0].max())
    near = p[p[:, 0] >= x_lat - step - 1e-9]
    ylo, yhi = near[:, 1].min() - step, near[:, 1].max() + step
    zlo, zhi = near[:, 2].min() - step, near[:, 2].max() + step
    x_hi = x_lat + 2 * step      # the true extreme lies within one lattice step beyond the lattice's
    best_x, best_y, best_z = -math.inf, 0.0, 0.0
    span_y, span_z, cy, cz = (yhi - ylo) / 2, (zhi - zlo) / 2, (yhi + ylo) / 2, (zhi + zlo) / 2
    grids = (2e-2, 4e-3, 8e-4, 2e-4)
    for hc in grids:
        ny, nz = int(math.ceil(span_y / hc)), int(math.ceil(span_z / hc))
        Y, Z = np.meshgrid(cy + np.arange(-ny, ny + 1) * hc, cz + np.arange(-nz, nz + 1) * hc, indexing="ij")
        y, z = Y.ravel(), Z.ravel()
        lo = x_lat - step if hc == grids[0] else best_x - 4 * hc - 2e-3
        xm = _column_max(y, z, lo, x_hi, max(hc / 2, 2.5e-4), g, max_skew, tol)
        i = int(np.argmax(xm))
        if xm[i] > best_x:
            best_x, best_y, best_z = float(xm[i]), float(y[i]), float(z[i])
        cy, cz, span_y, span_z = best_y, best_z, 2 * hc, 2 * hc
    if not math.isfinite(best_x):
        raise ValueError("no admissible point next to the lattice's widest points")
    x_star, z_star = best_x, best_z
    z_low = _widest_band_bottom(x_star, np.arange(ylo, yhi + 1e-9, 2.5e-3), z_star, g, max_skew, band_tol)

    axis = p[(np.abs(p[:, 0]) <= 1e-9) & (np.abs(p[:, 1]) <= 1e-9)]
    if len(axis) == 0:
        raise ValueError("no admissible lattice point on the axis x = y = 0")
    z_t = float(axis[:, 2].max())
    on_axis = lambda z: bool(_ok(np.array([0.0, 0.0, z]), g, max_skew)[0])  # noqa: E731
    z_top = z_t if on_axis(z_t + step) else _bisect_up(on_axis, z_t, z_t + step, tol)
    return DeltaExtremes(float(x_star), float(z_star), float(z_top), float(z_low))


def _widest_band_bottom(x_star: float, ys: np.ndarray, z_star: float, g: DeltaGeometry, max_skew: float | None,
                        band_tol: float) -> float:
    """The lowest z [m] below z_star down to which every section reaches x ≥ x_star - band_tol (for some y
    of ys).

    Why: Eq. 25 puts the table at the height of the delta's widest section. Where the ball-joint limit, not
    the height, bounds the reach, the widest section is a band of heights; the table goes at its bottom, so
    the whole widest part stays above it."""
    target = x_star - band_tol

    def reaches(z: float) -> bool:   # some point of the section at x = x_max - band_tol is admissible
        return bool(_ok(np.stack([np.full(len(ys), target), ys, np.full(len(ys), z)], -1), g, max_skew).any())

    z, h = z_star, 5e-3
    while reaches(z - h) and z - h > z_star - 1.0:
        z -= h
    lo, hi = z - h, z        # reaches(hi), not reaches(lo): bisect the lowest reaching height, mirrored
    return -_bisect_up(lambda s: reaches(-s), -hi, -lo, 2e-4)


def _aubo_admissible(q: np.ndarray, g: AuboGeometry) -> bool:
    """Joint limits and no self-intersection of non-adjacent links (as the enumeration tests them)."""
    if not ak.within_limits(q, g):
        return False
    seg, radii = ak.link_segments(q, g)
    return not bool(links_intersect(seg[None], radii, AUBO_PAIRS, 0.0)[0])


def aubo_x_range(g: AuboGeometry, lattice_range: tuple[float, float]) -> tuple[float, float]:
    """min and max of the flange point's x over admissible configurations with the base at O = 0 (Eq. 24) [m]:
    the lattice's range improved by a bounded optimisation from several starts (never worse than it)."""
    lo_q = np.append(np.asarray(g.joint_min, float)[:5], 0.0)
    hi_q = np.append(np.asarray(g.joint_max, float)[:5], 0.0)
    bounds = list(zip(lo_q[:5], hi_q[:5], strict=True))
    out = []
    for sign, lat in ((-1.0, lattice_range[1]), (1.0, lattice_range[0])):
        best = lat
        for t1 in np.linspace(lo_q[0], hi_q[0], 9):
            for t2 in (0.0, 0.5):
                x0 = np.clip(np.array([t1, t2, 0.3, -0.3, 0.0]), lo_q[:5], hi_q[:5])

                def f(x, sign=sign):
                    return sign * ak.anchors(np.append(x, 0.0), g)[-1, 0]
                r = minimize(f, x0, method="L-BFGS-B", bounds=bounds, options={"ftol": 1e-12, "gtol": 1e-10})
                qf = np.append(r.x, 0.0)
                if _aubo_admissible(qf, g):
                    val = float(ak.anchors(qf, g)[-1, 0])
                    best = max(best, val) if sign < 0 else min(best, val)
        out.append(best)
    return out[1], out[0]
