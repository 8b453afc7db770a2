"""Discrete-event simulation of the cycle: the robot scripts of cell.cycle run in simulated time, no ROS.

The scripts run through a DesRunner (the cell.runner interface the sequencer's CellRunner shares).
Events are the scripts' actions; a Move takes its motion's duration, a Wait that blocks resumes when the
signal is set plus the cell's handshake time, everything else is instantaneous. The photograph answers with
the next tube of the given list, and the plan is the solver's (what the coordinator computes).
"""
from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass, field

import numpy as np

from aliquot_planner.cell import cycle as cy
from aliquot_planner.cell.runner import Runner
from aliquot_planner.cell.trajectories import is_still as _still


@dataclass
class Interval:
    """One robot activity: robot, name, tube index, start and end [s]."""

    robot: str
    name: str
    tube: int | None
    t0: float
    t1: float
    motion: object = None
    scenario: tuple[str, str | None] | None = None


@dataclass
class SimResult:
    """Timeline, marks (name, tube) → time, plans and photographs per tube, and the cycle times [s]."""

    intervals: list[Interval] = field(default_factory=list)
    marks: dict[tuple[str, int], float] = field(default_factory=dict)
    plans: dict[int, cy.PlanInfo] = field(default_factory=dict)
    photos: dict[int, cy.TubeInfo] = field(default_factory=dict)
    scenarios: list[tuple[float, str, str | None]] = field(default_factory=list)
    tips: dict[int, float] = field(default_factory=dict)
    end_s: float = 0.0

    def cycle_times(self) -> list[float]:
        """Per tube: photograph → the AUBO's release of the tube in the spent rack (Table 2's measure) [s]."""
        out = []
        for k in sorted(self.photos):
            if (cy.CYCLE_END, k) in self.marks:
                out.append(self.marks[(cy.CYCLE_END, k)] - self.photos[k].t_photo)
        return out

    def periods(self) -> list[float]:
        """Photo-to-photo periods of consecutive tubes [s] (the throughput's measure)."""
        ks = sorted(self.photos)
        return [self.photos[b].t_photo - self.photos[a].t_photo for a, b in zip(ks[:-1], ks[1:], strict=True)]

    def tubes_per_hour(self) -> float:
        """3600 / the mean photo-to-photo period (NaN with fewer than two tubes)."""
        per = self.periods()
        return 3600.0 / float(np.mean(per)) if per else float("nan")

    def busy_s(self, robot: str) -> list[float]:
        """Per tube: the time a robot spends in its own motions and dwells for that tube [s] (no waiting):
        3600 / the larger robot's mean is the most tubes per hour any overlap of the two could give."""
        return [sum(i.t1 - i.t0 for i in self.intervals if i.robot == robot and i.tube == k) for k in sorted(self.photos)]

    def waits(self, robot: str) -> float:
        """Total idle time of a robot between its first and last activity [s]."""
        iv = sorted((i for i in self.intervals if i.robot == robot), key=lambda i: i.t0)
        return sum(max(b.t0 - a.t1, 0.0) for a, b in zip(iv[:-1], iv[1:], strict=True))


class DeadlockError(RuntimeError):
    """Both scripts wait for signals that never come."""


#: A DesRunner method's answer when the script must wait for the event loop (a motion, a signal, a time).
SUSPEND = object()


