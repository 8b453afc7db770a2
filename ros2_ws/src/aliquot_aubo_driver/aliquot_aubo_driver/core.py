"""The AUBO's core: the guarded framework (aliquot_planner.guarded.core) plus what is the AUBO's own.

Order for a motion (the framework's gate, validation and ZoneGuard in between): a fresh controller read
(Running, safety Normal/Reduced, nothing queued) before the checks, then one moveJoint per point (blend 0, so
the arm follows the straight joint-space segments that were checked). Any backend failure, protective stop,
collision or lost link: stop, FAULT, disarm; only enable(True) leaves FAULT, and it first drops whatever the
controller still has queued, so an old motion never resumes. The validation limits are the cell's joint
limits narrowed by the controller's (read at connect).
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from aliquot_aubo_driver.backend import (
    AuboBackend,
    BackendError,
    CommandNotExecuted,
    RobotSnapshot,
)
from aliquot_aubo_driver.backend import Limits as ControllerLimits
from aliquot_aubo_driver.validation import JOINT_NAMES, CommandRejected, Limits
from aliquot_planner.guarded.clock import SteadyWallClock
from aliquot_planner.guarded.core import CARRYING, SCENARIOS, GuardedCore, Outcome
from aliquot_planner.kinematics.aubo import anchors

__all__ = ["CARRYING", "SCENARIOS", "CoreParams", "DriverCore", "Outcome"]

START_AHEAD_MIN_S = 0.005   # a start nearer than this [s] is now: the motion is queued at once


@dataclass(frozen=True)
class CoreParams:
    """Tunables (config/aubo_driver.yaml): speeds [rad/s], accelerations [rad/s^2], times [s], angles [rad]."""

    max_joint_speed_rad_s: float = 1.0
    max_joint_accel_rad_s2: float = 3.0
    stop_accel_rad_s2: float = 6.0
    max_points: int = 64
    max_duration_s: float = 600.0
    max_stamp_age_s: float = 2.0
    max_stamp_future_s: float = 0.5
    allow_unstamped: bool = False
    start_tolerance_rad: float = 0.05
    max_start_jump_rad: float = 0.35
    goal_tolerance_rad: float = 0.01
    startup_timeout_s: float = 10.0
    auto_startup: bool = True
    completion_grace_s: float = 0.5
    separation_hold_s: float = 1.0


class DriverCore(GuardedCore):
    """The guarded core around one AUBO backend (arcs, pyaubo_sdk or sim)."""

    robot = "aubo"
    joint_names = JOINT_NAMES

    def __init__(self, backend: AuboBackend, guard, geometry, *, base=None, params: CoreParams | None = None,
                 guard_error: str | None = None, clock: SteadyWallClock | None = None, cell_q_min=None,
                 cell_q_max=None, safety=None, separation=None) -> None:
        self.g = geometry
        self.base = np.zeros(3) if base is None else np.asarray(base, float)
        self.p = params or CoreParams()
        self.cell_q_min = np.asarray(cell_q_min if cell_q_min is not None else geometry.joint_min, float)
        self.cell_q_max = np.asarray(cell_q_max if cell_q_max is not None else geometry.joint_max, float)
        self.ctrl_limits: ControllerLimits | None = None
        super().__init__(backend, guard, self.validation_limits(), clock=clock, guard_error=guard_error,
                         safety=safety, separation=separation)
        self.lifecycle_active = True      # the node deactivates it; a bare core (tests, benches) is active
        self.separation_hold_s = self.p.separation_hold_s
        self._active_path: np.ndarray | None = None
        self._pending: str | None = None  # a motion accepted with a start ahead, queued on the controller then
        self._active_sent_at = 0.0
        self._seen_busy = False
        self.snapshot: RobotSnapshot | None = None

    @property
    def active(self) -> str | None:
        """The running command's id (None when idle)."""
        return self.running

    @active.setter
    def active(self, cid: str | None) -> None:
        self.running = cid

    # ----------------------------------------------------------------- lifecycle
    def connect(self) -> None:
        """Open the link and read the limits in force (raises BackendError)."""
        with self.lock:
            self.backend.connect()
            self.ctrl_limits = self.backend.limits()
            self.limits = self.validation_limits()
            self.snapshot = self.backend.read_state()

    def disconnect(self) -> None:
        with self.lock:
            self.stop("driver deactivated")
            self.enabled = False
            self.backend.close()

    def validation_limits(self) -> Limits:
        """The cell's joint limits narrowed by the controller's, the speed cap likewise."""
        lim = self.ctrl_limits
        q_min, q_max = self.cell_q_min.copy(), self.cell_q_max.copy()
        v_max = np.full(6, self.p.max_joint_speed_rad_s)
        if lim is not None:
            q_min, q_max = np.maximum(q_min, lim.q_min), np.minimum(q_max, lim.q_max)
            v_max = np.minimum(v_max, lim.v_max)
        return Limits(q_min=q_min, q_max=q_max, v_max=v_max, max_start_jump_rad=self.p.max_start_jump_rad,
                      start_tolerance_rad=self.p.start_tolerance_rad, max_age_s=self.p.max_stamp_age_s,
                      max_future_s=self.p.max_stamp_future_s, max_points=self.p.max_points,
                      max_duration_s=self.p.max_duration_s, allow_unstamped=self.p.allow_unstamped)

    # ----------------------------------------------------------------- framework hooks
    def _measured_q(self):
        return None if self.snapshot is None else np.asarray(self.snapshot.q, dtype=float)

    def _fresh_q(self):
        try:
            snap = self.backend.read_state()
        except BackendError as exc:
            self._set_fault(f"read before motion failed: {exc}")
            raise CommandRejected(self.fault) from exc
        self.snapshot = snap
        if not snap.motion_allowed:
            reason = (f"robot mode {snap.robot_mode}, safety {snap.safety_mode}"
                      f"{', collision' if snap.collision else ''}: motion not allowed")
            self._set_fault(reason)
            raise CommandRejected(reason)
        if snap.exec_id != -1 or not snap.steady:
            raise CommandRejected(f"controller busy (exec id {snap.exec_id}); stop first")
        return snap.q

    def _arm(self) -> str | None:
        try:
            if not self.backend.connected:
                self.connect()
            # Whatever the controller still holds (a motion from before a fault or a reconnect) is dropped.
            self.backend.stop(self.p.stop_accel_rad_s2)
            snap = self.backend.read_state()
            if snap.safety_mode == "ProtectiveStop" or snap.collision:
                self.backend.unlock_protective_stop()
            if snap.robot_mode != "Running" and self.p.auto_startup:
                self.backend.startup(self.p.startup_timeout_s)
            snap = self.backend.read_state()
        except (BackendError, CommandNotExecuted) as exc:
            self.enabled = False
            self.fault = self.fault or f"enable failed: {exc}"
            return f"enable failed: {exc}"
        self.snapshot = snap
        if not snap.motion_allowed:
            return (f"cannot arm: robot mode {snap.robot_mode}, safety {snap.safety_mode}"
                    f"{', collision' if snap.collision else ''}")
        self._active_path = None
        return None

    def _hw_stop(self) -> str | None:
        try:
            self.backend.stop(self.p.stop_accel_rad_s2)
        except (BackendError, CommandNotExecuted) as exc:
            return str(exc)
        return None

    def _start(self, cid, motion, exe, start_mono=None) -> str | None:
        """Each point after the measured start is one queued moveJoint lasting at least its interval. The
        controller's queue has no start time: a start ahead (the stamp's, start_mono) is kept by queueing the
        points then, from a timer, after a last separation check against the other robot's newest state; a
        stop, fault or disarm before then drops them unsent."""
        q, dts = motion.knots[1:], np.diff(motion.times_s)
        self._active_path = q.copy()
        self._seen_busy = False
        points = [(qk, self.p.max_joint_accel_rad_s2, self.p.max_joint_speed_rad_s, float(dt))
                  for qk, dt in zip(q, dts, strict=True)]
        delay = float(start_mono) - self.clock.monotonic() if start_mono is not None else 0.0
        if delay > START_AHEAD_MIN_S:
            self._pending = cid
            timer = threading.Timer(delay, self._send_pending, args=(cid, points, motion.knots))
            timer.daemon = True
            timer.start()
            return None
        return self._send(points)

    def _send(self, points) -> str | None:
        self._active_sent_at, self._seen_busy = time.monotonic(), False
        try:
            self.backend.move_joints(points)
        except CommandNotExecuted as exc:
            self.stop(f"controller did not take the motion: {exc}")
            self.last_result = "aborted"
            return self.last_reason
        except BackendError as exc:
            self._set_fault(f"sending the motion failed: {exc}")
            return self.last_reason
        return None

    def _send_pending(self, cid: str, points, knots: np.ndarray) -> None:
        """At the motion's start time: queue it, unless it ended meanwhile or the other robot now refuses it."""
        with self.lock:
            if self._pending != cid or self.running != cid:
                return                      # stopped, faulted or disarmed before its start: nothing was sent
            self._pending = None
            if not self.enabled or self.fault:
                self._finish("aborted", "disarmed before its start time")
                return
            why = self.separation_refusal(knots, self.scenario)
            if why:
                self._finish("aborted", f"at its start time: {why}")
                self.events.append(f"{cid} not started: {why}")
                return
            self._send(points)

    def _on_finished(self) -> None:
        self._active_path = None
        self._pending = None

    def _remaining_path(self):
        if self._active_path is None:
            return None
        q_now = self.snapshot.q if self.snapshot is not None else self._active_path[0]
        return np.vstack([q_now[None, :], self._active_path])

    def _carrying_for(self, carrying):
        return carrying

    # ----------------------------------------------------------------- polling
    def poll(self) -> RobotSnapshot | None:
        """Read the controller, detect faults and completion; returns the snapshot (None when unreadable)."""
        with self.lock:
            if not self.backend.connected:
                if self.enabled or self.running is not None:
                    self._set_fault("connection to the controller lost")
                return None
            try:
                snap = self.backend.read_state()
            except BackendError as exc:
                self._set_fault(f"controller read failed: {exc}")
                return None
            self.snapshot = snap
            if self.enabled and not snap.motion_allowed:
                self._set_fault(f"controller reports robot mode {snap.robot_mode}, safety {snap.safety_mode}"
                                f"{', collision' if snap.collision else ''}")
                return snap
            if self.running is not None and self.scenario == "interaction":
                why = self.separation_refusal(snap.q[None, :], "interaction")   # the measured pose, each poll
                if why:
                    self.stop(why)
                    self.last_result = "aborted"
                    return snap
            if self.running is not None and self._active_path is not None and self._pending is None:
                if snap.exec_id != -1 or not snap.steady:
                    self._seen_busy = True
                elif self._seen_busy or time.monotonic() - self._active_sent_at > self.p.completion_grace_s:
                    err = float(np.max(np.abs(snap.q - self._active_path[-1])))
                    if err <= self.p.goal_tolerance_rad:
                        self._finish("succeeded", f"reached the goal (error {err:.4f} rad)")
                    else:
                        self._finish("aborted", f"controller idle {err:.4f} rad from the goal")
            return snap

    # ----------------------------------------------------------------- status
    def pose_m(self) -> list[float] | None:
        """Flange point P in `cell` [m] from the last measured joints."""
        if self.snapshot is None:
            return None
        return anchors(self.snapshot.q, self.g, self.base)[-1].tolist()

    def status_extra(self) -> dict:
        snap = self.snapshot
        return {"robot_mode": snap.robot_mode if snap else None, "safety_mode": snap.safety_mode if snap else None,
                "exec_id": snap.exec_id if snap else None, "link": self.backend.stats, "backend": self.backend.name}
