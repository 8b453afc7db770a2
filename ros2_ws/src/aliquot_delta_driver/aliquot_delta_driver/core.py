"""The delta's core: the guarded framework (aliquot_planner.guarded.core) plus what is the delta's own: the
control loop that streams the sampled setpoints at stream_rate_hz and reads the arm each read_every-th tick,
the device heartbeat and alarm checks, reconnects, the Cartesian line and the tracking monitor.

Any link error, device alarm or lost device heartbeat stops the motion and latches FAULT (the framework's
rule: only enable() clears it, and a motion is never resumed after a fault).
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from aliquot_delta_driver.backend import BackendError, DeltaBackend, DeviceState
from aliquot_delta_driver.streaming import cartesian_line, platform_to_tool_tip, sample
from aliquot_delta_driver.tracking import TrackingMonitor
from aliquot_delta_driver.validation import JOINT_NAMES, Limits, TrajectoryCommand
from aliquot_planner.config import CellConfig
from aliquot_planner.guarded.clock import SteadyWallClock
from aliquot_planner.guarded.core import SCENARIOS, GuardedCore, Outcome
from aliquot_planner.guarded.validation import check_against_arm, check_static
from aliquot_planner.kinematics import delta as dk

__all__ = ["SCENARIOS", "ActiveMotion", "CoreParams", "DriverCore", "Outcome"]


@dataclass
class CoreParams:
    """Loop and fault parameters (config/delta_driver.yaml)."""

    stream_rate_hz: float = 100.0
    read_every: int = 2
    heartbeat_timeout_s: float = 0.5
    settle_timeout_s: float = 2.0
    goal_tolerance_rad: float = 0.002
    cartesian_speed_m_s: float = 0.25
    reconnect_backoff_min_s: float = 0.1
    reconnect_backoff_max_s: float = 2.0
    separation_hold_s: float = 1.0


@dataclass
class ActiveMotion:
    """A motion being streamed: its setpoints (K, 3), the first tick time, and progress."""

    command_id: str
    setpoints: np.ndarray
    t0: float
    next_index: int = 0
    done_writing_at: float | None = None
    held_since: float | None = None     # holding for a newer state of the other robot since [s, monotonic]


class DriverCore(GuardedCore):
    """The guarded core around a DeltaBackend: streaming control loop, device checks, reconnects."""

    robot = "delta"
    joint_names = JOINT_NAMES
    separation_whole_path = False     # every streamed setpoint is checked before it is written (tick)

    def __init__(self, backend: DeltaBackend, cell: CellConfig, limits: Limits, params: CoreParams,
                 guard=None, clock: SteadyWallClock | None = None, guard_error: str | None = None, safety=None,
                 separation=None):
        super().__init__(backend, guard, limits, clock=clock, guard_error=guard_error, safety=safety,
                         separation=separation)
        self.cell = cell
        self.params = params
        self.separation_hold_s = params.separation_hold_s
        self.motion: ActiveMotion | None = None
        self.device: DeviceState | None = None
        self.seq = 0
        self.heartbeat = 0
        self._last_dev_hb: int | None = None
        self._last_dev_hb_change = time.monotonic()
        self._next_reconnect = 0.0
        self._backoff = params.reconnect_backoff_min_s
        self.loop_overruns = 0
        self.ticks = 0
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.tracking = TrackingMonitor(cell.delta)  # |setpoint - measured| of the running (or last) motion

    # ----------------------------------------------------------------------------------- lifecycle
    def connect(self) -> None:
        """Open the backend (raises BackendError) and read the arm once."""
        self.backend.connect()
        with self.lock:
            self.device = self.backend.cycle(None, self.seq, self._next_heartbeat())
            self._last_dev_hb, self._last_dev_hb_change = self.device.device_heartbeat, time.monotonic()

    def start_loop(self) -> None:
        """Start the control loop thread (idempotent)."""
        if self._thread is not None:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="delta-control-loop", daemon=True)
        self._thread.start()

    def stop_loop(self) -> None:
        """Stop the control loop thread and wait for it."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=3.0)
        self._thread = None

    def release(self) -> None:
        """Disarm (best effort), stop the loop and close the link."""
        with self.lock:
            self.lifecycle_active = False
            if self.backend.connected and self.enabled:
                try:
                    self.backend.quick_stop()
                    self.backend.set_enabled(False)
                except BackendError:
                    pass
            self.enabled = False
            self._finish("stopped", "driver released")
        self.stop_loop()
        self.backend.close()

    # ----------------------------------------------------------------------------------- framework hooks
    @property
    def connected(self) -> bool:
        return self.device is not None and bool(self.backend.connected)

    def _measured_q(self):
        return None if self.device is None else np.asarray(self.device.theta, dtype=float)

    def _arm(self) -> str | None:
        try:
            if not self.backend.connected:
                self.connect()
            self.backend.reset_alarm()
            self.backend.set_enabled(True)
            st = self.backend.cycle(None, self.seq, self._next_heartbeat())
            if st.alarm or not st.enabled:
                return f"arm refused servo-on (alarm code {st.alarm_code})"
            self.device = st
            self._last_dev_hb, self._last_dev_hb_change = st.device_heartbeat, time.monotonic()
        except BackendError as exc:
            return f"enable failed: {exc}"
        self._backoff = self.params.reconnect_backoff_min_s
        return None

    def _hw_stop(self) -> str | None:
        try:
            self.backend.quick_stop()
        except BackendError as exc:
            return str(exc)
        return None

    def _hw_disarm(self) -> str | None:
        try:
            self.backend.quick_stop()
            self.backend.set_enabled(False)
        except BackendError as exc:
            return str(exc)
        return None

    def _plan(self, motion):
        sp = sample(motion.times_s, motion.knots, self.params.stream_rate_hz)
        return np.vstack([motion.knots[:1], sp]), sp

    def _start(self, cid, motion, sp, start_mono=None) -> str | None:
        # streamed from start_mono when that is ahead (the stamp's start time): the arm holds its pose until then
        now = time.monotonic()
        self.motion = ActiveMotion(cid, sp, now if start_mono is None else max(now, float(start_mono)))
        self.tracking.start(cid)
        return None

    def _on_finished(self) -> None:
        self.motion = None

    def _remaining_path(self):
        m = self.motion
        if m is None or self.device is None:
            return None
        rest = m.setpoints[m.next_index:]
        q = np.asarray(self.device.theta)[None, :]
        return np.vstack([q, rest]) if len(rest) else q

    def pose_m(self):
        if self.device is None:
            return None
        p, ok = dk.fk(np.asarray(self.device.theta), self.cell.delta)
        if ok and np.all(np.isfinite(p)):
            return platform_to_tool_tip(p, self.cell.delta).tolist()
        return None

    # ----------------------------------------------------------------------------------- commands
    def submit_cartesian(self, tip_m, stamp_s: float, command_id: str, frame_id: str = "cell",
                         sender: str | None = "*", others=None) -> Outcome:
        """A straight tool-tip line to tip_m [m, frame cell] at cartesian_speed_m_s, checked like a trajectory."""
        if frame_id != "cell":
            with self.lock:
                return self._refuse(command_id, f"frame_id must be 'cell', got {frame_id!r}")

        def plan(q_now):
            times, knots = cartesian_line(q_now, tip_m, self.params.cartesian_speed_m_s, self.params.stream_rate_hz,
                                          self.cell.delta, max_duration_s=self.limits.max_duration_s)
            cmd = TrajectoryCommand(list(JOINT_NAMES), knots[1:].tolist(), times[1:].tolist(), stamp_s, command_id)
            pts = check_static(cmd, JOINT_NAMES, self.limits, self.clock.now())
            return check_against_arm(pts, q_now, JOINT_NAMES, self.limits)
        return self._submit(command_id, plan, sender, others)

    # ----------------------------------------------------------------------------------- loop
    def _next_heartbeat(self) -> int:
        self.heartbeat = (self.heartbeat + 1) & 0xFFFF
        return self.heartbeat

    def _hold_for_a_newer_peer_state(self, m: ActiveMotion, setpoint: np.ndarray, now: float) -> bool:
        """A setpoint refused only for the age of the other robot's state (clear of it as last measured) is
        held, not aborted: the motion's clock stops and the arm stays at the last setpoint until a newer state
        clears it, for at most separation_hold_s (a loaded machine delays a state by a few tenths of a second,
        and the growth is the other's speed times that age). Refused as measured, or held too long: abort."""
        if self.separation_refusal(setpoint[None, :], self.scenario, fresh=True) is not None:
            return False
        if m.held_since is None:
            m.held_since = now
        if now - m.held_since > self.separation_hold_s:
            return False
        m.t0 += 1.0 / self.params.stream_rate_hz     # the profile resumes where it stopped
        return True

    def tick(self) -> None:
        """One control tick: reconnect if due, write the next setpoint or the heartbeat, read, check faults."""
        with self.lock:
            self.ticks += 1
            now = time.monotonic()
            if not self.backend.connected:
                if now >= self._next_reconnect:
                    try:
                        self.connect()
                        self._backoff = self.params.reconnect_backoff_min_s
                    except BackendError:
                        self.backend.close()
                        self._next_reconnect = now + self._backoff
                        self._backoff = min(self._backoff * 2.0, self.params.reconnect_backoff_max_s)
                return
            setpoint = None
            m = self.motion
            if m is not None and self.enabled and not self.fault:
                due = min(int((now - m.t0) * self.params.stream_rate_hz), len(m.setpoints) - 1)
                if m.next_index <= due and m.next_index < len(m.setpoints):
                    setpoint = m.setpoints[due]
                    why = self.separation_refusal(setpoint[None, :], self.scenario)  # each streamed setpoint
                    if why and self._hold_for_a_newer_peer_state(m, setpoint, now):
                        setpoint = None            # the device keeps the last setpoint, checked when written
                    elif why:
                        self._finish("aborted", why)
                        self._hw_stop()
                        return
                    else:
                        m.held_since = None
                        m.next_index = due + 1
                        self.seq = (self.seq + 1) & 0xFFFF
            # Streaming: a setpoint every tick, the state every read_every-th tick. Idle: the heartbeat and
            # the state read alternate. Either way the state arrives at stream_rate/read_every (>= 50 Hz).
            read = self.ticks % self.params.read_every == 0
            st = None
            try:
                if setpoint is not None:
                    self.backend.write_setpoint(tuple(float(v) for v in setpoint), self.seq, self._next_heartbeat())
                elif not read or self.params.read_every == 1:
                    self.backend.write_heartbeat(self._next_heartbeat())
                if read:
                    st = self.backend.read_state()
            except BackendError as exc:
                self._set_fault(f"link {exc.kind}: {exc}")
                self.backend.close()
                self._next_reconnect = now + self._backoff
                return
            if st is None:
                return
            self.device = st
            m = self.motion
            if m is not None and m.next_index > 0:
                self.tracking.record(m.setpoints[m.next_index - 1], st.theta)  # the setpoint in force
            self._check_device(st, now)
            m = self.motion
            if m is not None and m.next_index >= len(m.setpoints):
                if m.done_writing_at is None:
                    m.done_writing_at = now
                err = float(np.max(np.abs(np.asarray(st.theta) - m.setpoints[-1])))
                if err <= self.params.goal_tolerance_rad and not st.moving:
                    self._finish("succeeded", f"reached the goal (error {err:.5f} rad)")
                elif now - m.done_writing_at > self.params.settle_timeout_s:
                    self._finish("aborted", f"goal not reached within {self.params.settle_timeout_s} s "
                                                  f"(error {err:.4f} rad)")

    def _check_device(self, st: DeviceState, now: float) -> None:
        if st.device_heartbeat != self._last_dev_hb:
            self._last_dev_hb, self._last_dev_hb_change = st.device_heartbeat, now
        elif now - self._last_dev_hb_change > self.params.heartbeat_timeout_s:
            self._set_fault(f"device heartbeat lost (unchanged for {now - self._last_dev_hb_change:.2f} s)")
        if st.alarm:
            text = getattr(getattr(self.backend, "rm", None), "alarm_codes", {}).get(st.alarm_code, "unknown")
            self._set_fault(f"device alarm {st.alarm_code}: {text}")
        elif self.enabled and not st.enabled:
            self._set_fault("the arm turned its servos off")

    def _run(self) -> None:
        period = 1.0 / self.params.stream_rate_hz
        nxt = time.monotonic()
        while not self._stop.is_set():
            try:
                self.tick()
            except Exception as exc:  # never let the loop die silently
                with self.lock:
                    self._set_fault(f"control loop error: {exc!r}")
            nxt += period
            delay = nxt - time.monotonic()
            if delay < 0:
                self.loop_overruns += 1
                if delay < -period:
                    nxt = time.monotonic()
                delay = 0.0
            self._stop.wait(delay)

    # ----------------------------------------------------------------------------------- state
    def status_extra(self) -> dict:
        return {"link": self.backend.stats().as_dict(), "loop_overruns": self.loop_overruns,
                "backend": self.backend.name,
                "device": None if self.device is None else {
                    "alarm": self.device.alarm, "alarm_code": self.device.alarm_code,
                    "moving": self.device.moving, "in_position": self.device.in_position}}

    def status_fields(self) -> dict:
        """The framework's fields plus extra.tracking (its batched FK runs after the core's lock)."""
        f = super().status_fields()
        f["extra"]["tracking"] = self.tracking.summary()
        return f

    def snapshot(self) -> dict:
        """The status fields plus what the diagnostics need (the tracking FK after the lock)."""
        f = self.status_fields()
        f["theta"] = f["joint_positions_rad"]
        f["tracking"] = f["extra"]["tracking"]
        return f
