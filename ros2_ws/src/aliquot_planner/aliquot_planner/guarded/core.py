"""The guarded core every driver builds on, free of ROS: gate -> validation -> zone guard -> start, arming,
the fault latch, scenario handling, the control lease, status fields and command outcomes.

Safety rules kept here once for every robot: nothing reaches the backend that has not passed the gate
(lifecycle active, no FAULT, armed, connected, idle, zones and a scenario loaded, the sender holding control),
validation and ZoneGuard.check_path over the whole path from the measured position; a fault stops the arm,
disarms and latches until an explicit enable; a motion is never resumed after a fault, a stop or a lapsed
lease. A driver subclasses GuardedCore and fills in the hardware hooks (the `_hw_*` and `_plan`/`_start`).
"""
from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from aliquot_planner.guarded.clock import SteadyWallClock
from aliquot_planner.guarded.control import ControlLease
from aliquot_planner.guarded.peer import PeerState, SafetyParams, other_robot
from aliquot_planner.guarded.validation import (
    CommandRejected,
    Limits,
    Motion,
    TrajectoryCommand,
    check_against_arm,
    check_static,
)

SCENARIOS = ("home", "dosing", "interaction")
CARRYING = (None, "rack", "tube")


@dataclass
class Outcome:
    """The answer to a command: accepted or not, why, and the command's result; unpacks as (accepted, reason)."""

    accepted: bool
    reason: str
    result: str = "none"

    def __iter__(self):
        return iter((self.accepted, self.reason))

    def __getitem__(self, i):
        return (self.accepted, self.reason)[i]


