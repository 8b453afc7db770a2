"""The contact monitor measures what happened: a recorded bag (rosbag2 MCAP, the recorder's writer) with a
planted near-miss of known clearance, the AUBO's states recorded 150 ms late, replayed to the real monitor node
over DDS in arrival order, read by `aliquot bag report`, and re-analysed by independent code. All three give the
planted clearance to 0.1 mm; pairing by arrival would not.

The scene: the AUBO holds a tube (payload) and turns about its base at 0.3 rad/s; the delta's tip follows the
tube 10 mm below its mouth, on the side away from the gripper, at 4.0 mm + c (t - t*)^2 of capsule clearance
(tool against tube), so the least gap is 4.0 mm at t* (a breach of the 10 mm separation limit).
"""
from __future__ import annotations

import json
import time

import numpy as np
import pytest

from aliquot_msgs_py import names, payloads, qos
from aliquot_msgs_py.testing import Processes, ros_env, wait_for
from aliquot_planner.analysis import bagio, leastgap, regap
from aliquot_planner.cell import joints
from aliquot_planner.cell.contact import ClearanceModel
from aliquot_planner.cell.params import CycleParams
from aliquot_planner.cli.main import main as aliquot
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.kinematics import aubo as ak
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.kinematics import payload as pl
from aliquot_planner.recording.topics import typestore
from aliquot_planner.recording.writer import BagWriter

CELL = load_cell_config()
TS = typestore()
BASE = np.array([-0.25, 0.0, -1.13])          # config/contact_monitor.yaml aubo_base_m (no zones artifact here)
PLANTED_M = 0.004
T_STAR = 1.0                                  # the near-miss, s after the start
OMEGA = 0.3                                   # the AUBO's base joint [rad/s]
CURV = 0.05                                   # clearance growth away from t* [m/s^2]
LATE_S = 0.15                                 # the AUBO's states reach the recorder this late
T0 = 1_700_000_000.0
ABS = names.absolute


def scene(planted_m: float = PLANTED_M, jump: bool = False):
    """Both robots' (t [s from start], joints); the least gap planted_m [m] at t* (tool against tube). jump: the
    tip 50 mm farther except within 30 ms of t*, so the breach and the contact start at the same instant."""
    p = CycleParams(aubo_base_m=tuple(BASE), gripper_offset_m=CELL.aubo.payload.gripper_length_m,
                    grip_below_mouth_m=CELL.aubo.payload.grip_below_mouth_m)
    q_star = joints.aubo_joints(np.array([[0.05, 0.25, -0.85]]), np.zeros(1), CELL, p, None)[0]
    ta = np.arange(0.013, 2.0, 0.05)                      # 20 Hz, not in phase with the delta
    qa = np.repeat(q_star[None], len(ta), axis=0)
    qa[:, 0] += OMEGA * (ta - T_STAR)
    td = np.round(np.arange(0.0, 2.0001, 0.02), 9)        # 50 Hz, one sample at t*
    qd_aubo = np.repeat(q_star[None], len(td), axis=0)
    qd_aubo[:, 0] += OMEGA * (td - T_STAR)
    mouth, _u = pl.tube_mouth_axis(qd_aubo, CELL.aubo, BASE)
    P, _R = ak.flange_frame(qd_aubo, CELL.aubo, BASE)
    away = mouth[:, :2] - P[:, :2]
    away /= np.linalg.norm(away, axis=1, keepdims=True)
    r = CELL.delta.link_radius["tool"] + CELL.aubo.payload.tube_radius_m + planted_m + CURV * (td - T_STAR) ** 2
    if jump:
        r = r + np.where(np.abs(td - T_STAR) <= 0.03, 0.0, 0.05)
    tip = mouth.copy()
    tip[:, :2] += r[:, None] * away
    tip[:, 2] -= 0.010
    qd, ok = dk.ik(tip + [0.0, 0.0, CELL.delta.tool_length], CELL.delta)
    assert ok.all()
    return {"delta": (td, qd), "aubo": (ta, qa)}


def _js(t, robot, q):
    T = TS.types
    sec = int(np.floor(T0 + t))
    ns = int(round((T0 + t - sec) * 1e9))
    hdr = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=ns),
                                   frame_id="cell" if robot == "delta" else "aubo_base")
    jn = ["theta1", "theta2", "theta3"] if robot == "delta" else list(ak.JOINT_NAMES)
    msg = T["sensor_msgs/msg/JointState"](header=hdr, name=jn, position=np.asarray(q, np.float64),
                                          velocity=np.zeros(0), effort=np.zeros(0))
    return TS.serialize_cdr(msg, "sensor_msgs/msg/JointState")


