"""The sequencer node over real rclpy: it refuses to start without zones, and a run whose drivers never answer
aborts with a clear reason on events/rejected, FAULT on /diagnostics, and not one trajectory sent."""
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import MultiThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from aliquot_msgs_py import names, payloads, qos
from aliquot_planner.nodes.sequencer import Sequencer

pytestmark = pytest.mark.ros


@pytest.fixture
def ctx():
    c = rclpy.Context()
    rclpy.init(context=c)
    try:
        yield c
    finally:
        rclpy.shutdown(context=c)


def _spin_until(ex, cond, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not cond():
        ex.spin_once(timeout_sec=0.05)
    return cond()


def test_no_zones_no_start(ctx, tmp_path):
    node = Sequencer(context=ctx, parameter_overrides=[Parameter("zones_dir", value=str(tmp_path / "none"))])
    try:
        ok, msg = node.start()
        assert not ok and "zones" in msg
        from std_srvs.srv import Trigger

        r = node._srv_pause(Trigger.Request(), Trigger.Response())
        assert not r.success and "not running" in r.message
        r = node._srv_resume(Trigger.Request(), Trigger.Response())
        assert not r.success and "not paused" in r.message
        r = node._srv_stop(Trigger.Request(), Trigger.Response())
        assert r.success and node.abort.is_set()
    finally:
        node.destroy_node()


def test_run_without_drivers_aborts_cleanly(ctx, zones_dir):
    node = Sequencer(context=ctx, parameter_overrides=[Parameter("zones_dir", value=str(zones_dir)),
                                                       Parameter("event_timeout_s", value=0.5)])
    probe = rclpy.create_node("probe", namespace=names.NAMESPACE, context=ctx)
    got = {"rej": [], "traj": 0, "diag": []}
    probe.create_subscription(String, names.REJECTED, lambda m: got["rej"].append(m.data), qos.EVENTS_QOS)
    for r in names.ROBOTS:
        probe.create_subscription(JointTrajectory, names.robot_topic(r, "joint_trajectory"),
                                  lambda m: got.__setitem__("traj", got["traj"] + 1), qos.STATE_QOS)
    probe.create_subscription(DiagnosticArray, names.DIAGNOSTICS,
                              lambda m: got["diag"].extend(s for s in m.status if s.name == "/aliquot/sequencer"),
                              qos.DIAGNOSTICS_QOS)
    ex = MultiThreadedExecutor(num_threads=3, context=ctx)
    ex.add_node(node)
    ex.add_node(probe)
    try:
        _spin_until(ex, lambda: probe.count_subscribers(names.absolute(names.REJECTED)) >= 0, 0.5)
        ok, msg = node.start()
        assert ok, msg
        again, why = node.start()
        assert not again and "already" in why
        assert _spin_until(ex, lambda: node.state == "FAULT" and got["rej"], 10.0)
        rej = payloads.Rejection.from_json(got["rej"][-1])
        assert "status" in rej.reason and "aborted" in rej.reason
        assert _spin_until(ex, lambda: any(s.values and dict((v.key, v.value) for v in s.values)["state"] == "FAULT"
                                           for s in got["diag"]), 3.0)
        assert got["traj"] == 0
    finally:
        ex.shutdown()
        probe.destroy_node()
        node.destroy_node()
