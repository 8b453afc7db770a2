"""Both drivers over real DDS on their real protocols (the delta over Modbus TCP to delta_emulator, the AUBO
over ARCS JSON-RPC to aubo_emulator), with the AUBO parked inside the delta's dosing zone: the auditor's cases.
- a rogue node (its own DDS participant) publishing a scenario, calling enable and sending an unstamped
  trajectory is refused with the holder named, and nothing reaches either emulator;
- the holder's unstamped (stamp 0, i.e. possibly delayed) command is refused;
- a switch to `dosing` the AUBO is not ready for is refused by both drivers; `home` stays, nothing moves;
- a protective stop faults both robots until the holder enables them again."""
from __future__ import annotations

import os
import secrets
import time

import numpy as np
import pytest

from aliquot_aubo_driver.arm_model import READY_Q
from aliquot_aubo_driver.testing import EmulatorProcess
from aliquot_delta_driver.testing import start_emulator
from aliquot_msgs_py import names, payloads, qos
from aliquot_msgs_py.testing import Processes, ros_env, wait_for
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.kinematics.aubo import JOINT_NAMES as AUBO_JOINTS
from aliquot_planner.zones.guard import ZoneGuard

pytestmark = pytest.mark.ros
CELL = load_cell_config()


def aubo_pose_in_dosing_zone(guard):
    rng = np.random.default_rng(3)
    for _ in range(20000):
        q = np.array(READY_Q) + rng.uniform(-1.5, 1.5, 6)
        if guard.check_path("aubo", q[None], "home").ok and not guard.check_path("aubo", q[None], "dosing").ok:
            return q
    raise AssertionError("no AUBO pose in the delta's dosing zone")


class Side:
    """A node of the test (in its own rclpy context: its own DDS participant), status and rejections."""

    def __init__(self, name):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from std_msgs.msg import String
        from std_srvs.srv import SetBool
        from trajectory_msgs.msg import JointTrajectory

        self.ctx = Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node(name, namespace=names.NAMESPACE, context=self.ctx)
        self.status = {r: [] for r in names.ROBOTS}
        self.rejected: list[payloads.Rejection] = []
        for r in names.ROBOTS:
            self.node.create_subscription(String, names.robot_topic(r, "status"),
                                          lambda m, r=r: self.status[r].append(payloads.RobotStatus.from_msg(m)),
                                          qos.LATCHED_QOS)
        self.node.create_subscription(String, names.REJECTED,
                                      lambda m: self.rejected.append(payloads.Rejection.from_msg(m)), qos.EVENTS_QOS)
        self.scen = self.node.create_publisher(String, names.SCENARIO, qos.LATCHED_QOS)
        self.traj = {r: self.node.create_publisher(JointTrajectory, names.robot_topic(r, "joint_trajectory"),
                                                   qos.STATE_QOS) for r in names.ROBOTS}
        self.enable_cli = {r: self.node.create_client(SetBool, names.absolute(names.driver_service(r, "enable")))
                           for r in names.ROBOTS}
        self.ps = self.node.create_publisher(String, names.PROTECTIVE_STOP, qos.qos_for(names.PROTECTIVE_STOP))
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)

    def spin(self):
        self.ex.spin_once(timeout_sec=0.02)

    def until(self, pred, timeout=15.0):
        return wait_for(pred, timeout, spin=self.spin)

    def last(self, r):
        return self.status[r][-1] if self.status[r] else None

    def scenario(self, sc):
        self.scen.publish(payloads.Scenario(stamp_s=time.time(), scenario=sc, reason="test").to_msg())

    def enable(self, r, on=True):
        from std_srvs.srv import SetBool
        assert self.until(self.enable_cli[r].service_is_ready, 20)
        fut = self.enable_cli[r].call_async(SetBool.Request(data=on))
        assert self.until(fut.done, 20)
        return fut.result()

    def send(self, robot, q_from, q_to, stamp=True):
        from builtin_interfaces.msg import Duration
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
        m = JointTrajectory()
        if stamp:
            m.header.stamp = self.node.get_clock().now().to_msg()
        m.joint_names = ["theta1", "theta2", "theta3"] if robot == "delta" else list(AUBO_JOINTS)
        m.points.append(JointTrajectoryPoint(positions=[float(v) for v in q_to], time_from_start=Duration(sec=1)))
        self.traj[robot].publish(m)
        return payloads.command_id(m.header.stamp)

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()
        self.ctx.try_shutdown()


