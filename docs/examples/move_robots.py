"""Move each robot of the running (emulated or real) cell once, from plain rclpy: the quick start's last step.

What an HMI does, in order: claim control of both drivers (a lease it renews while it runs), publish the
active zone scenario, enable both drivers, send each one a small stamped joint-space motion that starts at
its measured joints, wait for the driver's status to report the motion finished, and release control.
Run it with the drivers up and active (and no other commander holding them, e.g. a sequencer's run):

    python docs/examples/move_robots.py [--scenario interaction] [--step 0.05]

Exit 0 when both motions succeeded; otherwise the refusal or fault, as the drivers gave it.
"""
from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParametersAtomically
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from aliquot_msgs_py import names, payloads, qos

#: Which joint to turn and by how much (a fraction of --step) for each robot: the delta lowers its platform
#: a little (all three drive angles down), the AUBO turns its last wrist joint.
MOVES = {"delta": (["theta1", "theta2", "theta3"], [1.0, 1.0, 1.0]),
         "aubo": (["shoulder_joint", "upperArm_joint", "foreArm_joint", "wrist1_joint", "wrist2_joint",
                   "wrist3_joint"], [0.0, 0.0, 0.0, 0.0, 0.0, 4.0])}
LEASE_S = 2.0   # the control lease asked for [s]; renewed every LEASE_S / 3 while this script spins


