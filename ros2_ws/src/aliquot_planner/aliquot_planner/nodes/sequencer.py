"""Sequencer node: runs the aliquoting cycle of Figure 2 with both drivers, in real time.

The cycle is aliquot_planner.cell.cycle's two robot scripts, the same ones the discrete-event simulation
(`aliquot experiments`) runs; this node only executes their actions: a Move becomes a JointTrajectory for the
robot's driver (header.stamp = its id) and waits for the driver's status to report that id finished; a
scenario switch is checked with ZoneGuard (both robots inside the new scenario's limits) before it is
published; the photograph and the plan are the vision's and the coordinator's events.

Interfaces (relative to the node's namespace, /aliquot in the cell):
  ~ sequencer/start [std_srvs/Trigger]: run `cycles` tubes with the current parameters
  ~ sequencer/pause [std_srvs/Trigger]: hold before the next motion (a running motion finishes)
  ~ sequencer/resume [std_srvs/Trigger]: continue after a pause
  ~ sequencer/stop [std_srvs/Trigger]: abort the cycle and stop both drivers
  ~ scenario [std_msgs/String Scenario]: out, latched, the active zone scenario and what the AUBO carries
  ~ events/tip_installed [std_msgs/String TipInstalled]: out, the delta has a fresh tip (its release)
  ~ delta/joint_trajectory, aubo/joint_trajectory [trajectory_msgs/JointTrajectory]: out, the motions
  ~ delta/status, aubo/status [std_msgs/String RobotStatus]: in, joints, results of the motions
  ~ events/tube_photographed [std_msgs/String TubePhotographed]: in, the vision's result
  ~ interaction/plan [std_msgs/String InteractionPlan]: in, the coordinator's plan
  ~ events/rejected [std_msgs/String Rejection]: out, a refused input or a failed cycle, and why
  ~ /diagnostics [diagnostic_msgs/DiagnosticArray]: out, state, cycle marks and cycle times
"""
from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from aliquot_msgs_py import diagnostics, names, payloads, qos
from aliquot_planner.cell import cycle as cy
from aliquot_planner.cell import joints
from aliquot_planner.cell.experiments import load_setup
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.guarded.client import ControlClient
from aliquot_planner.kinematics import aubo as ak

FINAL = ("succeeded", "refused", "aborted", "stopped")
#: Joint names of the drivers' JointTrajectory (delta: aliquot_delta_driver's theta1..3; AUBO: the arm's).
JOINT_NAMES = {"delta": ["theta1", "theta2", "theta3"], "aubo": list(ak.JOINT_NAMES)}


class CycleAborted(RuntimeError):
    """The cycle cannot go on (refusal, fault, timeout, stop request); the message says why."""


def _cmd_key(cmd: str | None) -> tuple[int, int] | None:
    """'sec.nanosec' (zero-padded or not) → (sec, nanosec)."""
    if not cmd or "." not in cmd:
        return None
    a, b = cmd.split(".", 1)
    try:
        return int(a), int(b)
    except ValueError:
        return None


def _resolve(path: str) -> Path:
    p = Path(path)
    return p if p.is_absolute() else repo_root() / p