def test_rogue_unstamped_unready_switch_and_protective_stop(tmp_path, zones_dir):
    from aliquot_planner.guarded.client import ControlClient

    guard = ZoneGuard.load(zones_dir, CELL)
    q_aubo = aubo_pose_in_dosing_zone(guard)
    home = dk.ik(np.array([0.0, 0.0, -0.575]), CELL.delta)[0]
    creds = {"AUBO_CELL_USER": "cell", "AUBO_CELL_SECRET": secrets.token_hex(38)}
    emu = EmulatorProcess("--q0", *map(str, q_aubo), env={**os.environ, **creds})
    holder = rogue = None
    with Processes() as procs:
        emu.start()
        try:
            _, info, ctl = start_emulator(procs, tmp_path / "delta_emu.log", tcp=True, initial_theta=home)
            procs.start(["delta_driver", "--ros-args", "-r", "__ns:=/aliquot", "--params-file",
                         str(repo_root() / "config" / "delta_driver.yaml"), "-p", "backend:=modbus",
                         "-p", "transport:=tcp", "-p", "tcp_host:=127.0.0.1", "-p", f"tcp_port:={info['tcp_port']}",
                         "-p", "autostart:=true", "-p", f"zones_dir:={zones_dir}"],
                        env=ros_env(), log=tmp_path / "delta_driver.log")
            procs.start(["aubo_driver", "--ros-args", "-r", "__ns:=/aliquot", "--params-file",
                         str(repo_root() / "config" / "aubo_driver.yaml"), "-p", "backend:=arcs",
                         "-p", f"port:={emu.port}", "-p", "autostart:=true", "-p", "user_env:=AUBO_CELL_USER",
                         "-p", "secret_env:=AUBO_CELL_SECRET", "-p", f"zones_dir:={zones_dir}",
                         "-p", "rpc_timeout_s:=3.0"], env=ros_env(creds), log=tmp_path / "aubo_driver.log")
            holder = Side("cell_holder")
            assert holder.until(lambda: all(holder.last(r) and holder.last(r).state == "DISABLED"
                                            for r in names.ROBOTS), 60), \
                (tmp_path / "aubo_driver.log").read_text()[-2000:]
            control = ControlClient(holder.node, names.ROBOTS, lease_s=10.0)
            assert holder.until(lambda: control.claim(spin=holder.spin)[0], 30)
            holder.scenario("home")
            assert holder.until(lambda: all(holder.last(r).scenario == "home" for r in names.ROBOTS))
            for r in names.ROBOTS:
                assert holder.enable(r).success
            assert holder.until(lambda: all(holder.last(r).state == "IDLE" for r in names.ROBOTS))
            n_delta, n_aubo = ctl.call(cmd="state")["setpoints"], len(emu.motions())

            # The holder's own unstamped command: refused (its age cannot be judged).
            cid = holder.send("aubo", q_aubo, q_aubo + 0.01, stamp=False)
            assert holder.until(lambda: holder.last("aubo").last_command == cid
                                and "unstamped" in holder.last("aubo").last_reason)

            # A rogue node: its scenario, enable and unstamped trajectory are refused, the holder named.
            rogue = Side("rogue_hmi")
            n_rej = len(holder.rejected)
            assert holder.until(lambda: len(holder.node.get_publishers_info_by_topic(
                names.absolute(names.SCENARIO))) >= 2, 10)
            rogue.scenario("dosing")
            res = rogue.enable("aubo")
            assert not res.success and "/aliquot/cell_holder" in res.message and "/aliquot/rogue_hmi" in res.message
            rogue.send("delta", home, home + 0.01, stamp=False)
            assert holder.until(lambda: sum("/aliquot/cell_holder" in r.reason for r in holder.rejected[n_rej:]) >= 3)
            assert all(holder.last(r).scenario == "home" for r in names.ROBOTS)
            rogue.close()
            rogue = None
            # The rogue gone from the graph, the holder commands again: a switch the AUBO is not ready for.
            assert holder.until(lambda: len(holder.node.get_publishers_info_by_topic(
                names.absolute(names.SCENARIO))) == 1, 20)
            n_rej = len(holder.rejected)
            holder.scenario("dosing")
            assert holder.until(lambda: any("not inside dosing" in r.reason for r in holder.rejected[n_rej:]))
            assert holder.until(lambda: sum("switch to dosing refused" in r.reason
                                            for r in holder.rejected[n_rej:]) >= 2)
            time.sleep(0.5)
            assert all(holder.last(r).scenario == "home" for r in names.ROBOTS)
            assert ctl.call(cmd="state")["setpoints"] == n_delta and len(emu.motions()) == n_aubo

            # A protective stop: both FAULT; the holder's enable clears it.
            holder.ps.publish(payloads.ProtectiveStop(stamp_s=time.time(), source="contact_monitor",
                                                      reason="separation below the limit",
                                                      separation_m=0.004).to_msg())
            assert holder.until(lambda: all(holder.last(r).state == "FAULT" for r in names.ROBOTS))
            assert all("protective stop" in holder.last(r).fault for r in names.ROBOTS)
            for r in names.ROBOTS:
                assert holder.enable(r).success
            assert holder.until(lambda: all(holder.last(r).state == "IDLE" for r in names.ROBOTS))
        finally:
            for side in (rogue, holder):
                if side is not None:
                    side.close()
            emu.stop()


