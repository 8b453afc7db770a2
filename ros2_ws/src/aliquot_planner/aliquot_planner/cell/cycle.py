"""The aliquoting cycle of Figure 2 as two robot scripts, run either in simulated time (cell.des) or in real
time against the drivers (nodes.sequencer), so the simulation and the cell cannot drift apart.

Each script is a generator that yields actions (Move, Wait, Signal, ...) and receives the runner's answer.
Times are absolute seconds of the runner's clock. A cycle's time is the paper's measure of Table 2 (Section 7,
"the execution time of the technological process"): from the photograph of tube k to the AUBO's release of
tube k in the spent rack (mark CYCLE_END). The photo-to-photo period is the throughput.

AUBO, per tube: new-tube rack → photography point → photograph and turn → interaction point (stop) or along
the red line (in motion) → hold while the delta aspirates → spent rack. Every move with a tube in the gripper
(filled, or spent and still wet) runs under the tube limits a, v1 (Section 6.2) with the tube upright (Eq. 17);
the empty gripper under the free limits.
Delta, per tube: fresh tip (released `delay_s` after the photograph, the experiments' delay t0) → meeting
point at the approach height → fast descent below the surface → slow descent with the level → withdrawal →
small-tube zone (dispense) → used-tip drop → new-tip site.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np

from aliquot_planner.cell import motions as mo
from aliquot_planner.cell import profiles
from aliquot_planner.cell.params import CycleParams, Layout
from aliquot_planner.interaction import solver
from aliquot_planner.interaction.line import Line
from aliquot_planner.interaction.timing import Timing

#: Table 2 strategies: name → (InteractionPlan mode the coordinator uses, intake in motion).
STRATEGIES: dict[str, tuple[str, bool]] = {
    "photo": ("photo", False),          # interaction at the photographing point
    "stop": ("stop", False),            # interaction at the calculated point
    "photo_motion": ("photo", True),    # at the photographing point, liquid intake in motion
    "motion": ("motion", True),         # at the calculated point, liquid intake in motion
    "pipeline": ("motion", True),       # beyond the paper: as motion, the AUBO fetching the next tube while
                                        # the delta doses, the meeting planned from real release and profiles
}
#: The paper's four (Table 2).
PAPER_STRATEGIES = ("photo", "stop", "photo_motion", "motion")
#: Strategies in which the AUBO fetches the next tube while the delta doses (only under the `dosing`
#: scenario, whose zones keep the two robots apart; otherwise the AUBO waits for the delta as in the paper).
OVERLAP = frozenset({"pipeline"})
#: The cycle's bounds (Table 2): the photograph of tube k (TubeInfo.t_photo) to this mark of tube k.
CYCLE_END = "aubo_released"

STRATEGY_TITLES = {
    "photo": "Interaction at the photographing point",
    "stop": "Interaction at the calculated point",
    "photo_motion": "Interaction at the photographing point, liquid intake in motion",
    "motion": "Interaction at the calculated point, liquid intake in motion",
    "pipeline": "Beyond the paper: next tube fetched while the delta doses, meeting in motion from real profiles",
}


# ----------------------------------------------------------------------------------------------- actions
# Each action names its `kind`: the method of a cell.runner.Runner that executes it.
@dataclass
class Move:
    """Run a motion; answered with the time it ended."""

    kind: ClassVar[str] = "move"

    motion: mo.Motion
    tube: int | None = None
    start_at: float | None = None   # [s, the runner's clock] start exactly then (the meeting in motion's
                                    # intercept is timed from it): the command is sent ahead, stamped with it


@dataclass
class Wait:
    """Wait for a signal; answered with (time signalled, value)."""

    kind: ClassVar[str] = "wait"

    key: tuple


@dataclass
class Poll:
    """A signal's (time, value) if it is already set, else None; answered at once (never waits)."""

    kind: ClassVar[str] = "poll"

    key: tuple


@dataclass
class Signal:
    """Set a signal (other script's Wait returns); answered at once."""

    kind: ClassVar[str] = "signal"

    key: tuple
    value: Any = None


@dataclass
class Until:
    """Wait until an absolute time; answered with the time."""

    kind: ClassVar[str] = "until"

    t: float


@dataclass
class Now:
    """Answered with the current time."""

    kind: ClassVar[str] = "now"