class GuardedCore:
    """Arming/fault machine and command path around one backend and one ZoneGuard (None = no zones)."""

    robot = "robot"
    joint_names: tuple[str, ...] = ()
    #: What the separation check sees when a motion is taken: the whole path (a robot that afterwards checks
    #: only its measured pose, the AUBO), or its start (a robot that checks every streamed setpoint before it
    #: writes it, the delta: its later samples meet the other robot where that one will be, not where it is)
    separation_whole_path = True

    def __init__(self, backend, guard, limits: Limits, *, clock: SteadyWallClock | None = None,
                 guard_error: str | None = None, max_lease_s: float = 10.0, safety: SafetyParams | None = None,
                 separation=None) -> None:
        self.backend = backend
        self.guard = guard
        self.guard_error = guard_error
        self.limits = limits
        self.clock = clock or SteadyWallClock()
        self.control = ControlLease(self.clock.monotonic, max_lease_s=max_lease_s)
        self.lock = threading.RLock()
        self.lifecycle_active = False
        self.enabled = False
        self.fault: str | None = None
        self.scenario: str | None = None
        self.carrying: str | None = None
        self.running: str | None = None       # id of the motion in progress
        self.last_command: str | None = None
        self.last_result = "none"
        self.last_reason = ""
        self._generation = 0                  # bumped by every enable, disarm, stop and fault (see _submit)
        #: In interaction, how long a motion refused only for the other robot's state age waits for a newer
        #: state to clear it [s] (the drivers' separation_hold_s; 0: refuse at once)
        self.separation_hold_s = 1.0
        self.events: deque[str] = deque(maxlen=200)  # refusals and faults, for the node to log (drained by it)
        self.counts = {"accepted": 0, "refused": 0, "succeeded": 0, "aborted": 0, "stopped": 0, "faults": 0,
                       "guard_checks": 0}
        self.guard_time_s = 0.0
        self.safety = safety or SafetyParams()
        self.separation = separation          # SeparationCheck (None: no interference check possible)
        self.peer = PeerState(other_robot(self.robot)) if self.robot in ("delta", "aubo") else PeerState("")
        self.switch: dict | None = None         # the scenario switch this driver waits on (two-phase)
        self.switch_answer: dict | None = None  # this driver's answer to the latest request (in its status)
        self.sep_time_s = 0.0

    # ----------------------------------------------------------------- hooks (the driver's own)
    @property
    def connected(self) -> bool:
        return bool(self.backend.connected)

    def _measured_q(self) -> np.ndarray | None:
        """The last measured joints [rad] (no hardware read), None when unknown."""
        raise NotImplementedError

    def _fresh_q(self) -> np.ndarray:
        """The joints to start a command from (may read the arm; raises CommandRejected). Under the lock."""
        q = self._measured_q()
        if q is None:
            raise CommandRejected("no measured position yet")
        return q

    def _arm(self) -> str | None:
        """Arm the hardware (clear alarms, servo on); the error text, or None when armed."""
        raise NotImplementedError

    def _hw_stop(self) -> str | None:
        """Stop the arm now and hold; the error text, or None."""
        raise NotImplementedError

    def _hw_disarm(self) -> str | None:
        """Stop and servo off; the error text, or None."""
        return self._hw_stop()

    def _plan(self, motion: Motion):
        """(joint path to zone-check (K, n) from the measured position, what _start executes). Outside the lock."""
        return motion.knots, motion

    def _start(self, cid: str, motion: Motion, exe, start_mono: float | None = None) -> str | None:
        """Hand the checked motion to the arm (under the lock); the error text, or None when it runs.
        start_mono: when it should start [s, monotonic] (None or past: now), where the arm can honour it."""
        raise NotImplementedError

    def _remaining_path(self) -> np.ndarray | None:
        """The running motion's path still ahead, from the measured position (K, n), or None."""
        return None

    def _carrying_for(self, carrying: str | None) -> str | None:
        """What the guard's links include for a scenario's carrying (the AUBO's payload; None for the delta)."""
        return None

    def _guard_carrying(self) -> str | None:
        return self._carrying_for(self.carrying)

    # ----------------------------------------------------------------- state
    def state_name(self) -> str:
        """FAULT / INACTIVE / DISABLED / IDLE / MOVING (UNCONFIGURED is the node's)."""
        if self.fault:
            return "FAULT"
        if not self.lifecycle_active:
            return "INACTIVE"
        if not self.enabled:
            return "DISABLED"
        return "MOVING" if self.running is not None else "IDLE"

    @property
    def state(self) -> str:
        return self.state_name()

    def set_active(self, on: bool) -> None:
        """Lifecycle activate/deactivate; deactivation stops any motion and disarms."""
        with self.lock:
            self.lifecycle_active = on
            if not on and self.enabled:
                self._disarm("deactivated")

    # ----------------------------------------------------------------- outcomes
    def _refuse(self, cid: str, reason: str) -> Outcome:
        self.last_command, self.last_result, self.last_reason = cid, "refused", reason
        self.counts["refused"] += 1
        self.events.append(f"refused {cid}: {reason}")
        return Outcome(False, reason, "refused")

    def _finish(self, result: str, reason: str) -> None:
        """End the running motion with result (succeeded/aborted/stopped)."""
        self._generation += 1
        if self.running is not None:
            self.last_command, self.last_result, self.last_reason = self.running, result, reason
            self.running = None
            if result in self.counts:
                self.counts[result] += 1
            self._on_finished()

    def _on_finished(self) -> None:
        """The driver forgets its running motion's data."""

    def _set_fault(self, reason: str) -> None:
        """Stop (best effort), disarm, latch FAULT (the first reason is kept); the motion is aborted."""
        if self.fault is None:
            self.events.append(f"FAULT: {reason}")
            self.counts["faults"] += 1
            self.fault = reason
        self.enabled = False
        self._finish("aborted", f"fault: {reason}")
        if self.connected:
            try:
                self._hw_stop()
            except Exception:  # noqa: BLE001 - the fault is latched whatever the stop does
                pass

    def _disarm(self, why: str) -> None:
        self._finish("stopped", why)
        self.enabled = False
        if self.connected:
            err = self._hw_disarm()
            if err:
                self._set_fault(f"disarm failed: {err}")

    # ----------------------------------------------------------------- services
    def enable(self, on: bool, sender: str | None = "*", others: list[str] | None = None) -> tuple[bool, str]:
        """Arm (clears FAULT after a fresh hardware arming) or disarm (always allowed)."""
        with self.lock:
            if not on:
                self._disarm("disabled on request")
                return True, "disabled"
            if not self.lifecycle_active:
                return False, "driver is not active (lifecycle)"
            why = self.control.refusal(sender, others) if sender != "*" else None
            if why:
                self.events.append(f"refused enable: {why}")
                return False, why
            err = self._arm()
            if err:
                return False, err
            self.fault = None
            self.enabled = True
            self._generation += 1
            return True, "enabled"

    def stop(self, reason: str = "stop requested") -> tuple[bool, str]:
        """Stop: abort the motion and hold position (stays armed). Anyone may stop."""
        with self.lock:
            had = self.running is not None
            self._finish("stopped", reason)
            if self.connected:
                err = self._hw_stop()
                if err:
                    self._set_fault(f"stop failed: {err}")
                    return False, f"stop failed: {err}"
            return True, "stopped" if had else "no motion was running; holding"

    def claim(self, holder: str, lease_s: float) -> tuple[bool, str]:
        with self.lock:
            return self.control.claim(holder, lease_s)

    def release_control(self, holder: str) -> tuple[bool, str]:
        """The holder gives control back: a running motion is stopped; the arming stays for the next holder
        (a lease that lapses instead also disarms)."""
        with self.lock:
            ok, msg = self.control.release(holder)
            if ok and self.running is not None:
                self.stop(f"control released by {holder}")
            return ok, msg

    def check_lease(self) -> str | None:
        """Called periodically: a lapsed lease stops and disarms the robot; returns the reason when it did."""
        lease = self.control.lease          # read without the lock first: the control loop holds it through
        if lease is None or self.control.mono() < lease.expires_s:      # its I/O, and the state publisher
            return None                                                  # would wait behind it every period
        with self.lock:
            holder = self.control.lapsed()
            if holder is None:
                return None
            reason = f"control lease of {holder} lapsed: robot stopped and disarmed"
            self.events.append(reason)
            if self.enabled or self.running is not None:
                self._disarm(reason)
            return reason

    def set_scenario(self, scenario: str, carrying: str | None = None) -> str | None:
        """Adopt a scenario now (phase 2 of a switch, or an in-process caller); returns the stop reason when
        a running motion's remaining path leaves the new scenario's zone (it is stopped), else None."""
        if scenario not in SCENARIOS or carrying not in CARRYING:
            raise ValueError(f"bad scenario {scenario!r} / carrying {carrying!r}")
        with self.lock:
            changed = (scenario, carrying) != (self.scenario, self.carrying)
            self.scenario, self.carrying = scenario, carrying
            if not changed or self.running is None or self.guard is None:
                return None
            rest = self._remaining_path()
            if rest is None:
                return None
            res = self._guard_check(rest, scenario, self._guard_carrying())
            if res.ok:
                return None
            reason = f"scenario changed to {scenario}: the rest of the motion fails its zone check ({res.reason})"
            self.stop(reason)
            self.last_result = "aborted"
            return reason

    # ----------------------------------------------------------------- the other robot
    def _inside(self, scenario: str, carrying: str | None) -> str | None:
        """Why this robot (where it is, and the rest of a running motion) is not inside scenario's limits."""
        if self.guard is None:
            return f"no zones loaded ({self.guard_error or 'none'})"
        path = self._remaining_path()
        if path is None:
            q = self._measured_q()
            if q is None:
                return "no measured position"
            path = np.asarray(q, float)[None, :]
        res = self._guard_check(path, scenario, self._carrying_for(carrying))
        return None if res.ok else res.reason

    def request_scenario(self, scenario: str, carrying: str | None, request: str, sender: str | None,
                         others: list[str] | None = None) -> str | None:
        """Phase 1 of a two-phase switch (README): answer whether this robot is inside the new scenario's
        limits; adopt only once the other driver has answered yes for its robot. Returns a refusal or None."""
        if scenario not in SCENARIOS or carrying not in CARRYING:
            raise ValueError(f"bad scenario {scenario!r} / carrying {carrying!r}")
        with self.lock:
            answer = {"request": request, "scenario": scenario, "carrying": carrying, "ok": True, "reason": ""}
            why = self.control.refusal(sender, others) if sender != "*" else None
            if why:
                self.events.append(f"refused scenario {scenario}: {why}")
                self.switch_answer = {**answer, "ok": False, "reason": why}   # the other driver need not wait
                return f"scenario {scenario} refused: {why}"
            if (scenario, carrying) == (self.scenario, self.carrying) and self.switch is None:
                self.switch_answer = {**answer, "reason": "in force"}   # the other driver may be switching to it
                return None
            stale = self.peer.stale(self.clock.monotonic(), self.safety.peer_state_max_age_s)
            own = None if stale else self._inside(scenario, carrying)
            if stale or own:
                answer.update(ok=False, reason=stale or f"the {self.robot} robot is not inside {scenario}: {own}")
                self.switch_answer, self.switch = answer, None
                self.events.append(f"refused scenario {scenario}: {answer['reason']}")
                return f"scenario switch to {scenario} refused: {answer['reason']} ({self.scenario} stays)"
            self.switch_answer = answer
            self.switch = {**answer, "t": self.clock.monotonic()}
            return self._try_adopt()

    def _try_adopt(self) -> str | None:
        """Phase 2: adopt when the other driver answered yes to the same request; refuse when it said no."""
        sw, pa = self.switch, self.peer.switch
        if sw is None or not pa or pa.get("request") != sw["request"] or pa.get("scenario") != sw["scenario"] \
                or pa.get("carrying") != sw["carrying"]:
            return None
        self.switch = None
        if not pa.get("ok"):
            reason = f"scenario switch to {sw['scenario']} refused: {pa.get('reason')} ({self.scenario} stays)"
            self.events.append(reason)
            return reason
        own = self._inside(sw["scenario"], sw["carrying"])
        if own:
            self.switch_answer = {**self.switch_answer, "ok": False, "reason": own}
            return f"scenario switch to {sw['scenario']} refused: {own} ({self.scenario} stays)"
        self.set_scenario(sw["scenario"], sw["carrying"])
        return None

    def on_peer_joints(self, q, now: float | None = None) -> None:
        """The other robot's measured joints [rad], received now [s, monotonic]."""
        self.peer.update(q, self.clock.monotonic() if now is None else now)   # its own lock (PeerState)

    def on_peer_status(self, scenario, carrying, switch, now: float | None = None) -> str | None:
        """The other driver's status: its scenario and its switch answer; may complete a switch."""
        with self.lock:
            self.peer.scenario, self.peer.carrying, self.peer.switch = scenario, carrying, switch
            self.peer.status_t = self.clock.monotonic() if now is None else now
            return self._try_adopt()

    def check_peer(self) -> str | None:
        """Periodic: a switch unconfirmed too long is refused; in interaction, a motion whose other robot's
        state went stale (its driver died, the link dropped) is stopped. Returns the reason when it acted."""
        if self.switch is None and (self.scenario != "interaction" or self.running is None):
            return None                     # nothing to watch (read without the lock, as in check_lease)
        with self.lock:
            now = self.clock.monotonic()
            if self.switch is not None and now - self.switch["t"] > self.safety.scenario_confirm_timeout_s:
                sw, self.switch = self.switch, None
                return (f"scenario switch to {sw['scenario']} refused: no answer from the {self.peer.robot} driver "
                        f"within {self.safety.scenario_confirm_timeout_s} s ({self.scenario} stays)")
            if self.scenario == "interaction" and self.running is not None:
                stale = self.peer.stale(now, self.safety.peer_state_max_age_s)
                if stale:
                    reason = f"interaction motion stopped: {stale}"
                    self.stop(reason)
                    self.last_result = "aborted"
                    return reason
            return None

    def separation_refusal(self, path: np.ndarray, scenario: str, motion: Motion | None = None,
                           fresh: bool = False) -> str | None:
        """In interaction: why path comes too close to the other robot (README: separation), else None.
        With the motion: also its link speed, bounded so that the other driver's growth of this robot holds.
        fresh: judge the other robot as if its state were new (its age adds no growth): a path refused only
        for the state's age may wait for a newer one."""
        if scenario != "interaction":
            return None
        if self.separation is None:
            return "interaction: no separation check configured (the other robot's links are unknown)"
        if motion is not None:
            v = self.separation.max_link_speed(self.robot, motion.knots, motion.times_s, self._guard_carrying())
            cap = self.safety.speed(self.robot)
            if not v <= cap:
                return (f"interaction: a {self.robot} link would move at {v:.3f} m/s, over safety.link_speed_m_s "
                        f"{cap} (the other driver relies on it)")
        now = self.clock.monotonic()
        stale = self.peer.stale(now, self.safety.peer_state_max_age_s)
        if stale:
            return f"interaction: separation cannot be checked: {stale}"
        t0 = time.perf_counter()
        peer_q, peer_t = self.peer.sample()
        age = 0.0 if fresh else now - peer_t
        gap = self.separation.check(self.robot, path, self._guard_carrying(), peer_q,
                                    self.peer.carrying if self.peer.robot == "aubo" else None, age)
        self.sep_time_s += time.perf_counter() - t0
        if gap.ok:
            return None
        return (f"interaction: {self.robot} link {gap.own_link} comes within {gap.clearance_m + self.safety.min_separation_m:.4f} m "
                f"of the {self.peer.robot}'s {gap.other_link} at sample {gap.sample} (grown by its travel before "
                f"it stops, its state {age:.3f} s old; min_separation_m {self.safety.min_separation_m})")

    def _recheck_on_newer_peer_states(self, path: np.ndarray, scenario: str, motion, why: str) -> str | None:
        """A path refused only for the age of the other robot's state (clear of it as last measured): checked
        again on each newer state for at most separation_hold_s (a loaded machine delays a state by tenths of a
        second, and the growth is the other's speed times that age). None once one clears it, else the last
        refusal. Runs outside the lock, in the command's callback; the states arrive in a group of their own."""
        deadline = time.monotonic() + self.separation_hold_s
        _, seen = self.peer.sample()
        while time.monotonic() < deadline:
            time.sleep(0.002)
            _, t = self.peer.sample()
            if t == seen:
                continue
            seen = t
            why = self.separation_refusal(path, scenario, motion)
            if why is None:
                self.counts["separation_rechecks"] = self.counts.get("separation_rechecks", 0) + 1
                return None
        return why

    def protective_stop(self, source: str, reason: str, separation_m: float | None = None) -> str:
        """A protective stop (the contact monitor's interlock): stop, latch FAULT until an explicit enable."""
        with self.lock:
            sep = f", separation {separation_m:.4f} m" if separation_m is not None else ""
            why = f"protective stop from {source}: {reason}{sep}"
            self._set_fault(why)
            return why

    # ----------------------------------------------------------------- motion
    def _gate(self, sender: str | None, others: list[str] | None) -> str | None:
        """Why no motion may start now, or None."""
        if not self.lifecycle_active:
            return "driver is not active (lifecycle)"
        if self.fault:
            return f"FAULT latched ({self.fault}); call enable to re-arm"
        if sender != "*":
            why = self.control.refusal(sender, others)
            if why:
                return why
        if not self.enabled:
            return "driver is not enabled (call enable)"
        if not self.connected:
            return "no connection to the arm"
        if self.running is not None:
            return f"busy: motion {self.running} is running (stop it first)"
        if self.switch is not None:
            return (f"scenario switch to {self.switch['scenario']} pending (waiting for the {self.peer.robot} "
                    "driver's confirmation)")
        if self.guard is None:
            return f"no zones loaded ({self.guard_error or 'none'}): every motion is refused"
        if self.scenario is None:
            return "no scenario received: every motion is refused"
        return None

    def _guard_check(self, path: np.ndarray, scenario: str, carrying: str | None):
        t0 = time.perf_counter()
        res = self.guard.check_path(self.robot, path, scenario, carrying=carrying)
        self.guard_time_s += time.perf_counter() - t0
        self.counts["guard_checks"] += 1
        return res

    def submit_trajectory(self, cmd: TrajectoryCommand, sender: str | None = "*",
                          others: list[str] | None = None) -> Outcome:
        """Validate, zone-check and start a joint trajectory. Never raises; nothing moves unless all passed.

        sender is the commander's node name as the node resolved it ("*" = in-process caller, trusted)."""
        cid = cmd.command_id or "0.0"
        try:
            pts = check_static(cmd, self.joint_names, self.limits, self.clock.now())
        except CommandRejected as exc:
            with self.lock:
                return self._refuse(cid, str(exc))
        # a stamp ahead of now (at most max_stamp_future_s) is the motion's start time (ROS's JointTrajectory
        # convention): both drivers start it then, on the monotonic clock (the AUBO queues it on its controller then)
        start_mono = self.clock.monotonic() + max(0.0, float(cmd.stamp_s) - self.clock.now()) if cmd.stamp_s else None
        return self._submit(cid, lambda q: check_against_arm(pts, q, self.joint_names, self.limits),
                            sender, others, start_mono)

    handle_trajectory = submit_trajectory

    def _submit(self, cid: str, plan, sender: str | None = "*", others: list[str] | None = None,
                start_mono: float | None = None) -> Outcome:
        """Gate, then validate + plan + zone-check OUTSIDE the lock (the control loop keeps its rate during a
        long check), then start only if nothing changed meanwhile."""
        with self.lock:
            why = self._gate(sender, others)
            if why:
                return self._refuse(cid, why)
            try:
                q_now = np.asarray(self._fresh_q(), dtype=float)
            except CommandRejected as exc:
                return self._refuse(cid, str(exc))
            scenario, carrying, gen = self.scenario, self._guard_carrying(), self._generation
        try:
            motion = plan(q_now)
            path, exe = self._plan(motion)
            res = self._guard_check(path, scenario, carrying)
            sep_path = path if self.separation_whole_path else path[:1]
            sep = self.separation_refusal(sep_path, scenario, motion) if res.ok else None
            if sep and self.separation_refusal(sep_path, scenario, motion, fresh=True) is None:
                sep = self._recheck_on_newer_peer_states(sep_path, scenario, motion, sep)
        except (CommandRejected, ValueError) as exc:
            with self.lock:
                return self._refuse(cid, str(exc))
        except Exception as exc:  # noqa: BLE001 - a bug must refuse the command, never take the node down
            with self.lock:
                return self._refuse(cid, f"internal error while checking the command: {exc!r}")
        with self.lock:
            if not res.ok:
                where = f" at sample {res.sample_index}, link {res.link}, cell {res.cell}" \
                    if res.sample_index is not None else ""
                held = f", carrying {carrying}" if carrying else ""
                return self._refuse(cid, f"zone check failed ({scenario}{held}): {res.reason}{where}")
            if sep:
                return self._refuse(cid, sep)
            why = self._gate(sender, others)
            if why:
                return self._refuse(cid, why)
            q = self._measured_q()
            moved = float(np.max(np.abs(np.asarray(q) - q_now))) if q is not None else float("inf")
            if self.scenario != scenario or self._guard_carrying() != carrying or self._generation != gen \
                    or moved > self.limits.start_tolerance_rad:
                return self._refuse(cid, "the driver state changed during the check (scenario, arming or arm "
                                         "position); send the command again")
            self.running = cid
            self.last_command, self.last_result, self.last_reason = cid, "none", "running"
            err = self._start(cid, motion, exe, start_mono)
            if err is not None:
                return Outcome(False, err, self.last_result)
            self.counts["accepted"] += 1
            self.last_reason = f"accepted: {len(path)} path samples"
            return Outcome(True, self.last_reason, "accepted")

    # ----------------------------------------------------------------- status
    def pose_m(self) -> list[float] | None:
        """The tool point in `cell` [m] from the measured joints (the driver's kinematics)."""
        return None

    def status_extra(self) -> dict:
        """The driver's own status/diagnostic values."""
        return {}

    def status_fields(self) -> dict:
        """Fields of the RobotStatus payload (the node adds robot and stamp), read under the lock."""
        with self.lock:
            q = self._measured_q()
            return {
                "state": self.state_name(), "enabled": self.enabled, "connected": self.connected,
                "joint_names": list(self.joint_names) if q is not None else [],
                "joint_positions_rad": [float(x) for x in q] if q is not None else [],
                "pose_m": self.pose_m(), "active_command": self.running, "last_command": self.last_command,
                "last_result": self.last_result, "last_reason": self.last_reason[:2000],
                "fault": self.fault[:2000] if self.fault else None,
                "scenario": self.scenario, "carrying": self.carrying,
                "extra": {**self.status_extra(), **self.counts, "control": self.control.as_dict(),
                          "scenario_switch": self.switch_answer,
                          "peer_state_age_s": round(min(self.peer.q_age(self.clock.monotonic()), 1e6), 3),
                          "guard_ms_total": round(self.guard_time_s * 1e3, 3),
                          "clock_skew_s": round(self.clock.skew_s(), 3)},
            }
