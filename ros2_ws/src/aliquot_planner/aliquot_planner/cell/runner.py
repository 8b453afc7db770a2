"""One interface for executing the cycle's scripts: a Runner has one method per action kind of cell.cycle, and
`dispatch` is the only place that looks at an action. The discrete-event simulation (cell.des.DesRunner) and
the cell (CellRunner, in real time, against the drivers through a CellPort: the sequencer node's ROS side)
are two Runners of the same scripts, so the DES and the cell execute the same action sequence.

Pure Python/numpy (threads for the cell's two scripts); no ROS import. Times in s, joints in rad.
"""
from __future__ import annotations

import threading
import time
from typing import Any, Protocol

import numpy as np

from aliquot_planner.cell import cycle as cy
from aliquot_planner.cell import joints
from aliquot_planner.cell.speedcap import MARGIN as LINK_SPEED_MARGIN  # one margin: planned and slowed to
from aliquot_planner.cell.trajectories import TrajectoryPlanner, is_still

#: The action kinds (cell.cycle actions' `kind`), each a Runner method.
KINDS = ("move", "wait", "poll", "signal", "until", "now", "set_scenario", "set_carrying", "photograph",
         "get_plan", "tip_installed", "mark", "goto")


def action_record(robot: str, act) -> tuple:
    """What an action is, without its times: (robot, kind, what) — the motion's name, the signal's key, the
    scenario, the mark (the sequences the DES and the cell must share)."""
    kind = act.kind
    what: Any = None
    if kind == "move":
        what = act.motion.name
    elif kind in ("wait", "poll", "signal"):
        what = act.key
    elif kind == "set_scenario":
        what = (act.scenario, act.carrying)
    elif kind == "set_carrying":
        what = act.carrying
    elif kind == "mark":
        what = (act.name, act.tube)
    elif kind in ("photograph", "get_plan", "tip_installed"):
        what = act.tube
    elif kind == "goto":
        what = act.robot
    return (robot, kind, what)


class Runner:
    """Executes actions: dispatch(robot, action) calls the method named by the action's kind."""

    def __init__(self) -> None:
        self.log: list[tuple] = []
        self._log_lock = threading.Lock()

    def dispatch(self, robot: str, act):
        """Run one action of a robot's script; returns the answer the script receives."""
        kind = getattr(act, "kind", None)
        if kind not in KINDS:
            raise TypeError(f"unknown action {act!r}")
        with self._log_lock:
            self.log.append(action_record(robot, act))
        return getattr(self, kind)(robot, act)

    def actions(self, robot: str) -> list[tuple]:
        """The action sequence one robot's script ran (see action_record)."""
        return [r for r in self.log if r[0] == robot]

    # one method per action kind (cell.cycle); each runner implements all of them
    def move(self, robot: str, act: cy.Move): raise NotImplementedError
    def wait(self, robot: str, act: cy.Wait): raise NotImplementedError
    def poll(self, robot: str, act: cy.Poll): raise NotImplementedError
    def signal(self, robot: str, act: cy.Signal): raise NotImplementedError
    def until(self, robot: str, act: cy.Until): raise NotImplementedError
    def now(self, robot: str, act: cy.Now): raise NotImplementedError
    def set_scenario(self, robot: str, act: cy.SetScenario): raise NotImplementedError
    def set_carrying(self, robot: str, act: cy.SetCarrying): raise NotImplementedError
    def photograph(self, robot: str, act: cy.Photograph): raise NotImplementedError
    def get_plan(self, robot: str, act: cy.GetPlan): raise NotImplementedError
    def tip_installed(self, robot: str, act: cy.TipInstalled): raise NotImplementedError
    def mark(self, robot: str, act: cy.Mark): raise NotImplementedError
    def goto(self, robot: str, act: cy.GoTo): raise NotImplementedError


