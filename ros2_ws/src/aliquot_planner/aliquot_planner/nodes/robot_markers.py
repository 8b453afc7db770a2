"""robot_markers: both robots' links and the AUBO's payload as visualization_msgs/MarkerArray, from the
measured joint states, in frame `cell` beside the zones' markers; under /aliquot, so the recorder's bags carry
them and a bag opened in Foxglove (or RViz) shows the cell moving.

A thin shell: the links come from aliquot_planner.viz.scene (pure numpy kinematics: the delta's 13 links,
the AUBO's 8 and the payload's gripper and tube or rack), their cylinders and end spheres from viz.capsules.

Interfaces (names relative to the node's namespace, /aliquot in the cell):
  ~ delta/joint_states, aubo/joint_states [sensor_msgs/JointState]: in, measured joints [rad]
  ~ aubo/status [std_msgs/String, RobotStatus]: in (latched), what the AUBO carries
  ~ robots/markers [visualization_msgs/MarkerArray]: out at `rate_hz` while joints come in: per link a
    CYLINDER (ns `<group>`, id 2k) and a SPHERE_LIST of its two end caps (id 2k + 1); groups delta, aubo,
    payload; payload links not carried are sent as DELETE; header.stamp = the newest joint state's stamp
"""
from __future__ import annotations

import sys
import threading

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, String
from visualization_msgs.msg import Marker, MarkerArray

from aliquot_msgs_py import names, payloads, qos
from aliquot_planner.cell.params import aubo_base_from_zones
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.kinematics import payload as pk
from aliquot_planner.nodes.params.robot_markers import SCHEMA
from aliquot_planner.nodes.runtime import spin_until_signal
from aliquot_planner.viz import scene
from aliquot_planner.viz.capsules import capsules

#: Every payload link the AUBO may carry, in a fixed order: their marker ids do not change with the payload.
PAYLOAD_LINKS = ("gripper", "tube", "rack")


def link_ids(links: scene.Links) -> list[int]:
    """Marker index k of each link within its group (payload links by PAYLOAD_LINKS, the others in order)."""
    seen: dict[str, int] = {}
    out = []
    for name, group in zip(links.names, links.groups, strict=True):
        if group == "payload":
            out.append(PAYLOAD_LINKS.index(name))
        else:
            out.append(seen.get(group, 0))
            seen[group] = out[-1] + 1
    return out


def build_markers(links: scene.Links, frame_id: str, stamp, colors: dict[str, list[float]],
                  lifetime_s: float) -> MarkerArray:
    """Markers of the links (a CYLINDER and a SPHERE_LIST of the two caps each), and DELETEs for the payload
    links not carried."""
    cap = capsules(links.axes, links.radii)
    ids = link_ids(links)
    life = Duration(sec=int(lifetime_s), nanosec=int((lifetime_s % 1.0) * 1e9))
    out = MarkerArray()
    for i, (name, group) in enumerate(zip(links.names, links.groups, strict=True)):
        rgba = colors[group]
        color = ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))
        cyl = Marker()
        cyl.header.frame_id, cyl.header.stamp = frame_id, stamp
        cyl.ns, cyl.id, cyl.type, cyl.action = group, 2 * ids[i], Marker.CYLINDER, Marker.ADD
        c, q = cap.centre[i], cap.quat[i]
        cyl.pose.position.x, cyl.pose.position.y, cyl.pose.position.z = (float(x) for x in c)
        o = cyl.pose.orientation
        o.x, o.y, o.z, o.w = (float(x) for x in q)
        cyl.scale.x = cyl.scale.y = float(cap.diameter[i])
        cyl.scale.z = max(float(cap.length[i]), 1e-6)
        cyl.color, cyl.lifetime, cyl.text = color, life, name
        ends = Marker()
        ends.header = cyl.header
        ends.ns, ends.id, ends.type, ends.action = group, 2 * ids[i] + 1, Marker.SPHERE_LIST, Marker.ADD
        ends.pose.orientation.w = 1.0
        ends.scale.x = ends.scale.y = ends.scale.z = float(cap.diameter[i])
        ends.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in cap.ends[i]]
        ends.color, ends.lifetime, ends.text = color, life, name
        out.markers += [cyl, ends]
    carried = {n for n, g in zip(links.names, links.groups, strict=True) if g == "payload"}
    if any(g == "aubo" for g in links.groups):
        for k, name in enumerate(PAYLOAD_LINKS):
            if name not in carried:
                for mid in (2 * k, 2 * k + 1):
                    m = Marker()
                    m.header.frame_id, m.header.stamp = frame_id, stamp
                    m.ns, m.id, m.action = "payload", mid, Marker.DELETE
                    out.markers.append(m)
    return out