@dataclass
class SetScenario:
    """Switch the active zone scenario (and what the AUBO carries) once both robots are inside its limits."""

    kind: ClassVar[str] = "set_scenario"

    scenario: str
    carrying: str | None


@dataclass
class SetCarrying:
    """What the AUBO carries changed (the scenario stays); drives the orientation limit (Eq. 16/17)."""

    kind: ClassVar[str] = "set_carrying"

    carrying: str | None


@dataclass
class Photograph:
    """Wait for the vision result of the tube at the photography point; answered with a TubeInfo."""

    kind: ClassVar[str] = "photograph"

    tube: int


@dataclass
class GetPlan:
    """The coordinator's interaction plan for a tube; answered with a PlanInfo."""

    kind: ClassVar[str] = "get_plan"

    tube: int
    info: TubeInfo


@dataclass
class TipInstalled:
    """The delta has a fresh tip at position (published as events/tip_installed)."""

    kind: ClassVar[str] = "tip_installed"

    tube: int
    position: np.ndarray


@dataclass
class Mark:
    """A named instant of the timeline (cycle bookkeeping)."""

    kind: ClassVar[str] = "mark"

    name: str
    tube: int


@dataclass
class GoTo:
    """Bring a robot to the start of its script by the runner's own means (not part of the cycle)."""

    kind: ClassVar[str] = "goto"

    robot: str
    point: np.ndarray
    azimuth: float | None = None


@dataclass(frozen=True)
class TubeInfo:
    """What the camera reported: id, photograph time [s], levels above the bottom [m], aliquots."""

    tube_id: str
    t_photo: float
    levels_m: tuple[float, ...]
    aliquot_count: int
    aliquot_volume_m3: float


@dataclass(frozen=True)
class PlanInfo:
    """The interaction plan: mode photo|stop|motion, meeting time [s, absolute] and point [m, cell]."""

    mode: str
    t_meet: float
    point: np.ndarray
    predicted_delay_s: float = 0.0


# ------------------------------------------------------------------------------------------------ model
def scaled_timing(tm: Timing, k: float) -> Timing:
    """The timing model k times faster (speeds and rates × k, accelerations × k², durations / k)."""
    return replace(tm, v_free=tm.v_free * k, v_approach=tm.v_approach * k, v_aspiration=tm.v_aspiration * k,
                   tube_accel=tm.tube_accel * k * k, tube_speed=tm.tube_speed * k,
                   photo_analysis=tm.photo_analysis / k, dispense_rate=tm.dispense_rate * k,
                   dispense_settle=tm.dispense_settle / k, tip_drop=tm.tip_drop / k, tip_pick=tm.tip_pick / k)