# ------------------------------------------------------------------------------------------- the cell
class CycleAborted(RuntimeError):
    """The cycle cannot go on (refusal, fault, timeout, stop request); the message says why."""


class Waiter:
    """The cell's blocking: one condition for every event (driver status, photograph, plan, signal), the stop
    request, and the pause before the next motion."""

    def __init__(self) -> None:
        self.cond = threading.Condition()
        self.abort = threading.Event()
        self.paused = threading.Event()

    def notify(self) -> None:
        """Wake every waiter (new data arrived)."""
        with self.cond:
            self.cond.notify_all()

    def wait_for(self, get, timeout: float, what: str):
        """get() under the lock until it is not None; CycleAborted on stop or after timeout [s]."""
        end = time.monotonic() + timeout
        with self.cond:
            while True:
                v = get()
                if v is not None:
                    return v
                if self.abort.is_set():
                    raise CycleAborted("stop requested")
                left = end - time.monotonic()
                if left <= 0:
                    raise CycleAborted(f"timeout ({timeout:.1f} s) {what}")
                self.cond.wait(min(left, 0.1))

    def sleep(self, dt: float) -> None:
        """Sleep dt [s] (real time); CycleAborted on stop."""
        end = time.monotonic() + max(dt, 0.0)
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            if self.abort.wait(min(left, 0.05)):
                raise CycleAborted("stop requested")


class CellPort(Protocol):
    """The ROS side of the cell runner (the sequencer node): the drivers, the events and the outputs."""

    def now(self) -> float:
        """The cell's clock [s] (ROS time)."""

    def joints(self, robot: str) -> np.ndarray:
        """The robot's joints from a fresh status; CycleAborted when stale, missing or in FAULT."""

    def execute(self, robot: str, t: np.ndarray, q: np.ndarray, name: str, duration: float,
                start_at: float | None = None) -> None:
        """Send a joint trajectory and block until the driver reports it finished; CycleAborted otherwise.
        start_at [s, now()'s clock]: the driver starts it then (header.stamp), not on receipt."""

    def publish_scenario(self, scenario: str, carrying: str | None) -> None:
        """Announce the active zone scenario and what the AUBO carries."""

    def scenario_adopted(self, scenario: str, carrying: str | None) -> bool:
        """True once both drivers report the scenario (and the AUBO the carrying)."""

    def photograph(self, k: int, t_arrive: float) -> cy.TubeInfo:
        """Block until the vision reports the tube at the photography point (taken after t_arrive - 2 s)."""

    def plan(self, k: int, info: cy.TubeInfo) -> tuple[cy.PlanInfo, dict]:
        """Block until the coordinator's plan for the tube; the plan and its fields for the results."""

    def publish_tip(self, k: int, position: np.ndarray, tube_id: str | None) -> None:
        """Announce the delta's fresh tip."""

    def publish_mark(self, name: str, tube: int | None, t: float, values: dict) -> None:
        """Announce a cycle mark (diagnostics)."""


