"""Offline check of a whole simulated cycle: every motion turned into joints and passed through ZoneGuard
under the scenario active when it starts (with what the AUBO carries), and both robots' links compared sample
by sample, the AUBO's gripper and the tube or rack it holds included (contacts).

This is what the drivers and the contact monitor will see in the cell, found before anything moves.
Pure numpy (no ROS).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from aliquot_planner.cell import contact, des, joints
from aliquot_planner.cell.cycle import CycleModel
from aliquot_planner.config import CellConfig
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.kinematics import payload as pl
from aliquot_planner.zones.scenarios import SCENARIOS
from aliquot_planner.zones.segments import segment_distance

#: The meeting corridor: while the dosing tip is inside the held tube's bore (or in line above its mouth, up to
#: CORRIDOR_ABOVE_M), the dosing head (tool) and the platform edges may come closer to the tube and the gripper
#: than their capsules allow: the head goes into the tube past the grip, and the platform's capsules (r 65 mm,
#: the plate's in-plane size) overstate the thin plate's height by ~50 mm right above the mouth.
MEETING_PAIRS = tuple((d, a) for d in ("tool", "platform_12", "platform_23", "platform_31") for a in ("tube", "gripper"))
CORRIDOR_ABOVE_M = 0.06


@dataclass
class PlanReport:
    """Refusals (robot, motion, tube, scenario, reason), the least gap [m] between the robots and where."""

    refusals: list[tuple[str, str, int | None, str, str]] = field(default_factory=list)
    min_gap_m: float = float("inf")
    min_gap_at: tuple = ()
    contacts: int = 0
    motions: int = 0
    scenario_share: dict[str, float] = field(default_factory=dict)
    trajectories: dict[str, list[tuple[np.ndarray, np.ndarray]]] = field(default_factory=dict)


def motion_joints(robot: str, motion, cell: CellConfig, model: CycleModel, seed, aubo_v: float, aubo_a: float,
                  dt: float = 0.1, max_points: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """Sample times (K,) and joints (K, n) of a motion as the sequencer sends it."""
    p = model.params
    if motion.duration <= 0:
        pts, turns = motion.point(np.array([0.0])), motion.turn(np.array([0.0]))
        q = (joints.delta_joints(pts, cell) if robot == "delta"
             else joints.aubo_joints(pts, turns, cell, p, seed))
        return np.array([0.0]), q
    if robot == "delta":
        n = max(1, int(np.ceil(motion.duration / dt)))
        t = np.linspace(0.0, motion.duration, n + 1)
        return t, joints.delta_joints(motion.point(t), cell)
    return joints.aubo_sample_times(motion, lambda P, T: joints.aubo_joints(P, T, cell, p, seed), aubo_v, aubo_a,
                                    dt, max_points)


def check(model: CycleModel, tubes, cell: CellConfig, guard, aubo_v: float = 2.5, aubo_a: float = 12.0,
          contact_dt: float = 0.05, delta_max_rate: float = 3.0) -> tuple[des.SimResult, PlanReport]:
    """Simulate, then check every motion with the guard and the two robots against each other."""
    sim = des.simulate(model, tubes)
    rep = PlanReport()
    seeds: dict[str, np.ndarray | None] = {"delta": None, "aubo": None}
    timeline: dict[str, list[tuple[float, float, np.ndarray, np.ndarray]]] = {"delta": [], "aubo": []}
    for iv in sorted(sim.intervals, key=lambda i: (i.robot, i.t0)):
        rep.motions += 1
        scen, carrying = iv.scenario or ("home", None)
        try:
            t, q = motion_joints(iv.robot, iv.motion, cell, model, seeds[iv.robot], aubo_v, aubo_a)
        except joints.JointError as exc:
            rep.refusals.append((iv.robot, iv.motion.name, iv.tube, scen, f"joints: {exc}"))
            continue
        seeds[iv.robot] = q[-1]
        if iv.robot == "delta" and len(t) > 1:
            rate = float(np.max(np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None]))
            if rate > delta_max_rate:
                rep.refusals.append((iv.robot, iv.motion.name, iv.tube, scen,
                                     f"joint rate {rate:.2f} rad/s > {delta_max_rate} rad/s"))
        timeline[iv.robot].append((iv.t0, iv.t1, t + iv.t0, q))
        if guard is not None:
            res = guard.check_path(iv.robot, q, scen, carrying=carrying if iv.robot == "aubo" else None)
            if not res.ok:
                rep.refusals.append((iv.robot, iv.motion.name, iv.tube, f"{scen}/{carrying}",
                                     f"{res.reason} (link {res.link}, cell {res.cell})"))
    # contacts on a common clock, the payload the AUBO carries at each instant included
    base = np.asarray(model.params.aubo_base_m, dtype=float)
    if timeline["delta"] and timeline["aubo"]:
        t_end = min(timeline["delta"][-1][1], timeline["aubo"][-1][1])
        rep.scenario_share = scenario_share(sim.scenarios, t_end)
        counter = contact.ContactCounter()
        for tt in np.arange(0.0, t_end, contact_dt):
            qs = {}
            for r in ("delta", "aubo"):
                seg = [x for x in timeline[r] if x[0] <= tt] or timeline[r][:1]
                t0, t1, ts, q = seg[-1]
                qs[r] = np.array([np.interp(min(tt, t1), ts, q[:, j]) for j in range(q.shape[1])])
            scen, carrying = scenario_at(sim.scenarios, tt)
            c = closest_with_payload(qs["delta"], qs["aubo"], cell, base, carrying, scen == "interaction")
            counter.update(c)
            if c.gap_m < rep.min_gap_m:
                rep.min_gap_m, rep.min_gap_at = c.gap_m, (round(float(tt), 2), c.delta_link, c.aubo_link, scen)
        rep.contacts = counter.count
    return sim, rep


def scenario_at(scenarios: list[tuple[float, str, str | None]], t: float) -> tuple[str, str | None]:
    """The (scenario, carrying) in force at time t [s] of a timeline [(t_switch, scenario, carrying), ...]
    (the DES starts in interaction with nothing held)."""
    cur = ("interaction", None)
    for ts, s, c in scenarios:
        if ts > t:
            break
        cur = (s, c)
    return cur


def scenario_share(scenarios: list[tuple[float, str, str | None]], t_end: float,
                   t_start: float = 0.0) -> dict[str, float]:
    """Fraction of [t_start, t_end] [s] spent in each scenario of the timeline (they sum to 1)."""
    span = t_end - t_start
    share = dict.fromkeys(SCENARIOS, 0.0)
    if span <= 0:
        return share
    marks = sorted([(t, s) for t, s, _ in scenarios if t < t_end], key=lambda x: x[0])
    cur, t_prev = "interaction", t_start
    for t, s in marks:
        t = max(t, t_start)
        share[cur] += t - t_prev
        cur, t_prev = s, t
    share[cur] += t_end - t_prev
    return {k: v / span for k, v in share.items()}


def in_corridor(tip: np.ndarray, tube: np.ndarray, bore_m: float) -> bool:
    """True when the dosing tip (3,) [m] lies inside the held tube's bore: within bore_m of the axis of tube
    (2, 3) = [mouth, bottom], between the bottom and CORRIDOR_ABOVE_M above the mouth."""
    mouth, bottom = np.asarray(tube[0], float), np.asarray(tube[1], float)
    u = mouth - bottom
    length = float(np.linalg.norm(u))
    u = u / length
    s = float(np.dot(tip - bottom, u))
    radial = float(np.linalg.norm((tip - bottom) - s * u))
    return 0.0 <= s <= length + CORRIDOR_ABOVE_M and radial <= bore_m


def closest_with_payload(theta, q, cell: CellConfig, base, carrying: str | None,
                         meeting: bool) -> contact.Clearance:
    """The closest pair of links between the delta (13) and the AUBO with its payload, and their gap [m];
    in a meeting (interaction), with the dosing tip in the tube's corridor, MEETING_PAIRS are not counted."""
    theta = np.asarray(theta, float)
    p, ok = dk.fk(theta, cell.delta)
    if not bool(ok):
        return contact.Clearance(float("nan"), "", "")
    seg_d, r_d = dk.link_segments(theta, p, cell.delta)
    seg_a, r_a, names = pl.all_segments(np.asarray(q, float), cell.aubo, np.asarray(base, float), carrying)
    g = segment_distance(seg_d[:, None, 0], seg_d[:, None, 1], seg_a[None, :, 0], seg_a[None, :, 1])
    g = g - (r_d[:, None] + r_a[None, :])
    if meeting and "tube" in names and in_corridor(seg_d[dk.LINK_NAMES.index("tool"), 1],
                                                  seg_a[names.index("tube")], cell.aubo.payload.tube_bore_radius_m):
        for dl, al in MEETING_PAIRS:
            g[dk.LINK_NAMES.index(dl), names.index(al)] = np.inf
    i, j = np.unravel_index(np.argmin(g), g.shape)
    return contact.Clearance(float(g[i, j]), dk.LINK_NAMES[i], names[j])
