"""Joint trajectories for the drivers from the cycle's motions (moved out of the sequencer node). Pure numpy.

Delta: the motion sampled every sample_dt and mapped through the closed-form IK. AUBO: rest-to-rest segments
spaced so each fits its interval at the driver's joint speed and acceleration (cell.joints), with the red
line's IK solved once (a motion on the line with any time law is then an interpolation) and whole repeated
motions cached. The moves to the scripts' start poses are joint-space cosine ramps. SI units (s, rad, m).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from aliquot_planner.cell import cycle as cy
from aliquot_planner.cell import joints
from aliquot_planner.config import CellConfig


@dataclass(frozen=True)
class DriverLimits:
    """What the trajectories must respect: the AUBO driver's moveJoint speed [rad/s] and acceleration
    [rad/s²] and point count, the sample spacing [s] and the joint speed of the start-pose moves [rad/s]."""

    aubo_joint_speed_rad_s: float = 1.0
    aubo_joint_accel_rad_s2: float = 3.0
    aubo_max_points: int = 64
    sample_dt_s: float = 0.05
    goto_speed_rad_s: float = 0.4


def is_still(motion) -> bool:
    """True for a motion that does not move (a dwell: no trajectory is sent); known by construction for the
    cycle's motions (Motion.moving), else looked at on 7 samples."""
    if getattr(motion, "moving", None) is not None:
        return not motion.moving
    t = np.linspace(0.0, motion.duration, 7)
    pts, tr = motion.point(t), motion.turn(t)
    return float(np.max(np.abs(pts - pts[0]))) < 1e-7 and float(np.max(np.abs(tr - tr[0]))) < 1e-9


@dataclass
class TrajectoryPlanner:
    """Sample times (K+1,) and joints (K+1, n) of the cycle's motions for one model and cell."""

    cell: CellConfig
    model: cy.CycleModel
    limits: DriverLimits = field(default_factory=DriverLimits)
    _line: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)
    _cache: dict = field(default_factory=dict, repr=False)

    def motion(self, robot: str, motion, q_now: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A cycle motion of a robot starting at joints q_now; JointError when it has no joint solution."""
        if robot == "delta":
            n = max(1, int(math.ceil(motion.duration / self.limits.sample_dt_s)))
            t = np.linspace(0.0, motion.duration, n + 1)
            return t, joints.delta_joints(motion.point(t), self.cell)
        return self.aubo(motion, q_now)

    def line_table(self) -> tuple[np.ndarray, np.ndarray]:
        """IK of the tube mouth along the red line (2 mm steps, the line's grip turn), solved once."""
        if self._line is None:
            m = self.model
            lay, p = m.layout, m.params
            s = np.linspace(0.0, m.segment, max(2, int(np.ceil(m.segment / 0.002)) + 1))
            pts = lay.photo_point[None, :] + s[:, None] * lay.direction[None, :]
            q = joints.aubo_joints(pts, np.full(len(s), p.grip_turn_line_rad), self.cell, p, None)
            self._line = (s, q)
        return self._line

    def aubo(self, motion, q_now: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """An AUBO motion: samples on the red line (with the line's grip turn) from the line's IK table, the
        others from the IK seeded along the motion; whole repeated motions (every cycle's rack moves) from a
        cache keyed by the motion's samples and the start joints."""
        t_probe = np.linspace(0.0, motion.duration, 9)
        key = (motion.name, round(motion.duration, 6), np.round(motion.point(t_probe), 5).tobytes(),
               np.round(motion.turn(t_probe), 5).tobytes(), np.round(q_now, 2).tobytes())
        hit = self._cache.get(key)
        if hit is not None:
            return hit[0].copy(), hit[1].copy()
        m, lim = self.model, self.limits
        p = m.params
        s_tab, q_tab = self.line_table()

        def q_of(P, T):
            P = np.atleast_2d(P)
            T = np.broadcast_to(np.asarray(T, dtype=float), (len(P),))
            rel = P - m.layout.photo_point[None, :]
            ss = rel @ m.layout.direction
            off = np.max(np.abs(rel - ss[:, None] * m.layout.direction[None, :]), axis=1)
            on = (off < 1e-6) & (np.abs(T - p.grip_turn_line_rad) < 1e-9) & (ss >= -1e-6) & (ss <= m.segment + 1e-6)
            out = np.empty((len(P), 6))
            if np.any(on):
                out[on] = np.stack([np.interp(ss[on], s_tab, q_tab[:, j]) for j in range(6)], axis=1)
            for i in np.flatnonzero(~on):      # in order, each seeded with the previous solution
                prev = out[i - 1] if i > 0 else q_now
                out[i] = joints.aubo_joints(P[i:i + 1], T[i:i + 1], self.cell, p, prev)[0]
            return out

        dt0 = max(lim.sample_dt_s, 0.05)
        res = joints.aubo_sample_times(motion, q_of, lim.aubo_joint_speed_rad_s, lim.aubo_joint_accel_rad_s2, dt0,
                                       lim.aubo_max_points)
        if float(np.max(np.abs(res[1][0] - q_now))) > 0.05:   # not on the table's branch: solve it all
            res = joints.aubo_sample_times(
                motion, lambda P, T: joints.aubo_joints(P, T, self.cell, p, q_now), lim.aubo_joint_speed_rad_s,
                lim.aubo_joint_accel_rad_s2, dt0, lim.aubo_max_points)
        self._cache[key] = res
        return res[0].copy(), res[1].copy()

    def goto(self, robot: str, point, azimuth: float | None, q_now: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """A joint-space cosine ramp from q_now to the pose of a script's start (None when already there)."""
        lim = self.limits
        if robot == "delta":
            q_goal = joints.delta_joints(np.asarray(point)[None, :], self.cell)[0]
        else:
            q_goal = joints.aubo_joints(np.asarray(point)[None, :], np.array([azimuth or 0.0]), self.cell,
                                        self.model.params, None)[0]
        dist = float(np.max(np.abs(q_goal - q_now)))
        if dist < 1e-3:
            return None
        dur = max(dist / lim.goto_speed_rad_s, 0.5)
        n = max(2, int(math.ceil(dur / 0.25)))
        s = np.linspace(0.0, 1.0, n + 1)
        s = 0.5 - 0.5 * np.cos(np.pi * s)
        q = q_now[None, :] + s[:, None] * (q_goal - q_now)[None, :]
        t = np.linspace(0.0, dur, n + 1)
        if robot == "aubo":      # rest-to-rest segments must fit their intervals
            need = max(joints.segment_min_time(q[i + 1] - q[i], lim.aubo_joint_speed_rad_s,
                                               lim.aubo_joint_accel_rad_s2) for i in range(n))
            if need > 0.85 * dur / n:
                t = t * (need / (0.85 * dur / n))
        return t, q