class CellRunner(Runner):
    """The cell's Runner: real time, trajectories to the drivers through the port, scenario switches checked
    with the ZoneGuard (both robots inside the new scenario's limits) before they are announced."""

    def __init__(self, port: CellPort, waiter: Waiter, planner: TrajectoryPlanner, guard, time_scale: float = 1.0,
                 event_timeout_s: float = 20.0, scenario_timeout_s: float = 5.0):
        super().__init__()
        self.port, self.waiter, self.planner, self.guard = port, waiter, planner, guard
        self.time_scale = float(time_scale)
        self.event_timeout_s, self.scenario_timeout_s = float(event_timeout_s), float(scenario_timeout_s)
        self.board: dict[tuple, tuple[float, object]] = {}
        self.scenario: tuple[str, str | None] = ("interaction", None)
        self.tubes: dict[int, dict] = {}
        self.intervals: list[dict] = []
        self.marks: list[dict] = []
        self._separation = None          # the drivers' link-speed measure (within_link_speed), built on first use

    def within_link_speed(self, robot: str, t: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The sample times t [s] of a joint path q, slowed (never sped up) so that in `interaction` no link
        moves faster than the robot's safety.link_speed_m_s: each driver refuses a motion over it, since the
        other driver's separation check grows this robot by that speed. A margin keeps rounding off the cap."""
        if self.scenario[0] != "interaction" or self.guard is None or len(t) < 2:
            return t
        if self._separation is None:
            from aliquot_planner.guarded.peer import safety_params
            from aliquot_planner.guarded.separation import SeparationCheck

            self._separation = SeparationCheck(self.planner.cell, self.guard.base, safety_params(self.planner.cell))
        sep = self._separation
        carrying = self.scenario[1] if robot == "aubo" else None
        v = sep.max_link_speed(robot, q, t, carrying)
        cap = LINK_SPEED_MARGIN * sep.safety.speed(robot)
        if not v > cap:
            return t
        return t[0] + (t - t[0]) * (v / cap)

    # --- actions
    def move(self, robot: str, act: cy.Move) -> float:
        motion = act.motion
        while self.waiter.paused.is_set() and not self.waiter.abort.is_set():
            self.waiter.sleep(0.05)
        t0 = self.port.now()
        if motion.duration <= 0.0 or is_still(motion):
            self.waiter.sleep(motion.duration)
        else:
            q_now = self.port.joints(robot)
            t, q = self.planner.motion(robot, motion, q_now)
            jump = float(np.max(np.abs(q[0] - q_now)))
            if jump > 0.05:
                raise CycleAborted(f"{robot} is {jump:.3f} rad from the start of {motion.name}")
            q[0] = q_now
            t = self.within_link_speed(robot, t, q)
            if act.start_at is not None and self.port.now() > act.start_at:
                raise CycleAborted(f"{robot} {motion.name}: planned to start at {act.start_at:.3f} s, "
                                   f"{self.port.now() - act.start_at:.3f} s late (raise command_lead_s)")
            self.port.execute(robot, t, q, motion.name, max(motion.duration, float(t[-1])), start_at=act.start_at)
        t1 = self.port.now()
        self.intervals.append({"robot": robot, "name": motion.name, "tube": act.tube, "t0": t0, "t1": t1,
                               "planned_s": motion.duration})
        return t1

    def wait(self, robot: str, act: cy.Wait):
        return self.waiter.wait_for(lambda: self.board.get(act.key), self.event_timeout_s * 3,
                                    f"{robot} waiting for {act.key}")

    def poll(self, robot: str, act: cy.Poll):
        with self.waiter.cond:
            return self.board.get(act.key)

    def signal(self, robot: str, act: cy.Signal) -> None:
        with self.waiter.cond:
            self.board[act.key] = (self.port.now(), act.value)
            self.waiter.cond.notify_all()

    def until(self, robot: str, act: cy.Until) -> float:
        self.waiter.sleep(act.t - self.port.now())
        return self.port.now()

    def now(self, robot: str, act: cy.Now) -> float:
        return self.port.now()

    def set_scenario(self, robot: str, act: cy.SetScenario) -> None:
        self.switch(act.scenario, act.carrying)

    def set_carrying(self, robot: str, act: cy.SetCarrying) -> None:
        self.switch(self.scenario[0], act.carrying)

    def photograph(self, robot: str, act: cy.Photograph) -> cy.TubeInfo:
        info = self.port.photograph(act.tube, self.port.now())
        prev = self.tubes.get(act.tube - 1, {})
        if "t_photo" in prev:       # the throughput's measure: photo-to-photo period
            prev["period_s"] = (info.t_photo - prev["t_photo"]) * self.time_scale
        self.tubes.setdefault(act.tube, {}).update({
            "tube_id": info.tube_id, "t_photo": info.t_photo, "levels_m": list(info.levels_m),
            "aliquot_count": info.aliquot_count, "aliquot_volume_m3": info.aliquot_volume_m3})
        return info

    def get_plan(self, robot: str, act: cy.GetPlan) -> cy.PlanInfo:
        plan, rec = self.port.plan(act.tube, act.info)
        self.tubes.setdefault(act.tube, {}).update(rec)
        return plan

    def tip_installed(self, robot: str, act: cy.TipInstalled) -> None:
        self.port.publish_tip(act.tube, np.asarray(act.position, dtype=float),
                              self.tubes.get(act.tube, {}).get("tube_id"))
        self._mark("tip_installed", act.tube)

    def mark(self, robot: str, act: cy.Mark) -> None:
        self._mark(act.name, act.tube)

    def goto(self, robot: str, act: cy.GoTo) -> float:
        traj = self.planner.goto(robot, act.point, act.azimuth, self.port.joints(robot))
        if traj is not None:
            self.port.execute(robot, traj[0], traj[1], f"goto_{robot}", float(traj[0][-1]))
        return self.port.now()

    # --- helpers
    def switch(self, scenario: str, carrying: str | None) -> None:
        """Announce a scenario once both robots are inside its limits (ZoneGuard; none: unchecked), then wait
        for the drivers to adopt it."""
        end = time.monotonic() + self.scenario_timeout_s
        while self.guard is not None:
            qd, qa = self.port.joints("delta"), self.port.joints("aubo")
            rd = self.guard.check_path("delta", qd[None, :], scenario)
            ra = self.guard.check_path("aubo", qa[None, :], scenario, carrying=carrying)
            if rd.ok and ra.ok:
                break
            if time.monotonic() > end:
                bad = rd if not rd.ok else ra
                raise CycleAborted(f"scenario {scenario}/{carrying}: {'delta' if not rd.ok else 'aubo'} is not "
                                   f"inside its limits ({bad.reason})")
            self.waiter.sleep(0.05)
        self.scenario = (scenario, carrying)
        self.port.publish_scenario(scenario, carrying)
        self.waiter.wait_for(lambda: True if self.port.scenario_adopted(scenario, carrying) else None,
                             self.scenario_timeout_s, f"for the drivers to adopt scenario {scenario}/{carrying}")

    def _mark(self, name: str, tube: int | None) -> None:
        t = self.port.now()
        self.marks.append({"name": name, "tube": tube, "t": t})
        values: dict = {}
        if tube is not None:
            rec = self.tubes.setdefault(tube, {})
            rec[name] = t
            if name == cy.CYCLE_END and "t_photo" in rec:    # Table 2's cycle: photograph -> release
                rec["cycle_s"] = (t - rec["t_photo"]) * self.time_scale
            values["tube_id"] = rec.get("tube_id", "")
            if "cycle_s" in rec:
                values["cycle_s"] = f"{rec['cycle_s']:.4f}"
        self.port.publish_mark(name, tube, t, values)


def run_scripts(runner: Runner, model: cy.CycleModel, waiter: Waiter) -> list[str]:
    """Both robots' scripts of model on their own threads through runner (the cell); the errors, first
    first (the first one stops the other script)."""
    errors: list[str] = []

    def script(robot: str, gen) -> None:
        value = None
        try:
            while True:
                if waiter.abort.is_set():
                    raise CycleAborted(errors[0] if errors else "stop requested")
                try:
                    act = gen.send(value)
                except StopIteration:
                    return
                value = runner.dispatch(robot, act)
        except (CycleAborted, joints.JointError, ValueError, RuntimeError, TypeError) as exc:
            if not errors:
                errors.append(f"{robot}: {exc}")
            waiter.abort.set()
            waiter.notify()

    threads = [threading.Thread(target=script, args=(r, g), daemon=True)
               for r, g in (("aubo", cy.aubo_script(model)), ("delta", cy.delta_script(model)))]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    return errors
