"""The recorder and the simulated vision over real Fast DDS: record, SIGINT → complete bag read by rosbags
and by mcap; SIGKILL → at most 1 s lost, the unfinished bag streams and recovers."""
import os
import signal
import time
from pathlib import Path

import pytest
import rclpy
from geometry_msgs.msg import PointStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.executors import SingleThreadedExecutor
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from aliquot_msgs_py import names, payloads
from aliquot_msgs_py.qos import EVENTS_QOS, LATCHED_QOS, STATE_QOS
from aliquot_msgs_py.testing import Processes, wait_for
from aliquot_planner.config import load_cell_config
from aliquot_planner.recording import recover
from aliquot_planner.recording.topics import typestore

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
TS = typestore()


@pytest.fixture
def node():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    n = rclpy.create_node("bag_test", namespace=names.NAMESPACE, context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(n)
    n.executor_for_test = ex
    try:
        yield n
    finally:
        ex.shutdown()
        n.destroy_node()
        rclpy.shutdown(context=ctx)


def _spin(n, dt=0.02):
    n.executor_for_test.spin_once(timeout_sec=dt)


def _recorder(procs, bag, tmp_path, *extra):
    return procs.start(["recorder", "--ros-args", "--params-file", str(ROOT / "config/recorder.yaml"),
                        "-p", f"bag_path:={bag}", *extra], log=tmp_path / "recorder.log", cwd=ROOT)


def _recording(tmp_path, topic):
    """The recorder logged its subscription to topic (a SIGKILLed process elsewhere in the run can leave a
    stale match in DDS discovery for its lease time, so the publisher's match count alone is no proof)."""
    log = tmp_path / "recorder.log"
    return log.exists() and f"recording {names.absolute(topic)} " in log.read_text()


Q0 = [0.0] * 6   # flange normal (0, -1, 0): the tube mouth is gripper_length_m along -y, grip_below_mouth_m above P
_PAYLOAD = load_cell_config().aubo.payload   # the vision reads the same (cell.yaml aubo.payload)


def _status(state, mouth):
    """An AUBO status whose held tube's mouth is at `mouth` (pose_m = flange centre P, Q0 joints)."""
    pose = [mouth[0], mouth[1] + _PAYLOAD.gripper_length_m, mouth[2] - _PAYLOAD.grip_below_mouth_m]
    return payloads.RobotStatus(robot="aubo", stamp_s=time.time(), state=state, enabled=True, connected=True,
                                joint_names=[f"j{k}" for k in range(6)], joint_positions_rad=Q0, pose_m=pose).to_msg()


def test_record_sigint_read_by_rosbags_and_mcap(node, tmp_path):
    bag = tmp_path / "bag"
    photo = [float(x) for x in load_cell_config().raw["layout"]["photo_point_m"]]
    scenario = node.create_publisher(String, names.SCENARIO, LATCHED_QOS)
    events = node.create_publisher(String, names.TIP_INSTALLED, EVENTS_QOS)
    joints = node.create_publisher(JointState, names.AUBO_JOINT_STATES, STATE_QOS)
    status = node.create_publisher(String, names.AUBO_STATUS, LATCHED_QOS)
    seen = []
    node.create_subscription(String, names.TUBE_PHOTOGRAPHED, lambda m: seen.append(m.data), EVENTS_QOS)
    # Latched before the recorder exists: transient local must bring it into the bag.
    scen = payloads.Scenario(stamp_s=time.time(), scenario="home").to_msg()
    scenario.publish(scen)
    status.publish(_status("MOVING", [photo[0], photo[1] - 0.2, photo[2]]))
    with Processes() as procs:
        rec = _recorder(procs, bag, tmp_path)
        procs.start(["sim_vision", "--ros-args", "--params-file", str(ROOT / "config/sim_vision.yaml"),
                     "-p", "seed:=7"], log=tmp_path / "vision.log", cwd=ROOT)
        for pub, topic in ((events, names.TIP_INSTALLED), (joints, names.AUBO_JOINT_STATES), (status, names.AUBO_STATUS)):
            assert wait_for(lambda p=pub, tp=topic: p.get_subscription_count() >= 1 and _recording(tmp_path, tp), 20,
                            spin=lambda: _spin(node)), (tmp_path / "recorder.log").read_text()
        assert wait_for(lambda: status.get_subscription_count() >= 2, 20, spin=lambda: _spin(node))
        assert wait_for(lambda: len(node.get_publishers_info_by_topic(names.absolute(names.TUBE_PHOTOGRAPHED))) > 0
                        and _recording(tmp_path, names.TUBE_PHOTOGRAPHED), 20, spin=lambda: _spin(node))
        sent = []
        for i in range(10):
            m = payloads.TipInstalled(stamp_s=time.time(), position_m=[0.15, 0.45, -0.95], tip_id=f"tip{i}").to_msg()
            events.publish(m)
            sent.append(m.data)
            js = JointState(name=[f"j{k}" for k in range(6)], position=[0.1 * i] * 6)
            js.header.frame_id = "aubo_base"
            joints.publish(js)
            _spin(node, 0.01)
        # A topic outside the cell's table, appearing late, is found by discovery; a volatile publisher on a
        # topic the table declares latched makes the recorder widen its subscription.
        late = node.create_publisher(String, "extra/late", EVENTS_QOS)
        point = node.create_publisher(PointStamped, names.INTERACTION_POINT, STATE_QOS)
        for pub, topic in ((late, "extra/late"), (point, names.INTERACTION_POINT)):
            assert wait_for(lambda p=pub, tp=topic: p.get_subscription_count() >= 1 and _recording(tmp_path, tp), 20,
                            spin=lambda: _spin(node)), (tmp_path / "recorder.log").read_text()
        late.publish(String(data="late"))
        pt = PointStamped()
        pt.header.frame_id, pt.point.y = "cell", 0.288
        point.publish(pt)
        status.publish(_status("IDLE", photo))        # the AUBO holds a tube at the photo point
        assert wait_for(lambda: len(seen) == 1, 10, spin=lambda: _spin(node))
        status.publish(_status("IDLE", photo))        # same arrival: no second photograph
        wait_for(lambda: False, 0.5, spin=lambda: _spin(node))
        assert len(seen) == 1
        photo_ev = payloads.decode(seen[0])
        assert photo_ev.tube_id == "T0001" and photo_ev.photo_point_m == pytest.approx(photo, abs=1e-9)
        assert procs.stop(rec, timeout=10) == 0
    assert recover.is_complete(bag)
    with Reader(bag) as r:
        conns = {c.topic: c for c in r.connections}
        msgs = [(c.topic, t, TS.deserialize_cdr(raw, c.msgtype)) for c, t, raw in r.messages()]
    by = lambda topic: [m for tp, _t, m in msgs if tp == names.absolute(topic)]  # noqa: E731
    assert [m.data for m in by(names.TIP_INSTALLED)] == sent
    assert [m.data for m in by(names.SCENARIO)] == [scen.data]
    assert [list(m.position) for m in by(names.AUBO_JOINT_STATES)] == [[0.1 * i] * 6 for i in range(10)]
    assert by(names.AUBO_JOINT_STATES)[0].header.frame_id == "aubo_base"
    assert [m.data for m in by(names.TUBE_PHOTOGRAPHED)] == seen
    assert len(by(names.AUBO_STATUS)) == 3
    assert [m.data for m in by("extra/late")] == ["late"]
    assert [(m.header.frame_id, m.point.y) for m in by(names.INTERACTION_POINT)] == [("cell", 0.288)]
    assert conns[names.absolute(names.INTERACTION_POINT)].ext.offered_qos_profiles[0].durability.name == "VOLATILE"
    assert "re-subscribing" in (tmp_path / "recorder.log").read_text()
    assert conns[names.absolute(names.SCENARIO)].ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
    assert conns[names.absolute(names.TIP_INSTALLED)].ext.offered_qos_profiles[0].durability.name == "VOLATILE"
    assert names.DIAGNOSTICS in conns
    # Independently: mcap + mcap-ros2-support decode the same messages.
    with (bag / "bag.mcap").open("rb") as f:
        dec = [(ch.topic, m.log_time) for _s, ch, m, _d in
               make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(log_time_order=True)]
    assert sorted(dec) == sorted((tp, t) for tp, t, _m in msgs)


def test_sigkill_loses_at_most_one_second(node, tmp_path):
    bag = tmp_path / "killed"
    pub = node.create_publisher(String, names.REJECTED, EVENTS_QOS)
    with Processes() as procs:
        rec = _recorder(procs, bag, tmp_path)
        assert wait_for(lambda: pub.get_subscription_count() >= 1 and _recording(tmp_path, names.REJECTED), 20,
                        spin=lambda: _spin(node)), (tmp_path / "recorder.log").read_text()
        sent: list[tuple[float, str]] = []
        t_end = time.monotonic() + 3.0
        i = 0
        while time.monotonic() < t_end:
            m = payloads.Rejection(stamp_s=time.time(), node="t", topic="x", reason=f"r{i}").to_msg()
            pub.publish(m)
            sent.append((time.monotonic(), m.data))
            i += 1
            _spin(node, 0.05)
        os.killpg(rec.pid, signal.SIGKILL)
        t_kill = time.monotonic()
        rec.wait(5)
    assert not recover.is_complete(bag)
    got = [m.raw for m in recover.stream(bag) if m.topic == names.absolute(names.REJECTED)]
    texts = [TS.deserialize_cdr(raw, "std_msgs/msg/String").data for raw in got]
    must = [d for t, d in sent if t <= t_kill - 1.0]
    assert len(must) > 10
    assert texts[:len(must)] == must, f"lost {len(must) - len(texts)} of the messages older than 1 s"
    assert texts == [d for _t, d in sent[:len(texts)]]      # in order, nothing invented
    counts = recover.recover(bag, tmp_path / "fixed")
    with Reader(tmp_path / "fixed") as r:
        assert r.message_count == sum(counts.values())
        assert [TS.deserialize_cdr(raw, c.msgtype).data for c, _t, raw in r.messages()
                if c.topic == names.absolute(names.REJECTED)] == texts