class Hmi:
    """A minimal HMI: status and joint states in; control, scenario, enable and trajectories out."""

    def __init__(self, node):
        self.node = node
        self.status: dict[str, payloads.RobotStatus] = {}
        self.joints: dict[str, JointState] = {}
        self.rejected: list[payloads.Rejection] = []
        self.scenario_pub = node.create_publisher(String, names.SCENARIO, qos.qos_for(names.SCENARIO))
        self.traj_pub = {r: node.create_publisher(JointTrajectory, names.robot_topic(r, "joint_trajectory"),
                                                  qos.STATE_QOS) for r in names.ROBOTS}
        for r in names.ROBOTS:
            node.create_subscription(String, names.robot_topic(r, "status"),
                                     lambda m, r=r: self.status.__setitem__(r, payloads.RobotStatus.from_msg(m)),
                                     qos.LATCHED_QOS)
            node.create_subscription(JointState, names.robot_topic(r, "joint_states"),
                                     lambda m, r=r: self.joints.__setitem__(r, m), qos.STATE_QOS)
        node.create_subscription(String, names.REJECTED,
                                 lambda m: self.rejected.append(payloads.Rejection.from_msg(m)), qos.EVENTS_QOS)
        # The single point of control: a driver takes scenario, enable and motions only from the node holding
        # its lease (stop and disable from anyone). Claim, renew and release are one service per driver.
        self.control = {r: node.create_client(SetParametersAtomically, names.driver_service(r, "claim_control"))
                        for r in names.ROBOTS}
        self.held: dict[str, bool] = dict.fromkeys(names.ROBOTS, False)
        node.create_timer(LEASE_S / 3, self.renew)

    def spin_until(self, cond, timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if cond():
                return True
            rclpy.spin_once(self.node, timeout_sec=0.05)
        return cond()

    def claim(self, robot: str, release: bool = False):
        """Claim (or renew, or release) `robot`'s control: holder = this node's full name, lease_s, release."""
        def prm(name, **value):
            return Parameter(name=name, value=ParameterValue(**value))
        req = SetParametersAtomically.Request(parameters=[
            prm("holder", type=ParameterType.PARAMETER_STRING, string_value=self.node.get_fully_qualified_name()),
            prm("lease_s", type=ParameterType.PARAMETER_DOUBLE, double_value=LEASE_S),
            prm("release", type=ParameterType.PARAMETER_BOOL, bool_value=release)])
        return self.control[robot].call_async(req)

    def renew(self) -> None:
        """Renew the lease before it lapses: a lapsed lease (this script died or stopped spinning) stops and
        disarms the robot."""
        for r in names.ROBOTS:
            if self.held[r]:
                self.claim(r)

    def claim_all(self, release: bool = False) -> str:
        """Claim both drivers' control (release=True: give back what is held); '' or the drivers' refusals
        (a refused claim names the holder)."""
        if not release and not all(c.wait_for_service(timeout_sec=10.0) for c in self.control.values()):
            return "a claim_control service is not available"
        futs = {r: self.claim(r, release) for r in names.ROBOTS if not release or self.held[r]}
        self.spin_until(lambda: all(f.done() for f in futs.values()), 10.0)
        res = {r: f.result().result if f.done() else None for r, f in futs.items()}
        for r, x in res.items():
            self.held[r] = not release and x is not None and x.successful
        return "; ".join(f"{r}: {x.reason if x else 'no answer'}" for r, x in res.items()
                         if x is None or not x.successful)

    def enable(self, robot: str) -> str:
        cli = self.node.create_client(SetBool, names.driver_service(robot, "enable"))
        if not cli.wait_for_service(timeout_sec=10.0):
            return f"{names.absolute(names.driver_service(robot, 'enable'))} is not available"
        fut = cli.call_async(SetBool.Request(data=True))
        self.spin_until(fut.done, 20.0)
        res = fut.result()
        self.node.destroy_client(cli)   # a driver counts the enable clients: leave none behind
        return "" if res is not None and res.success else (res.message if res else "no answer")

    def move(self, robot: str, step: float, duration_s: float = 2.0) -> str:
        want, scale = MOVES[robot]
        js = self.joints[robot]
        q0 = [float(js.position[list(js.name).index(n)]) for n in want]
        q1 = [q + step * k for q, k in zip(q0, scale, strict=True)]
        msg = JointTrajectory(joint_names=want)
        # The stamp is the motion's id in the status, and its age is judged: 0 ("unstamped") is refused.
        msg.header.stamp = self.node.get_clock().now().to_msg()
        for t, q in ((0.0, q0), (duration_s, q1), (2 * duration_s, q0)):
            pt = JointTrajectoryPoint(positions=q)
            pt.time_from_start.sec, pt.time_from_start.nanosec = int(t), int((t % 1) * 1e9)
            msg.points.append(pt)
        cmd = payloads.command_id(msg.header.stamp)
        self.traj_pub[robot].publish(msg)
        done = lambda: (self.status.get(robot) is not None and self.status[robot].last_command == cmd  # noqa: E731
                        and self.status[robot].last_result != "none" and self.status[robot].active_command != cmd)
        if not self.spin_until(done, 4 * duration_s + 20.0):
            return f"{robot}: motion {cmd} did not finish"
        st = self.status[robot]
        return "" if st.last_result == "succeeded" else f"{robot}: {st.last_result}: {st.last_reason}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="interaction", choices=payloads.SCENARIOS)
    ap.add_argument("--step", type=float, default=0.05, help="joint step [rad] (the AUBO's wrist turns 4x this)")
    ap.add_argument("--wait", type=float, default=60.0, help="how long to wait for the drivers to be up [s]")
    a = ap.parse_args(argv)
    rclpy.init()
    node = rclpy.create_node("move_robots", namespace=names.NAMESPACE)
    hmi = Hmi(node)
    try:
        if not hmi.spin_until(lambda: all(r in hmi.status and r in hmi.joints for r in names.ROBOTS), a.wait):
            missing = [f"{r} {what}" for r in names.ROBOTS for what, got in (("status", hmi.status),
                                                                           ("joint states", hmi.joints)) if r not in got]
            print(f"nothing from {', '.join(missing)} within {a.wait:g} s: are both drivers up and active? "
                  f"({', '.join(f'{r}: {hmi.status[r].state} {hmi.status[r].last_reason}' for r in hmi.status)})")
            return 1
        err = hmi.claim_all()
        if err:
            print(f"control refused: {err}")
            return 1
        hmi.scenario_pub.publish(payloads.Scenario(stamp_s=time.time(), scenario=a.scenario).to_msg())
        if not hmi.spin_until(lambda: all(hmi.status[r].scenario == a.scenario for r in names.ROBOTS), 10.0):
            print(f"the drivers did not take scenario {a.scenario}: {[hmi.status[r].scenario for r in names.ROBOTS]}",
                  *[f"rejected: {r.reason}" for r in hmi.rejected], sep="\n")
            return 1
        for robot in names.ROBOTS:
            err = hmi.enable(robot)
            if err:
                print(f"{robot}: enable refused: {err}")
                return 1
            hmi.spin_until(lambda robot=robot: hmi.status[robot].state == "IDLE", 20.0)
            err = hmi.move(robot, a.step)
            if err:
                print(err, *[f"rejected: {r.reason}" for r in hmi.rejected], sep="\n")
                return 1
            print(f"{robot}: moved and back, {hmi.status[robot].last_result}")
        return 0
    finally:
        hmi.claim_all(release=True)   # give control back (the arming stays; a lapsed lease would disarm)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