@dataclass
class CycleModel:
    """Everything the scripts need: parameters, timing model, layout, strategy, delay t0 and tube count."""

    params: CycleParams
    timing: Timing
    layout: Layout
    strategy: str = "photo"
    delay_s: float = 0.0
    cycles: int = 1
    segment_m: float | None = None        # usable length of the red line (None: layout's)
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy {self.strategy!r} is not one of {list(STRATEGIES)}")
        if not (math.isfinite(self.delay_s) and self.delay_s >= 0):
            raise ValueError(f"delay_s must be >= 0, got {self.delay_s}")
        if self.cycles < 1:
            raise ValueError("cycles must be >= 1")

    @property
    def overlaps(self) -> bool:
        """The AUBO fetches the next tube while the delta doses (an OVERLAP strategy under the dosing scenario)."""
        return self.strategy in OVERLAP and self.params.use_dosing_scenario

    # --- geometry
    @property
    def base_xy(self) -> np.ndarray:
        """The AUBO base axis (x, y) [m]."""
        return np.asarray(self.params.aubo_base_m[:2], dtype=float)

    @property
    def line(self) -> Line:
        """The red line in the solver's frame."""
        lay = self.layout
        return Line(tuple(lay.photo_point), tuple(lay.direction), self.segment, lay.delta_approach_z)

    @property
    def dosing_scenario(self) -> str:
        """The scenario while the delta doses: `dosing`, or `interaction` with use_dosing_scenario false."""
        return "dosing" if self.params.use_dosing_scenario else "interaction"

    @property
    def segment(self) -> float:
        """Usable length of the red line [m]."""
        return self.layout.segment_length if self.segment_m is None else float(self.segment_m)

    def above(self, p, dz: float | None = None) -> np.ndarray:
        """A point dz [m] above p (default the rack lift)."""
        q = np.array(p, dtype=float)
        q[2] += self.params.aubo_rack_lift_m if dz is None else dz
        return q

    @property
    def aubo_start(self) -> np.ndarray:
        """Where the AUBO starts and ends: above the spent-tube rack, empty (tube mouth height frame)."""
        return self.above(self.layout.spent_rack)

    @property
    def t1(self) -> float:
        """The tube's start along the line after the photograph [s] (turn and image analysis)."""
        return max(self.turn_s, self.timing.photo_analysis)

    @property
    def turn_s(self) -> float:
        """Duration of the photograph's turn [s]."""
        p = self.params
        return 4.0 * p.aubo_photo_turn_rad / p.aubo_photo_turn_speed_radps

    # --- the delta's intake (Section 6.1 segments II-IV)
    def intake(self, levels_m, z_start: float) -> mo.VerticalSchedule:
        """Tip heights: fast to just below the surface, slow with the level, fast back to the approach height."""
        tm, p = self.timing, self.params
        z_mouth = float(self.layout.photo_point[2])
        z_bottom = z_mouth - p.tube_length_m
        z_surf = z_bottom + float(levels_m[0]) - p.delta_immersion_m
        z_low = min(z_bottom + float(levels_m[-1]) + tm.aspiration_margin, z_surf)
        z_app = float(self.layout.delta_approach_z)
        return mo.VerticalSchedule([(z_start, z_surf, tm.v_approach), (z_surf, z_low, tm.v_aspiration),
                                    (z_low, z_app, tm.v_approach)])

    def intake_s(self, levels_m) -> float:
        """Duration of the whole intake from the approach height [s]."""
        return self.intake(levels_m, float(self.layout.delta_approach_z)).duration

    def dispense_s(self, info: TubeInfo) -> float:
        """Dispensing the tube's aliquots at the small-tube zone [s] (timing model)."""
        return info.aliquot_count * self.timing.aliquot_s(info.aliquot_volume_m3)

    def tip_drop_s(self) -> float:
        """Ejecting the used tip [s]."""
        tm = self.timing
        return 2.0 * tm.tip_descent / tm.v_approach + tm.tip_drop

    def tip_pick_s(self) -> float:
        """Pressing a new tip on [s]."""
        tm = self.timing
        return 2.0 * tm.tip_descent / tm.v_approach + tm.tip_pick

    # --- motions
    def delta_fly(self, name: str, a, b, v0: float | None = None) -> mo.Motion:
        """A fast straight move of the tip from a to b (segments I and V): v0 is the speed in the horizontal
        plane, as in Eq. 31 (a height change rides along; a purely vertical move goes at v0)."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        full = float(np.linalg.norm(b - a))
        plan = max(float(np.linalg.norm(b[:2] - a[:2])), abs(float(b[2] - a[2])))
        v = (v0 or self.timing.v_free) * (full / plan if plan > 1e-12 else 1.0)
        acc = self.params.delta_fast_accel_mps2 * (full / plan if plan > 1e-12 else 1.0)
        return mo.path_motion("delta", name, [a, b], v, acc)

    def aubo_route(self, name: str, a, b, az: tuple[float, float], *, carrying: str | None,
                   slow: bool) -> mo.Motion:
        """The AUBO's tube mouth from a to b along an arc about its base (slow: the tube limits a, v1), the grip
        azimuth turning from az[0] to az[1]."""
        pts = mo.route([a, b], self.base_xy)
        if slow:
            return mo.path_motion("aubo", name, pts, self.timing.tube_speed, self.timing.tube_accel, carrying, az)
        return mo.path_motion("aubo", name, pts, self.params.aubo_free_speed_mps, self.params.aubo_free_accel_mps2,
                              carrying, az)

    def aubo_vertical(self, name: str, a, b, carrying: str | None, az: float) -> mo.Motion:
        """Into or out of a rack at the rack speed; with a tube in the gripper also within the tube limits."""
        p, tm = self.params, self.timing
        if carrying == "tube":
            return mo.path_motion("aubo", name, [a, b], min(p.aubo_rack_speed_mps, tm.tube_speed),
                                  min(p.aubo_free_accel_mps2, tm.tube_accel), carrying, (az, az))
        return mo.path_motion("aubo", name, [a, b], p.aubo_rack_speed_mps, p.aubo_free_accel_mps2, carrying,
                              (az, az))

    def line_profile(self, s_from: float, t_brake: float | None) -> profiles.Profile:
        """The tube along the red line from displacement s_from: accelerate at a, cruise at v1, brake at the
        segment's end, or from t_brake [s after the start] on (intake finished)."""
        tm = self.timing
        rest = max(self.segment - s_from, 0.0)
        prof = profiles.trapezoid(rest, tm.tube_speed, tm.tube_accel) if rest > 0 else profiles.still(0.0)
        if t_brake is not None and rest > 0:
            prof = profiles.truncate_and_brake(prof, t_brake, tm.tube_accel)
        return prof

    def line_point(self, s: float) -> np.ndarray:
        """Tube mouth at displacement s [m] along the red line."""
        return self.layout.photo_point + s * self.layout.direction

    # --- the plan as the coordinator would make it (DES)
    def problem(self, delay_s: float, info: TubeInfo | None) -> solver.Problem:
        """The solver's inputs for this layout, relative to the photograph (t = 0)."""
        line = self.line
        x0, y0 = line.to_local(self.layout.new_tips)
        nx, ny = line.to_local(self.layout.small_tubes)
        dwell = self.intake_s(info.levels_m) if info is not None else 0.0
        tm = self.timing
        return solver.Problem(t0=delay_s, t1=self.t1, v0=tm.v_free, v1=tm.tube_speed, a=tm.tube_accel, x0=x0,
                              y0=y0, y1=line.y1, segment_m=self.segment, dwell_s=dwell, next_xy=(nx, ny))

    def plan(self, info: TubeInfo, release_at: float | None = None) -> PlanInfo:
        """The coordinator's decision for this strategy and delay (Section 6.2), absolute times. release_at
        [s, absolute]: when the delta can be released at the earliest (busy with the previous tube), else the
        experiment's delay alone."""
        mode = STRATEGIES[self.strategy][0]
        delay = self.delay_s if release_at is None else max(self.delay_s, release_at - info.t_photo)
        sol = solver.solve(self.problem(delay, info), mode)
        return PlanInfo(mode, info.t_photo + sol.t_meet_s, np.asarray(self.line.to_cell(0.0, sol.y_m)),
                        sol.delay_s)

    def release_time(self, plan: PlanInfo) -> float:
        """The delta's release [s, absolute] a plan assumed: Eq. 31 inverted, t_meet - |P_meet - P_release| / v0."""
        d = float(np.linalg.norm(np.asarray(plan.point)[:2] - self.layout.new_tips[:2]))
        return plan.t_meet - d / self.timing.v_free

    def meeting_time(self, t_line: float, t_release: float) -> float:
        """When the delta, released at new tips at t_release [s] and flying with its real profile (ramps), meets
        the tube that starts along the red line at t_line [s] and accelerates to v1 (no braking before the
        meeting): Eqs. 31 and 36 with both robots' true velocity profiles."""
        line = mo.line_motion("aubo", "along_line", self.layout.photo_point, self.layout.direction,
                              self.line_profile(0.0, None), "tube")
        t, _ = intercept(line, t_line, self.layout.new_tips, t_release, self.timing.v_free,
                         float(self.layout.delta_approach_z), a=self.params.delta_fast_accel_mps2)
        return t


