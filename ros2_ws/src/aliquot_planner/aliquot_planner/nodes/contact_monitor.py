"""Contact monitor node: measures the clearance between the two robots, payload included, and stops both when
it falls below the separation limit (the interlock).

Thin shell over aliquot_planner.cell.monitor: both robots' joint states are paired by their header stamps
(never by arrival; interpolated between samples at most `max_pair_gap_s` apart), the AUBO's links carry what
the Scenario says it holds, and the meeting is the designed contact (the tip in the held tube's bore: its wall
clearance is reported instead; see cell/contact.py). A link gap below cell.yaml safety.min_separation_m (or the
tip against the bore) publishes a ProtectiveStop; every driver stops its robot and latches a fault on it.
Inputs older than `max_input_age_s`, or samples too far apart to pair, are a fault of the monitor on
/diagnostics (it cannot see then), never a silent skip.

Interfaces (relative to the node's namespace, /aliquot in the cell):
  ~ delta/joint_states, aubo/joint_states [sensor_msgs/JointState]: in, measured joints [rad], header.stamp
  ~ scenario [std_msgs/String, Scenario]: in, latched; aubo_carrying switches the payload links
  ~ safety/protective_stop [std_msgs/String, ProtectiveStop]: out, reliable depth 50; on each breach, repeated
    every stop_repeat_period_s while it lasts
  ~ monitor/contacts [std_msgs/String]: out, latched, JSON {schema: aliquot/Contacts/2, stamp_s, contacts,
    breaches, samples, uncovered_samples, in_contact, in_breach, min_separation_m, min_gap_m [m], min_at
    {gap_m, t_s, delta_link, aubo_link, scenario, carrying}, min_bore_clearance_m, bore_at, meeting_samples,
    by_scenario {scenario: min_at-like}, by_pair {"delta_link/aubo_link": gap_m}, max_pair_gap_s {robot: s},
    input_age_s {robot: s or null}, stale {robot: bool}, stale_episodes, late_samples, bad_samples,
    gaps {robot: [[t0, t1], ...]} (sample gaps beyond max_pair_gap_s, last 20), protective_stops,
    aubo_base_m, corridor_m, max_pair_gap_limit_s (what it measured with: the bag report uses them),
    late_scenarios, max_scenario_late_s (Scenarios that came after the instants they govern were evaluated)}
  ~ /diagnostics [diagnostic_msgs/DiagnosticArray]: out, ERROR on contact, breach or stale input
"""
from __future__ import annotations

import json
import math
import sys
import threading

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from aliquot_msgs_py import diagnostics, names, payloads, qos
from aliquot_planner.cell import monitor, pairing
from aliquot_planner.cell.contact import ClearanceModel, carrying_key
from aliquot_planner.cell.params import aubo_base_from_zones
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.nodes.params.contact_monitor import SCHEMA
from aliquot_planner.nodes.runtime import spin_until_signal

WANT = {"delta": monitor.DELTA_JOINT_NAMES, "aubo": ak.JOINT_NAMES}
MAX_GAPS_KEPT = 20


