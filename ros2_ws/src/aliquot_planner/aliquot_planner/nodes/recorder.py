"""Recorder node: every topic under /aliquot and /diagnostics into a rosbag2 MCAP bag (rosbags).

Thin shell over aliquot_planner.recording: discovers topics periodically (so late topics are
recorded too), subscribes with raw=True and writes the CDR bytes as received, with the
publishers' offered QoS in the metadata; flushes at least every flush_period_s (<= 1 s) so a
SIGKILL loses at most that much; closes the bag cleanly on SIGINT/SIGTERM. With max_bag_size_bytes or
max_bag_duration_s set, the recording continues in a new bag when one is full (recording.split).
"""
from __future__ import annotations

import functools
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from aliquot_msgs_py import diagnostics, names
from aliquot_msgs_py.qos import DIAGNOSTICS_QOS, qos_for
from aliquot_planner.nodes.params.recorder import SCHEMA
from aliquot_planner.nodes.runtime import spin_until_signal
from aliquot_planner.recording import qos as bagqos
from aliquot_planner.recording.flush import FlushPolicy
from aliquot_planner.recording.paths import default_bag_path
from aliquot_planner.recording.split import SplitBagWriter, SplitPolicy
from aliquot_planner.recording.topics import choose_type, is_recorded, message_class

#: Absolute topic → type of the cell's table, to break a tie if a topic is advertised with two types.
PREFERRED_TYPES = {names.absolute(k): v for k, v in names.TOPIC_TYPES.items()}


def rclpy_qos(q) -> QoSProfile:
    """rclpy QoSProfile of a rosbags Qos (history, depth, reliability, durability)."""
    return QoSProfile(
        history=HistoryPolicy(q.history.value), depth=q.depth,
        reliability=ReliabilityPolicy(q.reliability.value), durability=DurabilityPolicy(q.durability.value),
    )


class Recorder(Node):
    """Subscribes to the cell's topics as they appear and writes them into one bag."""

    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        SCHEMA.declare(self)
        p = self.get_parameter
        path = p("bag_path").value or str(default_bag_path())
        self.namespace = p("namespace").value
        self.extra = list(p("extra_topics").value)
        self.policy = FlushPolicy(float(p("flush_period_s").value))
        custom = {"recorder": "aliquot_planner.nodes.recorder",
                  "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
        try:
            from aliquot_planner.config import load_cell_config
            custom["config_sha256"] = load_cell_config().sha256
        except Exception as exc:  # the bag is still useful without the hash
            self.get_logger().warning(f"cell config not loaded ({exc}); bag has no config_sha256")
        split = SplitPolicy(int(p("max_bag_size_bytes").value), float(p("max_bag_duration_s").value))
        self.bag = SplitBagWriter(path, split, fsync=bool(p("fsync").value), custom_data=custom)
        self._subs: dict[str, tuple[object, object, str]] = {}   # topic → (subscription, its Qos, type)
        self._skipped: set[str] = set()
        self._diag_pub = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS, DIAGNOSTICS_QOS)
        self.create_timer(float(p("discovery_period_s").value), self.discover)
        self.create_timer(self.policy.period_s / 2.0, self._maybe_flush)
        self.create_timer(float(p("diagnostics_period_s").value), self._publish_diagnostics)
        # The cell's own topics are subscribed at once with their declared QoS, so an event published
        # before discovery has seen its publisher is not lost; discovery adds any other topic.
        for topic, msgtype in PREFERRED_TYPES.items():
            if is_recorded(topic, self.namespace, self.extra):
                self._subscribe(topic, msgtype, bagqos.subscription_for([bagqos.from_profile(qos_for(topic))]))
        self.get_logger().info(f"recording {self.namespace}/* and {self.extra} into {self.bag.path}")
        self.discover()

    def _subscribe(self, topic: str, msgtype: str, sub_qos) -> None:
        try:
            cls = message_class(msgtype)
        except (ImportError, AttributeError) as exc:
            self.get_logger().error(f"not recording {topic}: cannot import {msgtype} ({exc})")
            self._skipped.add(topic)
            return
        sub = self.create_subscription(cls, topic, functools.partial(self._on_message, topic),
                                       rclpy_qos(sub_qos), raw=True)
        self._subs[topic] = (sub, sub_qos, msgtype)
        self.get_logger().info(f"recording {topic} [{msgtype}] ({sub_qos.reliability.name.lower()}, "
                               f"{sub_qos.durability.name.lower()})")

    def _offered(self, topic: str) -> list:
        """The publishers' offered QoS profiles of a topic, as DDS discovery reports them."""
        return bagqos.unique([bagqos.from_profile(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)])

    def discover(self) -> None:
        """Subscribe to every recorded topic with a publisher; widen a subscription that misses an offer."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._skipped or not is_recorded(topic, self.namespace, self.extra):
                continue
            offered = self._offered(topic)
            if not offered:
                continue  # only subscribers so far: the offered QoS is not known yet
            if topic in self._subs:
                sub, sub_qos, msgtype = self._subs[topic]
                if msgtype not in types:
                    self.get_logger().error(f"{topic} is advertised as {types}, recorded as {msgtype}")
                    self._skipped.add(topic)
                elif bagqos.too_strict(sub_qos, offered):
                    self.get_logger().warning(f"{topic}: a publisher offers weaker QoS; re-subscribing")
                    self.destroy_subscription(sub)
                    self._subscribe(topic, msgtype, bagqos.subscription_for(offered))
                continue
            msgtype = choose_type(topic, types, PREFERRED_TYPES)
            if msgtype is None:
                self.get_logger().error(f"not recording {topic}: no type of {types} is in the Jazzy typestore")
                self._skipped.add(topic)
                continue
            self._subscribe(topic, msgtype, bagqos.subscription_for(offered))

    def _on_message(self, topic: str, raw: bytes) -> None:
        t_ns = self.get_clock().now().nanoseconds
        if self.bag.connection(topic) is None:
            # The topic enters the bag with its first message, with the offers of the publishers now
            # matched (the declared profile of the cell's table if the graph has already lost them).
            offered = self._offered(topic)
            if not offered and topic in PREFERRED_TYPES:
                offered = [bagqos.from_profile(qos_for(topic))]
            self.bag.add_topic(topic, self._subs[topic][2], offered)
        self.bag.write(topic, t_ns, raw)

    def _maybe_flush(self) -> None:
        now = time.monotonic()
        if self.policy.due(now, self.bag.pending):
            self.bag.flush()
            self.policy.mark(now)

    def _publish_diagnostics(self) -> None:
        st = diagnostics.node_status(self, diagnostics.OK, "recording",
                                     {"bag": str(self.bag.path), "piece": self.bag.index,
                                      "messages": self.bag.written, "topics": len(self._subs)})
        self._diag_pub.publish(diagnostics.array(self.get_clock().now().to_msg(), st))

    def close(self) -> None:
        """Finish the bag (footer, final metadata.yaml)."""
        self.bag.close()
        self.get_logger().info(f"closed {', '.join(map(str, self.bag.paths))}: {self.bag.written} messages")


def main(argv: list[str] | None = None) -> int:
    """Run until SIGINT/SIGTERM, then drain what DDS already delivered and close the bag."""
    return spin_until_signal(Recorder, argv, drain_s=0.3, on_stop=lambda node: node.close())


if __name__ == "__main__":
    sys.exit(main())
