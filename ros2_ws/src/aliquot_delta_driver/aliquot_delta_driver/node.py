"""delta_driver: the lifecycle node of the GSK delta, a thin ROS shell around core.DriverCore.

configure loads the cell geometry, the zones artifact (refused on a hash mismatch) and the register map,
and connects the backend (parameter `backend`: modbus | sim); activate accepts motions; deactivate,
cleanup and shutdown release everything. Interfaces are listed in the package README.
"""
from __future__ import annotations

import os
import sys
import threading
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from aliquot_delta_driver.backend import BackendError
from aliquot_delta_driver.core import CoreParams, DriverCore
from aliquot_delta_driver.register_map import check_placeholders, load_register_map
from aliquot_delta_driver.validation import JOINT_NAMES, Limits, TrajectoryCommand
from aliquot_msgs_py import diagnostics, names, payloads, qos
from aliquot_planner.config import load_cell_config, repo_root

PARAMS = {
    # name: (default, meaning)
    "backend": ("sim", "modbus (real controller or delta_emulator) | sim (in-process arm model)"),
    "autostart": (False, "configure and activate at start"),
    "cell_config": ("", "cell.yaml path ('' = the checkout's config/cell.yaml)"),
    "register_map": ("", "delta_modbus.yaml path ('' = the checkout's config/delta_modbus.yaml)"),
    "zones_dir": ("build/zones", "zones artifact directory (relative paths from the checkout root)"),
    "transport": ("", "override the map's link.transport: rtu | tcp"),
    "serial_port": ("", "override the map's link.serial_port"),
    "baudrate": (0, "override the map's link.baudrate (0 = the map's)"),
    "tcp_host": ("", "override the map's link.host"),
    "tcp_port": (0, "override the map's link.tcp_port (0 = the map's)"),
    "unit_id": (0, "override the map's link.unit_id, the controller's station address 1..247 (0 = the map's)"),
    "accept_placeholder_register_map": (False, "backend modbus: configure even though register-map points are "
                                               "placeholders (the device emulator only; real hardware: false)"),
    "stream_rate_hz": (100.0, "setpoint streaming and control-loop rate [Hz]"),
    "read_every": (2, "read the arm's state every n-th control tick (state rate = stream_rate_hz / n)"),
    "state_rate_hz": (50.0, "joint_states and status publish rate [Hz]"),
    "diagnostics_rate_hz": (2.0, "/diagnostics publish rate [Hz]"),
    "max_joint_speed_rad_s": (3.0, "joint speed limit between trajectory points [rad/s]"),
    "max_start_jump_rad": (0.05, "largest allowed distance of the first point from the measured position [rad]"),
    "start_tolerance_rad": (0.01, "a point at t=0 must be this close to the measured position [rad]"),
    "max_stamp_age_s": (1.0, "commands with an older header.stamp are stale (stamp 0 = now) [s]"),
    "max_stamp_future_s": (0.5, "commands stamped further ahead are refused [s]"),
    "max_points": (20000, "largest trajectory"),
    "max_duration_s": (120.0, "longest trajectory [s]"),
    "heartbeat_timeout_s": (0.5, "device heartbeat unchanged this long = FAULT [s]"),
    "settle_timeout_s": (2.0, "time to reach the goal after the last setpoint [s]"),
    "goal_tolerance_rad": (0.002, "goal reached when every joint is this close [rad]"),
    "cartesian_speed_m_s": (0.25, "tool-tip speed of delta/cartesian_target motions [m/s]"),
    "reconnect_backoff_min_s": (0.1, "first reconnect delay after a lost link [s]"),
    "reconnect_backoff_max_s": (2.0, "reconnect delay bound [s]"),
    "link_timeout_s": (0.0, "override the map's link.timeout_s (0 = the map's) [s]"),
    "link_retries": (-1, "override the map's link.retries (-1 = the map's)"),
    "sim_record": ("", "sim backend: JSON-lines record of every setpoint ('' = none)"),
    "sim_initial_theta_rad": ([0.0], "sim backend: power-on joint angles (3 values; one value = the map's)"),
    "arm_model": ("kinematic", "sim backend's arm model: kinematic (ideal servos) | dynamic (aliquot_planner.dynamics)"),
    "sim_max_speed_rad_s": (0.0, "sim backend: servo profile speed limit (0 = the map's device.max_speed_rad_s) [rad/s]"),
    "sim_max_accel_rad_s2": (0.0, "sim backend: servo profile accel limit (0 = the map's device.max_accel_rad_s2) "
                                  "[rad/s^2]"),
}