def _string(text):
    return TS.serialize_cdr(TS.types["std_msgs/msg/String"](data=text), "std_msgs/msg/String")


def write_bag(path, sc):
    """The scene as the recorder would have it: log time = arrival (the AUBO's LATE_S after its stamp)."""
    msgs = [(-0.5, ABS(names.SCENARIO), "std_msgs/msg/String",
             _string(payloads.Scenario(stamp_s=T0 - 0.5, scenario="interaction", aubo_carrying="tube",
                                       reason="test").to_json()))]
    for robot, lag in (("delta", 0.0), ("aubo", LATE_S)):
        t, q = sc[robot]
        topic = ABS(names.robot_topic(robot, "joint_states"))
        msgs += [(tk + lag, topic, "sensor_msgs/msg/JointState", _js(tk, robot, qk)) for tk, qk in zip(t, q, strict=True)]
    msgs.sort(key=lambda m: m[0])
    w = BagWriter(path, fsync=False)
    for t, topic, typ, raw in msgs:
        if w.connection(topic) is None:
            w.add_topic(topic, typ, [])
        w.write(topic, int(round((T0 + t) * 1e9)), raw)
    w.close()
    return msgs


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    base = tmp_path_factory.mktemp("replay")
    sc = scene()
    msgs = write_bag(base / "bag", sc)
    return base, sc, msgs


def test_report_measures_the_planted_near_miss_by_stamp(bag):
    base, _sc, _msgs = bag
    assert aliquot(["bag", "report", str(base / "bag"), "--out", str(base / "out"), "--zones",
                    str(base / "no_zones")]) == 0
    rep = json.loads((base / "out" / "report.json").read_text())
    g = rep["least_gap"]
    assert rep["least_gap_m"] == g["min_gap_m"]
    assert g["min_gap_m"] == pytest.approx(PLANTED_M, abs=1e-4)
    assert (g["min_at"]["delta_link"], g["min_at"]["aubo_link"]) == ("tool", "tube")
    assert g["min_at"]["t_s"] == pytest.approx(T0 + T_STAR, abs=0.021)
    assert g["by_scenario"]["interaction"]["gap_m"] == g["min_gap_m"] and g["by_pair"]["tool/tube"] == g["min_gap_m"]
    assert g["contacts"] == 0 and g["breaches"] == 1 and g["uncovered_samples"] == 0
    assert g["aubo_base_m"] == pytest.approx(BASE.tolist())
    md = (base / "out" / "report.md").read_text()
    assert "Least gap **4.0 mm** (tool / tube" in md


def test_independent_reanalysis_agrees(bag):
    base, _sc, _msgs = bag
    ind = regap.recheck(base / "bag", CELL, BASE, 0.010, 0.1)
    assert ind.min_gap_m == pytest.approx(PLANTED_M, abs=1e-4)
    assert (ind.delta_link, ind.aubo_link) == ("tool", "tube") and ind.left_out == 0
    gap, _ = leastgap.analyse(bagio.load(base / "bag"), CELL, None)
    assert abs(gap["min_gap_m"] - ind.min_gap_m) < 1e-5


def test_pairing_by_arrival_would_overstate_the_margin(bag):
    """The check has teeth: the latest AUBO state *received* at each delta sample gives another figure."""
    _base, sc, msgs = bag
    model = ClearanceModel(CELL, BASE, 0.010)
    ta, qa = sc["aubo"]
    arrivals = ta + LATE_S
    td, qd = sc["delta"]
    k = np.searchsorted(arrivals, td, side="right") - 1
    use = k >= 0
    ev = model.evaluate(qd[use], qa[k[use]], "tube")
    assert float(np.nanmin(ev.least)) > PLANTED_M + 0.002


