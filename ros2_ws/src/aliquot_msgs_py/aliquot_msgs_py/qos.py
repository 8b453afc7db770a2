"""QoS profiles of the cell's topics (docs/interfaces.md) and the lookup by topic name."""
from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_system_default,
)

from aliquot_msgs_py import names

#: Events: reliable, keep the last 50, volatile (a late joiner does not get old events).
EVENTS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=50,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
)
#: Latched state (plan, point, scenario, status, zones): reliable, transient local, the last sample only.
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: Streams (joint states, trajectories): reliable, keep the last 10, volatile.
STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
)
#: /diagnostics: the ROS default profile.
DIAGNOSTICS_QOS = qos_profile_system_default

_BY_TOPIC = {
    names.TUBE_PHOTOGRAPHED: EVENTS_QOS,
    names.TIP_INSTALLED: EVENTS_QOS,
    names.REJECTED: EVENTS_QOS,
    names.PROTECTIVE_STOP: EVENTS_QOS,
    names.INTERACTION_POINT: LATCHED_QOS,
    names.INTERACTION_PLAN: LATCHED_QOS,
    names.SCENARIO: LATCHED_QOS,
    names.DELTA_STATUS: LATCHED_QOS,
    names.AUBO_STATUS: LATCHED_QOS,
    names.ZONES_MARKERS: LATCHED_QOS,
    names.DELTA_JOINT_STATES: STATE_QOS,
    names.AUBO_JOINT_STATES: STATE_QOS,
    names.DELTA_TRAJECTORY: STATE_QOS,
    names.AUBO_TRAJECTORY: STATE_QOS,
    names.DELTA_CARTESIAN_TARGET: STATE_QOS,
    names.ROBOT_MARKERS: STATE_QOS,
    names.CONTACTS: LATCHED_QOS,
    names.DIAGNOSTICS: DIAGNOSTICS_QOS,
}


def qos_for(topic: str) -> QoSProfile:
    """The profile of a cell topic, given relative ('scenario') or absolute ('/aliquot/scenario')."""
    rel = topic[len(names.NAMESPACE) + 1:] if topic.startswith(names.NAMESPACE + "/") else topic
    try:
        return _BY_TOPIC[rel]
    except KeyError:
        raise KeyError(f"no QoS is defined for topic {topic!r}") from None