def intercept(tube: mo.Motion, t_tube0: float, p_from: np.ndarray, t_now: float, v: float, z: float,
              horizon: float = 120.0, a: float = 0.0) -> tuple[float, np.ndarray]:
    """Earliest time t ≥ t_now [s] at which a straight flight (planar speed v, ramps a; a = 0: constant speed)
    from p_from reaches the tube mouth's xy at height z, the tube following `tube` started at t_tube0 (Eqs. 31
    and 36 with the real start times and the flight's true duration)."""

    def gap(t: float) -> float:
        q = tube.point(t - t_tube0)
        d = max(float(np.linalg.norm(q[:2] - p_from[:2])), abs(z - float(p_from[2])))
        return (t - t_now) - (profiles.trapezoid(d, v, a).duration if d > 0 else 0.0)

    lo = t_now
    if gap(lo) >= 0:
        return lo, _at(tube, lo - t_tube0, z)
    step, hi = 0.05, t_now + 0.05
    while gap(hi) < 0:
        lo, hi = hi, hi + step
        if hi - t_now > horizon:
            raise RuntimeError("the delta cannot catch the tube within the horizon")
    for _ in range(40):        # 0.05 s / 2^40: far below any clock
        mid = 0.5 * (lo + hi)
        if gap(mid) >= 0:
            hi = mid
        else:
            lo = mid
    return hi, _at(tube, hi - t_tube0, z)


