"""The delta_driver node as a process over real Fast DDS, its modbus backend on real RTU frames through a pty
pair to delta_emulator (another process): lifecycle, gating, a motion that joint_states follow, an
out-of-zone refusal with no setpoint on the wire, a DDS-level fuzz, a device fault -> FAULT + diagnostics
ERROR -> enable; and the sim backend with autostart."""
from __future__ import annotations

import json
import math
import random
import time

import numpy as np
import pytest

from aliquot_delta_driver.testing import (
    axis_points_outside,
    find_test_poses,
    read_record,
    recheck_events,
    start_emulator,
)
from aliquot_msgs_py import diagnostics, names, payloads, qos
from aliquot_msgs_py.pty_pair import PtyPair
from aliquot_msgs_py.testing import Processes, ros_env, wait_for
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.guarded.testing import start_peer
from aliquot_planner.zones.guard import ZoneGuard

pytestmark = pytest.mark.ros

CELL = load_cell_config()
G = CELL.delta
PARAMS = str(repo_root() / "config" / "delta_driver.yaml")


class Graph:
    """A test node: publishes scenario/trajectories, records status/joint_states/diagnostics/rejections."""

    def __init__(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PointStamped
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        from trajectory_msgs.msg import JointTrajectory

        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node("delta_graph_test", namespace=names.NAMESPACE)
        n = self.node
        self.status: list[payloads.RobotStatus] = []
        self.joints: list[tuple[float, list[float]]] = []
        self.diags: list = []
        self.rejected: list[payloads.Rejection] = []
        n.create_subscription(String, names.DELTA_STATUS, lambda m: self.status.append(payloads.RobotStatus.from_msg(m)),
                              qos.LATCHED_QOS)
        n.create_subscription(JointState, names.DELTA_JOINT_STATES,
                              lambda m: self.joints.append((time.monotonic(), list(m.position))), qos.STATE_QOS)
        n.create_subscription(DiagnosticArray, names.DIAGNOSTICS, lambda m: self.diags.extend(
            s for s in m.status if s.name == "/aliquot/delta_driver"), qos.DIAGNOSTICS_QOS)
        n.create_subscription(String, names.REJECTED, lambda m: self.rejected.append(payloads.Rejection.from_msg(m)),
                              qos.EVENTS_QOS)
        self.scenario_pub = n.create_publisher(String, names.SCENARIO, qos.LATCHED_QOS)
        self.traj_pub = n.create_publisher(JointTrajectory, names.DELTA_TRAJECTORY, qos.STATE_QOS)
        self.cart_pub = n.create_publisher(PointStamped, names.DELTA_CARTESIAN_TARGET, qos.STATE_QOS)
        from aliquot_planner.guarded.client import ControlClient
        self.control = ControlClient(n, ("delta", "aubo"), lease_s=10.0)  # renewed while the test thread spins
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(n)
        self.JointTrajectory, self.PointStamped = JointTrajectory, PointStamped

    def spin(self, t=0.02):
        self.ex.spin_once(timeout_sec=t)

    def until(self, pred, timeout=10.0):
        return wait_for(pred, timeout, spin=self.spin)

    def call(self, srv_type, name, req, timeout=10.0):
        cli = self.node.create_client(srv_type, names.absolute(name))
        try:
            assert self.until(cli.service_is_ready, 15.0), f"service {name} not available"
            fut = cli.call_async(req)
            assert self.until(fut.done, timeout), f"service {name} timed out"
            return fut.result()
        finally:
            self.node.destroy_client(cli)

    def transition(self, tid):
        from lifecycle_msgs.srv import ChangeState

        req = ChangeState.Request()
        req.transition.id = tid
        return self.call(ChangeState, "delta_driver/change_state", req, timeout=30.0).success

    def claim(self, timeout=60.0):
        """Claim both drivers (the aubo peer may still be starting)."""
        deadline = time.monotonic() + timeout
        while True:
            ok, why = self.control.claim(spin=self.spin)
            if ok or time.monotonic() > deadline:
                return ok, why
            self.until(lambda: False, 0.5)

    def enable(self, on=True):
        """Claim control (the driver takes enable only from the holder), then enable."""
        from std_srvs.srv import SetBool

        if on:
            self.claim()

        return self.call(SetBool, names.driver_service("delta", "enable"), SetBool.Request(data=on))

    def scenario(self, sc, timeout=30.0):
        """Switch to sc and wait until the driver reports it; True if taken.

        The switch is refused while the driver has no state of the other robot yet (a peer that is still
        starting on a loaded machine), as it must be: the test asks again, as an operator would.
        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.scenario_pub.publish(payloads.Scenario(stamp_s=time.time(), scenario=sc, reason="test").to_msg())
            if self.until(lambda: self.last() is not None and self.last().scenario == sc, 2.0):
                return True
        return False

    def trajectory(self, pts, times, joint_names=("theta1", "theta2", "theta3"), stamp=None):
        from builtin_interfaces.msg import Duration
        from trajectory_msgs.msg import JointTrajectoryPoint

        m = self.JointTrajectory()
        now = self.node.get_clock().now() if stamp is None else None
        if now is not None:
            m.header.stamp = now.to_msg()
        else:
            m.header.stamp.sec, m.header.stamp.nanosec = stamp
        m.joint_names = list(joint_names)
        for p, t in zip(pts, times, strict=True):
            pt = JointTrajectoryPoint()
            pt.positions = [float(v) for v in p]
            sec = math.floor(t) if math.isfinite(t) else 0
            pt.time_from_start = Duration(sec=int(sec), nanosec=int((t - sec) * 1e9) if math.isfinite(t) else 0)
            m.points.append(pt)
        self.traj_pub.publish(m)
        return f"{m.header.stamp.sec}.{m.header.stamp.nanosec:09d}"

    def last(self):
        return self.status[-1] if self.status else None

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown()


@pytest.fixture(scope="module")
def poses(zones_dir):
    return find_test_poses(ZoneGuard.load(zones_dir, CELL), CELL, "dosing")


def _line(q0, q1, n=8, duration=0.8):
    f = np.linspace(1.0 / n, 1.0, n)
    return [list(q0 + x * (q1 - q0)) for x in f], list(f * duration)


def test_node_over_rtu_to_the_emulator(tmp_path, zones_dir, poses):
    from lifecycle_msgs.msg import Transition
    from std_srvs.srv import Trigger

    q_in, q_out = poses
    record = tmp_path / "rec.jsonl"
    # the relay runs in its own process: in this one the rclpy executor and the garbage of earlier tests can
    # hold the GIL for a second, which stalled the line past 3 x 0.3 s at configure on a fresh-clone run
    with PtyPair(baudrate=115200, process=True) as pp, Processes() as procs:
        _, _, ctl = start_emulator(procs, tmp_path / "emu.log", serial=pp.a, record=record, initial_theta=q_in)
        node = procs.start(["delta_driver", "--ros-args", "-r", "__ns:=/aliquot", "--params-file", PARAMS,
                            # the demo's link settings: on a loaded box a 0.1 s x 1 try RTU read over the pty timed
                            # out mid-fuzz and the link was (rightly) faulted; timeouts have their own tests
                            "-p", "link_timeout_s:=0.3", "-p", "link_retries:=2",
                            "-p", "backend:=modbus", "-p", "transport:=rtu", "-p", f"serial_port:={pp.b}",
                            "-p", f"zones_dir:={zones_dir}"], env=ros_env(), log=tmp_path / "node.log")
        start_peer(procs, "aubo", tmp_path / "aubo_peer.log", zones_dir)   # the other robot (sim)
        g = Graph()
        try:
            def log():
                return (tmp_path / "node.log").read_text()
            assert g.until(lambda: g.last() is not None and g.last().state == "UNCONFIGURED", 20), log()
            assert g.transition(Transition.TRANSITION_CONFIGURE), log()
            assert g.until(lambda: g.last().state == "INACTIVE" and g.last().connected), g.last()
            assert g.transition(Transition.TRANSITION_ACTIVATE)
            assert g.until(lambda: g.last().state == "DISABLED")
            # Without control: refused naming the lease; claimed, the scenario is taken.
            cid = g.trajectory(*_line(q_in, q_in + 0.02))
            assert g.until(lambda: g.last().last_command == cid and g.last().last_result == "refused")
            assert "no commander holds control" in g.last().last_reason
            assert g.claim()[0]
            assert g.scenario("dosing"), (g.last(), [r.reason for r in g.rejected])
            # Not enabled: refused, nothing on the wire.
            pts, ts = _line(q_in, q_in + 0.02)
            cid = g.trajectory(pts, ts)
            assert g.until(lambda: g.last().last_command == cid and g.last().last_result == "refused")
            assert "not enabled" in g.last().last_reason
            res = g.enable(True)
            assert res.success, res.message
            assert g.until(lambda: g.last().state == "IDLE" and g.last().scenario == "dosing"), \
                (g.last(), [r.reason for r in g.rejected])
            # joint_states stream (their rate is a figure of bench/delta_link.py, not a timed assertion here:
            # a loaded CI box publishes fewer than the configured 50 Hz)
            n0, t0 = len(g.joints), time.monotonic()
            g.until(lambda: time.monotonic() - t0 > 1.0, 2.0)
            assert len(g.joints) - n0 >= 5
            # A motion: status MOVING then succeeded, joint_states follow to the goal.
            goal = q_in + np.array([0.03, -0.02, 0.025])
            pts, ts = _line(q_in, goal)
            cid = g.trajectory(pts, ts)
            assert g.until(lambda: g.last().active_command == cid and g.last().state == "MOVING", 5)
            assert g.until(lambda: g.last().last_command == cid and g.last().last_result == "succeeded", 6), g.last()
            # joint_states and status are two topics: the last sample may trail the status by a tick
            assert g.until(lambda: np.allclose(g.joints[-1][1], goal, atol=2e-3), 2), (g.joints[-1][1], goal)
            assert len({tuple(np.round(j, 4)) for _, j in g.joints[-120:]}) > 10  # it moved through poses
            n_sp = ctl.call(cmd="state")["setpoints"]
            assert n_sp >= 10  # streamed, not just the goal (a loaded machine skips some of the 100 Hz ticks)
            # Out of the zone: refused with the reason, no setpoint reaches the emulator.
            q = np.array(g.joints[-1][1])
            pts = [list(q + 0.01), list(q_out)]
            cid = g.trajectory(pts, [0.1, 3.0])
            assert g.until(lambda: g.last().last_command == cid and g.last().last_result == "refused")
            assert "zone check failed" in g.last().last_reason
            assert g.until(lambda: any(r.payload == cid for r in g.rejected))
            # DDS-level fuzz: malformed, non-finite, stale, wrong names, huge jumps; the node stays up.
            rnd = random.Random(5)
            for i in range(60):
                q = np.array(g.joints[-1][1])
                kind = i % 6
                if kind == 0:
                    g.trajectory([[math.nan, 0.1, 0.2]], [0.5])
                elif kind == 1:
                    g.trajectory([list(q + 0.01)], [0.3], joint_names=("theta1", "theta2", "x"))
                elif kind == 2:
                    g.trajectory([list(q + 0.01)], [0.3], stamp=(1, 0))
                elif kind == 3:
                    jump = rnd.choice([-1, 1]) * rnd.uniform(0.3, 2.0)
                    g.trajectory([list(q + jump * np.ones(3))], [rnd.uniform(0.0, 0.5)])
                elif kind == 4:
                    g.trajectory([list(q), list(q + 0.01)], [0.2, 0.1])
                else:
                    m = g.PointStamped()
                    m.header.frame_id = "cell"
                    m.point.x, m.point.y, m.point.z = math.inf, rnd.uniform(-1, 1), -0.9
                    g.cart_pub.publish(m)
                n_rej = len(g.rejected)
                g.until(lambda n_rej=n_rej: len(g.rejected) > n_rej, 5.0)  # paced: the subscription keeps 10
            assert g.until(lambda: len(g.rejected) >= 58, 10), [r.reason for r in g.rejected]
            assert node.poll() is None
            assert ctl.call(cmd="state")["setpoints"] == n_sp
            # A device alarm: FAULT with the reason, diagnostics ERROR, motions refused until enable.
            if g.last().state == "FAULT":     # a loaded machine stalled the link past the device's watchdog
                assert "heartbeat" in g.last().fault, g.last().fault
                assert g.enable(True).success and g.until(lambda: g.last().state == "IDLE", 10)
            ctl.call(cmd="inject", fault="alarm", code=3)
            assert g.until(lambda: g.last().state == "FAULT", 5)
            assert "device alarm 3" in g.last().fault
            assert g.until(lambda: g.diags and diagnostics.level_of(g.diags[-1]) == diagnostics.ERROR, 5)
            assert "crc_errors" in {kv.key for kv in g.diags[-1].values}
            cid = g.trajectory(*_line(np.array(g.joints[-1][1]), np.array(g.joints[-1][1]) + 0.01))
            assert g.until(lambda: g.last().last_command == cid and "FAULT latched" in g.last().last_reason)
            assert g.enable(True).success
            assert g.until(lambda: g.last().state == "IDLE")
            assert g.call(Trigger, names.driver_service("delta", "stop"), Trigger.Request()).success
            # Lifecycle back down.
            assert g.transition(Transition.TRANSITION_DEACTIVATE)
            assert g.until(lambda: g.last().state == "INACTIVE")
            assert g.transition(Transition.TRANSITION_CLEANUP)
            assert g.until(lambda: g.last().state == "UNCONFIGURED")
            assert node.poll() is None
        finally:
            g.close()
            ctl.close()
    events = read_record(record)
    n, problems = recheck_events(events, ZoneGuard.load(zones_dir, CELL), "dosing", (G.joint_min, G.joint_max))
    assert n >= 10 and problems == []   # every setpoint written re-checked (how many: load-dependent, see above)
    assert axis_points_outside(events, zones_dir, "dosing", CELL) == []


def test_sim_backend_autostart(tmp_path, zones_dir, poses):
    record = tmp_path / "sim.jsonl"
    with Processes() as procs:
        node = procs.start(["delta_driver", "--ros-args", "-r", "__ns:=/aliquot", "--params-file", PARAMS,
                            "-p", "backend:=sim", "-p", "autostart:=true", "-p", f"zones_dir:={zones_dir}",
                            "-p", f"sim_record:={record}",
                            "-p", "sim_initial_theta_rad:=[" + ",".join(f"{v:.6f}" for v in poses[0]) + "]"],
                           env=ros_env(), log=tmp_path / "node.log")
        start_peer(procs, "aubo", tmp_path / "aubo_peer.log", zones_dir)   # the other robot (sim)
        g = Graph()
        try:
            assert g.until(lambda: g.last() is not None and g.last().state == "DISABLED", 25), \
                (tmp_path / "node.log").read_text()
            assert g.claim()[0]
            assert g.scenario("interaction"), (g.last(), [r.reason for r in g.rejected])
            assert g.last().extra["backend"] == "sim"
            assert g.enable(True).success
            assert g.until(lambda: g.last().state == "IDLE" and g.last().scenario == "interaction"), \
                (g.last(), [r.reason for r in g.rejected])
            q0 = np.array(g.last().joint_positions_rad)
            assert np.allclose(q0, poses[0], atol=1e-5)
            for attempt in range(2):
                cid = g.trajectory(*_line(q0, q0 + 0.01))
                g.until(lambda cid=cid: g.last().last_command == cid and g.last().last_result != "none"
                        and g.last().active_command is None, 5)
                st = g.last()
                if attempt == 0 and st.state == "FAULT" and "heartbeat" in (st.fault or ""):
                    # a loaded machine stalled the process past the device's watchdog (0.5 s): the device
                    # rightly servoed off; an explicit enable re-arms it, as an operator would
                    assert g.enable(True).success and g.until(lambda: g.last().state == "IDLE", 10), g.last()
                    continue
                break
            assert st.last_command == cid and st.last_result == "succeeded", \
                (st.last_command, cid, st.last_result, st.last_reason, st.fault)
            assert np.allclose(g.last().joint_positions_rad, q0 + 0.01, atol=2e-3)
            assert node.poll() is None
        finally:
            g.close()
    events = [json.loads(line) for line in record.read_text().splitlines()]
    # streamed, not just the goal: how many of the 100 Hz ticks a 0.8 s motion gets depends on the machine's load
    assert sum(e["event"] == "setpoint" and e["accepted"] for e in events) >= 10


def test_configure_is_refused_on_a_zones_hash_mismatch(tmp_path, zones_dir):
    bad = tmp_path / "zones"
    bad.mkdir()
    meta = json.loads((zones_dir / "zones.json").read_text())
    meta["config_sha256"] = "0" * 64  # built from "another" cell config
    (bad / "zones.json").write_text(json.dumps(meta))
    (bad / "zones.npz").symlink_to(zones_dir / "zones.npz")
    with Processes() as procs:
        node = procs.start(["delta_driver", "--ros-args", "-r", "__ns:=/aliquot", "--params-file", PARAMS,
                            "-p", "backend:=sim", "-p", "autostart:=true", "-p", f"zones_dir:={bad}"],
                           env=ros_env(), log=tmp_path / "node.log")
        g = Graph()
        try:
            assert g.until(lambda: g.last() is not None and "configure failed" in g.last().last_reason, 20), \
                (tmp_path / "node.log").read_text()
            st = g.last()
            assert st.state == "UNCONFIGURED" and not st.connected
            assert "rebuild" in st.last_reason
            from std_srvs.srv import SetBool  # asked as is: an unconfigured driver offers no control to claim

            assert not g.call(SetBool, names.driver_service("delta", "enable"), SetBool.Request(data=True)).success
            assert node.poll() is None
        finally:
            g.close()
