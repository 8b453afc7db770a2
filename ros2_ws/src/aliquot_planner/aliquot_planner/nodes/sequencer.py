"""Sequencer node: runs the aliquoting cycle of Figure 2 with both drivers, in real time.

The cycle is aliquot_planner.cell.cycle's two robot scripts, run by cell.runner.CellRunner: the same Runner
interface the discrete-event simulation (`aliquot experiments`) runs them through, and the same trajectory
generation (cell.trajectories). This node is its ROS side (cell.runner.CellPort): a trajectory becomes a
JointTrajectory for the robot's driver (header.stamp = its id) and the node waits for the driver's status to
report that id finished; scenarios, tips and cycle marks are published; the photograph and the plan are the
vision's and the coordinator's events. Every call to the drivers is in the "drivers" section below.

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
from rclpy.time import Time as RosTime
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from aliquot_msgs_py import diagnostics, names, payloads, qos
from aliquot_planner.cell import cycle as cy
from aliquot_planner.cell import joints
from aliquot_planner.cell.experiments import load_setup
from aliquot_planner.cell.runner import CellRunner, CycleAborted, Waiter, run_scripts
from aliquot_planner.cell.trajectories import DriverLimits, TrajectoryPlanner
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.guarded.client import ControlClient
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.nodes.params.sequencer import SCHEMA

FINAL = ("succeeded", "refused", "aborted", "stopped")
#: Joint names of the drivers' JointTrajectory (delta: aliquot_delta_driver's theta1..3; AUBO: the arm's).
JOINT_NAMES = {"delta": ["theta1", "theta2", "theta3"], "aubo": list(ak.JOINT_NAMES)}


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
        SCHEMA.declare(self)
        self.cell = load_cell_config(self.p("cell_config") or None)
        self.guard = None
        self.guard_error = ""
        try:
            from aliquot_planner.zones.guard import ZoneGuard

            self.guard = ZoneGuard.load(_resolve(self.p("zones_dir")), self.cell)
        except Exception as exc:  # noqa: BLE001 - any failure leaves the sequencer unable to start
            self.guard_error = f"zones not loaded: {exc}"
            self.get_logger().error(self.guard_error)
        self.waiter = Waiter()
        self.lock = self.waiter.cond
        self.status: dict[str, tuple[float, payloads.RobotStatus]] = {}
        self.photos: list[payloads.TubePhotographed] = []
        self.plans: dict[str, payloads.InteractionPlan] = {}
        self.state = "IDLE"
        self.error = ""
        self.paused = self.waiter.paused
        self.abort = self.waiter.abort
        self.runner: threading.Thread | None = None
        self.cell_runner: CellRunner | None = None
        self.planner: TrajectoryPlanner | None = None
        self.run_info: dict = {}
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
        self.scenario: tuple[str, str | None] = ("interaction", None)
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

    # ------------------------------------------------------------------------------------------ run
    def start(self) -> tuple[bool, str]:
        """Start a run of `cycles` tubes with the current parameters (in a worker thread)."""
        if self.runner is not None and self.runner.is_alive():
            return False, f"already {self.state}"
        if self.guard is None:
            return False, self.guard_error or "no zones loaded"
        try:
            setup = load_setup(self.p("cell_config") or None, self.p("params_file") or None,
                               _resolve(self.p("zones_dir")), float(self.p("time_scale")), cell=self.cell,
                               profile=str(self.p("speed_profile")) or None, link_speed_cap=True)
            model = setup.model(str(self.p("strategy")), float(self.p("delay_s")), int(self.p("cycles")))
        except (ValueError, OSError) as exc:
            return False, f"cannot start: {exc}"
        limits = DriverLimits(float(self.p("aubo_joint_speed_rad_s")), float(self.p("aubo_joint_accel_rad_s2")),
                              int(self.p("aubo_max_points")), float(self.p("sample_dt_s")),
                              float(self.p("goto_speed_rad_s")))
        if self.planner is None or self.planner.model.layout is not model.layout or self.planner.limits != limits:
            self.planner = TrajectoryPlanner(self.cell, model, limits)   # keeps its IK table and cache otherwise
        else:
            self.planner.model = model
        self.setup, self.model = setup, model
        self.abort.clear()
        self.paused.clear()
        self.error = ""
        self.cell_runner = CellRunner(self, self.waiter, self.planner, self.guard, setup.time_scale,
                                      float(self.p("event_timeout_s")), float(self.p("scenario_timeout_s")))
        self.run_info = {"strategy": model.strategy, "delay_s": float(self.p("delay_s")), "profile": setup.profile,
                         "time_scale": setup.time_scale, "cycles": model.cycles, "started_s": self.now(),
                         "tubes": self.cell_runner.tubes, "intervals": self.cell_runner.intervals}
        self.state = "RUNNING"
        self.runner = threading.Thread(target=self._run, args=(model,), daemon=True)
        self.runner.start()
        return True, (f"started {model.cycles} cycle(s), strategy {model.strategy}, delay {model.delay_s:.3f} s, "
                      f"profile {setup.profile} (time scale x{setup.time_scale:g})")

    def _run(self, model: cy.CycleModel) -> None:
        run = self.cell_runner
        errors: list[str] = []
        try:
            self.waiter.wait_for(lambda: True if all(r in self.status for r in names.ROBOTS) else None,
                                 float(self.p("event_timeout_s")), "for both drivers' status")
            ok, why = self.control.claim(timeout=float(self.p("event_timeout_s")))
            if not ok:
                raise CycleAborted(f"control of the drivers not granted: {why}")
            run.switch("interaction", None)
            self.planner.line_table()
        except (CycleAborted, joints.JointError) as exc:
            errors.append(str(exc))
        if not errors:
            errors = run_scripts(run, model, self.waiter)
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
        # control goes back with the run: an operator (panel, `aliquot cell enable`) re-arms a faulted robot
        # between runs, which a held lease would refuse; the next start claims again
        ok, why = self.control.release(timeout=float(self.p("event_timeout_s")))
        if not ok:
            self.get_logger().warning(f"control release not confirmed by every driver: {why}")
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

    # ------------------------------------------------------------------- drivers (every call to them is here)
    def joints(self, robot: str, max_age_s: float = 2.0) -> np.ndarray:
        """The robot's joints from its latest status (CellPort); CycleAborted when stale, missing or FAULT."""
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

    def execute(self, robot: str, t: np.ndarray, q: np.ndarray, name: str, duration: float,
                start_at: float | None = None) -> None:
        """Send a JointTrajectory (header.stamp = its id; start_at [s, ROS time] ahead of now: its start) and
        wait for the driver to report that id finished (CellPort)."""
        msg = JointTrajectory()
        if start_at is None:
            stamp = self.get_clock().now().to_msg()
        else:
            stamp = RosTime(nanoseconds=int(round(start_at * 1e9))).to_msg()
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
        # the motion's name under its command id, for the bag report (which names motions by their cycle step)
        st = diagnostics.node_status(self, diagnostics.OK, f"{robot} {name}",
                                     {"robot": robot, "command": payloads.command_id(stamp), "name": name,
                                      "duration_s": f"{duration:.4f}"}, component="motion")
        self.diag_pub.publish(diagnostics.array(stamp, st))
        self.traj_pub[robot].publish(msg)
        timeout = duration + float(self.p("motion_timeout_margin_s")) + max(0.0, (start_at or 0.0) - self.now())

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

        st = self.waiter.wait_for(finished, timeout, f"for {robot} to finish {name}")
        if st.state == "FAULT" or st.last_result != "succeeded":
            raise CycleAborted(f"{robot} {name}: {st.last_result or st.state} ({st.fault or st.last_reason})")

    def scenario_adopted(self, scenario: str, carrying: str | None) -> bool:
        """True once both drivers report the scenario, the AUBO also the carrying (CellPort; under the lock)."""
        for r in names.ROBOTS:
            got = self.status.get(r)
            if got is None or got[1].scenario != scenario or (r == "aubo" and got[1].carrying != carrying):
                return False
        return True

    def _stop_drivers(self) -> None:
        for cli in self.stop_cli.values():
            if cli.service_is_ready():
                cli.call_async(Trigger.Request())

    # ------------------------------------------------------------------------- events and outputs (CellPort)
    def publish_scenario(self, scenario: str, carrying: str | None) -> None:
        """The active zone scenario, latched."""
        self.scenario = (scenario, carrying)
        self.scen_pub.publish(payloads.Scenario(stamp_s=self.now(), scenario=scenario, aubo_carrying=carrying,
                                                reason="sequencer").to_msg())

    def photograph(self, k: int, t_arrive: float) -> cy.TubeInfo:
        """The vision's next photograph taken after t_arrive - 2 s (and of a tube with our prefix)."""
        prefix = str(self.p("tube_prefix"))

        def fresh():
            for ev in self.photos:
                if ev.stamp_s >= t_arrive - 2.0 and ev.tube_id.startswith(prefix):
                    return ev
            return None

        ev = self.waiter.wait_for(fresh, float(self.p("event_timeout_s")), f"for the photograph of tube {k}")
        with self.lock:
            self.photos.remove(ev)
        return cy.TubeInfo(ev.tube_id, ev.stamp_s, tuple(ev.levels_m), ev.aliquot_count, ev.aliquot_volume_m3)

    def plan(self, k: int, info: cy.TubeInfo) -> tuple[cy.PlanInfo, dict]:
        """The coordinator's (first) plan for the tube."""
        plan = self.waiter.wait_for(lambda: self.plans.get(info.tube_id), float(self.p("event_timeout_s")),
                                    f"for the interaction plan of {info.tube_id}")
        rec = {"plan_mode": plan.mode, "plan_point_m": plan.point_m, "plan_t_meet_s": plan.t_meet_s,
               "predicted_delay_s": plan.predicted_delay_s}
        return cy.PlanInfo(plan.mode, plan.t_meet_s, np.asarray(plan.point_m, dtype=float),
                           plan.predicted_delay_s), rec

    def publish_tip(self, k: int, position: np.ndarray, tube_id: str | None) -> None:
        """events/tip_installed."""
        self.tip_pub.publish(payloads.TipInstalled(stamp_s=self.now(), position_m=[float(x) for x in position],
                                                   tip_id=f"tip-{k}", tube_id=tube_id).to_msg())

    def publish_mark(self, name: str, tube: int | None, t: float, values: dict) -> None:
        """A cycle mark on /diagnostics (`/aliquot/sequencer: cycle`)."""
        st = diagnostics.node_status(self, diagnostics.OK, f"{name} tube {tube}",
                                     {"mark": name, "tube": tube, "t_s": f"{t:.6f}", **values}, component="cycle")
        self.diag_pub.publish(diagnostics.array(self.get_clock().now().to_msg(), st))

    # ----------------------------------------------------------------------------------- diagnostics
    def _diagnostics(self) -> None:
        level = {"FAULT": diagnostics.ERROR, "PAUSED": diagnostics.WARN}.get(self.state, diagnostics.OK)
        vals = {"state": self.state, "error": self.error, "strategy": self.p("strategy"),
                "delay_s": self.p("delay_s"), "zones": "loaded" if self.guard else self.guard_error,
                "scenario": f"{self.scenario[0]}/{self.scenario[1]}"}
        for k, rec in sorted(self.run_info.get("tubes", {}).items()):
            if "cycle_s" in rec:
                vals[f"cycle_{k}_s"] = f"{rec['cycle_s']:.4f}"
        st = diagnostics.node_status(self, level, self.error or self.state.lower(), vals)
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