class Sequencer(Node):
    """The cycle's executor: services in, trajectories and scenario out, driver statuses and events in."""

    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", names.NAMESPACE)
        super().__init__("sequencer", **kwargs)
        d = self.declare_parameter
        d("cell_config", "")
        d("zones_dir", "build/zones")
        d("params_file", "")               # the cycle model's file ('' = config/sequencer.yaml); see below
        d("strategy", "photo")
        d("delay_s", 0.0)
        d("cycles", 1)
        d("time_scale", 1.0)
        d("autostart", False)
        d("sample_dt_s", 0.05)
        d("motion_timeout_margin_s", 5.0)
        d("event_timeout_s", 20.0)
        d("scenario_timeout_s", 5.0)
        d("aubo_joint_speed_rad_s", 1.0)   # the AUBO driver's max_joint_speed_rad_s (its moveJoint v)
        d("aubo_joint_accel_rad_s2", 3.0)  # the AUBO driver's max_joint_accel_rad_s2 (its moveJoint a)
        d("aubo_max_points", 64)           # the AUBO driver's max_points
        d("goto_speed_rad_s", 0.4)         # joint speed of the moves to the scripts' start poses
        d("results_file", "")              # JSON of each run's marks and cycle times ('' = none)
        d("tube_prefix", "")               # only photographs whose tube_id starts with this are used
        self.cell = load_cell_config(self.p("cell_config") or None)
        self.guard = None
        self.guard_error = ""
        try:
            from aliquot_planner.zones.guard import ZoneGuard

            self.guard = ZoneGuard.load(_resolve(self.p("zones_dir")), self.cell)
        except Exception as exc:  # noqa: BLE001 - any failure leaves the sequencer unable to start
            self.guard_error = f"zones not loaded: {exc}"
            self.get_logger().error(self.guard_error)
        self.lock = threading.Condition()
        self.status: dict[str, tuple[float, payloads.RobotStatus]] = {}
        self.photos: list[payloads.TubePhotographed] = []
        self.plans: dict[str, payloads.InteractionPlan] = {}
        self.state = "IDLE"
        self.error = ""
        self.paused = threading.Event()
        self.abort = threading.Event()
        self.runner: threading.Thread | None = None
        self.scenario: tuple[str, str | None] = ("interaction", None)
        self.marks: list[dict] = []
        self.run_info: dict = {}
        self._traj_cache: dict = {}
        self._line: tuple[np.ndarray, np.ndarray] | None = None
        self._cb = ReentrantCallbackGroup()
        self.scen_pub = self.create_publisher(String, names.SCENARIO, qos.LATCHED_QOS)
        self.tip_pub = self.create_publisher(String, names.TIP_INSTALLED, qos.EVENTS_QOS)
        self.rej_pub = self.create_publisher(String, names.REJECTED, qos.EVENTS_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS, qos.DIAGNOSTICS_QOS)
        self.traj_pub = {r: self.create_publisher(JointTrajectory, names.robot_topic(r, "joint_trajectory"),
                                                  qos.STATE_QOS) for r in names.ROBOTS}
        for r in names.ROBOTS:
            self.create_subscription(String, names.robot_topic(r, "status"),
                                     lambda m, r=r: self._on_status(r, m), qos.LATCHED_QOS, callback_group=self._cb)
        self.create_subscription(String, names.TUBE_PHOTOGRAPHED, self._on_photo, qos.EVENTS_QOS,
                                 callback_group=self._cb)
        self.create_subscription(String, names.INTERACTION_PLAN, self._on_plan, qos.LATCHED_QOS,
                                 callback_group=self._cb)
        self.stop_cli = {r: self.create_client(Trigger, names.driver_service(r, "stop"), callback_group=self._cb)
                         for r in names.ROBOTS}
        # Single point of control (aliquot_planner.guarded): the drivers take scenarios and motions only from
        # the lease holder; claimed at each run's start, renewed by the client's timer while this node spins.
        self.control = ControlClient(self, names.ROBOTS, lease_s=2.0, callback_group=self._cb)
        for leaf, fn in (("start", self._srv_start), ("pause", self._srv_pause), ("resume", self._srv_resume),
                         ("stop", self._srv_stop)):
            self.create_service(Trigger, f"sequencer/{leaf}", fn, callback_group=self._cb)
        self.create_timer(1.0, self._diagnostics, callback_group=self._cb)
        if self.p("autostart"):
            self._autostart_timer = self.create_timer(0.5, self._try_autostart, callback_group=self._cb)
        self.get_logger().info(f"sequencer ready ({'zones loaded' if self.guard else self.guard_error})")

    # ----------------------------------------------------------------------------------------- helpers
    def p(self, name: str):
        """A parameter's value."""
        return self.get_parameter(name).value

    def now(self) -> float:
        """ROS time [s]."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _reject(self, topic: str, reason: str, payload: str = "") -> None:
        self.rej_pub.publish(payloads.Rejection.about(self.now(), self.get_fully_qualified_name(), topic, reason,
                                                      payload).to_msg())

    # --------------------------------------------------------------------------------------- callbacks
    def _on_status(self, robot: str, msg: String) -> None:
        try:
            st = payloads.RobotStatus.from_json(msg.data)
        except payloads.PayloadError as exc:
            self._reject(names.absolute(names.robot_topic(robot, "status")), str(exc), msg.data)
            return
        with self.lock:
            self.status[robot] = (time.monotonic(), st)
            self.lock.notify_all()

    def _on_photo(self, msg: String) -> None:
        try:
            ev = payloads.TubePhotographed.from_json(msg.data)
        except payloads.PayloadError as exc:
            self._reject(names.absolute(names.TUBE_PHOTOGRAPHED), str(exc), msg.data)
            return
        with self.lock:
            self.photos.append(ev)
            self.lock.notify_all()

    def _on_plan(self, msg: String) -> None:
        try:
            plan = payloads.InteractionPlan.from_json(msg.data)
        except payloads.PayloadError as exc:
            self._reject(names.absolute(names.INTERACTION_PLAN), str(exc), msg.data)
            return
        with self.lock:
            self.plans.setdefault(plan.tube_id, plan)
            self.lock.notify_all()

    def _try_autostart(self) -> None:
        with self.lock:
            ready = all(r in self.status and self.status[r][1].state == "IDLE" for r in names.ROBOTS)
        if ready and self.state == "IDLE":
            self._autostart_timer.cancel()
            ok, msg = self.start()
            self.get_logger().info(f"autostart: {msg}")

    def _srv_start(self, _req, resp):
        resp.success, resp.message = self.start()
        return resp

    def _srv_pause(self, _req, resp):
        if self.state != "RUNNING":
            resp.success, resp.message = False, f"not running (state {self.state})"
        else:
            self.paused.set()
            self.state = "PAUSED"
            resp.success, resp.message = True, "pausing before the next motion"
        return resp

    def _srv_resume(self, _req, resp):
        if self.state != "PAUSED":
            resp.success, resp.message = False, f"not paused (state {self.state})"
        else:
            self.paused.clear()
            self.state = "RUNNING"
            resp.success, resp.message = True, "resumed"
        return resp

    def _srv_stop(self, _req, resp):
        was = self.state
        self.abort.set()
        self.paused.clear()
        self._stop_drivers()
        resp.success, resp.message = True, f"stop requested (state was {was})"
        return resp

    def _stop_drivers(self) -> None:
        for cli in self.stop_cli.values():
            if cli.service_is_ready():
                cli.call_async(Trigger.Request())

    # ------------------------------------------------------------------------------------------ run
    def start(self) -> tuple[bool, str]:
        """Start a run of `cycles` tubes with the current parameters (in a worker thread)."""
        if self.runner is not None and self.runner.is_alive():
            return False, f"already {self.state}"
        if self.guard is None:
            return False, self.guard_error or "no zones loaded"
        try:
            setup = load_setup(self.p("cell_config") or None, self.p("params_file") or None,
                               _resolve(self.p("zones_dir")), float(self.p("time_scale")), cell=self.cell)
            model = setup.model(str(self.p("strategy")), float(self.p("delay_s")), int(self.p("cycles")))
        except (ValueError, OSError) as exc:
            return False, f"cannot start: {exc}"
        if getattr(self, "model", None) is None or self.model.layout is not model.layout:
            self._line = None
        self.setup, self.model = setup, model
        self.abort.clear()
        self.paused.clear()
        self.marks, self.error = [], ""
        self.run_info = {"strategy": model.strategy, "delay_s": float(self.p("delay_s")),
                         "time_scale": setup.time_scale, "cycles": model.cycles, "started_s": self.now(),
                         "tubes": {}, "intervals": []}
        self.state = "RUNNING"
        self.runner = threading.Thread(target=self._run, args=(model,), daemon=True)
        self.runner.start()
        return True, (f"started {model.cycles} cycle(s), strategy {model.strategy}, delay {model.delay_s:.3f} s "
                      f"(time scale x{setup.time_scale:g})")

    def _run(self, model: cy.CycleModel) -> None:
        board: dict[tuple, tuple[float, object]] = {}
        errors: list[str] = []
        try:
            self._wait(lambda: True if all(r in self.status for r in names.ROBOTS) else None,
                       float(self.p("event_timeout_s")), "for both drivers' status")
            ok, why = self.control.claim(timeout=float(self.p("event_timeout_s")))
            if not ok:
                raise CycleAborted(f"control of the drivers not granted: {why}")
            self._set_scenario("interaction", None)
            self._line_table()
        except (CycleAborted, joints.JointError) as exc:
            errors.append(str(exc))
        threads = []
        if not errors:
            for robot, gen in (("aubo", cy.aubo_script(model)), ("delta", cy.delta_script(model))):
                th = threading.Thread(target=self._script, args=(robot, gen, board, errors), daemon=True)
                threads.append(th)
                th.start()
            for th in threads:
                th.join()
        if errors:
            self.error = errors[0]
            self.state = "FAULT"
            self.get_logger().error(f"cycle aborted: {self.error}")
            self._reject("sequencer", f"cycle aborted: {self.error}")
            self._stop_drivers()
        else:
            self.state = "IDLE"
            self.get_logger().info("run finished: " + ", ".join(
                f"{k}: {v.get('cycle_s', float('nan')):.2f} s" for k, v in self.run_info["tubes"].items()))
        self.run_info["error"] = self.error
        self.run_info["finished_s"] = self.now()
        self._write_results()
        self._diagnostics()

    def _write_results(self) -> None:
        path = self.p("results_file")
        if not path:
            return
        p = _resolve(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        runs = json.loads(p.read_text()) if p.is_file() else []
        runs.append(self.run_info)
        tmp = p.with_name(p.name + ".tmp")
        tmp.write_text(json.dumps(runs, indent=1))
        os.replace(tmp, p)      # readers never see a half-written file

    def _script(self, robot: str, gen, board: dict, errors: list[str]) -> None:
        value = None
        try:
            while True:
                if self.abort.is_set():
                    raise CycleAborted(errors[0] if errors else "stop requested")
                try:
                    act = gen.send(value)
                except StopIteration:
                    return
                value = self._do(robot, act, board)
        except (CycleAborted, joints.JointError, ValueError, RuntimeError) as exc:
            if not errors:
                errors.append(f"{robot}: {exc}")
            self.abort.set()
            with self.lock:
                self.lock.notify_all()

    # --------------------------------------------------------------------------------------- actions
    def _do(self, robot: str, act, board: dict):
        if isinstance(act, cy.Move):
            return self._move(robot, act.motion, act.tube)
        if isinstance(act, cy.Wait):
            return self._wait(lambda: board.get(act.key), float(self.p("event_timeout_s")) * 3,
                              f"{robot} waiting for {act.key}")
        if isinstance(act, cy.Poll):
            with self.lock:
                return board.get(act.key)
        if isinstance(act, cy.Signal):
            with self.lock:
                board[act.key] = (self.now(), act.value)
                self.lock.notify_all()
            return None
        if isinstance(act, cy.Until):
            self._sleep(act.t - self.now())
            return self.now()
        if isinstance(act, cy.Now):
            return self.now()
        if isinstance(act, cy.SetScenario):
            self._set_scenario(act.scenario, act.carrying)
            return None
        if isinstance(act, cy.SetCarrying):
            self._set_scenario(self.scenario[0], act.carrying)
            return None
        if isinstance(act, cy.Photograph):
            return self._photograph(act.tube)
        if isinstance(act, cy.GetPlan):
            return self._plan(act.tube, act.info)
        if isinstance(act, cy.TipInstalled):
            info = self.run_info["tubes"].get(act.tube, {})
            ev = payloads.TipInstalled(stamp_s=self.now(), position_m=[float(x) for x in act.position],
                                       tip_id=f"tip-{act.tube}", tube_id=info.get("tube_id"))
            self.tip_pub.publish(ev.to_msg())
            self._mark("tip_installed", act.tube)
            return None
        if isinstance(act, cy.Mark):
            self._mark(act.name, act.tube)
            return None
        if isinstance(act, cy.GoTo):
            return self._goto(robot, act)
        raise CycleAborted(f"unknown action {act!r}")

    def _sleep(self, dt: float) -> None:
        end = time.monotonic() + max(dt, 0.0)
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            if self.abort.wait(min(left, 0.05)):
                raise CycleAborted("stop requested")

    def _wait(self, get, timeout: float, what: str):
        end = time.monotonic() + timeout
        with self.lock:
            while True:
                v = get()
                if v is not None:
                    return v
                if self.abort.is_set():
                    raise CycleAborted("stop requested")
                left = end - time.monotonic()
                if left <= 0:
                    raise CycleAborted(f"timeout ({timeout:.1f} s) {what}")
                self.lock.wait(min(left, 0.1))

    def _mark(self, name: str, tube: int | None) -> None:
        t = self.now()
        self.marks.append({"name": name, "tube": tube, "t": t})
        if tube is not None:
            rec = self.run_info["tubes"].setdefault(tube, {})
            rec[name] = t
            if name == "delta_at_dosing" and "t_photo" in rec:
                rec["cycle_s"] = (t - rec["t_photo"]) * self.setup.time_scale
        st = diagnostics.status("aliquot/sequencer/cycle", diagnostics.OK, f"{name} tube {tube}",
                                {"mark": name, "tube": tube, "t_s": f"{t:.6f}",
                                 **({"cycle_s": f"{rec['cycle_s']:.4f}"} if tube is not None and "cycle_s" in
                                    (rec := self.run_info["tubes"].get(tube, {})) else {})})
        self.diag_pub.publish(diagnostics.array(self.get_clock().now().to_msg(), st))

    def _joints(self, robot: str, max_age_s: float = 2.0) -> np.ndarray:
        with self.lock:
            got = self.status.get(robot)
        if got is None:
            raise CycleAborted(f"no {robot} status")
        t, st = got
        if time.monotonic() - t > max_age_s:
            raise CycleAborted(f"{robot} status is {time.monotonic() - t:.1f} s old")
        if st.state == "FAULT":
            raise CycleAborted(f"{robot} in FAULT: {st.fault}")
        if len(st.joint_positions_rad) != len(JOINT_NAMES[robot]):
            raise CycleAborted(f"{robot} status has no joint positions")
        return np.asarray(st.joint_positions_rad, dtype=float)

    def _set_scenario(self, scenario: str, carrying: str | None) -> None:
        """Publish a scenario once both robots are inside its limits (ZoneGuard), and wait for the drivers."""
        timeout = float(self.p("scenario_timeout_s"))
        end = time.monotonic() + timeout
        while True:
            qd, qa = self._joints("delta"), self._joints("aubo")
            rd = self.guard.check_path("delta", qd[None, :], scenario)
            ra = self.guard.check_path("aubo", qa[None, :], scenario, carrying=carrying)
            if rd.ok and ra.ok:
                break
            if time.monotonic() > end:
                bad = rd if not rd.ok else ra
                raise CycleAborted(f"scenario {scenario}/{carrying}: {'delta' if not rd.ok else 'aubo'} is not "
                                   f"inside its limits ({bad.reason})")
            self._sleep(0.05)
        self.scenario = (scenario, carrying)
        msg = payloads.Scenario(stamp_s=self.now(), scenario=scenario, aubo_carrying=carrying,
                                reason="sequencer").to_msg()
        self.scen_pub.publish(msg)

        def adopted():
            with_ok = []
            for r in names.ROBOTS:
                got = self.status.get(r)
                ok = got is not None and got[1].scenario == scenario and (
                    r == "delta" or got[1].carrying == carrying)
                with_ok.append(ok)
            return True if all(with_ok) else None

        self._wait(adopted, timeout, f"for the drivers to adopt scenario {scenario}/{carrying}")

    def _photograph(self, k: int) -> cy.TubeInfo:
        t_arrive = self.now()
        prefix = str(self.p("tube_prefix"))

        def fresh():
            for ev in self.photos:
                if ev.stamp_s >= t_arrive - 2.0 and ev.tube_id.startswith(prefix):
                    return ev
            return None

        ev = self._wait(fresh, float(self.p("event_timeout_s")), f"for the photograph of tube {k}")
        with self.lock:
            self.photos.remove(ev)
        info = cy.TubeInfo(ev.tube_id, ev.stamp_s, tuple(ev.levels_m), ev.aliquot_count, ev.aliquot_volume_m3)
        self.run_info["tubes"].setdefault(k, {}).update({"tube_id": ev.tube_id, "t_photo": ev.stamp_s,
                                                        "levels_m": list(ev.levels_m),
                                                        "aliquot_count": ev.aliquot_count,
                                                        "aliquot_volume_m3": ev.aliquot_volume_m3})
        return info

    def _plan(self, k: int, info: cy.TubeInfo) -> cy.PlanInfo:
        plan = self._wait(lambda: self.plans.get(info.tube_id), float(self.p("event_timeout_s")),
                          f"for the interaction plan of {info.tube_id}")
        self.run_info["tubes"].setdefault(k, {}).update({"plan_mode": plan.mode, "plan_point_m": plan.point_m,
                                                        "plan_t_meet_s": plan.t_meet_s,
                                                        "predicted_delay_s": plan.predicted_delay_s})
        return cy.PlanInfo(plan.mode, plan.t_meet_s, np.asarray(plan.point_m, dtype=float), plan.predicted_delay_s)

    # --------------------------------------------------------------------------------------- motions
    def _is_still(self, motion) -> bool:
        t = np.linspace(0.0, motion.duration, 7)
        pts, tr = motion.point(t), motion.turn(t)
        return float(np.max(np.abs(pts - pts[0]))) < 1e-7 and float(np.max(np.abs(tr - tr[0]))) < 1e-9

    def _move(self, robot: str, motion, tube) -> float:
        while self.paused.is_set() and not self.abort.is_set():
            self._sleep(0.05)
        t0 = self.now()
        if motion.duration <= 0.0 or self._is_still(motion):
            self._sleep(motion.duration)
        else:
            q_now = self._joints(robot)
            if robot == "delta":
                n = max(1, int(math.ceil(motion.duration / float(self.p("sample_dt_s")))))
                t = np.linspace(0.0, motion.duration, n + 1)
                q = joints.delta_joints(motion.point(t), self.cell)
            else:
                t, q = self._aubo_trajectory(motion, q_now)
            jump = float(np.max(np.abs(q[0] - q_now)))
            if jump > 0.05:
                raise CycleAborted(f"{robot} is {jump:.3f} rad from the start of {motion.name}")
            q[0] = q_now
            self._send(robot, t, q, motion.name, motion.duration)
        t1 = self.now()
        self.run_info["intervals"].append({"robot": robot, "name": motion.name, "tube": tube, "t0": t0, "t1": t1,
                                           "planned_s": motion.duration})
        return t1

    def _line_table(self) -> tuple[np.ndarray, np.ndarray] | None:
        """IK of the tube mouth along the red line (2 mm steps, the line's grip turn), solved once: a motion on
        the line with any time law is then an interpolation, so the in-motion handshakes pay no IK time."""
        if self._line is None and getattr(self, "model", None) is not None:
            m = self.model
            lay, p = m.layout, m.params
            s = np.linspace(0.0, m.segment, max(2, int(np.ceil(m.segment / 0.002)) + 1))
            pts = lay.photo_point[None, :] + s[:, None] * lay.direction[None, :]
            q = joints.aubo_joints(pts, np.full(len(s), p.grip_turn_line_rad), self.cell, p, None)
            self._line = (s, q)
        return self._line

    def _aubo_trajectory(self, motion, q_now: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sample times and joints of an AUBO motion. Samples on the red line (with the line's grip turn) come
        from the line's IK table, the others from the IK seeded along the motion; whole repeated motions
        (every cycle's rack moves) from a cache keyed by the motion's samples and the start joints."""
        t_probe = np.linspace(0.0, motion.duration, 9)
        key = (motion.name, round(motion.duration, 6), np.round(motion.point(t_probe), 5).tobytes(),
               np.round(motion.turn(t_probe), 5).tobytes(), np.round(q_now, 2).tobytes())
        hit = self._traj_cache.get(key)
        if hit is not None:
            return hit[0].copy(), hit[1].copy()
        m = self.model
        p = m.params
        s_tab, q_tab = self._line_table()

        def q_of(P, T):
            P = np.atleast_2d(P)
            T = np.broadcast_to(np.asarray(T, dtype=float), (len(P),))
            rel = P - m.layout.photo_point[None, :]
            ss = rel @ m.layout.direction
            off = np.max(np.abs(rel - ss[:, None] * m.layout.direction[None, :]), axis=1)
            on = (off < 1e-6) & (np.abs(T - p.grip_turn_line_rad) < 1e-9) & (ss >= -1e-6) & (ss <= m.segment + 1e-6)
            out = np.empty((len(P), 6))
            if np.any(on):
                out[on] = np.stack([np.interp(ss[on], s_tab, q_tab[:, j]) for j in range(6)], axis=1)
            seed = q_now
            for i in np.flatnonzero(~on):      # in order, each seeded with the previous solution
                prev = out[i - 1] if i > 0 else seed
                out[i] = joints.aubo_joints(P[i:i + 1], T[i:i + 1], self.cell, p, prev)[0]
            return out

        res = joints.aubo_sample_times(
            motion, q_of, float(self.p("aubo_joint_speed_rad_s")), float(self.p("aubo_joint_accel_rad_s2")),
            max(float(self.p("sample_dt_s")), 0.05), int(self.p("aubo_max_points")))
        if float(np.max(np.abs(res[1][0] - q_now))) > 0.05:   # not on the table's branch: solve it all
            res = joints.aubo_sample_times(
                motion, lambda P, T: joints.aubo_joints(P, T, self.cell, p, q_now),
                float(self.p("aubo_joint_speed_rad_s")), float(self.p("aubo_joint_accel_rad_s2")),
                max(float(self.p("sample_dt_s")), 0.05), int(self.p("aubo_max_points")))
        self._traj_cache[key] = res
        return res[0].copy(), res[1].copy()

    def _send(self, robot: str, t: np.ndarray, q: np.ndarray, name: str, duration: float) -> None:
        msg = JointTrajectory()
        stamp = self.get_clock().now().to_msg()
        msg.header.stamp = stamp
        msg.header.frame_id = names.FRAME_CELL
        msg.joint_names = list(JOINT_NAMES[robot])
        for tk, qk in zip(t, q, strict=True):
            pt = JointTrajectoryPoint()
            pt.positions = [float(x) for x in qk]
            sec = int(math.floor(tk))
            pt.time_from_start = Duration(sec=sec, nanosec=int(round((tk - sec) * 1e9)) % 1_000_000_000)
            msg.points.append(pt)
        key = (int(stamp.sec), int(stamp.nanosec))
        self.traj_pub[robot].publish(msg)
        timeout = duration + float(self.p("motion_timeout_margin_s"))

        def finished():
            got = self.status.get(robot)
            if got is None:
                return None
            st = got[1]
            if _cmd_key(st.last_command) == key and st.last_result in FINAL:
                return st
            if st.state == "FAULT":
                return st
            return None

        st = self._wait(finished, timeout, f"for {robot} to finish {name}")
        if st.state == "FAULT" or st.last_result != "succeeded":
            raise CycleAborted(f"{robot} {name}: {st.last_result or st.state} ({st.fault or st.last_reason})")

    def _goto(self, robot: str, act: cy.GoTo) -> float:
        """A joint-space move to the script's start pose (not part of the cycle)."""
        q_now = self._joints(robot)
        if robot == "delta":
            q_goal = joints.delta_joints(np.asarray(act.point)[None, :], self.cell)[0]
        else:
            q_goal = joints.aubo_joints(np.asarray(act.point)[None, :], np.array([act.azimuth or 0.0]), self.cell,
                                        self.model.params, None)[0]
        dist = float(np.max(np.abs(q_goal - q_now)))
        if dist < 1e-3:
            return self.now()
        dur = max(dist / float(self.p("goto_speed_rad_s")), 0.5)
        n = max(2, int(math.ceil(dur / 0.25)))
        s = np.linspace(0.0, 1.0, n + 1)
        s = 0.5 - 0.5 * np.cos(np.pi * s)
        q = q_now[None, :] + s[:, None] * (q_goal - q_now)[None, :]
        t = np.linspace(0.0, dur, n + 1)
        if robot == "aubo":
            # rest-to-rest segments must fit their intervals
            v, a = float(self.p("aubo_joint_speed_rad_s")), float(self.p("aubo_joint_accel_rad_s2"))
            need = max(joints.segment_min_time(q[i + 1] - q[i], v, a) for i in range(n))
            if need > 0.85 * dur / n:
                t = t * (need / (0.85 * dur / n))
        self._send(robot, t, q, f"goto_{robot}", float(t[-1]))
        return self.now()

    # ----------------------------------------------------------------------------------- diagnostics
    def _diagnostics(self) -> None:
        level = {"FAULT": diagnostics.ERROR, "PAUSED": diagnostics.WARN}.get(self.state, diagnostics.OK)
        vals = {"state": self.state, "error": self.error, "strategy": self.p("strategy"),
                "delay_s": self.p("delay_s"), "zones": "loaded" if self.guard else self.guard_error,
                "scenario": f"{self.scenario[0]}/{self.scenario[1]}"}
        for k, rec in sorted(self.run_info.get("tubes", {}).items()):
            if "cycle_s" in rec:
                vals[f"cycle_{k}_s"] = f"{rec['cycle_s']:.4f}"
        st = diagnostics.status("aliquot/sequencer", level, self.error or self.state.lower(), vals)
        self.diag_pub.publish(diagnostics.array(self.get_clock().now().to_msg(), st))


def main(argv: list[str] | None = None) -> int:
    """Spin until SIGINT/SIGTERM."""
    rclpy.init(args=argv if argv is not None else sys.argv)
    node = None
    executor = MultiThreadedExecutor(num_threads=4)
    try:
        node = Sequencer()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.abort.set()
            executor.shutdown()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
