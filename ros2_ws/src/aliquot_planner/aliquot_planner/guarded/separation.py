"""The interference check between the two robots (pure numpy; m, rad, s).

Every link of the robot that moves (its sampled path, payload included) against the other robot's links at
its latest measured joints, each of those grown by what the other can travel before it stops
(SafetyParams.growth_m: per link the smaller of the robot's link-speed cap and the kinematic bound of
its joint speeds at the measured pose, times the state's age plus the stopping time). The least clearance (axis distance - both radii - growth) must be at least
`min_separation_m`. Only the meeting itself is exempt, as the contact monitor defines it (cell.contact.
tip_in_meeting): while the dosing tip is over the held tube's mouth or inside the tube (for the drivers,
within the tube's capsule radius below the mouth: see meeting()), and the tube lies in
the meeting corridor (the horizontal band of radius meeting_corridor_radius_m around the layout's line of
interaction, photo_point_m along interaction_direction), the delta's tool and platform against the tube and
the gripper are the designed contact.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aliquot_planner.cell.contact import MEETING_DELTA, MEETING_PAYLOAD, meeting_corridor, tip_in_meeting
from aliquot_planner.config import CellConfig
from aliquot_planner.guarded.peer import SafetyParams
from aliquot_planner.interaction.line import line_from_config
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.kinematics import payload as pl
from aliquot_planner.zones.segments import segment_distance

#: The path is checked at joint steps of at most this [rad] (the AUBO's knots lie up to 0.3 rad apart; a
#: link end 1 m from a joint then moves <= 10 mm between checked samples, within the links' 10 mm clearance).
MAX_STEP_RAD = 0.01


def densify(path: np.ndarray, max_step: float) -> np.ndarray:
    """The joint path (K, n) with samples inserted so that no joint moves more than max_step between two."""
    if len(path) < 2:
        return path
    steps = np.maximum(1, np.ceil(np.max(np.abs(np.diff(path, axis=0)), axis=1) / max_step)).astype(int)
    parts = [path[:1]]
    for i, k in enumerate(steps):
        f = np.arange(1, k + 1)[:, None] / k
        parts.append(path[i] + f * (path[i + 1] - path[i]))
    return np.vstack(parts)


@dataclass(frozen=True)
class Gap:
    """The least clearance found [m] (inf when none) and where: path sample, own link, other's link."""

    clearance_m: float
    sample: int = -1
    own_link: str = ""
    other_link: str = ""

    @property
    def ok(self) -> bool:
        return self.clearance_m >= 0.0


