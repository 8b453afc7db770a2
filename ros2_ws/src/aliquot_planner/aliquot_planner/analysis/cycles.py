"""Cut a run into cycles and measure each (times in s from bag start).

Cycle boundaries (one tube = one cycle): cycle i's window starts at the log time of the i-th
events/tube_photographed and ends at the next one; that photo-to-photo period is the throughput's measure
(period_s, tubes per hour = 3600 / its mean). The cycle time is Table 2's measure: from the photograph to the
AUBO's release of the tube in the spent rack (the sequencer's `aubo_released` mark on /diagnostics for that
tube_id; None when the bag has no such mark). The last window ends when the last motion after its start
ends (the last MOVING -> other transition of either robot's status), or at the bag end if a robot is still
MOVING; it is marked open (closed=False) and kept out of the period means.
Robot timelines are the state segments of <robot>/status (a segment lasts from a status sample to the
next sample with another state); a robot's wait is its IDLE time inside the cycle. A motion is named by the
cycle step it was (the sequencer's `/aliquot/sequencer: motion` diagnostics), else by its command id.
Margins: `min_zone_margin_m` are the zone margins the drivers report (keys ending in margin_m);
`min_margin_m` is the least gap between the robots in the cycle (set by analysis.report from
analysis.leastgap, the contact monitor's measure).
"""
from __future__ import annotations

import functools
import math
import statistics
from dataclasses import asdict, dataclass, field
from typing import Any

from aliquot_planner.analysis.events import Timeline, margins, motion_name

ROBOTS = ("delta", "aubo")
#: The sequencer's diagnostics status of its cycle marks, and the mark that ends Table 2's cycle
#: (aliquot_planner.cell.cycle.CYCLE_END).
MARK_STATUS = "/aliquot/sequencer: cycle"
CYCLE_END = "aubo_released"


@dataclass(frozen=True)
class Segment:
    """A robot state between t0 and t1 [s], with the command running (if any)."""

    t0: float
    t1: float
    state: str
    command: str | None
    motion: str | None = None      # the cycle step (e.g. to_meeting_point), or the command id when unnamed

    @property
    def duration(self) -> float:
        return self.t1 - self.t0


@dataclass
class RobotCycle:
    """One robot in one cycle: its segments and the times spent per state [s]."""

    segments: list[Segment] = field(default_factory=list)
    moving_s: float = 0.0
    wait_s: float = 0.0          # IDLE time
    longest_wait_s: float = 0.0
    fault_s: float = 0.0
    motions: int = 0             # distinct commands seen MOVING in the cycle
    min_zone_margin_m: float | None = None


@dataclass
class Cycle:
    """One tube's cycle."""

    index: int
    tube_id: str
    t_start: float
    t_end: float
    closed: bool
    aliquot_count: int
    aliquot_volume_m3: float
    mode: str | None = None
    strategy: str | None = None
    point_m: list[float] | None = None
    t_meet_s: float | None = None
    predicted_delay_s: float | None = None
    saved_s: float | None = None
    robots: dict[str, RobotCycle] = field(default_factory=dict)
    tips: int = 0
    scenarios: list[str] = field(default_factory=list)
    faults: list[dict[str, Any]] = field(default_factory=list)
    min_zone_margin_m: float | None = None
    min_margin_m: float | None = None        # least gap between the robots [m] (analysis.report)
    t_released: float | None = None

    @property
    def cycle_time_s(self) -> float | None:
        """Table 2's cycle [s]: photograph -> the AUBO's release of the tube (None without the mark)."""
        return None if self.t_released is None else self.t_released - self.t_start

    @property
    def period_s(self) -> float:
        """Photo-to-photo period [s] (the throughput's measure; the open last window's is not one)."""
        return self.t_end - self.t_start


def segments(series, end_s: float) -> list[Segment]:
    """State segments of a robot's (t, RobotStatus) samples, the last one running to end_s."""
    out: list[Segment] = []
    cur: tuple[float, str, str | None] | None = None
    for t, st in series:
        if cur is None:
            cur = (t, st.state, st.active_command)
            continue
        if st.state != cur[1] or (st.state == "MOVING" and st.active_command != cur[2]):
            out.append(Segment(cur[0], t, cur[1], cur[2]))
            cur = (t, st.state, st.active_command)
    if cur is not None:
        out.append(Segment(cur[0], max(end_s, cur[0]), cur[1], cur[2]))
    return out


def clip(segs: list[Segment], t0: float, t1: float) -> list[Segment]:
    """The parts of segments inside [t0, t1)."""
    out = []
    for s in segs:
        a, b = max(s.t0, t0), min(s.t1, t1)
        if b > a:
            out.append(Segment(a, b, s.state, s.command, s.motion))
    return out


def named(segs: list[Segment], tl: Timeline) -> list[Segment]:
    """Segments with the cycle step of their command."""
    return [Segment(s.t0, s.t1, s.state, s.command, motion_name(tl, s.command)) for s in segs]


def strategy_of(plan) -> str:
    """A plan's strategy label: plan.inputs['strategy'] if the sequencer gave one, else its mode."""
    if plan is None:
        return "unplanned"
    label = plan.inputs.get("strategy") if isinstance(plan.inputs, dict) else None
    return str(label) if label else plan.mode


def _last_motion_end(segs_by_robot: dict[str, list[Segment]], after: float, end_s: float) -> float:
    ends = [s.t1 for segs in segs_by_robot.values() for s in segs if s.state == "MOVING" and s.t1 > after]
    return max(ends) if ends else end_s


