"""Benchmark: the delta driver node's publish rates over real Fast DDS, on its Modbus backend over RTU (pty) to
delta_emulator: delta/joint_states and delta/status [Hz] idle and during a motion (configured 50 Hz).
Prints; asserts nothing (the graph test only checks that the streams flow).

Run: python bench/delta_node_rates.py [SECONDS]   (default 5 s per phase)
"""
from __future__ import annotations

import os
import random
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from aliquot_delta_driver.testing import find_test_poses, start_emulator
from aliquot_msgs_py import names, payloads, qos
from aliquot_msgs_py.pty_pair import PtyPair
from aliquot_msgs_py.testing import Processes, ros_env, wait_for
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.guarded.client import ControlClient
from aliquot_planner.guarded.testing import start_peer
from aliquot_planner.zones.guard import ZoneGuard
from aliquot_planner.zones.testing import ensure_artifact


def main(seconds: float = 5.0) -> int:
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(102, 200)))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    zones = ensure_artifact()
    cell = load_cell_config()
    q_in, _ = find_test_poses(ZoneGuard.load(zones, cell), cell, "dosing")
    tmp = Path(tempfile.mkdtemp(prefix="delta_rates_"))
    with PtyPair(baudrate=115200) as pp, Processes() as procs:
        start_emulator(procs, tmp / "emu.log", serial=pp.a, initial_theta=q_in)
        procs.start(["delta_driver", "--ros-args", "-r", "__ns:=/aliquot", "--params-file",
                     str(repo_root() / "config" / "delta_driver.yaml"), "-p", "backend:=modbus", "-p",
                     "transport:=rtu", "-p", f"serial_port:={pp.b}", "-p", f"zones_dir:={zones}"],
                    env=ros_env(), log=tmp / "node.log")
        start_peer(procs, "aubo", tmp / "aubo_peer.log", zones)   # the other robot (the switch is two-phase)
        rclpy.init()
        try:
            node = rclpy.create_node("delta_rates_bench", namespace=names.NAMESPACE)
            js: list[float] = []
            st: list[payloads.RobotStatus] = []
            stamps: list[float] = []
            node.create_subscription(JointState, names.DELTA_JOINT_STATES,
                                     lambda m: (js.append(time.monotonic()), stamps.append(
                                         m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)),
                                     qos.qos_for(names.DELTA_JOINT_STATES))
            node.create_subscription(String, names.DELTA_STATUS, lambda m: st.append(payloads.RobotStatus.from_msg(m)),
                                     qos.qos_for(names.DELTA_STATUS))
            scen = node.create_publisher(String, names.SCENARIO, qos.qos_for(names.SCENARIO))
            traj = node.create_publisher(JointTrajectory, names.DELTA_TRAJECTORY, qos.qos_for(names.DELTA_TRAJECTORY))
            ex = SingleThreadedExecutor()
            ex.add_node(node)
            spin = lambda: ex.spin_once(timeout_sec=0.005)  # noqa: E731

            def call(cli, req, timeout=15.0):
                assert cli.wait_for_service(timeout_sec=timeout)
                fut = cli.call_async(req)
                assert wait_for(fut.done, timeout, spin=spin)
                return fut.result()

            cs = node.create_client(ChangeState, "delta_driver/change_state")
            for t in (Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE):
                if not call(cs, ChangeState.Request(transition=Transition(id=t))).success:
                    print(f"lifecycle transition {t} failed; log: {tmp / 'node.log'}")
                    return 1
            control = ControlClient(node, names.ROBOTS, lease_s=10.0)   # renewed while this thread spins
            if not wait_for(lambda: control.claim(spin=spin)[0], 60.0, spin=spin):
                print(f"control not granted: {control.last}")
                return 1
            scen.publish(payloads.Scenario(stamp_s=time.time(), scenario="dosing").to_msg())
            if not call(node.create_client(SetBool, names.driver_service("delta", "enable")),
                        SetBool.Request(data=True)).success:
                print("enable failed")
                return 1
            wait_for(lambda: st and st[-1].state == "IDLE", 10.0, spin=spin)

            def measure(label: str) -> None:
                n_js, n_st, t0 = len(js), len(st), time.monotonic()
                wait_for(lambda: False, seconds, spin=spin)
                el = time.monotonic() - t0
                gaps = np.diff(js[n_js:]) * 1e3 if len(js) - n_js > 2 else np.array([np.nan])
                print(f"{label}: joint_states {(len(js) - n_js) / el:.1f} Hz, status {(len(st) - n_st) / el:.1f} Hz "
                      f"(configured 50 Hz); joint_states gap p50 {np.median(gaps):.1f} ms, "
                      f"max {np.max(gaps):.1f} ms over {el:.1f} s")

            measure("idle")
            # a slow back-and-forth motion through the measurement (0.03 rad in each joint, 100 Hz setpoints)
            m = JointTrajectory()
            m.header.stamp = node.get_clock().now().to_msg()
            m.joint_names = ["theta1", "theta2", "theta3"]
            q0 = np.asarray(q_in)
            for k, f in enumerate(np.sin(np.linspace(0, np.pi, 9))[1:]):
                t = (k + 1) * seconds / 8
                pt = JointTrajectoryPoint(positions=[float(v) for v in q0 + 0.03 * f],
                                          time_from_start=Duration(sec=int(t), nanosec=int((t % 1) * 1e9)))
                m.points.append(pt)
            traj.publish(m)
            wait_for(lambda: st and st[-1].state == "MOVING", 5.0, spin=spin)
            measure("moving")
            print(f"load average {os.getloadavg()[0]:.1f}")
        finally:
            rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(float(sys.argv[1]) if len(sys.argv) > 1 else 5.0))