class DesRunner(Runner):
    """The simulated cell: each method answers at once or schedules the script's resumption and SUSPENDs."""

    def __init__(self, model: cy.CycleModel, tubes: list[cy.TubeInfo]):
        super().__init__()
        self.model, self.tubes = model, tubes
        self.res = SimResult()
        self.t = 0.0                      # the time of the robot being advanced [s]
        self.queue: list[tuple[float, int, str, object]] = []
        self.seq = itertools.count()
        self.signals: dict[tuple, tuple[float, object]] = {}
        self.waiting: dict[tuple, list[str]] = {}
        self.scenario = ["interaction", None]   # the runner starts in interaction (robots anywhere but the table)

    def resume(self, t: float, robot: str, value) -> None:
        """Resume a robot's script at time t with value."""
        heapq.heappush(self.queue, (t, next(self.seq), robot, value))

    def move(self, robot, act):
        t, d = self.t, act.motion.duration
        if act.start_at is not None:        # sent ahead, started at its stamp: no latency at the start
            t = max(t, float(act.start_at))
        elif d > 0 and not _still(act.motion):
            d += self.model.params.motion_latency_s
        self.res.intervals.append(Interval(robot, act.motion.name, act.tube, t, t + d, act.motion,
                                           (self.scenario[0], self.scenario[1])))
        self.resume(t + d, robot, t + d)
        return SUSPEND

    def wait(self, robot, act):
        if act.key in self.signals:
            return self.signals[act.key]
        self.waiting.setdefault(act.key, []).append(robot)
        return SUSPEND

    def poll(self, robot, act):
        return self.signals.get(act.key)

    def signal(self, robot, act):
        self.signals[act.key] = (self.t, act.value)
        for w in self.waiting.pop(act.key, []):
            self.resume(self.t + self.model.params.handshake_s, w, (self.t, act.value))

    def until(self, robot, act):
        if act.t > self.t:
            self.resume(act.t, robot, act.t)
            return SUSPEND
        return self.t

    def now(self, robot, act):
        return self.t

    def set_scenario(self, robot, act):
        self.scenario[:] = [act.scenario, act.carrying]
        self.res.scenarios.append((self.t, act.scenario, act.carrying))

    def set_carrying(self, robot, act):
        self.scenario[1] = act.carrying
        self.res.scenarios.append((self.t, self.scenario[0], act.carrying))

    def photograph(self, robot, act):
        src = self.tubes[act.tube]
        info = cy.TubeInfo(src.tube_id, self.t, tuple(src.levels_m), src.aliquot_count, src.aliquot_volume_m3)
        self.res.photos[act.tube] = info
        return info

    def get_plan(self, robot, act):
        # what the coordinator computes, from the delta's earliest release when it is still busy (its predictor)
        free = self.signals.get(("delta_free", act.tube - 1))
        plan = self.model.plan(act.info, None if free is None else free[1])
        self.res.plans[act.tube] = plan
        return plan

    def tip_installed(self, robot, act):
        self.res.tips[act.tube] = self.t

    def mark(self, robot, act):
        self.res.marks[(act.name, act.tube)] = self.t

    def goto(self, robot, act):
        return None


def simulate(model: cy.CycleModel, tubes: list[cy.TubeInfo], runner: DesRunner | None = None) -> SimResult:
    """Run both scripts of model over the tubes (t_photo of each is filled in) and return the timeline."""
    if len(tubes) < model.cycles:
        raise ValueError(f"{model.cycles} cycles need {model.cycles} tubes, got {len(tubes)}")
    run = runner or DesRunner(model, tubes)
    scripts = {"aubo": cy.aubo_script(model), "delta": cy.delta_script(model)}
    done: set[str] = set()
    for r in scripts:
        run.resume(0.0, r, None)
    while run.queue:
        t, _, robot, value = heapq.heappop(run.queue)
        run.t = t
        gen = scripts[robot]
        while True:
            try:
                act = gen.send(value)
            except StopIteration:
                done.add(robot)
                break
            value = run.dispatch(robot, act)
            if value is SUSPEND:
                break
        run.res.end_s = max(run.res.end_s, t)
    if len(done) != len(scripts):
        raise DeadlockError(f"scripts {sorted(set(scripts) - done)} wait for {sorted(run.waiting)}")
    return run.res


def tubes_from_vision(tubes) -> list[cy.TubeInfo]:
    """cy.TubeInfo list (t_photo = 0) from aliquot_planner.vision.tubes.Tube objects."""
    return [cy.TubeInfo(t.tube_id, 0.0, tuple(t.levels_m), int(t.aliquot_count), float(t.aliquot_volume_m3))
            for t in tubes]


def mean(xs) -> float:
    """Mean of a non-empty sequence (NaN when empty)."""
    return float(np.mean(xs)) if len(xs) else float("nan")
