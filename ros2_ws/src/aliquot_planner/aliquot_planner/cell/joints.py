"""Motions of the cycle turned into joint trajectories for the drivers. Pure numpy.

Delta: the tip hangs tool_length below the platform centre P; joints from the closed-form IK (Eq. 1).
AUBO: the tool point is the mouth of the held tube; the flange normal is horizontal (α = π/2, Eq. 17) and
points from the flange to the tube, radially from the base turned by the motion's turn; the flange centre P
is gripper_offset behind the tube axis and grip_below_mouth below the mouth. Joints from the damped
least-squares IK of aliquot_planner.kinematics.aubo_ik, each sample seeded with the previous one (a continuous branch).

The AUBO driver queues one rest-to-rest moveJoint per point (blend 0): a segment of joint step dq lasts at
least t_min(dq) at the driver's speed and acceleration, so points are spaced so every segment fits in its
interval and the arm keeps the planned times.
"""
from __future__ import annotations

import math

import numpy as np

from aliquot_planner.cell.motions import Motion
from aliquot_planner.cell.params import CycleParams
from aliquot_planner.config import CellConfig
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.kinematics import delta as dk


class JointError(ValueError):
    """A motion sample has no joint solution (unreachable, outside the joint limits)."""


def delta_joints(tips: np.ndarray, cell: CellConfig) -> np.ndarray:
    """Drive angles (N, 3) [rad] for tool-tip points (N, 3) [m]; JointError when any is unreachable."""
    tips = np.atleast_2d(np.asarray(tips, dtype=float))
    plat = tips + np.array([0.0, 0.0, cell.delta.tool_length])
    theta, ok = dk.ik(plat, cell.delta)
    ok = np.asarray(ok) & dk.within_limits(theta, cell.delta)
    if not np.all(ok):
        i = int(np.flatnonzero(~ok)[0])
        raise JointError(f"delta tip {tips[i].round(4).tolist()} m is unreachable within the drive limits")
    return theta


def aubo_flange_targets(mouths: np.ndarray, turns: np.ndarray, p: CycleParams) -> tuple[np.ndarray, np.ndarray]:
    """Flange centres P (N, 3) [m] and flange normals (N, 3) for tube mouths (N, 3) and grip turns (N,) [rad]:
    the normal points radially from the base axis, turned by the grip turn about the tube axis."""
    mouths = np.atleast_2d(np.asarray(mouths, dtype=float))
    base = np.asarray(p.aubo_base_m, dtype=float)
    az = np.arctan2(mouths[:, 1] - base[1], mouths[:, 0] - base[0]) + np.asarray(turns, dtype=float)
    n = np.stack([np.cos(az), np.sin(az), np.zeros_like(az)], axis=1)
    P = mouths - p.gripper_offset_m * n - np.array([0.0, 0.0, p.grip_below_mouth_m])
    return P, n


def aubo_seed(flange, p: CycleParams) -> np.ndarray:
    """An elbow-up start guess for the IK: shoulder toward the flange, upper arm raised, forearm down, the
    wrist link hanging (θ2 + θ3 + θ4 = 0) and θ5 = -π/2 (flange normal horizontal)."""
    base = np.asarray(p.aubo_base_m, dtype=float)
    az = math.atan2(float(flange[1]) - base[1], float(flange[0]) - base[0])
    return np.array([az, 1.0, -2.0, 1.0, -math.pi / 2.0, 0.0])