def _inside(t: float, t0: float, t1: float, closed: bool) -> bool:
    """t in [t0, t1) for a closed cycle, [t0, t1] for the open last one."""
    return t0 <= t < t1 or (not closed and t0 <= t <= t1)


def cycles(tl: Timeline, labels: dict[str, str] | None = None) -> list[Cycle]:
    """Every cycle of the run, in order (see the module docstring for the boundaries).

    labels (tube_id → strategy label, e.g. 'motion@4s' from the demo that ran it) overrides strategy_of.
    """
    segs = {r: named(segments(tl.status.get(r, []), tl.end_s), tl) for r in ROBOTS}
    marg = margins(tl)
    released = release_times(tl)
    out: list[Cycle] = []
    photos = tl.photos
    for i, (t0, photo) in enumerate(photos):
        if i + 1 < len(photos):
            t1, closed = photos[i + 1][0], True
        else:
            t1, closed = _last_motion_end(segs, t0, tl.end_s), False
        plans = [p for t, p in tl.plans if p.tube_id == photo.tube_id]
        plan = plans[-1] if plans else None
        c = Cycle(index=i + 1, tube_id=photo.tube_id, t_start=t0, t_end=t1, closed=closed,
                  aliquot_count=photo.aliquot_count, aliquot_volume_m3=photo.aliquot_volume_m3)
        c.t_released = next((t for t in released.get(photo.tube_id, []) if t >= t0), None)
        if plan is not None:
            c.mode, c.point_m, c.t_meet_s = plan.mode, list(plan.point_m), plan.t_meet_s
            c.predicted_delay_s, c.saved_s = plan.predicted_delay_s, plan.saved_s
        c.strategy = (labels or {}).get(photo.tube_id) or strategy_of(plan)
        inside = functools.partial(_inside, t0=t0, t1=t1, closed=closed)
        for r in ROBOTS:
            rc = RobotCycle(segments=clip(segs[r], t0, t1))
            rc.moving_s = sum(s.duration for s in rc.segments if s.state == "MOVING")
            waits = [s.duration for s in rc.segments if s.state == "IDLE"]
            rc.wait_s = sum(waits)
            rc.longest_wait_s = max(waits, default=0.0)
            rc.fault_s = sum(s.duration for s in rc.segments if s.state == "FAULT")
            rc.motions = len({s.command for s in rc.segments if s.state == "MOVING"})
            ms = [m for t, src, m in marg if src == r and inside(t)]
            rc.min_zone_margin_m = min(ms) if ms else None
            c.robots[r] = rc
        ms = [m for t, _src, m in marg if inside(t)]
        c.min_zone_margin_m = min(ms) if ms else None
        c.tips = sum(1 for t, _ in tl.tips if inside(t))
        c.scenarios = [s.scenario for t, s in tl.scenarios if inside(t)]
        for r in ROBOTS:
            for t, st in tl.status.get(r, []):
                if inside(t) and st.state == "FAULT":
                    c.faults.append({"t": t, "source": r, "kind": "fault", "reason": st.fault or ""})
        for t, rej in tl.rejections:
            if inside(t):
                c.faults.append({"t": t, "source": rej.node, "kind": "rejected", "reason": rej.reason})
        for t, d in tl.diagnostics:
            if inside(t) and d["level"] >= 2:
                c.faults.append({"t": t, "source": d["name"], "kind": "diagnostics", "reason": d["message"]})
        c.faults.sort(key=lambda f: f["t"])
        out.append(c)
    return out


def release_times(tl: Timeline) -> dict[str, list[float]]:
    """tube_id → log times [s] of the sequencer's release marks (Table 2's cycle end), in order."""
    out: dict[str, list[float]] = {}
    for t, d in tl.diagnostics:
        v = d.get("values") or {}
        if d.get("name") == MARK_STATUS and v.get("mark") == CYCLE_END and v.get("tube_id"):
            out.setdefault(v["tube_id"], []).append(t)
    return out


def summary(cs: list[Cycle]) -> dict[str, dict[str, Any]]:
    """Per strategy: cycle count, mean and stdev of Table 2's cycle time (photograph -> release), the mean
    photo-to-photo period of the closed windows and its tubes per hour, mean waits [s], faults."""
    out: dict[str, dict[str, Any]] = {}
    for label in sorted({c.strategy for c in cs}):
        group = [c for c in cs if c.strategy == label]
        times = [c.cycle_time_s for c in group if c.cycle_time_s is not None]
        periods = [c.period_s for c in group if c.closed]
        out[label] = {
            "cycles": len(group),
            "closed_cycles": len(periods),
            "mean_cycle_s": statistics.fmean(times) if times else None,
            "stdev_cycle_s": statistics.stdev(times) if len(times) > 1 else (0.0 if times else None),
            "mean_period_s": statistics.fmean(periods) if periods else None,
            "tubes_per_hour": 3600.0 / statistics.fmean(periods) if periods else None,
            "mean_wait_s": {r: statistics.fmean([c.robots[r].wait_s for c in group]) for r in ROBOTS},
            "faults": sum(len(c.faults) for c in group),
            "min_margin_m": min([c.min_margin_m for c in group if c.min_margin_m is not None], default=None),
            "min_zone_margin_m": min([c.min_zone_margin_m for c in group if c.min_zone_margin_m is not None],
                                     default=None),
        }
    return out


def as_dict(c: Cycle) -> dict[str, Any]:
    """A cycle as plain JSON-ready data (with cycle_time_s)."""
    d = asdict(c)
    d["cycle_time_s"] = c.cycle_time_s
    d["period_s"] = c.period_s
    for r in d["robots"].values():
        for s in r["segments"]:
            s["duration"] = s["t1"] - s["t0"]
    return _finite(d)


def _finite(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return obj