# ------------------------------------------------------------------------------------------ the monitor node
class Replay:
    """Publishes a bag's joint states and scenario in arrival order, stamps shifted to now; records outputs."""

    def __init__(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String

        self.node = rclpy.create_node("replay", namespace=names.NAMESPACE)
        from rclpy.qos import HistoryPolicy, QoSProfile

        deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=500, reliability=qos.STATE_QOS.reliability,
                          durability=qos.STATE_QOS.durability)     # a busy machine delays, never drops, samples
        self.js = {r: self.node.create_publisher(JointState, names.robot_topic(r, "joint_states"), deep)
                   for r in names.ROBOTS}
        self.scen = self.node.create_publisher(String, names.SCENARIO, qos.qos_for(names.SCENARIO))
        self.contacts, self.stops, self.diags = [], [], []
        sub = self.node.create_subscription
        sub(String, names.CONTACTS, lambda m: self.contacts.append(json.loads(m.data)), qos.qos_for(names.CONTACTS))
        sub(String, names.PROTECTIVE_STOP, lambda m: self.stops.append(payloads.ProtectiveStop.from_msg(m)),
            qos.qos_for(names.PROTECTIVE_STOP))
        sub(DiagnosticArray, names.DIAGNOSTICS, self.diags.append, qos.DIAGNOSTICS_QOS)
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)

    def spin(self):
        self.ex.spin_once(timeout_sec=0.01)

    def until(self, pred, timeout=15.0):
        return wait_for(pred, timeout, spin=self.spin)

    def play(self, sc, shift):
        """Publish in arrival order at arrival times (the AUBO's LATE_S after its stamps), stamps + shift."""
        from sensor_msgs.msg import JointState

        jn = {"delta": ["theta1", "theta2", "theta3"], "aubo": list(ak.JOINT_NAMES)}
        out = [(tk + (LATE_S if r == "aubo" else 0.0), r, tk, qk) for r in ("delta", "aubo")
               for tk, qk in zip(*sc[r], strict=True)]
        out.sort(key=lambda x: x[0])
        start = time.monotonic()
        for arr, r, tk, qk in out:
            while time.monotonic() - start < arr:
                self.spin()
            m = JointState()
            m.header.stamp = payloads.s_to_stamp(shift + tk)
            m.header.frame_id = "cell"
            m.name = jn[r]
            m.position = [float(x) for x in qk]
            self.js[r].publish(m)

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()


def _level(st):
    return st.level[0] if isinstance(st.level, (bytes, bytearray)) else int(st.level)


@pytest.mark.ros
@pytest.mark.parametrize("planted, jump", [(PLANTED_M, False), (-0.002, True)])
def test_monitor_node_pairs_late_states_by_stamp_and_stops_both(tmp_path, planted, jump):
    """A near-miss (4 mm: a breach) and a sudden contact (-2 mm: a breach and a contact starting together; the
    stop is published first, with the measured gap)."""
    import rclpy

    sc = scene(planted, jump)
    log = tmp_path / "monitor.log"
    root = repo_root()
    with Processes() as procs:
        procs.start(["contact_monitor", "--ros-args", "-r", "__ns:=/aliquot", "--params-file",
                     str(root / "config" / "contact_monitor.yaml"), "-p", f"zones_dir:={tmp_path / 'none'}",
                     "-p", "publish_period_s:=0.2"], env=ros_env(), log=log)
        rclpy.init()
        rp = Replay()
        try:
            assert rp.until(lambda: all(p.get_subscription_count() >= 1 for p in rp.js.values())
                            and rp.scen.get_subscription_count() >= 1 and rp.contacts, 60.0), log.read_text()
            shift = time.time() + 0.5
            rp.scen.publish(payloads.Scenario(stamp_s=shift - 0.5, scenario="interaction", aubo_carrying="tube",
                                              reason="replay").to_msg())
            time.sleep(0.3)
            rp.play(sc, shift - 0.5)
            n = len(sc["delta"][0]) + len(sc["aubo"][0])
            # (every sample arrives, late on a busy machine: the monitor queues input_queue_depth per robot)
            assert rp.until(lambda: rp.contacts and rp.contacts[-1]["samples"] >= n - 45, 40.0), rp.contacts[-1:]
            last = rp.contacts[-1]
            assert last["min_gap_m"] == pytest.approx(planted, abs=1e-4), last
            assert (last["min_at"]["delta_link"], last["min_at"]["aubo_link"]) == ("tool", "tube")
            assert last["min_at"]["carrying"] == "tube" and last["by_scenario"]["interaction"]["gap_m"] == last["min_gap_m"]
            assert last["uncovered_samples"] == 0 and last["late_samples"] == 0 and last["breaches"] == 1
            assert last["contacts"] == (1 if planted < 0 else 0) and last["late_scenarios"] == 0
            # the interlock: a protective stop with the measured separation
            assert rp.until(lambda: rp.stops, 20.0)
            # (stamped at the first instant below the 10 mm limit)
            assert planted - 1e-4 <= rp.stops[0].separation_m < 0.010
            assert rp.stops[0].source.endswith("contact_monitor") and "tool / tube" in rp.stops[0].reason
            assert "breach lasts" not in rp.stops[0].reason
            # the inputs stop: stale input is a fault of the monitor on /diagnostics
            assert rp.until(lambda: any(st.name == "/aliquot/contact_monitor" and _level(st) == 2
                                        and "stale input" in st.message for d in rp.diags for st in d.status), 20.0)
        finally:
            rp.close()
            rclpy.shutdown()
