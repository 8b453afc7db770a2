"""The lifecycle node shell every guarded driver subclasses: parameters, topics, services, lifecycle, status.

configure loads the cell and the zones artifact and builds the driver's core (`make_core`); activate accepts
commands; deactivate, cleanup and shutdown release everything. All decisions are the core's.

Single point of control. rclpy (this install) hands subscription callbacks a MessageInfo with timestamps and
sequence numbers but no publisher id, and service callbacks nothing about the caller; so a command's sender
is read from the graph: the nodes that publish on the command topic (or hold a client of the enable
service). A command is taken only when the lease holder is the one node that can have sent it; with another
node on the endpoint, it is refused naming both (a second commander is a configuration mistake). The claim
is `<robot>_driver/claim_control` (rcl_interfaces/SetParametersAtomically: holder, lease_s, release).

Parameters: every safety limit (`SAFETY`) is read-only once configured (set_parameters fails with the
reason), a negative or NaN one is refused at any time; the others are read at configure and refused after it
too, except `LIVE` ones (applied at once) and `AT_START` ones (the timers': refused once the node runs).
Nothing is accepted and ignored.
"""
from __future__ import annotations

import math
import os
import threading
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from aliquot_msgs_py import diagnostics, names, payloads, qos
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.guarded.peer import other_robot, safety_params
from aliquot_planner.guarded.separation import SeparationCheck
from aliquot_planner.guarded.validation import TrajectoryCommand

#: Parameters of every driver: name -> (default, meaning). Units in the names.
COMMON_PARAMS = {
    "autostart": (False, "configure and activate at start"),
    "cell_config": ("", "cell.yaml path ('' = the checkout's config/cell.yaml)"),
    "zones_dir": ("build/zones", "zones artifact directory (relative paths from the checkout root)"),
    "state_rate_hz": (50.0, "joint_states publish (and controller poll) rate [Hz]"),
    "status_period_s": (0.5, "status republish period (also published on every change) [s]"),
    "diagnostics_period_s": (0.5, "/diagnostics publish period [s]"),
    "max_joint_speed_rad_s": (1.0, "joint speed limit between trajectory points [rad/s]"),
    "max_start_jump_rad": (0.05, "largest distance of the first point from the measured position [rad]"),
    "start_tolerance_rad": (0.01, "a point at t = 0 stands for the measured position: this close to it [rad]"),
    "max_stamp_age_s": (1.0, "commands with an older header.stamp are stale [s]"),
    "max_stamp_future_s": (0.5, "commands stamped further ahead are refused [s]"),
    "allow_unstamped": (False, "accept header.stamp 0 (its age cannot be judged: a delayed command would pass)"),
    "max_points": (64, "largest trajectory"),
    "max_duration_s": (120.0, "longest trajectory [s]"),
    "goal_tolerance_rad": (0.01, "goal reached when every joint is this close [rad]"),
    "max_lease_s": (10.0, "longest control lease a commander may ask for [s]"),
    "separation_hold_s": (1.0, "in interaction, a motion (the delta: a streamed setpoint) refused only for the "
                               "other robot's state age waits this long for a newer state to clear it [s]"),
}
#: How long enable waits for the graph to name a client it already counts (DDS discovery runs ahead of the
#: node names) before refusing it as another commander [s].
UNNAMED_WAIT_S = 1.0
UNNAMED = "not yet named in the graph"
#: Read live (a change applies at once); every other parameter is read at configure and refused after it.
LIVE = ("status_period_s",)
#: Read when the node starts (its timers): refused at any time after.
AT_START = ("state_rate_hz", "diagnostics_period_s")
#: Safety limits: read-only after configure, never negative or NaN.
SAFETY = ("max_joint_speed_rad_s", "max_start_jump_rad", "start_tolerance_rad", "max_stamp_age_s",
          "max_stamp_future_s", "allow_unstamped", "max_points", "max_duration_s", "goal_tolerance_rad",
          "max_lease_s", "zones_dir", "cell_config")


def stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def trajectory_command(msg: JointTrajectory) -> TrajectoryCommand:
    """trajectory_msgs/JointTrajectory -> TrajectoryCommand (id: payloads.command_id of header.stamp)."""
    st = msg.header.stamp
    return TrajectoryCommand(
        joint_names=list(msg.joint_names), positions=[list(p.positions) for p in msg.points],
        times_s=[p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points],
        velocities=[list(p.velocities) for p in msg.points], stamp_s=stamp_s(st),
        command_id=payloads.command_id(st))


