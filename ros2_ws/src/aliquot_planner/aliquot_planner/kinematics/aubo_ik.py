"""Numerical inverse kinematics of the AUBO-i5 for Cartesian targets (racks, photography point). Pure numpy.

Damped least squares on aliquot_planner.kinematics.aubo.flange_frame: the flange point P [m] (in the frame
of `base`, e.g. `cell` with base = O) and optionally the flange normal's direction (unit vector). The joint
limits are enforced by projecting every step into [joint_min, joint_max]; the Jacobian is by central
differences. Several seeds (the given one first, then deterministic random ones) are tried and the first
solution within tolerance returned.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aliquot_planner.config import AuboGeometry
from aliquot_planner.kinematics.aubo import flange_frame


@dataclass(frozen=True)
class IKResult:
    """q (6,) [rad]; ok when within tolerance; residual position error [m] and normal-angle error [rad]."""

    q: np.ndarray
    ok: bool
    position_error_m: float
    angle_error_rad: float
    iterations: int


def _residual(q: np.ndarray, g: AuboGeometry, base, p_target, n_target, w_dir: float) -> np.ndarray:
    P, R = flange_frame(q, g, base)
    r = [p_target - P]
    if n_target is not None:
        r.append(w_dir * (n_target - R[..., :, 2]))
    return np.concatenate(r, axis=-1)


def solve(p_target, g: AuboGeometry, *, normal=None, seed=None, base=None, tol_m: float = 1e-4,
          tol_rad: float = 1e-3, max_iter: int = 200, damping: float = 0.05, restarts: int = 8,
          rng_seed: int = 0, w_dir: float = 0.3) -> IKResult:
    """Joint angles putting the flange point at p_target [m] (and its normal along `normal`), within limits."""
    p_target = np.asarray(p_target, dtype=float)
    n_target = None
    if normal is not None:
        n_target = np.asarray(normal, dtype=float)
        n_target = n_target / np.linalg.norm(n_target)
    lo, hi = np.asarray(g.joint_min), np.asarray(g.joint_max)
    rng = np.random.default_rng(rng_seed)
    seeds = [np.clip(np.asarray(seed, float), lo, hi)] if seed is not None else []
    seeds += [rng.uniform(lo * 0.8, hi * 0.8) for _ in range(restarts)]
    best: IKResult | None = None
    h = 1e-6
    eye6 = np.eye(6) * h
    total_it = 0
    for q0 in seeds:
        q = q0.copy()
        for _it in range(max_iter):
            total_it += 1
            r = _residual(q, g, base, p_target, n_target, w_dir)
            perr = float(np.linalg.norm(r[:3]))
            aerr = 0.0
            if n_target is not None:
                aerr = float(np.arccos(np.clip(np.dot(flange_frame(q, g, base)[1][:, 2], n_target), -1, 1)))
            if perr <= tol_m and aerr <= tol_rad:
                return IKResult(q, True, perr, aerr, total_it)
            qs = np.vstack([q + eye6, q - eye6])
            rs = _residual(qs, g, base, p_target, n_target, w_dir)
            J = -(rs[:6] - rs[6:]).T / (2 * h)          # d(model)/dq = -d(residual)/dq
            lam2 = damping ** 2
            dq = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(J.shape[0]), r)
            step = np.linalg.norm(dq)
            if step > 0.5:
                dq *= 0.5 / step
            q = np.clip(q + dq, lo, hi)
            if step < 1e-10:
                break
        res = IKResult(q, False, perr, aerr, total_it)
        if best is None or res.position_error_m + res.angle_error_rad < best.position_error_m + best.angle_error_rad:
            best = res
    assert best is not None
    return best
