"""The delta trajectories of Section 6 (Figures 27, 31, 34, 38, 41), built on config/cell.yaml `figure26:`.

Stages of the dosing tip: I to the meeting point at 300 mm/s (at the approach height), II down into the tube
at 90 mm/s to just below the upper liquid level, III aspiration at 3 mm/s, IV out at 90 mm/s, V to the dosing
area at 300 mm/s while lowering. Stage 0 is waiting at the new-tips zone (the delay t0), 6 the final settle.

  fig27  Exp. 1: meet at the photography point, the tube held still.
  fig31  Exp. 2: the delta is t0 = 9 s late; the tube moves on along the red line and stops at the
         relocated point (Eq. 33 with Eq. 34), the delta meets it there.
  fig34  Exp. 3: meet at the photography point; when the pipette enters the tube both move along the red
         line (accelerate at a to v1, then constant) until the pipette is out (interaction in motion).
  fig38  Exp. 4: t0 = 9 s and in motion: the tube sets off at t1 and the delta joins it on the move
         (Eq. 33 with Eq. 36); at the end of the red line the tube brakes to rest.
  fig41  Exp. 5: as fig38 with t0 = 6 s.

The delta's own motions are accelerate/cruise/brake profiles within the drives' torque (accel_* in the
config), so the meeting time is solved with the real profile (meet_time), not the constant-speed Eq. 33;
paper_meeting gives the paper's idealised solution (the interaction engineer's solver) for comparison.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import brentq

from aliquot_planner.config import CellConfig
from aliquot_planner.dynamics.params import DynamicsParams, dynamics_params
from aliquot_planner.dynamics.profiles import Trapezoid, TubeMotion, smoothstep
from aliquot_planner.kinematics import delta as dk

NAMES = ("fig27", "fig31", "fig34", "fig38", "fig41")
LAYOUTS = ("cell", "paper")
#: The paper's durations [s]; fig41's is implied by "2.28 s relative to Experiment 1" (21.94 + 6 - 2.28).
PAPER_DURATION_S = {"fig27": 21.94, "fig31": 30.46, "fig34": 20.04, "fig38": 28.94, "fig41": 25.66}
STAGE_NAMES = {0: "wait", 1: "I", 2: "II", 3: "III", 4: "IV", 5: "V", 6: "settle"}
SETTLE_S = 0.5


@dataclass
class Trajectory:
    """Target tip positions on the control-rate grid t (n,) [s] in `cell`, with stage labels and the tube."""

    name: str
    t: np.ndarray
    tip: np.ndarray
    stage: np.ndarray
    tube: np.ndarray
    duration_s: float
    info: dict = field(default_factory=dict)

    @property
    def interaction(self) -> np.ndarray:
        """Samples with the pipette in the tube (stages II-IV)."""
        return (self.stage >= 2) & (self.stage <= 4)

    @property
    def aspiration(self) -> np.ndarray:
        """Samples of stage III."""
        return self.stage == 3


@dataclass(frozen=True)
class Layout:
    """The layout points the trajectories use (cell frame, m)."""

    start: np.ndarray        # new-tips zone at the approach height (the delta's release point)
    photo: np.ndarray        # tube mouth at the photography point
    direction: np.ndarray    # unit vector of the red line
    segment: float           # usable length of the red line
    z_approach: float
    dosing: np.ndarray       # end of stage V

    @staticmethod
    def from_cell(cell: CellConfig, dp: DynamicsParams) -> Layout:
        # the Section 6 experiments are the paper's Figure 26 case: its sites (cell.yaml `figure26:`) when given,
        # else the cell's `layout:`
        lay, tr = (cell.section("figure26") or cell.section("layout")), dp.trajectory
        za = float(lay["delta_approach_z_m"])
        photo = np.array(lay["photo_point_m"], float)
        d = np.array(lay["interaction_direction"], float)
        d = d / np.linalg.norm(d)
        tips = np.array(lay["new_tips_m"], float)
        small = np.array(lay["small_tubes_m"], float)
        return Layout(start=np.array([tips[0], tips[1], za]), photo=np.array([photo[0], photo[1], za]),
                      direction=d, segment=float(lay["interaction_segment_length_m"]), z_approach=za,
                      dosing=np.array([small[0], small[1], small[2] + float(tr["dosing_height_above_mouth_m"])]))


def _line(p0: np.ndarray, p1: np.ndarray, v: float, a: float) -> tuple[Trapezoid, np.ndarray, np.ndarray]:
    L = float(np.linalg.norm(p1 - p0))
    u = (p1 - p0) / L if L > 0 else np.zeros(3)
    return Trapezoid(max(L, 1e-12), v, a), p0, u


def _meet(start: np.ndarray, tube_at, t0: float, v: float, a: float, t_hi: float) -> float:
    """Earliest t ≥ t0 at which the delta, leaving `start` at t0 on a straight accel/cruise/brake profile,
    reaches where the tube is at t (tube_at(t) -> point)."""
    def f(t: float) -> float:
        return t0 + Trapezoid(float(np.linalg.norm(tube_at(t) - start)) + 1e-12, v, a).duration - t
    lo = t0
    if f(lo) <= 0:
        return lo
    return float(brentq(f, lo, t_hi, xtol=1e-6))


def paper_meeting(kind: str, t0: float, x0: float, y0: float, t1: float, v0: float, v1: float, a: float,
                  segment: float) -> tuple[float, float]:
    """The paper's idealised meeting (t [s], s [m] along the line) from aliquot_planner.interaction.solver:
    Eq. 33 (delta at constant v0) with Eq. 34 (kind 'stop') or Eq. 36 ('motion'); y1 = 0 at the photo point."""
    from aliquot_planner.interaction import solver
    sol = solver.solve(solver.Problem(t0=t0, t1=t1, v0=v0, v1=v1, a=a, x0=x0, y0=y0, y1=0.0, segment_m=segment),
                       mode=kind)
    return sol.t_meet_s, sol.s_m


def build(name: str, cell: CellConfig, dp: DynamicsParams | None = None, layout: str = "cell") -> Trajectory:
    """The trajectory `name` (one of NAMES) sampled at the controller rate.

    layout 'cell' uses config/cell.yaml `figure26:` (else `layout:`); 'paper' the layout the paper's durations imply
    (dynamics.trajectory.paper_layout: a longer red line and the dosing site further along it).
    """
    if name not in NAMES:
        raise ValueError(f"unknown trajectory {name!r}; choose from {NAMES}")
    if layout not in LAYOUTS:
        raise ValueError(f"unknown layout {layout!r}; choose from {LAYOUTS}")
    dp = dynamics_params(cell) if dp is None else dp
    tr = dict(dp.trajectory)
    lay = Layout.from_cell(cell, dp)
    if layout == "paper":
        pl = dict(tr.get("paper_layout") or {})
        tr["aspiration_depth_m"] = pl["aspiration_depth_m"]
        along = lay.photo + float(pl["dosing_distance_along_line_m"]) * lay.direction
        lay = replace(lay, segment=float(pl["segment_length_m"]),
                      dosing=np.array([along[0], along[1], lay.dosing[2]]))
    vf, vd, va = float(tr["speed_fast_m_s"]), float(tr["speed_descent_m_s"]), float(tr["speed_aspiration_m_s"])
    af, asl = float(tr["accel_fast_m_s2"]), float(tr["accel_slow_m_s2"])
    ta, tv, t1 = float(tr["tube_accel_m_s2"]), float(tr["tube_speed_m_s"]), float(tr["tube_start_s"])
    delays = dict(tr.get("delays_s") or {})
    t0 = float(delays.get(name, 0.0))
    z_a = lay.z_approach
    z_mouth = z_a - float(tr["tube_mouth_below_approach_m"])
    z2 = z_mouth - float(tr["liquid_below_mouth_m"])
    z3 = z2 - float(tr["aspiration_depth_m"])
    # z profiles of stages II-IV (down, aspirate, up), relative to the start of stage II
    p2 = Trapezoid(z_a - z2, vd, asl, 0.0, va)
    p3 = Trapezoid(z2 - z3, va, asl, va, 0.0)
    p4 = Trapezoid(z_a - z3, vd, asl)
    t_enter_rel = float(brentq(lambda u: float(p2.position(u)) - (z_a - z_mouth), 0.0, p2.duration))

    def tube_point(tube: TubeMotion, t):
        s = tube.position(t)
        return lay.photo[None, :] + np.atleast_1d(s)[:, None] * lay.direction[None, :]

    info: dict = {"delay_s": t0}
    # --- the tube's motion and the meeting time t_e (end of stage I) ---
    if name in ("fig27", "fig34"):
        tube = TubeMotion("static")
        t_e = _meet(lay.start, lambda t: lay.photo, t0, vf, af, t0 + 30)
        if name == "fig34":
            tube = TubeMotion("move", t_start=t_e + t_enter_rel, a=ta, v=tv, s_max=lay.segment)
    elif name == "fig31":
        def gap(s: float) -> float:
            tb = TubeMotion("stop", t_start=t1, a=ta, v=tv, s_stop=s)
            return tb.arrival() - _meet(lay.start, lambda t, s=s: lay.photo + s * lay.direction, t0, vf, af, t0 + 30)
        s_stop = float(brentq(gap, 1e-6, lay.segment))
        tube = TubeMotion("stop", t_start=t1, a=ta, v=tv, s_stop=s_stop)
        t_e = tube.arrival()
    else:
        tube = TubeMotion("move", t_start=t1, a=ta, v=tv, s_max=lay.segment)
        t_e = _meet(lay.start, lambda t: tube_point(tube, t)[0], t0, vf, af, t0 + 60)
    meet_pt = tube_point(tube, t_e)[0]
    info.update(meeting_time_s=t_e, meeting_point_m=meet_pt.tolist(),
                meeting_distance_along_line_m=float(tube.position(t_e)))
    if name in ("fig31", "fig38", "fig41"):
        rel = lay.start - lay.photo
        x0 = float(np.linalg.norm(rel - np.dot(rel, lay.direction) * lay.direction))
        y0 = float(-np.dot(rel, lay.direction))  # paper y of the start, y1 = 0 at the photo point, y falls along the line
        tp, sp = paper_meeting("stop" if name == "fig31" else "motion", t0, x0, y0, t1, vf, tv, ta, lay.segment)
        info.update(paper_eq_meeting_time_s=tp, paper_eq_meeting_distance_m=sp)

    t_II = t_e
    t_III = t_II + p2.duration
    t_IV = t_III + p3.duration
    t_V = t_IV + p4.duration
    # --- stage V from where the tube left the pipette, carrying its velocity off smoothly ---
    pV0 = np.array([*tube_point(tube, t_V)[0][:2], z_a])
    v_in = float(tube.speed(t_V)) * lay.direction
    vin = float(np.linalg.norm(v_in))
    drift = (v_in / vin) * vin * vin / (2 * af) if vin > 0 else np.zeros(3)
    pV, pV_start, uV = _line(pV0, lay.dosing - drift, vf, af)
    t_end = t_V + max(pV.duration, vin / af)
    t_stop = t_end + SETTLE_S

    rate = dp.pid.rate_hz
    n = int(math.ceil(t_stop * rate)) + 1
    t = np.arange(n) / rate
    tip = np.empty((n, 3))
    stage = np.zeros(n, dtype=np.int64)
    tube_xyz = tube_point(tube, t)
    # stage 0 and I
    pI, pI0, uI = _line(lay.start, meet_pt, vf, af)
    m = t < t_II
    tau = t[m] - t0
    s = pI.position(tau)
    # join the moving tube during the braking phase, so the tip never exceeds the fast speed
    t_brake = pI.phases[3]
    blend = smoothstep((tau - (t_e - t0 - t_brake)) / max(t_brake, 1e-9))[:, None]
    tip[m] = pI0 + s[:, None] * uI + blend * (tube_xyz[m] - meet_pt)
    stage[m] = np.where(t[m] < t0, 0, 1)
    # stages II-IV: xy with the tube, z from the profiles
    m = (t >= t_II) & (t < t_V)
    tip[m, :2] = tube_xyz[m, :2]
    tt = t[m]
    z = np.where(tt < t_III, z_a - p2.position(tt - t_II),
                 np.where(tt < t_IV, z2 - p3.position(tt - t_III), z3 + p4.position(tt - t_IV)))
    tip[m, 2] = z
    stage[m] = np.where(tt < t_III, 2, np.where(tt < t_IV, 3, 4))
    # stage V and settle
    m = t >= t_V
    tau = t[m] - t_V
    tauc = np.minimum(tau, vin / af) if vin > 0 else np.zeros_like(tau)
    carry = (v_in / vin)[None, :] * (vin * tauc - 0.5 * af * tauc * tauc)[:, None] if vin > 0 else 0.0
    tip[m] = pV_start + pV.position(tau)[:, None] * uV + carry
    stage[m] = np.where(t[m] < t_end, 5, 6)
    info.update(stage_start_s={"I": t0, "II": t_II, "III": t_III, "IV": t_IV, "V": t_V, "end": t_end},
                tube_enters_s=t_II + t_enter_rel, z_approach_m=z_a, z_mouth_m=z_mouth,
                z_aspiration_m=[z2, z3], dosing_point_m=lay.dosing.tolist())
    info["layout"] = layout
    return Trajectory(name=name, t=t, tip=tip, stage=stage, tube=tube_xyz, duration_s=float(t_end), info=info)


def joint_setpoints(traj: Trajectory, cell: CellConfig) -> np.ndarray:
    """IK setpoints θ (n, 3) [rad] of the trajectory's tip positions (platform = tip + tool length)."""
    g = cell.delta
    p = traj.tip + np.array([0.0, 0.0, g.tool_length])
    th, ok = dk.ik(p, g)
    if not np.all(ok) or not np.all(dk.within_limits(th, g)):
        bad = int(np.nonzero(~(ok & dk.within_limits(th, g)))[0][0])
        raise ValueError(f"{traj.name}: tip {traj.tip[bad]} at t = {traj.t[bad]:.3f} s is out of reach or limits")
    return th