def _at(tube: mo.Motion, t: float, z: float) -> np.ndarray:
    q = tube.point(t).copy()
    q[2] = z
    return q


# ---------------------------------------------------------------------------------------------- scripts
def aubo_script(m: CycleModel):
    """The serial robot's part of every cycle (a generator of actions)."""
    lay, p = m.layout, m.params
    _, in_motion = STRATEGIES[m.strategy]
    az_line, az_new, az_spent = p.grip_turn_line_rad, p.grip_turn_new_rack_rad, p.grip_turn_spent_rack_rad
    cur = m.aubo_start
    yield GoTo("aubo", cur, az_spent)
    for k in range(m.cycles):
        above_new = m.above(lay.new_rack)
        if k > 0 and p.aubo_return_waits_for_delta and not m.overlaps:
            yield Wait(("delta_at_new_tips", k - 1))   # the delta's rods hang over the AUBO's way while it doses
        yield Move(m.aubo_route("to_new_rack", cur, above_new, (az_spent, az_new), carrying=None, slow=False), k)
        yield Move(m.aubo_vertical("into_new_rack", above_new, lay.new_rack, None, az_new), k)
        yield Move(mo.hold("aubo", "grip", lay.new_rack, p.aubo_grip_s, None, az_new), k)
        yield SetCarrying("tube")
        yield Move(m.aubo_vertical("out_of_new_rack", lay.new_rack, above_new, "tube", az_new), k)
        yield Move(m.aubo_route("carry_to_photo", above_new, lay.photo_point, (az_new, az_line), carrying="tube",
                                slow=True), k)
        yield SetScenario("interaction", "tube")   # Section 4.4: the AUBO is in the meeting region from here
        yield Mark("aubo_at_photo", k)
        info: TubeInfo = yield Photograph(k)
        yield Signal(("photo", k), info)
        plan: PlanInfo = yield GetPlan(k, info)
        yield Signal(("plan", k), plan)
        # the photograph's turn, then (until t1) holding, then the move on the red line: one trajectory
        now = yield Now()
        # the calculated point in motion: the tube's trajectory is sent command_lead_s ahead and both drivers
        # start their parts at its stamp (the delta's intercept is timed from the tube's law)
        ahead = m.params.command_lead_s if in_motion and plan.mode != "photo" and m.strategy != "photo_motion" \
            else 0.0
        start = now + ahead
        turn = (mo.turn_motion("photo_turn", lay.photo_point, p.aubo_photo_turn_rad, p.aubo_photo_turn_speed_radps,
                               az_line) if m.turn_s > 0 else None)
        t_turn = turn.duration if turn is not None else 0.0
        hold_s = max(info.t_photo + m.t1 - (start + t_turn), 0.0)
        lead = [x for x in (turn, mo.hold("aubo", "hold_for_t1", lay.photo_point, hold_s, "tube", az_line)
                            if hold_s > 0 else None) if x is not None]
        t_line = start + t_turn + hold_s         # when the tube starts along the line
        here = lay.photo_point.copy()
        tm = m.timing
        if not in_motion:
            s = 0.0
            if plan.mode == "stop":
                s = float(np.dot(plan.point[:2] - lay.photo_point[:2], lay.direction[:2]))
                s = min(max(s, 0.0), m.segment)
            if s > 1e-4:
                mv = mo.line_motion("aubo", "to_meeting_point", lay.photo_point, lay.direction,
                                    profiles.half_and_half(s, tm.tube_speed, tm.tube_accel), "tube", az_line)
                yield Move(mo.chain("turn_and_to_meeting_point", *lead, mv), k)
                here = mv.end
            elif lead:
                yield Move(mo.chain("photo_turn", *lead), k)
            yield Signal(("aubo_ready", k), here)
        elif plan.mode == "photo" or m.strategy == "photo_motion":
            if lead:
                yield Move(mo.chain("photo_turn", *lead), k)
            yield Signal(("aubo_ready", k), here)
            t_mouth, _ = yield Wait(("tip_at_mouth", k))
            # the tube and the tip in it start together, at a stamp command_lead_s ahead
            t0 = (yield Now()) + m.params.command_lead_s
            rest = m.intake(info.levels_m, float(lay.photo_point[2]))
            line = mo.line_motion("aubo", "along_line", lay.photo_point, lay.direction,
                                  m.line_profile(0.0, max((t_mouth - t0) + rest.duration, 0.0)), "tube", az_line)
            yield Signal(("line", k), (t0, line))
            yield Move(line, k, start_at=t0)
            here = line.end
        elif m.strategy in OVERLAP:
            if lead:
                yield Move(mo.chain("photo_turn", *lead), k)
            if m.overlaps:      # the red line is the interaction zone's: not entered while the delta doses
                yield Wait(("interaction", k))
            t_line = (yield Now()) + m.params.command_lead_s     # started at its stamp, with the delta's part
            # the meeting from the delta's release and both robots' real velocity profiles, at the real start
            brake_at = (m.meeting_time(t_line, m.release_time(plan)) - t_line) + m.intake_s(info.levels_m)
            line = mo.line_motion("aubo", "along_line", lay.photo_point, lay.direction,
                                  m.line_profile(0.0, max(brake_at, 0.0)), "tube", az_line)
            yield Signal(("line", k), (t_line, line))
            yield Move(line, k, start_at=t_line)
            here = line.end
        else:
            brake_at = (plan.t_meet - t_line) + m.intake_s(info.levels_m)
            line = mo.line_motion("aubo", "along_line", lay.photo_point, lay.direction,
                                  m.line_profile(0.0, max(brake_at, 0.0)), "tube", az_line)
            yield Signal(("line", k), (t_line, line))
            yield Move(mo.chain("turn_and_along_line", *lead, line) if lead else line, k,
                       start_at=start if ahead > 0 else None)
            here = line.end
        yield Wait(("withdrawn", k))
        if p.aubo_leaves_after_delta and not p.dosing_waits_for_aubo:
            yield Wait(("delta_off_line", k))      # leaving together brings the tool to the tube's mouth
        above_spent = m.above(lay.spent_rack)
        yield Move(m.aubo_route("to_spent_rack", here, above_spent, (az_line, az_spent), carrying="tube",
                                slow=True), k)
        yield Signal(("aubo_left", k))
        yield Wait(("delta_at_dosing", k))          # the delta is back inside its dosing work zone
        yield SetScenario(m.dosing_scenario, "tube")   # ... and the AUBO out of the meeting region
        yield Move(m.aubo_vertical("into_spent_rack", above_spent, lay.spent_rack, "tube", az_spent), k)
        yield Move(mo.hold("aubo", "release", lay.spent_rack, p.aubo_release_s, None, az_spent), k)
        yield Mark(CYCLE_END, k)
        yield SetCarrying(None)
        yield Move(m.aubo_vertical("out_of_spent_rack", lay.spent_rack, above_spent, None, az_spent), k)
        yield Mark("aubo_cycle_end", k)
        cur = above_spent


