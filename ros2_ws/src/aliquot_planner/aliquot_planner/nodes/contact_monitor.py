"""Contact monitor node: follows both robots' measured joints and counts contacts between their links.

Thin shell over aliquot_planner.cell.contact: every joint-state sample of either robot (with the other's
latest) gives the gap between the delta's 13 and the AUBO's 8 spherocylinders; a contact is a gap < 0,
counted once per episode. The emulators' joint states come through the drivers.

Interfaces (relative to the node's namespace, /aliquot in the cell):
  ~ delta/joint_states, aubo/joint_states [sensor_msgs/JointState]: in, the measured joints [rad]
  ~ monitor/contacts [std_msgs/String]: out, latched, JSON {schema: aliquot/Contacts/1, stamp_s, contacts,
    samples, min_gap_m, min_at: {delta_link, aubo_link, gap_m}, in_contact}
  ~ /diagnostics [diagnostic_msgs/DiagnosticArray]: out, contact count and the least gap (ERROR on contact)
"""
from __future__ import annotations

import json
import math
import sys
import threading

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from aliquot_msgs_py import diagnostics, names, qos
from aliquot_planner.cell import contact
from aliquot_planner.cell.params import aubo_base_from_zones
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.nodes.params.contact_monitor import SCHEMA
from aliquot_planner.nodes.runtime import spin_until_signal

DELTA_JOINTS = ("theta1", "theta2", "theta3")


class ContactMonitor(Node):
    """Counts contacts between the robots' links from their joint states."""

    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", names.NAMESPACE)
        super().__init__("contact_monitor", **kwargs)
        SCHEMA.declare(self)
        v = lambda k: self.get_parameter(k).value  # noqa: E731
        self.cell = load_cell_config(v("cell_config") or None)
        zdir = v("zones_dir")
        zpath = zdir if zdir.startswith("/") else str(repo_root() / zdir)
        self.base = np.asarray(aubo_base_from_zones(zpath, tuple(v("aubo_base_m"))), dtype=float)
        self.counter = contact.ContactCounter()
        self.q: dict[str, np.ndarray | None] = {"delta": None, "aubo": None}
        self.lock = threading.Lock()
        self.bad_samples = 0
        self.pub = self.create_publisher(String, names.CONTACTS, qos.qos_for(names.CONTACTS))
        self.diag_pub = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS, qos.DIAGNOSTICS_QOS)
        self.create_subscription(JointState, names.DELTA_JOINT_STATES, lambda m: self._on_js("delta", m),
                                 qos.STATE_QOS)
        self.create_subscription(JointState, names.AUBO_JOINT_STATES, lambda m: self._on_js("aubo", m),
                                 qos.STATE_QOS)
        self.create_timer(float(v("publish_period_s")), self.publish)
        self.get_logger().info(f"contact monitor: AUBO base {self.base.round(4).tolist()} m")

    def _on_js(self, robot: str, msg: JointState) -> None:
        want = DELTA_JOINTS if robot == "delta" else ak.JOINT_NAMES
        try:
            idx = [list(msg.name).index(n) for n in want]
            q = np.asarray([msg.position[i] for i in idx], dtype=float)
        except (ValueError, IndexError):
            self.bad_samples += 1
            return
        if not np.all(np.isfinite(q)):
            self.bad_samples += 1
            return
        with self.lock:
            self.q[robot] = q
            if self.q["delta"] is None or self.q["aubo"] is None:
                return
            c = contact.closest(self.q["delta"], self.q["aubo"], self.cell, self.base)
            if self.counter.update(c):
                self.get_logger().error(f"CONTACT #{self.counter.count}: {c.delta_link} / {c.aubo_link} "
                                        f"gap {c.gap_m * 1e3:.1f} mm")
                self.publish()

    def snapshot(self) -> dict:
        """The monitor's state as the JSON payload of monitor/contacts."""
        with self.lock:
            c = self.counter
            m = c.min_at
            return {"schema": "aliquot/Contacts/1", "stamp_s": self.get_clock().now().nanoseconds * 1e-9,
                    "contacts": c.count, "samples": c.samples, "in_contact": c.in_contact,
                    "min_gap_m": c.min_gap_m if math.isfinite(c.min_gap_m) else None,
                    "min_at": ({"delta_link": m.delta_link, "aubo_link": m.aubo_link, "gap_m": m.gap_m}
                               if m is not None else None),
                    "bad_samples": self.bad_samples}

    def publish(self) -> None:
        """Publish the count (monitor/contacts) and a diagnostic status."""
        snap = self.snapshot()
        self.pub.publish(String(data=json.dumps(snap, allow_nan=False)))
        level = diagnostics.ERROR if snap["contacts"] else (diagnostics.OK if snap["samples"] else diagnostics.WARN)
        msg = (f"{snap['contacts']} contact(s)" if snap["contacts"] else
               ("no contact" if snap["samples"] else "waiting for both robots' joint states"))
        vals = {"contacts": snap["contacts"], "samples": snap["samples"],
                "min_gap_m": f"{snap['min_gap_m']:.4f}" if snap["min_gap_m"] is not None else "n/a"}
        if snap["min_at"]:
            vals["closest_links"] = f"{snap['min_at']['delta_link']}/{snap['min_at']['aubo_link']}"
        st = diagnostics.node_status(self, level, msg, vals)
        self.diag_pub.publish(diagnostics.array(self.get_clock().now().to_msg(), st))


def main(argv: list[str] | None = None) -> int:
    """Spin until SIGINT/SIGTERM."""
    return spin_until_signal(ContactMonitor, argv, on_stop=lambda node: node.publish())


if __name__ == "__main__":
    sys.exit(main())