def aubo_joints(mouths: np.ndarray, turns: np.ndarray, cell: CellConfig, p: CycleParams, seed: np.ndarray | None,
                tol_m: float = 2e-4, max_step_rad: float = 0.6) -> np.ndarray:
    """Joint angles (N, 6) [rad] for tube mouths and turns, continuous from seed; JointError when a sample has
    no solution or the branch jumps by more than max_step_rad between samples."""
    from aliquot_planner.kinematics import aubo_ik as ik

    P, n = aubo_flange_targets(mouths, turns, p)
    base = np.asarray(p.aubo_base_m, dtype=float)
    q = aubo_seed(P[0], p) if seed is None else np.asarray(seed, dtype=float)
    out = np.empty((len(P), 6))
    for i in range(len(P)):
        r = ik.solve(P[i], cell.aubo, normal=n[i], seed=q, base=base, tol_m=tol_m, restarts=0 if i else 8)
        if not r.ok and i:
            r = ik.solve(P[i], cell.aubo, normal=n[i], seed=q, base=base, tol_m=tol_m, restarts=8)
        if not r.ok:
            raise JointError(f"AUBO: no IK for the tube mouth {np.round(mouths[i], 4).tolist()} m "
                             f"(flange {np.round(P[i], 4).tolist()}, error {r.position_error_m:.4f} m)")
        if i and float(np.max(np.abs(r.q - q))) > max_step_rad:
            raise JointError(f"AUBO: IK branch jump of {float(np.max(np.abs(r.q - q))):.3f} rad at sample {i}")
        q = r.q
        out[i] = q
    if not np.all(ak.within_limits(out, cell.aubo)):
        raise JointError("AUBO: a sample leaves the joint limits")
    return out


def segment_min_time(dq: np.ndarray, v: float, a: float) -> float:
    """Shortest time [s] of one rest-to-rest joint move dq (6,) [rad] at speed ≤ v, acceleration ≤ a
    (the emulated controller's moveJoint profile, aliquot_aubo_driver.arm_model.path_profile)."""
    adq = float(np.max(np.abs(dq)))
    if adq <= 1e-12:
        return 0.0
    v_s, a_s = v / adq, a / adq
    if v_s * v_s / a_s > 1.0:
        v_s = math.sqrt(a_s)
    return v_s / a_s + 1.0 / v_s


def fine_times(motion: Motion, step_m: float = 0.02, step_rad: float = 0.04) -> np.ndarray:
    """Sample times (≥ 2) of a motion so the tool moves ≤ step_m and turns ≤ step_rad between samples."""
    t = np.linspace(0.0, motion.duration, 201)
    pts, turns = motion.point(t), motion.turn(t)
    travel = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    turning = float(np.sum(np.abs(np.diff(turns))))
    n = max(1, int(math.ceil(max(travel / step_m, turning / step_rad))))
    return np.linspace(0.0, motion.duration, n + 1)


def aubo_sample_times(motion: Motion, q_of, v: float, a: float, dt0: float, max_points: int,
                      margin: float = 0.85) -> tuple[np.ndarray, np.ndarray]:
    """Sample times (K+1,) from 0 to the motion's end and the joints there (K+1, 6): the finest uniform grid
    (≥ dt0, ≤ max_points - 1 intervals) on which every rest-to-rest segment fits within margin of its interval.

    q_of(points, turns) → joints, solved on a fine grid (continuity) and interpolated. Raises JointError when
    no grid keeps the timing.
    """
    T = motion.duration
    tf = fine_times(motion)
    qf = q_of(motion.point(tf), motion.turn(tf))
    n = max(1, min(max_points - 1, int(math.ceil(T / dt0 - 1e-9))))
    best = None
    for cand in sorted({n, *range(1, n + 1)}, reverse=True):
        t = np.linspace(0.0, T, cand + 1)
        q = np.stack([np.interp(t, tf, qf[:, j]) for j in range(qf.shape[1])], axis=1)
        dt = T / cand
        need = max(segment_min_time(q[i + 1] - q[i], v, a) for i in range(cand))
        if need <= margin * dt:
            return t, q
        if best is None or need / dt < best[0]:
            best = (need / dt, cand)
    raise JointError(f"AUBO motion {motion.name}: {T:.2f} s is too short for the joint limits "
                     f"(v {v} rad/s, a {a} rad/s^2; best grid needs {best[0]:.2f} x its interval)")