class ContactMonitor(Node):
    """Measures the robots' clearance from their stamped joint states and stops both on a breach."""

    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", names.NAMESPACE)
        super().__init__("contact_monitor", **kwargs)
        SCHEMA.declare(self)
        v = lambda k: self.get_parameter(k).value  # noqa: E731
        for k in ("publish_period_s", "max_pair_gap_s", "max_input_age_s", "stop_repeat_period_s"):
            x = float(v(k))
            if not (math.isfinite(x) and x > 0.0):
                raise ValueError(f"{k} must be a finite number > 0, got {v(k)!r}")
        if carrying_key(v("default_carrying")) not in ("none", "tube", "rack"):
            raise ValueError(f"default_carrying must be none, tube or rack, got {v('default_carrying')!r}")
        self.cell = load_cell_config(v("cell_config") or None)
        zdir = v("zones_dir")
        zpath = zdir if zdir.startswith("/") else str(repo_root() / zdir)
        self.base = np.asarray(aubo_base_from_zones(zpath, tuple(v("aubo_base_m"))), dtype=float)
        self.max_age_s = float(v("max_input_age_s"))
        self.repeat_s = float(v("stop_repeat_period_s"))
        self.core = monitor.MonitorCore(ClearanceModel(self.cell, self.base), float(v("max_pair_gap_s")),
                                        str(v("default_carrying")))
        self.lock = threading.Lock()
        self.bad = {"delta": 0, "aubo": 0, "scenario": 0}
        self.stale = {"delta": False, "aubo": False}
        self.stale_episodes = 0
        self.last_stop_s = -math.inf
        self.stops_published = 0
        self.pub = self.create_publisher(String, names.CONTACTS, qos.qos_for(names.CONTACTS))
        self.stop_pub = self.create_publisher(String, names.PROTECTIVE_STOP, qos.qos_for(names.PROTECTIVE_STOP))
        self.diag_pub = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS, qos.DIAGNOSTICS_QOS)
        depth = int(v("input_queue_depth"))
        if depth < 10:
            raise ValueError(f"input_queue_depth must be >= 10, got {depth}")
        # the joint states' QoS with a deeper queue of our own: a monitor that falls behind for a while (a busy
        # machine) takes every sample late rather than losing them (KEEP_LAST 10 dropped ~1/4 of them at load 24)
        js_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=qos.STATE_QOS.reliability,
                            durability=qos.STATE_QOS.durability)
        for robot, topic in (("delta", names.DELTA_JOINT_STATES), ("aubo", names.AUBO_JOINT_STATES)):
            self.create_subscription(JointState, topic, lambda m, r=robot: self._on_js(r, m), js_qos)
        self.create_subscription(String, names.SCENARIO, self._on_scenario, qos.qos_for(names.SCENARIO))
        self.create_timer(float(v("publish_period_s")), self.publish)
        self.get_logger().info(f"contact monitor: AUBO base {self.base.round(4).tolist()} m, min separation "
                               f"{self.core.model.min_separation_m * 1e3:.1f} mm, meeting corridor "
                               f"{self.core.model.corridor_m * 1e3:.1f} mm")

    def now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # ------------------------------------------------------------------------------------------ inputs
    def _on_scenario(self, msg: String) -> None:
        try:
            sc = payloads.Scenario.from_msg(msg)
        except payloads.PayloadError as exc:
            self.bad["scenario"] += 1
            self.get_logger().warning(f"scenario refused: {exc}")
            return
        with self.lock:
            in_time = self.core.set_scenario(sc.stamp_s, sc.scenario, sc.aubo_carrying)
        if not in_time:
            self.get_logger().warning(f"scenario {sc.scenario}/{sc.aubo_carrying} arrived "
                                      f"{self.core.pairer.t_done - sc.stamp_s:.2f} s after the instants it "
                                      "governs were evaluated (they kept the previous payload)")

    def _on_js(self, robot: str, msg: JointState) -> None:
        t = payloads.stamp_to_s(msg.header.stamp)
        try:
            idx = [list(msg.name).index(n) for n in WANT[robot]]
            q = np.asarray([msg.position[i] for i in idx], dtype=float)
        except (ValueError, IndexError):
            self.bad[robot] += 1
            return
        if t <= 0.0 or not np.all(np.isfinite(q)):       # unstamped samples cannot be paired
            self.bad[robot] += 1
            return
        with self.lock:
            events = self.core.add(robot, t, q)
        for ev in sorted(events, key=lambda e: e.kind != "breach"):   # the stop first, then the contact report
            self._on_event(ev)

    # --------------------------------------------------------------------------------------- interlock
    def _on_event(self, ev: monitor.Event) -> None:
        w = ev.where
        what = "tip against the tube's bore" if ev.bore else f"{w.delta_link} / {w.aubo_link}"
        if ev.kind == "contact":
            self.get_logger().error(f"CONTACT #{self.core.tally.contacts}: {what} gap {w.gap_m * 1e3:.1f} mm "
                                    f"(scenario {w.scenario}, carrying {w.carrying})")
            self.publish()
        else:
            self._stop(w, what)

    def _stop(self, w: monitor.Least, what: str) -> None:
        lim = self.core.model.min_separation_m
        reason = (f"separation {w.gap_m * 1e3:.1f} mm < {lim * 1e3:.1f} mm: {what} (scenario {w.scenario}, "
                  f"carrying {w.carrying}, t {w.t_s:.3f} s)")
        msg = payloads.ProtectiveStop(stamp_s=self.now_s(), source=self.get_fully_qualified_name(), reason=reason,
                                      separation_m=max(min(w.gap_m, 10.0), -10.0))
        self.stop_pub.publish(msg.to_msg())
        self.last_stop_s = self.now_s()
        self.stops_published += 1
        self.get_logger().error(f"PROTECTIVE STOP: {reason}")

    # ------------------------------------------------------------------------------------------ output
    def snapshot(self) -> dict:
        """The monitor's state as the JSON payload of monitor/contacts."""
        now = self.now_s()
        with self.lock:
            snap = self.core.tally.to_dict()
            ages = {}
            for r in pairing.ROBOTS:
                last = self.core.pairer.latest(r)
                ages[r] = None if last is None else now - last
            gaps: dict[str, list] = {r: [] for r in pairing.ROBOTS}
            for r, a, b in self.core.pairer.gaps[-MAX_GAPS_KEPT:]:
                gaps[r].append([a, b])
            snap.update({"schema": "aliquot/Contacts/2", "stamp_s": now, "input_age_s": ages,
                         "stale": dict(self.stale), "stale_episodes": self.stale_episodes,
                         "late_samples": self.core.pairer.late, "bad_samples": dict(self.bad),
                         "sample_gaps": len(self.core.pairer.gaps), "gaps": gaps,
                         "protective_stops": self.stops_published,
                         "late_scenarios": self.core.late_scenarios,
                         "max_scenario_late_s": self.core.max_scenario_late_s,
                         "aubo_base_m": self.base.tolist(), "corridor_m": self.core.model.corridor_m,
                         "max_pair_gap_limit_s": self.core.pairer.max_gap_s})
        return snap

    def _check_inputs(self, snap: dict) -> None:
        """Input staleness (a monitor fault) and the repeated stop while a breach lasts."""
        for r, age in snap["input_age_s"].items():
            stale = age is not None and age > self.max_age_s
            if stale and not self.stale[r]:
                self.stale_episodes += 1
                self.get_logger().error(f"{r} joint states {age:.2f} s old (> {self.max_age_s} s): the monitor "
                                        "cannot see the robots")
            self.stale[r] = stale
        snap["stale"], snap["stale_episodes"] = dict(self.stale), self.stale_episodes
        tally = self.core.tally
        if tally.in_breach and self.now_s() - self.last_stop_s >= self.repeat_s and tally.events:
            last = next(e for e in reversed(tally.events) if e.kind == "breach")
            self._stop(last.where, "breach lasts")

    def publish(self) -> None:
        """Publish the figures (monitor/contacts) and a diagnostic status."""
        snap = self.snapshot()
        self._check_inputs(snap)
        self.pub.publish(String(data=json.dumps(snap, allow_nan=False)))
        waiting = [r for r, a in snap["input_age_s"].items() if a is None]
        stale = [r for r, s in snap["stale"].items() if s]
        if snap["contacts"] or snap["breaches"] or stale:
            level = diagnostics.ERROR
        elif waiting or snap["uncovered_samples"] or snap["sample_gaps"] or snap["late_scenarios"]:
            level = diagnostics.WARN
        else:
            level = diagnostics.OK
        parts = []
        if snap["contacts"]:
            parts.append(f"{snap['contacts']} contact(s)")
        if snap["breaches"]:
            parts.append(f"{snap['breaches']} separation breach(es)")
        if stale:
            parts.append("stale input: " + ", ".join(f"{r} joint states {snap['input_age_s'][r]:.2f} s old"
                                                      for r in stale))
        if waiting:
            parts.append("waiting for " + " and ".join(f"{r} joint states" for r in waiting))
        if snap["sample_gaps"]:
            parts.append(f"{snap['sample_gaps']} sample gap(s) > {self.core.pairer.max_gap_s} s "
                         f"({snap['uncovered_samples']} instants not covered)")
        if snap["late_scenarios"]:
            parts.append(f"{snap['late_scenarios']} scenario(s) arrived after the instants they govern (up to "
                         f"{snap['max_scenario_late_s']:.2f} s): those kept the previous payload")
        msg = "; ".join(parts) or "no contact"

        def fmt(x):
            return "n/a" if x is None else f"{x:.4f}"

        vals = {"contacts": snap["contacts"], "breaches": snap["breaches"], "samples": snap["samples"],
                "uncovered_samples": snap["uncovered_samples"], "min_gap_m": fmt(snap["min_gap_m"]),
                "min_separation_m": fmt(snap["min_separation_m"]),
                "min_bore_clearance_m": fmt(snap["min_bore_clearance_m"]),
                "delta_input_age_s": fmt(snap["input_age_s"]["delta"]),
                "aubo_input_age_s": fmt(snap["input_age_s"]["aubo"]),
                "max_delta_pair_gap_s": fmt(snap["max_pair_gap_s"]["delta"]),
                "max_aubo_pair_gap_s": fmt(snap["max_pair_gap_s"]["aubo"]),
                "late_samples": snap["late_samples"], "protective_stops": snap["protective_stops"]}
        if snap["min_at"]:
            vals["closest_links"] = f"{snap['min_at']['delta_link']}/{snap['min_at']['aubo_link']}"
        st = diagnostics.node_status(self, level, msg, vals)
        self.diag_pub.publish(diagnostics.array(self.get_clock().now().to_msg(), st))


def main(argv: list[str] | None = None) -> int:
    """Spin until SIGINT/SIGTERM."""
    return spin_until_signal(ContactMonitor, argv, on_stop=lambda node: node.publish(),
                             startup_errors=(ValueError,))


if __name__ == "__main__":
    sys.exit(main())