def test_the_other_driver_dying_mid_motion_stops_the_delta(tmp_path, zones_dir):
    """In `interaction`, the AUBO's driver is killed (SIGKILL) while the delta streams a motion: its
    joint_states stop, the AUBO's growth rises with its state's age, and the delta stops (by the growth or by
    the age limit) instead of moving on unchecked."""
    import signal

    from aliquot_planner.guarded.client import ControlClient
    from aliquot_planner.guarded.peer import safety_params
    from aliquot_planner.guarded.testing import start_peer

    home = dk.ik(np.array([0.0, 0.0, -0.575]), CELL.delta)[0]
    goal = dk.ik(np.array([0.0, 0.0, -0.625]), CELL.delta)[0]
    holder = None
    with Processes() as procs:
        try:
            _, info, ctl = start_emulator(procs, tmp_path / "delta_emu.log", tcp=True, initial_theta=home)
            procs.start(["delta_driver", "--ros-args", "-r", "__ns:=/aliquot", "--params-file",
                         str(repo_root() / "config" / "delta_driver.yaml"), "-p", "backend:=modbus",
                         "-p", "transport:=tcp", "-p", "tcp_host:=127.0.0.1", "-p", f"tcp_port:={info['tcp_port']}",
                         "-p", "autostart:=true", "-p", f"zones_dir:={zones_dir}"],
                        env=ros_env(), log=tmp_path / "delta_driver.log")
            aubo = start_peer(procs, "aubo", tmp_path / "aubo_driver.log", zones_dir)
            holder = Side("cell_holder")
            assert holder.until(lambda: all(holder.last(r) and holder.last(r).state == "DISABLED"
                                            for r in names.ROBOTS), 60)
            control = ControlClient(holder.node, names.ROBOTS, lease_s=10.0)
            assert holder.until(lambda: control.claim(spin=holder.spin)[0], 30)
            holder.scenario("interaction")
            assert holder.until(lambda: all(holder.last(r).scenario == "interaction" for r in names.ROBOTS))
            assert holder.enable("delta").success
            assert holder.until(lambda: holder.last("delta").state == "IDLE")
            from builtin_interfaces.msg import Duration
            from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
            m = JointTrajectory()
            m.header.stamp = holder.node.get_clock().now().to_msg()
            m.joint_names = ["theta1", "theta2", "theta3"]
            f = np.linspace(0.1, 1.0, 10)
            for x in f:
                m.points.append(JointTrajectoryPoint(positions=[float(v) for v in home + x * (goal - home)],
                                                     time_from_start=Duration(sec=int(6 * x),
                                                                              nanosec=int((6 * x % 1) * 1e9))))
            holder.traj["delta"].publish(m)
            cid = payloads.command_id(m.header.stamp)
            assert holder.until(lambda: holder.last("delta").active_command == cid), holder.last("delta")
            aubo.send_signal(signal.SIGKILL)
            t_kill = time.monotonic()
            assert holder.until(lambda: holder.last("delta").last_command == cid
                                and holder.last("delta").last_result == "aborted", 10), holder.last("delta")
            waited = time.monotonic() - t_kill
            # Whichever comes first: the AUBO's growth (its speed x its state's age) reaching the delta's links,
            # or the age passing peer_state_max_age_s.
            why = holder.last("delta").last_reason
            assert ("state is" in why and "old" in why) or "grown by its travel" in why, why
            assert waited < 6.0   # stopped, not run to its end (6 s); the limit itself: peer_state_max_age_s
            assert safety_params(CELL).peer_state_max_age_s < 6.0
            n = ctl.call(cmd="state")["setpoints"]
            time.sleep(0.5)
            assert ctl.call(cmd="state")["setpoints"] == n          # nothing streamed after the stop
        finally:
            if holder is not None:
                holder.close()