def _stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _command_id(stamp) -> str:
    return f"{stamp.sec}.{stamp.nanosec:09d}"


def _resolve(path: str) -> Path:
    p = Path(os.path.expanduser(path))
    return p if p.is_absolute() else repo_root() / p


class DeltaDriverNode(LifecycleNode):
    """Lifecycle shell: parameters, topics, services; all decisions are DriverCore's."""

    def __init__(self):
        super().__init__("delta_driver")
        for name, (default, meaning) in PARAMS.items():
            self.declare_parameter(name, default)
            del meaning
        self.core: DriverCore | None = None
        self.cell = None
        self._lifecycle = "UNCONFIGURED"
        self._last_error = ""
        self._state_lock = threading.Lock()
        # Commands in arrival order (one group), services beside them (stop must not wait behind a check),
        # publishing timers in a third.
        self._cb = MutuallyExclusiveCallbackGroup()
        self._srv_cb = MutuallyExclusiveCallbackGroup()
        self._pub_cb = MutuallyExclusiveCallbackGroup()
        self.status_pub = self.create_publisher(String, names.DELTA_STATUS, qos.LATCHED_QOS)
        self.joint_pub = self.create_publisher(JointState, names.DELTA_JOINT_STATES, qos.STATE_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS, qos.DIAGNOSTICS_QOS)
        self.reject_pub = self.create_publisher(String, names.REJECTED, qos.EVENTS_QOS)
        self.create_subscription(JointTrajectory, names.DELTA_TRAJECTORY, self._on_trajectory, qos.STATE_QOS,
                                 callback_group=self._cb)
        self.create_subscription(PointStamped, names.DELTA_CARTESIAN_TARGET, self._on_cartesian, qos.STATE_QOS,
                                 callback_group=self._cb)
        self.create_subscription(String, names.SCENARIO, self._on_scenario, qos.LATCHED_QOS, callback_group=self._cb)
        self.create_service(SetBool, names.driver_service("delta", "enable"), self._on_enable,
                            callback_group=self._srv_cb)
        self.create_service(Trigger, names.driver_service("delta", "stop"), self._on_stop, callback_group=self._srv_cb)
        rate = float(self.get_parameter("state_rate_hz").value)
        self.create_timer(1.0 / max(rate, 1.0), self._publish_state, callback_group=self._pub_cb)
        drate = float(self.get_parameter("diagnostics_rate_hz").value)
        self.create_timer(1.0 / max(drate, 0.1), self._publish_diagnostics, callback_group=self._pub_cb)
        self._scenario_pending: payloads.Scenario | None = None
        self._publish_state()

    def p(self, name: str):
        return self.get_parameter(name).value

    # ------------------------------------------------------------------------------------- lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self.cell = load_cell_config(self.p("cell_config") or None)
            rm = load_register_map(self.p("register_map") or None)
            warn = check_placeholders(rm, str(self.p("backend")), bool(self.p("accept_placeholder_register_map")))
            if warn:
                self.get_logger().warning(warn)
            guard = self._load_guard()
            backend = self._make_backend(rm)
            g = self.cell.delta
            limits = Limits(joint_min=g.joint_min, joint_max=g.joint_max,
                            max_speed_rad_s=float(self.p("max_joint_speed_rad_s")),
                            max_start_jump_rad=float(self.p("max_start_jump_rad")),
                            start_tolerance_rad=float(self.p("start_tolerance_rad")),
                            max_age_s=float(self.p("max_stamp_age_s")),
                            max_future_s=float(self.p("max_stamp_future_s")),
                            max_points=int(self.p("max_points")), max_duration_s=float(self.p("max_duration_s")))
            params = CoreParams(**{k: float(self.p(k)) for k in (
                "stream_rate_hz", "heartbeat_timeout_s", "settle_timeout_s", "goal_tolerance_rad",
                "cartesian_speed_m_s", "reconnect_backoff_min_s", "reconnect_backoff_max_s")},
                                read_every=max(1, int(self.p("read_every"))))
            core = DriverCore(backend, self.cell, limits, params, guard=guard,
                              clock=lambda: self.get_clock().now().nanoseconds * 1e-9)
            core.connect()
        except Exception as exc:  # noqa: BLE001 - any failure refuses the transition with its reason
            self._last_error = f"configure failed: {exc}"
            self.get_logger().error(self._last_error)
            try:
                backend.close()  # type: ignore[possibly-undefined]
                if hasattr(backend, "shutdown"):
                    backend.shutdown()
            except Exception:
                pass
            return TransitionCallbackReturn.FAILURE
        self.core = core
        if self._scenario_pending is not None:
            core.set_scenario(self._scenario_pending.scenario, self._scenario_pending.aubo_carrying)
        core.start_loop()
        self._lifecycle, self._last_error = "INACTIVE", ""
        self.get_logger().info(f"configured: backend {backend.name}, zones {self.p('zones_dir')}")
        return TransitionCallbackReturn.SUCCESS

    def _load_guard(self):
        from aliquot_planner.zones.guard import ZoneGuard

        return ZoneGuard.load(_resolve(str(self.p("zones_dir"))), self.cell)

    def _make_backend(self, rm):
        kind = self.p("backend")
        if kind == "sim":
            from aliquot_delta_driver.sim_backend import SimBackend

            g = self.cell.delta
            q0 = [float(v) for v in self.p("sim_initial_theta_rad")]
            return SimBackend(rm, joint_limits=(g.joint_min, g.joint_max), record_path=self.p("sim_record") or None,
                              initial_theta=q0 if len(q0) == 3 else None, delta_geometry=g,
                              arm_model=str(self.p("arm_model")), cell=self.cell,
                              max_speed_rad_s=float(self.p("sim_max_speed_rad_s")) or None,
                              max_accel_rad_s2=float(self.p("sim_max_accel_rad_s2")) or None)
        if kind != "modbus":
            raise ValueError(f"parameter backend must be 'modbus' or 'sim', got {kind!r}")
        from aliquot_delta_driver.modbus_backend import ModbusBackend

        return ModbusBackend(
            rm, transport=self.p("transport") or None, serial_port=self.p("serial_port") or None,
            host=self.p("tcp_host") or None, port=int(self.p("tcp_port")) or None,
            baudrate=int(self.p("baudrate")) or None, unit_id=int(self.p("unit_id")) or None,
            timeout_s=float(self.p("link_timeout_s")) or None,
            retries=None if int(self.p("link_retries")) < 0 else int(self.p("link_retries")))

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.core.set_active(True)
        self._lifecycle = "ACTIVE"
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.core.set_active(False)
        self._lifecycle = "INACTIVE"
        return super().on_deactivate(state)

    def _release(self) -> None:
        core, self.core = self.core, None
        if core is not None:
            core.release()
            if hasattr(core.backend, "shutdown"):
                core.backend.shutdown()

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        self._lifecycle = "UNCONFIGURED"
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        self._lifecycle = "FINALIZED"
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        self._lifecycle = "UNCONFIGURED"
        return TransitionCallbackReturn.SUCCESS

    # ------------------------------------------------------------------------------------- inputs
    def _reject(self, topic: str, reason: str, payload: str = "") -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        self.reject_pub.publish(payloads.Rejection.about(now, self.get_fully_qualified_name(), topic, reason,
                                                         payload).to_msg())

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        cid = _command_id(msg.header.stamp)
        core = self.core
        if core is None:
            self._reject(names.DELTA_TRAJECTORY, "driver is not configured", cid)
            return
        try:
            cmd = TrajectoryCommand(
                joint_names=list(msg.joint_names),
                positions=[list(pt.positions) for pt in msg.points],
                times_s=[pt.time_from_start.sec + pt.time_from_start.nanosec * 1e-9 for pt in msg.points],
                stamp_s=_stamp_s(msg.header.stamp), command_id=cid)
        except Exception as exc:  # noqa: BLE001
            self._reject(names.DELTA_TRAJECTORY, f"malformed trajectory: {exc}", cid)
            return
        ok, reason = core.submit_trajectory(cmd)
        if not ok:
            self._reject(names.DELTA_TRAJECTORY, reason, cid)
        self._publish_state()

    def _on_cartesian(self, msg: PointStamped) -> None:
        cid = _command_id(msg.header.stamp)
        core = self.core
        if core is None:
            self._reject(names.DELTA_CARTESIAN_TARGET, "driver is not configured", cid)
            return
        ok, reason = core.submit_cartesian([msg.point.x, msg.point.y, msg.point.z], _stamp_s(msg.header.stamp),
                                           cid, frame_id=msg.header.frame_id)
        if not ok:
            self._reject(names.DELTA_CARTESIAN_TARGET, reason, cid)
        self._publish_state()

    def _on_scenario(self, msg: String) -> None:
        try:
            sc = payloads.Scenario.from_msg(msg)
        except payloads.PayloadError as exc:
            self._reject(names.SCENARIO, f"bad Scenario payload: {exc}", msg.data[:500])
            return
        self._scenario_pending = sc
        if self.core is not None:
            self.core.set_scenario(sc.scenario, sc.aubo_carrying)

    def _on_enable(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        if self.core is None:
            res.success, res.message = False, "driver is not configured"
        else:
            res.success, res.message = self.core.enable(bool(req.data))
        self._publish_state()
        return res

    def _on_stop(self, req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        if self.core is None:
            res.success, res.message = False, "driver is not configured"
        else:
            res.success, res.message = self.core.stop()
        self._publish_state()
        return res

    # ------------------------------------------------------------------------------------- outputs
    def _publish_state(self) -> None:
        # One writer at a time (timers and services run on several threads): a state read before a change
        # must never be published after the state that reports the change.
        with self._state_lock:
            self._publish_state_locked()

    def _publish_state_locked(self) -> None:
        now = self.get_clock().now()
        core = self.core
        if core is None:
            st = payloads.RobotStatus(robot="delta", stamp_s=now.nanoseconds * 1e-9, state="UNCONFIGURED",
                                      enabled=False, connected=False, joint_names=list(JOINT_NAMES),
                                      last_reason=self._last_error[:2000])
            self.status_pub.publish(st.to_msg())
            return
        s = core.snapshot()
        while core.events:
            ev = core.events.popleft()
            if ev.startswith("FAULT"):
                self.get_logger().error(ev)
            else:
                self.get_logger().warning(ev)
        if s["theta"]:
            js = JointState()
            js.header.stamp = now.to_msg()
            js.header.frame_id = names.FRAME_CELL
            js.name = list(JOINT_NAMES)
            js.position = [float(v) for v in s["theta"]]
            self.joint_pub.publish(js)
        state = s["state"]
        if state not in ("FAULT",) and self._lifecycle == "INACTIVE":
            state = "INACTIVE"
        try:
            st = payloads.RobotStatus(
                robot="delta", stamp_s=now.nanoseconds * 1e-9, state=state, enabled=s["enabled"],
                connected=s["connected"], joint_names=list(JOINT_NAMES) if s["theta"] else [],
                joint_positions_rad=s["theta"], pose_m=s["pose_m"], active_command=s["active_command"],
                last_command=s["last_command"], last_result=s["last_result"], last_reason=s["last_reason"][:2000],
                fault=(s["fault"] or None) and s["fault"][:2000], scenario=s["scenario"], carrying=s["carrying"],
                extra={"link": s["link"], "device": s["device"], "loop_overruns": s["loop_overruns"],
                       "backend": core.backend.name, "tracking": s["tracking"]})
            self.status_pub.publish(st.to_msg())
        except payloads.PayloadError as exc:
            self.get_logger().error(f"status payload refused: {exc}")

    def _publish_diagnostics(self) -> None:
        core = self.core
        name = "aliquot/delta_driver"
        if core is None:
            sts = diagnostics.status(name, diagnostics.WARN, f"unconfigured {self._last_error}".strip())
        else:
            s = core.snapshot()
            if s["fault"]:
                level, msg = diagnostics.ERROR, f"FAULT: {s['fault']}"
            elif not s["connected"]:
                level, msg = diagnostics.ERROR, "not connected"
            else:
                level, msg = diagnostics.OK, s["state"]
            values = {**s["link"], "state": s["state"], "backend": core.backend.name,
                      "loop_overruns": s["loop_overruns"], "scenario": s["scenario"],
                      **tracking_values(s["tracking"])}
            sts = diagnostics.status(name, level, msg[:2000], values, hardware_id="gsk_c4_1100")
        self.diag_pub.publish(diagnostics.array(self.get_clock().now().to_msg(), sts))


def tracking_values(tr: dict) -> dict:
    """The tracking summary as /diagnostics key/values: tracking_<what>_<max|last>_<unit>, 6 significant digits."""
    out = {"tracking_command": tr["command_id"] or "", "tracking_samples": tr["samples"]}
    for k, v in tr.items():
        if k not in ("command_id", "samples"):
            out[f"tracking_{k}"] = f"{v:.6g}"
    return out


def main(argv: list[str] | None = None) -> int:
    """Console script delta_driver (run with --ros-args -r __ns:=/aliquot --params-file config/delta_driver.yaml)."""
    rclpy.init(args=argv if argv is not None else sys.argv)
    node = DeltaDriverNode()
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(node)
    if node.p("autostart"):
        def _autostart():
            if node.trigger_configure() == TransitionCallbackReturn.SUCCESS:
                node.trigger_activate()
        threading.Timer(0.1, _autostart).start()
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        try:
            node._release()
        except BackendError:
            pass
        executor.shutdown()
        node.destroy_node()
        if rclpy.ok():
            rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