def resolve(path: str) -> Path:
    p = Path(os.path.expanduser(path))
    return p if p.is_absolute() else repo_root() / p


class GuardedDriverNode(LifecycleNode):
    """Lifecycle shell of a guarded driver; subclasses set ROBOT, PARAMS, JOINT_FRAME and make_core()."""

    ROBOT = "robot"
    PARAMS: dict = {}           # the driver's own parameters and defaults overriding COMMON_PARAMS
    JOINT_FRAME = names.FRAME_CELL
    HARDWARE_ID = ""

    def __init__(self, **kwargs) -> None:
        super().__init__(f"{self.ROBOT}_driver", **kwargs)
        self.params = {**COMMON_PARAMS, **self.PARAMS}
        for name, (default, meaning) in self.params.items():
            self.declare_parameter(name, default, ParameterDescriptor(
                description=meaning + (" (safety limit: read-only after configure)" if name in SAFETY else "")))
        self._started = False
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.core = None
        self.cell = None
        self.lifecycle_label = "UNCONFIGURED"
        self.config_error = ""
        self._status_lock = threading.Lock()
        self._last_status_key = None
        self._last_status_t = 0.0
        # Commands in arrival order (one group), services beside them (stop must not wait behind a check),
        # timers in a third.
        self._cb = MutuallyExclusiveCallbackGroup()
        self._srv_cb = MutuallyExclusiveCallbackGroup()
        self._pub_cb = MutuallyExclusiveCallbackGroup()
        r = self.ROBOT
        self.status_pub = self.create_publisher(String, names.robot_topic(r, "status"), qos.LATCHED_QOS)
        self.joint_pub = self.create_publisher(JointState, names.robot_topic(r, "joint_states"), qos.STATE_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS, qos.DIAGNOSTICS_QOS)
        self.reject_pub = self.create_publisher(String, names.REJECTED, qos.EVENTS_QOS)
        self.traj_topic = names.robot_topic(r, "joint_trajectory")
        self.create_subscription(JointTrajectory, self.traj_topic, self._on_trajectory, qos.STATE_QOS,
                                 callback_group=self._cb)
        self.create_subscription(String, names.SCENARIO, self._on_scenario, qos.LATCHED_QOS, callback_group=self._cb)
        self.enable_service = names.driver_service(r, "enable")
        self.create_service(SetBool, self.enable_service, self._on_enable, callback_group=self._srv_cb)
        self.create_service(Trigger, names.driver_service(r, "stop"), self._on_stop, callback_group=self._srv_cb)
        self.create_service(SetParametersAtomically, names.driver_service(r, "claim_control"), self._on_claim,
                            callback_group=self._srv_cb)
        # The other robot (two-phase scenario switch, separation in interaction) and the protective stop.
        self.other = other_robot(r)
        # its own group: a tick or a command check on another thread never holds the other robot's state back
        self.create_subscription(JointState, names.robot_topic(self.other, "joint_states"), self._on_peer_joints,
                                 qos.STATE_QOS, callback_group=MutuallyExclusiveCallbackGroup())
        self.create_subscription(String, names.robot_topic(self.other, "status"), self._on_peer_status,
                                 qos.LATCHED_QOS, callback_group=self._cb)
        self.create_subscription(String, names.PROTECTIVE_STOP, self._on_protective_stop,
                                 qos.qos_for(names.PROTECTIVE_STOP), callback_group=self._srv_cb)
        self.create_timer(1.0 / max(float(self.p("state_rate_hz")), 1.0), self._tick, callback_group=self._pub_cb)
        self.create_timer(max(float(self.p("diagnostics_period_s")), 0.05), self._publish_diagnostics,
                          callback_group=self._pub_cb)
        self._started = True
        self.publish_status()

    def p(self, name: str):
        return self.get_parameter(name).value

    def now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # ------------------------------------------------------------------------------------- parameters
    def _on_set_parameters(self, params) -> SetParametersResult:
        for prm in params:
            v = prm.value
            if prm.name in SAFETY and isinstance(v, (int, float)) and not isinstance(v, bool):
                if not math.isfinite(float(v)) or v < 0:
                    return SetParametersResult(successful=False, reason=f"{prm.name} = {v!r}: a safety limit must "
                                                                        "be a finite number >= 0")
            if prm.name in SAFETY and self.core is not None:
                return SetParametersResult(successful=False, reason=(
                    f"{prm.name} is a safety limit, read-only after configure (in force: {self.p(prm.name)!r}); "
                    "to change it: deactivate, cleanup, set it, configure"))
            if prm.name in AT_START and self._started:
                return SetParametersResult(successful=False, reason=(
                    f"{prm.name} is read when the node starts: set it on the command line or in the params file"))
            if prm.name in self.params and prm.name not in LIVE and self.core is not None:
                return SetParametersResult(successful=False, reason=(
                    f"{prm.name} is read at configure, read-only after it (in force: {self.p(prm.name)!r}); to "
                    "change it: deactivate, cleanup, set it, configure"))
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------------------------- the driver's part
    def make_core(self, cell, guard):
        """Build (and connect where the driver does at configure) the driver's core; pass it
        safety=self.safety_of(cell) and separation=self.separation_of(cell, guard)."""
        raise NotImplementedError

    @staticmethod
    def safety_of(cell):
        """cell.yaml `safety:` (ConfigError when a value is missing, negative or NaN)."""
        return safety_params(cell)

    @staticmethod
    def separation_of(cell, guard):
        """The interference check against the other robot (needs the AUBO's base from the zones artifact)."""
        return SeparationCheck(cell, guard.base, safety_params(cell))

    def activate_core(self) -> None:
        """Activation work of the driver (e.g. connect); raise to refuse the transition."""

    def release_core(self, core) -> None:
        """Stop, disarm and close the link."""

    def poll_core(self):
        """One poll of the arm at state_rate_hz (drivers with their own loop do nothing)."""

    def limits_kwargs(self) -> dict:
        """The common safety limits as Limits keywords."""
        return dict(max_start_jump_rad=float(self.p("max_start_jump_rad")),
                    start_tolerance_rad=float(self.p("start_tolerance_rad")),
                    max_age_s=float(self.p("max_stamp_age_s")), max_future_s=float(self.p("max_stamp_future_s")),
                    max_points=int(self.p("max_points")), max_duration_s=float(self.p("max_duration_s")),
                    allow_unstamped=bool(self.p("allow_unstamped")))

    # ------------------------------------------------------------------------------------- lifecycle
    def on_configure(self, state) -> TransitionCallbackReturn:
        try:
            from aliquot_planner.zones.guard import ZoneGuard

            self.cell = load_cell_config(resolve(self.p("cell_config")) if self.p("cell_config") else None)
            guard = ZoneGuard.load(resolve(str(self.p("zones_dir"))), self.cell)
            cap = safety_params(self.cell).joint_speed(self.ROBOT)
            if float(self.p("max_joint_speed_rad_s")) > cap:
                raise ValueError(f"max_joint_speed_rad_s {self.p('max_joint_speed_rad_s')} exceeds cell.yaml "
                                 f"safety.joint_speed_rad_s.{self.ROBOT} = {cap} (the other driver relies on it)")
            core = self.make_core(self.cell, guard)
            core.set_active(False)
        except Exception as exc:  # noqa: BLE001 - any failure refuses the transition with its reason
            self.config_error = f"configure failed: {exc}"
            self.get_logger().error(self.config_error)
            self.publish_status()
            return TransitionCallbackReturn.FAILURE
        self.core = core
        self.lifecycle_label, self.config_error = "INACTIVE", ""
        self.get_logger().info(f"configured: backend {self.p('backend')}, zones {self.p('zones_dir')}")
        self.publish_status()
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        try:
            self.activate_core()
        except Exception as exc:  # noqa: BLE001
            self.config_error = f"activate failed: {exc}"
            self.get_logger().error(self.config_error)
            self.publish_status()
            return TransitionCallbackReturn.FAILURE
        self.core.set_active(True)
        self.lifecycle_label, self.config_error = "ACTIVE", ""
        self.publish_status()
        return super().on_activate(state)

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        if self.core is not None:
            self.core.set_active(False)
        self.lifecycle_label = "INACTIVE"
        self.publish_status()
        return super().on_deactivate(state)

    def shutdown_core(self) -> None:
        core, self.core = self.core, None
        if core is not None:
            try:
                self.release_core(core)
            except Exception as exc:  # noqa: BLE001
                self.get_logger().warning(f"release: {exc}")

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        self.shutdown_core()
        self.lifecycle_label = "UNCONFIGURED"
        self.publish_status()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        self.shutdown_core()
        self.lifecycle_label = "FINALIZED"
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state) -> TransitionCallbackReturn:
        self.shutdown_core()
        self.lifecycle_label = "UNCONFIGURED"
        return TransitionCallbackReturn.SUCCESS

    # ------------------------------------------------------------------------------------- senders
    def _node_names(self, infos) -> set[str]:
        """Fully qualified names of the endpoints' nodes (an endpoint of a node not yet named in the graph
        keeps rmw's placeholder name, so it counts as another node)."""
        me = self.get_fully_qualified_name()
        out = set()
        for i in infos:
            fq = (i.node_namespace.rstrip("/") + "/" + i.node_name) if i.node_namespace else "/" + i.node_name
            if fq != me:
                out.add(f"{fq} ({UNNAMED})" if "_UNKNOWN_" in fq else fq)
        return out

    def sender_of_topic(self, topic: str) -> tuple[str | None, list[str]]:
        """(the holder when it is the one node publishing on topic, else None; the other publishing nodes)."""
        nodes = self._node_names(self.get_publishers_info_by_topic(self.resolve_topic_name(topic)))
        return self._attribute(nodes)

    def sender_of_service(self, service: str) -> tuple[str | None, list[str]]:
        """The same for the nodes holding a client of this driver's service. The clients are counted as DDS
        endpoints too: a client whose node is not yet named in the graph counts as another commander."""
        full = self.resolve_service_name(service)
        nodes, named = set(), 0
        for name, ns in self.get_node_names_and_namespaces():
            try:
                clients = self.get_client_names_and_types_by_node(name, ns)
            except Exception:  # noqa: BLE001 - a node that left meanwhile
                continue
            k = sum(c == full for c, _ in clients)
            if k:
                nodes.add((ns.rstrip("/") + "/" + name) if ns else "/" + name)
                named += k
        nodes.discard(self.get_fully_qualified_name())
        sender, others = self._attribute(nodes)
        unnamed = self.count_clients(full) - named
        if unnamed > 0:
            others = [*others, f"{unnamed} client(s) {UNNAMED}"]
        return sender, others

    @staticmethod
    def _settled(resolve) -> tuple[str | None, list[str]]:
        """resolve() again while every other sender it names is an endpoint the graph has not named yet (a node
        that just came or just left: DDS discovery runs ahead of the node names), up to UNNAMED_WAIT_S."""
        sender, others = resolve()
        deadline = time.monotonic() + UNNAMED_WAIT_S
        while others and all(UNNAMED in o for o in others) and time.monotonic() < deadline:
            time.sleep(0.05)
            sender, others = resolve()
        return sender, others

    def _attribute(self, nodes: set[str]) -> tuple[str | None, list[str]]:
        holder = self.core.control.holder if self.core is not None else None
        others = sorted(nodes - {holder}) if holder else []
        if holder and holder in nodes:
            return holder, others
        return (next(iter(nodes)) if len(nodes) == 1 else None), others

    # ------------------------------------------------------------------------------------- inputs
    def reject(self, topic: str, reason: str, payload: str = "") -> None:
        try:
            self.reject_pub.publish(payloads.Rejection.about(self.now_s(), self.get_fully_qualified_name(), topic,
                                                             reason or "refused", payload).to_msg())
        except payloads.PayloadError as exc:
            self.get_logger().error(f"cannot publish rejection: {exc}")

    def _not_active(self) -> str | None:
        if self.core is None:
            return "driver is not configured"
        if self.lifecycle_label != "ACTIVE":
            return f"driver is {self.lifecycle_label}, not active"
        return None

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        st = msg.header.stamp
        cid = payloads.command_id(st)
        why = self._not_active()
        if why:
            self.reject(self.traj_topic, why, cid)
            return
        try:
            cmd = trajectory_command(msg)
        except Exception as exc:  # noqa: BLE001
            self.reject(self.traj_topic, f"malformed trajectory: {exc}", cid)
            return
        sender, others = self._settled(lambda: self.sender_of_topic(self.traj_topic))
        out = self.core.submit_trajectory(cmd, sender, others)
        if not out.accepted:
            self.reject(self.traj_topic, out.reason, cid)
        self.publish_status(force=True)

    def _on_scenario(self, msg: String) -> None:
        try:
            sc = payloads.Scenario.from_msg(msg)
        except payloads.PayloadError as exc:
            self.reject(names.SCENARIO, f"bad Scenario payload: {exc}", msg.data[:500])
            return
        if self.core is None:   # no lease can be held yet: the commander publishes it again once it holds one
            self.reject(names.SCENARIO, "driver is not configured: scenario not taken", msg.data[:500])
            return
        sender, others = self._settled(lambda: self.sender_of_topic(names.SCENARIO))
        try:
            reason = self.core.request_scenario(sc.scenario, sc.aubo_carrying, f"{sc.stamp_s:.9f}", sender, others)
        except ValueError as exc:
            reason = str(exc)
        if reason:
            self.reject(names.SCENARIO, reason, msg.data[:500])
        self.publish_status(force=True)

    def _on_peer_joints(self, msg: JointState) -> None:
        core = self.core
        if core is not None and len(msg.position) == len(msg.name) and msg.position:
            core.on_peer_joints(list(msg.position))

    def _on_peer_status(self, msg: String) -> None:
        core = self.core
        if core is None:
            return
        try:
            st = payloads.RobotStatus.from_msg(msg)
        except payloads.PayloadError:
            return
        if st.robot != self.other:
            return
        reason = core.on_peer_status(st.scenario, st.carrying, (st.extra or {}).get("scenario_switch"))
        if reason:
            self.reject(names.SCENARIO, reason)
        self.publish_status()   # only when something changed: the two drivers must not echo each other

    def _on_protective_stop(self, msg: String) -> None:
        try:
            ps = payloads.ProtectiveStop.from_msg(msg)
        except payloads.PayloadError as exc:
            # An unreadable stop is still a stop: the sender meant to stop the robots.
            ps = payloads.ProtectiveStop(stamp_s=self.now_s(), source="unknown", reason=f"unreadable: {exc}"[:500])
        if self.core is not None:
            why = self.core.protective_stop(ps.source, ps.reason, ps.separation_m)
            self.get_logger().error(why)
        self.publish_status(force=True)

    def _on_enable(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        why = self._not_active()
        if why:
            res.success, res.message = False, why
        elif not req.data:
            res.success, res.message = self.core.enable(False)
        else:
            t0 = time.monotonic()
            sender, others = self._settled(lambda: self.sender_of_service(self.enable_service))
            res.success, res.message = self.core.enable(True, sender, others)
            # Arming may power the arm on: say how long it took, so a slow controller shows in the log.
            self.get_logger().info(f"enable from {sender or 'unknown sender'}: {res.message} "
                                   f"({time.monotonic() - t0:.2f} s)")
            if not res.success:
                self.reject(self.enable_service, res.message)
        self.publish_status(force=True)
        return res

    def _on_stop(self, req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        if self.core is None:
            res.success, res.message = False, "driver is not configured"
        else:
            res.success, res.message = self.core.stop("stop service")
        self.publish_status(force=True)
        return res

    def _on_claim(self, req, res):
        vals = {prm.name: prm.value for prm in req.parameters}
        holder = vals.get("holder").string_value if "holder" in vals else ""
        lease = vals.get("lease_s").double_value if "lease_s" in vals else float("nan")
        release = bool(vals["release"].bool_value) if "release" in vals else False
        if self.core is None:
            ok, msg = False, "driver is not configured"
        elif release:
            ok, msg = self.core.release_control(holder)
        else:
            ok, msg = self.core.claim(holder, lease)
        if not ok:
            self.reject(names.driver_service(self.ROBOT, "claim_control"), msg, holder)
        res.result.successful, res.result.reason = ok, msg
        self.publish_status(force=True)
        return res

    # ------------------------------------------------------------------------------------- outputs
    def _tick(self) -> None:
        core = self.core
        if core is not None and self.lifecycle_label == "ACTIVE":
            self.poll_core()
            why = core.check_lease()
            if why:
                self.reject(names.driver_service(self.ROBOT, "claim_control"), why)
            why = core.check_peer()
            if why:
                self.reject(names.SCENARIO if why.startswith("scenario") else self.traj_topic, why)
        self.publish_status()

    def publish_status(self, force: bool = False) -> None:
        # One writer at a time (timers and services run on several threads): a state read before a change
        # must never be published after the state that reports the change.
        with self._status_lock:
            self._publish_status_locked(force)

    def _publish_status_locked(self, force: bool) -> None:
        now = self.get_clock().now()
        core = self.core
        if core is None:
            fields = {"state": "UNCONFIGURED", "enabled": False, "connected": False, "last_reason":
                      self.config_error[:2000], "extra": {"error": self.config_error} if self.config_error else {}}
        else:
            fields = core.status_fields()
            while core.events:
                ev = core.events.popleft()
                if ev.startswith("FAULT"):      # (rclpy keys a log call by its line: one severity a line)
                    self.get_logger().error(ev)
                else:
                    self.get_logger().warning(ev)
            if fields["joint_positions_rad"]:
                js = JointState()
                js.header.stamp = now.to_msg()
                js.header.frame_id = self.JOINT_FRAME
                js.name = list(fields["joint_names"])
                js.position = list(fields["joint_positions_rad"])
                self.joint_pub.publish(js)
            if fields["state"] != "FAULT" and self.lifecycle_label != "ACTIVE":
                fields["state"] = "INACTIVE"
            if self.config_error:
                fields["extra"]["error"] = self.config_error
        key = {k: v for k, v in fields.items() if k not in ("joint_positions_rad", "pose_m", "extra")}
        key["switch"] = fields.get("extra", {}).get("scenario_switch")
        t = now.nanoseconds * 1e-9
        if not force and key == self._last_status_key and t - self._last_status_t < float(self.p("status_period_s")):
            return
        self._last_status_key, self._last_status_t = key, t
        try:
            self.status_pub.publish(payloads.RobotStatus(robot=self.ROBOT, stamp_s=t, **fields).to_msg())
        except payloads.PayloadError as exc:
            self.get_logger().error(f"status payload refused: {exc}")

    def diagnostic_values(self, fields: dict) -> dict:
        """Key/values of the driver's /diagnostics status."""
        extra = fields.get("extra", {})
        out = {"lifecycle": self.lifecycle_label, "state": fields["state"], "scenario": fields.get("scenario"),
               "carrying": fields.get("carrying"), "holder": extra.get("control", {}).get("holder") or ""}
        for k, v in extra.items():
            if isinstance(v, dict):
                out.update({f"{k}.{kk}": vv for kk, vv in v.items() if not isinstance(vv, dict)})
            else:
                out[k] = v
        return out

    def _publish_diagnostics(self) -> None:
        core = self.core
        if core is None:
            level = diagnostics.ERROR if self.config_error else diagnostics.WARN
            sts = diagnostics.node_status(self, level, (self.config_error or "not configured")[:2000],
                                          hardware_id=self.HARDWARE_ID)
        else:
            f = core.status_fields()
            if core.fault:
                level, msg = diagnostics.ERROR, f"FAULT: {core.fault}"
            elif self.lifecycle_label == "ACTIVE" and not f["connected"]:
                level, msg = diagnostics.ERROR, "not connected"
            else:
                level, msg = diagnostics.OK, f["state"]
            sts = diagnostics.node_status(self, level, msg[:2000], self.diagnostic_values(f),
                                          hardware_id=self.HARDWARE_ID)
        self.diag_pub.publish(diagnostics.array(self.get_clock().now().to_msg(), sts))


def run(node_cls, argv=None, threads: int = 4) -> int:
    """Console-script main: spin the node on a multi-threaded executor; autostart configures and activates."""
    import sys

    import rclpy
    from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor

    rclpy.init(args=argv if argv is not None else sys.argv)
    node = node_cls()
    executor = MultiThreadedExecutor(num_threads=threads)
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
        node.shutdown_core()
        executor.shutdown()
        node.destroy_node()
        if rclpy.ok():
            rclpy.try_shutdown()
    return 0
