"""The cell's topics an HMI listens to, wired into a CellState (rclpy; the `aliquot cell status` command and
the operator panel share it): both statuses, scenario, plan, contacts, refusals, /diagnostics and, for the
views, both robots' measured joints."""
from __future__ import annotations

from aliquot_msgs_py import names
from aliquot_planner.viz.scene import AUBO_JOINTS, DELTA_JOINTS, SceneError, joints_by_name


def subscribe_state(node, state) -> None:
    """Feed a CellState from the cell's topics (the status command and the operator panel share this)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import String

    from aliquot_msgs_py import diagnostics, qos

    for r in names.ROBOTS:
        node.create_subscription(String, names.absolute(names.robot_topic(r, "status")),
                                 lambda m, r=r: state.on_status(r, m.data), qos.LATCHED_QOS)
    node.create_subscription(String, names.absolute(names.SCENARIO), lambda m: state.on_scenario(m.data),
                             qos.LATCHED_QOS)
    node.create_subscription(String, names.absolute(names.INTERACTION_PLAN), lambda m: state.on_plan(m.data),
                             qos.LATCHED_QOS)
    node.create_subscription(String, names.absolute(names.CONTACTS), lambda m: state.on_contacts(m.data),
                             qos.qos_for(names.CONTACTS))
    node.create_subscription(String, names.absolute(names.REJECTED), lambda m: state.on_rejection(m.data),
                             qos.EVENTS_QOS)

    def on_diag(msg):
        for s in msg.status:
            state.on_diagnostic(s.name, diagnostics.level_of(s), s.message, {kv.key: kv.value for kv in s.values})

    node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, on_diag, qos.DIAGNOSTICS_QOS)


def subscribe_joints(node, state) -> None:
    """Feed both robots' measured joints (sensor_msgs/JointState) into the CellState; bad samples are dropped
    (counted in state.bad)."""
    from sensor_msgs.msg import JointState

    from aliquot_msgs_py import qos

    def on_js(robot, want, msg):
        try:
            state.on_joints(robot, joints_by_name(msg.name, msg.position, want))
        except SceneError as exc:
            state.bad.append(f"{robot}/joint_states: {exc}")

    node.create_subscription(JointState, names.absolute(names.DELTA_JOINT_STATES),
                             lambda m: on_js("delta", DELTA_JOINTS, m), qos.STATE_QOS)
    node.create_subscription(JointState, names.absolute(names.AUBO_JOINT_STATES),
                             lambda m: on_js("aubo", AUBO_JOINTS, m), qos.STATE_QOS)
