"""Discrete-event simulation of the cycle: the robot scripts of cell.cycle run in simulated time, no ROS.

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

    def waits(self, robot: str) -> float:
        """Total idle time of a robot between its first and last activity [s]."""
        iv = sorted((i for i in self.intervals if i.robot == robot), key=lambda i: i.t0)
        return sum(max(b.t0 - a.t1, 0.0) for a, b in zip(iv[:-1], iv[1:], strict=True))


class DeadlockError(RuntimeError):
    """Both scripts wait for signals that never come."""


def simulate(model: cy.CycleModel, tubes: list[cy.TubeInfo]) -> SimResult:
    """Run both scripts of model over the tubes (t_photo of each is filled in) and return the timeline."""
    if len(tubes) < model.cycles:
        raise ValueError(f"{model.cycles} cycles need {model.cycles} tubes, got {len(tubes)}")
    res = SimResult()
    hs = model.params.handshake_s
    scripts = {"aubo": cy.aubo_script(model), "delta": cy.delta_script(model)}
    seq = itertools.count()
    queue: list[tuple[float, int, str, object]] = []
    signals: dict[tuple, tuple[float, object]] = {}
    waiting: dict[tuple, list[str]] = {}
    done: set[str] = set()
    scenario = ["interaction", None]   # the runner starts in interaction (robots anywhere but the table)
    for r in scripts:
        heapq.heappush(queue, (0.0, next(seq), r, None))

    while queue:
        t, _, robot, value = heapq.heappop(queue)
        gen = scripts[robot]
        while True:
            try:
                act = gen.send(value)
            except StopIteration:
                done.add(robot)
                break
            value = None
            if isinstance(act, cy.Move):
                d = act.motion.duration
                if d > 0 and not _still(act.motion):
                    d += model.params.motion_latency_s
                res.intervals.append(Interval(robot, act.motion.name, act.tube, t, t + d, act.motion,
                                              (scenario[0], scenario[1])))
                heapq.heappush(queue, (t + d, next(seq), robot, t + d))
                break
            if isinstance(act, cy.Wait):
                if act.key in signals:
                    value = signals[act.key]
                    continue
                waiting.setdefault(act.key, []).append(robot)
                break
            if isinstance(act, cy.Poll):
                value = signals.get(act.key)
                continue
            if isinstance(act, cy.Signal):
                signals[act.key] = (t, act.value)
                for w in waiting.pop(act.key, []):
                    heapq.heappush(queue, (t + hs, next(seq), w, (t, act.value)))
                continue
            if isinstance(act, cy.Until):
                if act.t > t:
                    heapq.heappush(queue, (act.t, next(seq), robot, act.t))
                    break
                value = t
                continue
            if isinstance(act, cy.Now):
                value = t
                continue
            if isinstance(act, cy.Photograph):
                src = tubes[act.tube]
                info = cy.TubeInfo(src.tube_id, t, tuple(src.levels_m), src.aliquot_count, src.aliquot_volume_m3)
                res.photos[act.tube] = info
                value = info
                continue
            if isinstance(act, cy.GetPlan):
                plan = model.plan(act.info)
                res.plans[act.tube] = plan
                value = plan
                continue
            if isinstance(act, cy.SetScenario):
                scenario[:] = [act.scenario, act.carrying]
                res.scenarios.append((t, act.scenario, act.carrying))
                continue
            if isinstance(act, cy.SetCarrying):
                scenario[1] = act.carrying
                res.scenarios.append((t, scenario[0], act.carrying))
                continue
            if isinstance(act, cy.TipInstalled):
                res.tips[act.tube] = t
                continue
            if isinstance(act, cy.Mark):
                res.marks[(act.name, act.tube)] = t
                continue
            if isinstance(act, cy.GoTo):
                continue
            raise TypeError(f"unknown action {act!r}")
        res.end_s = max(res.end_s, t)
    if len(done) != len(scripts):
        raise DeadlockError(f"scripts {sorted(set(scripts) - done)} wait for {sorted(waiting)}")
    return res


def _still(motion) -> bool:
    """True for a motion that does not move (a dwell: no trajectory is sent, so no completion latency)."""
    t = np.linspace(0.0, motion.duration, 7)
    pts, tr = motion.point(t), motion.turn(t)
    return float(np.max(np.abs(pts - pts[0]))) < 1e-7 and float(np.max(np.abs(tr - tr[0]))) < 1e-9


def tubes_from_vision(tubes) -> list[cy.TubeInfo]:
    """cy.TubeInfo list (t_photo = 0) from aliquot_planner.vision.tubes.Tube objects."""
    return [cy.TubeInfo(t.tube_id, 0.0, tuple(t.levels_m), int(t.aliquot_count), float(t.aliquot_volume_m3))
            for t in tubes]


def mean(xs) -> float:
    """Mean of a non-empty sequence (NaN when empty)."""
    return float(np.mean(xs)) if len(xs) else float("nan")