def delta_script(m: CycleModel):
    """The delta's part of every cycle (a generator of actions)."""
    lay, p = m.layout, m.params
    _, in_motion = STRATEGIES[m.strategy]
    home = np.asarray(p.delta_home_tip_m, dtype=float)
    z_app = float(lay.delta_approach_z)
    yield GoTo("delta", lay.new_tips.copy())
    yield SetScenario(m.dosing_scenario, None)
    cur = lay.new_tips.copy()
    for k in range(m.cycles):
        _, info = yield Wait(("photo", k))
        yield Until(info.t_photo + m.delay_s - m.tip_pick_s())
        yield Move(mo.hold("delta", "install_tip", cur, m.tip_pick_s()), k)
        yield TipInstalled(k, cur.copy())
        _, plan = yield Wait(("plan", k))
        if m.overlaps:      # the delta is on its way to meet: the AUBO may enter the red line
            yield Signal(("interaction", k))
        if in_motion and not (plan.mode == "photo" or m.strategy == "photo_motion"):
            # meeting in motion: fly to the intercept and follow the tube, one trajectory (the tube's law is known)
            _, (t_tube0, line) = yield Wait(("line", k))
            # the intercept is timed from a start command_lead_s ahead, at which the driver starts the motion
            # (its header.stamp): planning, sending and the driver's checks take tenths of a second, and at
            # the tube's speed a late start leaves the tip behind the mouth
            start = (yield Now()) + m.params.command_lead_s
            _, target = intercept(line, t_tube0, cur, start, m.timing.v_free, z_app,
                                  a=m.params.delta_fast_accel_mps2)
            fly = m.delta_fly("to_meeting_point", cur, target)
            sched = m.intake(info.levels_m, z_app)
            track = mo.track_motion("intake_in_motion", line, start + fly.duration - t_tube0, (0.0, 0.0), sched,
                                    z_app, -1.0)
            last = mo.chain("meet_and_intake_in_motion", fly, track)
            yield Move(last, k, start_at=start)
        else:
            target = plan.point.copy() if plan.mode == "stop" else lay.photo_point.copy()
            target[2] = z_app
            fly = m.delta_fly("to_meeting_point", cur, target)
            ready = yield Poll(("aubo_ready", k))
            if ready is None:   # the AUBO is not steady at the point yet: fly, then descend once it is
                yield Move(fly, k)
                ready = yield Wait(("aubo_ready", k))
                fly = None
            xy = np.asarray(ready[1], dtype=float)
            pos = np.array([xy[0], xy[1], z_app])
            if not in_motion:
                last = _vertical_motion("intake", pos, m.intake(info.levels_m, z_app))
                yield Move(mo.chain("meet_and_intake", fly, last) if fly is not None else last, k)
            else:
                z_mouth = float(lay.photo_point[2])
                down = _vertical_motion("descend_to_mouth", pos,
                                        mo.VerticalSchedule([(z_app, z_mouth, m.timing.v_approach)]))
                yield Move(mo.chain("meet_and_descend", fly, down) if fly is not None else down, k)
                at_mouth = yield Now()
                yield Signal(("tip_at_mouth", k), at_mouth)
                _, (t_tube0, line) = yield Wait(("line", k))
                now = yield Now()
                start = max(now, t_tube0)        # with the tube, at its stamp
                sched = m.intake(info.levels_m, z_mouth)
                last = mo.track_motion("intake_in_motion", line, start - t_tube0, (0.0, 0.0), sched, z_mouth, -1.0)
                yield Move(last, k, start_at=start if start > now else None)
        t_w = yield Now()
        yield Signal(("withdrawn", k), t_w)
        cur = last.end
        rest = [m.delta_fly("to_small_tubes", cur, lay.small_tubes), mo.hold("delta", "dispense", lay.small_tubes,
                                                                              m.dispense_s(info)),
                m.delta_fly("to_used_tips", lay.small_tubes, lay.used_tips),
                mo.hold("delta", "drop_tip", lay.used_tips, m.tip_drop_s()),
                m.delta_fly("to_new_tips", lay.used_tips, lay.new_tips)]
        # the earliest release with the next tip (what the coordinator's predictor estimates in the cell)
        yield Signal(("delta_free", k), t_w + sum(x.duration for x in rest) + m.tip_pick_s())
        if p.dosing_waits_for_aubo:
            yield Wait(("aubo_left", k))
        yield Move(rest[0], k)
        yield Signal(("delta_off_line", k))
        yield Signal(("delta_at_dosing", k))       # the AUBO switches to dosing once it has left the line
        yield Mark("delta_at_dosing", k)
        for mv in rest[1:]:
            yield Move(mv, k)
        yield Signal(("delta_at_new_tips", k))
        cur = lay.new_tips.copy()
    if p.delta_return_home:
        yield Move(m.delta_fly("to_home", cur, home, p.delta_home_speed_mps), None)
        yield SetScenario("home", None)


def _vertical_motion(name: str, pos: np.ndarray, sched: mo.VerticalSchedule) -> mo.Motion:
    """The tip moving vertically above a fixed xy through a schedule."""
    xy = np.asarray(pos, dtype=float)

    def f(t):
        t = np.asarray(t, dtype=float)
        z = sched(t)
        out = np.empty(np.shape(t) + (3,))
        out[..., 0], out[..., 1], out[..., 2] = xy[0], xy[1], z
        return out

    return mo.Motion("delta", name, sched.duration, f, None, None, sched.duration > 0)
