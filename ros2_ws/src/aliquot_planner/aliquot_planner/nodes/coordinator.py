"""Coordinator node (Section 6): where and when the delta and the serial robot meet.

A thin ROS shell over aliquot_planner.interaction.core.CoordinatorCore. Interfaces (names relative to the
node's namespace, /aliquot in the cell):
  ~ events/tube_photographed [std_msgs/String TubePhotographed]: in, a tube at the photography point
  ~ events/tip_installed [std_msgs/String TipInstalled]: in, the delta has a fresh tip (its release)
  ~ delta/status, aubo/status [std_msgs/String RobotStatus]: in, the robots' state (the delta's task)
  ~ interaction/point [geometry_msgs/PointStamped]: out, latched, the meeting point in `cell`,
    header.stamp = planned meeting time
  ~ interaction/plan [std_msgs/String InteractionPlan]: out, latched, mode, time, point, delay, saving
  ~ events/rejected [std_msgs/String Rejection]: out, every refused input and why
  ~ /diagnostics [diagnostic_msgs/DiagnosticArray]: out, health, counts, the predictor's recent error
  ~ coordinator/reset [std_srvs/Trigger]: forget tubes, tips, states, plans and what was learned
"""
from __future__ import annotations

import gc
import sys

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from aliquot_msgs_py import diagnostics, names, payloads, qos
from aliquot_planner.config import load_cell_config
from aliquot_planner.interaction.core import CoordinatorCore, CoreConfig
from aliquot_planner.interaction.decision import DecisionConfig
from aliquot_planner.interaction.predictor import DelayPredictor
from aliquot_planner.interaction.timing import Timing
from aliquot_planner.nodes.params.coordinator import SCHEMA
from aliquot_planner.nodes.runtime import spin_until_signal


class Coordinator(Node):
    """Subscribes to the events and robot states, publishes the interaction point and plan."""

    def __init__(self, **kwargs):
        super().__init__("coordinator", **kwargs)
        SCHEMA.declare(self)
        v = lambda name: self.get_parameter(name).value  # noqa: E731
        cell = load_cell_config(v("cell_config") or None)
        cfg = CoreConfig(
            decision=DecisionConfig(mode=str(v("mode")), delay_tolerance_s=float(v("delay_tolerance_s")),
                                    min_saving_s=float(v("min_saving_s")), comotion=bool(v("comotion")),
                                    saving_reference=str(v("saving_reference"))),
            stale_after_s=float(v("stale_after_s")), future_tolerance_s=float(v("future_tolerance_s")),
            status_timeout_s=float(v("status_timeout_s")), replan_eps_s=float(v("replan_eps_s")),
            replan_eps_m=float(v("replan_eps_m")), max_tubes=int(v("max_tubes")),
            fixed_release_delay_s=(float(v("experiment_release_delay_s"))
                                   if float(v("experiment_release_delay_s")) >= 0 else None))
        predictor = DelayPredictor(Timing.from_config(cell), window=int(v("predictor_window")),
                                   prior_weight_s2=float(v("predictor_prior_weight_s2")))
        self.core = CoordinatorCore(cell, cfg, predictor)
        self.point_pub = self.create_publisher(PointStamped, names.INTERACTION_POINT,
                                               qos.qos_for(names.INTERACTION_POINT))
        self.plan_pub = self.create_publisher(String, names.INTERACTION_PLAN, qos.qos_for(names.INTERACTION_PLAN))
        self.rej_pub = self.create_publisher(String, names.REJECTED, qos.qos_for(names.REJECTED))
        self.diag_pub = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS, qos.DIAGNOSTICS_QOS)
        sub = self.create_subscription
        sub(String, names.TUBE_PHOTOGRAPHED, lambda m: self._handle(names.TUBE_PHOTOGRAPHED, m,
                                                                   self.core.on_tube), qos.qos_for(names.TUBE_PHOTOGRAPHED))
        sub(String, names.TIP_INSTALLED, lambda m: self._handle(names.TIP_INSTALLED, m, self.core.on_tip),
            qos.qos_for(names.TIP_INSTALLED))
        for robot in names.ROBOTS:
            topic = names.robot_topic(robot, "status")
            sub(String, topic, lambda m, r=robot, t=topic: self._handle(
                t, m, lambda text, now: self.core.on_status(r, text, now)), qos.qos_for(topic))
        self.create_service(Trigger, names.COORDINATOR_RESET, self._reset)
        self.create_timer(float(v("diagnostics_period_s")), self._diagnostics)
        self.get_logger().info(f"coordinator: mode {cfg.decision.mode}, usable segment "
                               f"{self.core.usable_m:.3f} m of {self.core.line.length_m:.3f} m")

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _handle(self, topic: str, msg: String, fn) -> None:
        """Run one input through the core; never let a bad input end the node."""
        now = self._now()
        try:
            res = fn(msg.data, now)
        except Exception as exc:  # a bug must not kill the coordinator: report it as a rejection
            self.get_logger().error(f"internal error on {topic}: {exc!r}")
            res = self.core.reject(f"internal error: {exc!r}")
        if res.rejected is not None:
            rej = payloads.Rejection.about(now, self.get_fully_qualified_name(), names.absolute(topic),
                                           res.rejected, msg.data)
            self.rej_pub.publish(rej.to_msg())
            self.get_logger().warning(f"rejected on {topic}: {res.rejected}")
        if res.plan is not None:
            pt = PointStamped()
            pt.header.frame_id = names.FRAME_CELL
            pt.header.stamp = payloads.s_to_stamp(res.plan.t_meet_s)
            pt.point.x, pt.point.y, pt.point.z = res.plan.point_m
            self.plan_pub.publish(res.plan.to_msg())
            self.point_pub.publish(pt)

    def _reset(self, _req, resp):
        self.core.reset()
        resp.success, resp.message = True, "coordinator reset: tubes, tips, states, plans and learning cleared"
        self.get_logger().info(resp.message)
        return resp

    def _diagnostics(self) -> None:
        level, msg, values = self.core.health(self._now())
        st = diagnostics.node_status(self, level, msg, values)
        self.diag_pub.publish(diagnostics.array(self.get_clock().now().to_msg(), st))


def main(argv: list[str] | None = None) -> int:
    """Run until SIGINT/SIGTERM."""

    def make() -> Coordinator:
        node = Coordinator()
        gc.freeze()   # start-up objects leave the collector's generations: fewer, shorter pauses per event
        return node

    return spin_until_signal(make, argv)


if __name__ == "__main__":
    sys.exit(main())