class SeparationCheck:
    """Least clearance between a robot's path and the other robot's measured links (minus the limit)."""

    def __init__(self, cell: CellConfig, aubo_base, safety: SafetyParams) -> None:
        self.cell, self.safety = cell, safety
        self.base = np.asarray(aubo_base, float)
        line = line_from_config(cell)
        self.c0 = np.array(line.photo[:2])
        self.dir = np.array(line.direction[:2])
        self.length = float(line.length_m)
        self._cache = None
        self._mouth_cache = None

    def links(self, robot: str, q, carrying: str | None = None):
        """Link axes (..., k, 2, 3), radii (k,), names; NaN axes where a delta pose does not assemble."""
        q = np.asarray(q, float)
        if robot == "delta":
            p, ok = dk.fk(q, self.cell.delta)
            seg, r = dk.link_segments(q, p, self.cell.delta)
            seg = np.where(np.asarray(ok)[..., None, None, None], seg, np.nan)
            return seg, r, dk.LINK_NAMES
        return pl.all_segments(q, self.cell.aubo, self.base, carrying)

    def in_corridor(self, pts) -> np.ndarray:
        """Points (..., 3) within the corridor radius (horizontally) of the line of interaction."""
        xy = np.asarray(pts, float)[..., :2] - self.c0
        s = np.clip(xy @ self.dir, 0.0, self.length)
        d = xy - s[..., None] * self.dir
        return np.hypot(d[..., 0], d[..., 1]) <= self.safety.meeting_corridor_radius_m

    def _other(self, robot: str, q, carrying):
        """The other robot's links and their speed bounds at q, kept while q is the same measurement (every
        streamed setpoint between two of its joint_states reuses them)."""
        q = np.asarray(q, float)
        key = (robot, q.tobytes(), carrying)
        c = self._cache                       # one read: the control loop and a command check may race here
        if c is None or c[0] != key:
            seg, r, n = self.links(robot, q, carrying)
            c = (key, (seg, r, n, self.link_speed_bound(robot, q, carrying)))
            self._cache = c
        return c[1]

    def _held_mouth(self, q_aubo):
        """The held tube's mouth and axis at the AUBO's measured joints, kept while they are the same
        measurement (the delta checks every streamed setpoint against one AUBO state)."""
        q = np.asarray(q_aubo, float)
        key = q.tobytes()
        c = self._mouth_cache
        if c is None or c[0] != key:
            c = (key, pl.tube_mouth_axis(q, self.cell.aubo, self.base))
            self._mouth_cache = c
        return c[1]

    def link_speed_bound(self, robot: str, q, carrying: str | None = None, eps: float = 1e-4) -> np.ndarray:
        """Per link, the fastest any of its points can move at joints q when every joint turns at the robot's
        safety.joint_speed_rad_s [m/s]: sum over joints of w_max |d(end)/dq_i|, the larger of the two ends
        (a point between them moves no faster). The AUBO's base: 0."""
        q = np.asarray(q, float)
        seg0, _, _ = self.links(robot, q, carrying)
        qs = q[None, :] + eps * np.eye(len(q))
        seg1, _, _ = self.links(robot, qs, carrying)
        jac = np.linalg.norm(seg1 - seg0[None], axis=-1) / eps          # (n joints, k links, 2 ends)
        return self.safety.joint_speed(robot) * jac.sum(axis=0).max(axis=-1)

    def max_link_speed(self, robot: str, knots, times_s, carrying: str | None = None) -> float:
        """The fastest link end between consecutive knots (K, n) at times (K,) [m/s] (0 for one knot)."""
        seg, _, _ = self.links(robot, np.asarray(knots, float), carrying)
        if len(seg) < 2:
            return 0.0
        step = np.linalg.norm(np.diff(seg, axis=0), axis=-1).max(axis=(1, 2))
        return float(np.nanmax(step / np.diff(np.asarray(times_s, float))))

    def meeting(self, robot, dense, own_seg, own_n, carrying, other_q, oth_seg, oth_n, other_carrying,
                grow_m: float = 0.0):
        """The path samples in the meeting and the exempt pairs there: (rows, delta link indices, payload link
        indices), None when the AUBO holds no tube. The meeting is the contact monitor's (cell.contact.
        tip_in_meeting: the tip in the approach region above the mouth or inside the bore), with the held
        tube's axis in the corridor around the line of interaction; there the delta's tool and platform
        against the tube and the gripper are the designed contact, every other pair is checked."""
        aubo_carrying = other_carrying if robot == "delta" else carrying
        if aubo_carrying != "tube":
            return None
        pg = self.cell.aubo.payload
        if robot == "delta":
            tips = own_seg[:, own_n.index("tool"), 1]                              # (K, 3)
            mouth, u = self._held_mouth(other_q)
            tube = oth_seg[oth_n.index("tube")]                                     # (2, 3)
            tube_in = np.full(len(tips), bool(np.all(self.in_corridor(tube))))
            a_names = oth_n
        else:
            tips = np.broadcast_to(oth_seg[oth_n.index("tool"), 1], (len(dense), 3))
            mouth, u = pl.tube_mouth_axis(dense, self.cell.aubo, self.base)         # (K, 3) each
            tube_in = np.all(self.in_corridor(own_seg[:, own_n.index("tube")]), axis=-1)
            a_names = own_n
        # the approach region grows with the other robot: at its boundary the tool and the tube are still
        # min_separation_m apart after the growth, so entering it never passes through a refusal
        corridor = meeting_corridor(self.cell, self.safety.min_separation_m) + grow_m
        # In the tube, the drivers take the tube's capsule (its outer radius and clearance, tube_radius_m), not
        # the bore: their two states are tens of ms apart (the delta's setpoint ahead of its measured tip, the
        # AUBO's measured tube behind its command), which at the tube's speed puts a tip that is in the bore
        # 5-7 mm off its axis, and refusing there would stop one robot with the tip in the moving tube. The
        # price: a tip below the mouth up to tube_radius_m off the axis (in the bore, or against the tube's
        # outside) is not refused here. The contact monitor pairs both states by stamp and judges the bore: a
        # tip outside it below the mouth is a contact there, and its protective stop stops both robots.
        meet = tip_in_meeting(tips, mouth, u, corridor, pg.tube_length_m,
                              max(pg.tube_bore_radius_m, pg.tube_radius_m))[0] & tube_in
        if robot != "delta" and len(meet) and meet[0]:
            # an AUBO path that starts in the meeting carries it along the line (Section 6: the tube moves with
            # the tip inside, the delta following; the contact monitor watches the tip against the bore wall),
            # for as long as the tube stays in the corridor; the other robot's measured tip stays behind
            meet = meet | np.logical_and.accumulate(tube_in)
        rows = np.nonzero(meet)[0]
        if not len(rows):
            return None
        d_idx = list(MEETING_DELTA)
        a_idx = [a_names.index(n) for n in MEETING_PAYLOAD if n in a_names]
        return rows, d_idx, a_idx

    def check(self, robot: str, path, carrying: str | None, other_q, other_carrying: str | None,
              other_age_s: float) -> Gap:
        """The least clearance of path (K, n) against the other robot at other_q, less min_separation_m; the
        sample index counts the densified path's samples."""
        other = "aubo" if robot == "delta" else "delta"
        dense = densify(np.atleast_2d(np.asarray(path, float)), MAX_STEP_RAD)
        own_seg, own_r, own_n = self.links(robot, dense, carrying)
        oth_seg, oth_r, oth_n, vbound = self._other(other, other_q, other_carrying)
        if not np.all(np.isfinite(oth_seg)):
            return Gap(-math.inf, -1, "", "the other robot's measured pose does not assemble")
        grow = self.safety.growth_m(other, other_age_s, vbound)
        dist = segment_distance(own_seg[:, :, None, 0], own_seg[:, :, None, 1], oth_seg[None, None, :, 0],
                                oth_seg[None, None, :, 1])
        gap = dist - own_r[None, :, None] - (oth_r + grow)[None, None, :] - self.safety.min_separation_m
        gap = np.where(np.isnan(gap), -math.inf, gap)     # an unassemblable delta sample counts as contact
        meet = self.meeting(robot, dense, own_seg, own_n, carrying, other_q, oth_seg, oth_n, other_carrying,
                            float(np.max(grow)))
        if meet is not None:
            rows, d_idx, a_idx = meet
            if robot == "delta":
                gap[np.ix_(rows, d_idx, a_idx)] = math.inf
            else:
                gap[np.ix_(rows, a_idx, d_idx)] = math.inf
        k, a, b = np.unravel_index(int(np.argmin(gap)), gap.shape)
        return Gap(float(gap[k, a, b]), int(k), own_n[a], oth_n[b])