class RobotMarkers(Node):
    """Publishes both robots' links as markers from their measured joints."""

    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", names.NAMESPACE)
        super().__init__("robot_markers", **kwargs)
        SCHEMA.declare(self)
        v = lambda k: self.get_parameter(k).value  # noqa: E731
        rate = float(v("rate_hz"))
        if not (rate > 0 and np.isfinite(rate)):
            raise ValueError(f"rate_hz must be > 0, got {rate}")
        self.lifetime_s = float(v("lifetime_s"))
        if not (self.lifetime_s >= 0 and np.isfinite(self.lifetime_s)):
            raise ValueError(f"lifetime_s must be >= 0, got {self.lifetime_s}")
        self.colors = {g: [float(x) for x in v(f"{g}_rgba")] for g in scene.GROUPS}
        for g, c in self.colors.items():
            if len(c) != 4 or not all(0.0 <= x <= 1.0 for x in c):
                raise ValueError(f"{g}_rgba must be 4 values in [0, 1], got {c}")
        self.frame_id = str(v("frame_id"))
        self.cell = load_cell_config(v("cell_config") or None)
        zdir = str(v("zones_dir"))
        zpath = zdir if zdir.startswith("/") else str(repo_root() / zdir)
        self.base = np.asarray(aubo_base_from_zones(zpath, tuple(v("aubo_base_m"))), dtype=float)
        self.lock = threading.Lock()
        self.q: dict[str, np.ndarray | None] = {"delta": None, "aubo": None}
        self.stamp = None
        self.fresh = False
        self.carrying: str | None = None
        self.bad_samples = 0
        self.published = 0
        self.pub = self.create_publisher(MarkerArray, names.ROBOT_MARKERS, qos.qos_for(names.ROBOT_MARKERS))
        self.create_subscription(JointState, names.DELTA_JOINT_STATES,
                                 lambda m: self._on_js("delta", scene.DELTA_JOINTS, m), qos.STATE_QOS)
        self.create_subscription(JointState, names.AUBO_JOINT_STATES,
                                 lambda m: self._on_js("aubo", scene.AUBO_JOINTS, m), qos.STATE_QOS)
        self.create_subscription(String, names.AUBO_STATUS, self._on_aubo_status, qos.LATCHED_QOS)
        self.create_timer(1.0 / rate, self.publish)
        self.get_logger().info(f"robot markers on {names.ROBOT_MARKERS} at {rate:g} Hz, AUBO base "
                               f"{self.base.round(4).tolist()} m, frame {self.frame_id}")

    def _on_js(self, robot: str, want, msg: JointState) -> None:
        try:
            q = scene.joints_by_name(msg.name, msg.position, want)
        except scene.SceneError as exc:
            self.bad_samples += 1
            self.get_logger().warning(f"{robot}/joint_states dropped: {exc}", throttle_duration_sec=5.0)
            return
        with self.lock:
            self.q[robot] = q
            if self.stamp is None or (msg.header.stamp.sec, msg.header.stamp.nanosec) > (self.stamp.sec,
                                                                                          self.stamp.nanosec):
                self.stamp = msg.header.stamp
            self.fresh = True

    def _on_aubo_status(self, msg: String) -> None:
        try:
            st = payloads.RobotStatus.from_msg(msg)
        except payloads.PayloadError:
            return
        carrying = st.carrying if st.carrying in pk.CARRYING else None
        with self.lock:
            if carrying != self.carrying:
                self.fresh = True
            self.carrying = carrying

    def publish(self) -> None:
        """Publish the links of the latest joints (nothing new since the last publish: nothing sent)."""
        with self.lock:
            if not self.fresh:
                return
            self.fresh = False
            q_d, q_a, carrying = self.q["delta"], self.q["aubo"], self.carrying
            stamp = self.stamp if self.stamp is not None else self.get_clock().now().to_msg()
        links = scene.scene_links(self.cell, self.base, q_d, q_a, carrying)
        if not len(links):
            return
        self.pub.publish(build_markers(links, self.frame_id, stamp, self.colors, self.lifetime_s))
        self.published += 1


def main(argv: list[str] | None = None) -> int:
    """Spin until SIGINT/SIGTERM; exit 1 on a bad parameter."""
    return spin_until_signal(RobotMarkers, argv, startup_errors=(ValueError,))


if __name__ == "__main__":
    sys.exit(main())
