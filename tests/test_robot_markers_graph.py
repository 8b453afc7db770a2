"""Both robots as markers in the bag: the drivers (sim backends), robot_markers, zones_publisher and the
recorder as processes over Fast DDS; both robots move; the bag (rosbag2, MCAP) is read back with rosbags.

robots/markers is in the bag, every marker in frame `cell` beside the zones' markers; each MarkerArray's
links are those of a measured joint state of the same bag (the kinematics of viz.scene), so the cell is
seen moving as it moved; the payload links not carried are deleted; and bad joint states draw nothing."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from aliquot_msgs_py import names
from aliquot_msgs_py.testing import Processes, ros_env, wait_for
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.hmi.commands import CellCommands
from aliquot_planner.hmi.testing import SLOW_MOVE, Probe, start_sim_drivers
from aliquot_planner.recording.topics import typestore
from aliquot_planner.viz import scene

pytestmark = pytest.mark.ros
ROOT = repo_root()
CELL = load_cell_config()
TS = typestore()
ROBOTS = ("delta", "aubo")


def _ends(arr, ns):
    """{link name: its two end points (2, 3)} of one group's SPHERE_LIST markers in a MarkerArray."""
    out = {}
    for m in arr.markers:
        if m.ns == ns and m.type == 7 and m.action == 0:  # SPHERE_LIST, ADD
            out[m.text] = np.array([[p.x, p.y, p.z] for p in m.points])
    return out


def _closest(ends: dict, names_, candidates: list[np.ndarray]) -> float:
    """The least, over candidate link sets (k, 2, 3), of the largest end-point error [m]."""
    mine = np.stack([ends[n] for n in names_])
    return min(float(np.abs(c - mine).max()) for c in candidates)


def test_the_bag_shows_both_robots_moving(tmp_path, zones_dir):
    bag = tmp_path / "bag"
    base = json.loads((zones_dir / "zones.json").read_text())["placement_O_m"]
    with Processes() as procs:
        start_sim_drivers(procs, tmp_path, zones_dir)
        procs.start(["robot_markers", "--ros-args", "-r", "__ns:=/aliquot", "--params-file",
                     str(ROOT / "config" / "robot_markers.yaml"), "-p", f"zones_dir:={zones_dir}"],
                    env=ros_env(), log=tmp_path / "robot_markers.log")
        procs.start(["zones_publisher", "--ros-args", "-r", "__ns:=/aliquot", "-p", f"artifact_dir:={zones_dir}"],
                    env=ros_env(), log=tmp_path / "zones_publisher.log")
        rec = procs.start(["recorder", "--ros-args", "--params-file", str(ROOT / "config" / "recorder.yaml"),
                           "-p", f"bag_path:={bag}"], env=ros_env(), log=tmp_path / "recorder.log", cwd=ROOT)
        probe = Probe()
        try:
            logs = lambda: "\n".join(f.read_text()[-1500:] for f in tmp_path.glob("*.log"))  # noqa: E731
            assert probe.until(lambda: all(probe.state(r) == "DISABLED" for r in ROBOTS), 40), logs()

            def recording(topic):
                log = tmp_path / "recorder.log"
                return log.exists() and f"recording {names.absolute(topic)} " in log.read_text()

            assert wait_for(lambda: all(recording(t) for t in (names.ROBOT_MARKERS, names.ZONES_MARKERS,
                                                                names.DELTA_JOINT_STATES, names.AUBO_JOINT_STATES)),
                            40, spin=probe.spin), logs()
            cmd = CellCommands(probe.node)
            assert cmd.enable().ok
            assert cmd.scenario("dosing").ok  # the robots apart: no separation question
            assert probe.claim()[0]
            for r in ROBOTS:
                probe.move(r, SLOW_MOVE[r], 2.0)
            assert probe.until(lambda: all(probe.status[r].last_result == "succeeded" for r in ROBOTS), 20), \
                probe.status
            probe.until(lambda: False, 0.5)
            assert probe.release()[0]
            assert procs.stop(rec, timeout=15) == 0
        finally:
            probe.close()

    with Reader(bag) as r:
        msgs = [(c.topic, TS.deserialize_cdr(raw, c.msgtype)) for c, _t, raw in r.messages()]
    by = lambda topic: [m for tp, m in msgs if tp == names.absolute(topic)]  # noqa: E731
    arrays, zones = by(names.ROBOT_MARKERS), by(names.ZONES_MARKERS)
    assert len(arrays) >= 10 and len(zones) >= 1
    assert {m.header.frame_id for a in arrays + zones for m in a.markers} == {names.FRAME_CELL}

    delta_q = [np.array(m.position) for m in by(names.DELTA_JOINT_STATES)]
    aubo_q = [np.array(m.position) for m in by(names.AUBO_JOINT_STATES)]
    delta_sets = [scene.delta_links(q, CELL).axes for q in delta_q]
    aubo_sets = [scene.aubo_links(q, CELL, base).axes for q in aubo_q]
    tips = []
    # the first ones may come before one robot's joint states do; from the first with both, every one has both
    first = next(i for i, a in enumerate(arrays) if _ends(a, "aubo") and _ends(a, "delta"))
    both = arrays[first:]
    assert len(both) >= 10
    exact = 0
    for a in both:
        d, au, pl = _ends(a, "delta"), _ends(a, "aubo"), _ends(a, "payload")
        assert set(d) == set(scene.dk.LINK_NAMES) and set(au) == set(scene.ak.LINK_NAMES)
        assert set(pl) == {"gripper"}
        # the links of a joint state the bag holds: exactly (1e-6 m), or, for a state the recorder did not get
        # (joint states are keep-last 10 at 50 Hz: a loaded recorder may miss one), one of its neighbours on
        # the straight joint-space move (< 5 mm, a fifth of the tool's travel)
        err_d = _closest(d, scene.dk.LINK_NAMES, delta_sets)
        err_a = _closest({**au, **pl}, scene.ak.LINK_NAMES + ("gripper",), aubo_sets)
        assert err_d < 5e-3 and err_a < 5e-3, (err_d, err_a)
        exact += err_d < 1e-6 and err_a < 1e-6
        deleted = {(m.ns, m.id) for m in a.markers if m.action == 2}
        assert deleted == {("payload", i) for i in (2, 3, 4, 5)}  # tube and rack, not carried
        tips.append(d["tool"][1])
        # every cylinder sits between its caps
        for m in a.markers:
            if m.type == 3:  # CYLINDER
                ends = (d | au | pl)[m.text]
                assert np.allclose([m.pose.position.x, m.pose.position.y, m.pose.position.z], ends.mean(axis=0),
                                   atol=1e-9)
                assert m.scale.z == pytest.approx(float(np.linalg.norm(ends[1] - ends[0])), abs=1e-6)
    assert exact >= len(both) // 2, (exact, len(both))
    tips = np.array(tips)
    # the delta's tool moved in the bag: SLOW_MOVE (+0.08 rad on every drive) lifts it 7.7 mm at the sim's start
    # pose (its furthest from where it started: a motion may come back)
    assert np.max(np.linalg.norm(tips - tips[0], axis=1)) > 0.005
    assert len({tuple(np.round(t, 4)) for t in tips}) >= 5          # through poses between, as it moved
    assert not any(math.isnan(x) for t in tips for x in t)


def test_bad_joint_states_draw_nothing_and_the_payload_follows_the_status(zones_dir):
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from aliquot_msgs_py import payloads
    from aliquot_planner.nodes.robot_markers import RobotMarkers

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = RobotMarkers(context=ctx, parameter_overrides=[rclpy.parameter.Parameter("zones_dir",
                                                                                     value=str(zones_dir))])
    sent = []
    node.pub.publish = sent.append  # the message as it would go on the wire
    try:
        bad = JointState(name=list(scene.DELTA_JOINTS), position=[0.1, math.nan, 0.2])
        node._on_js("delta", scene.DELTA_JOINTS, bad)
        node._on_js("delta", scene.DELTA_JOINTS, JointState(name=["theta1"], position=[0.1]))
        node.publish()
        assert node.bad_samples == 2 and sent == []
        q = [-2.3562, 0.6, -0.5, 0.0, 0.0, 0.0]
        node._on_js("aubo", scene.AUBO_JOINTS, JointState(name=list(scene.AUBO_JOINTS), position=q))
        node._on_aubo_status(String(data=payloads.RobotStatus(robot="aubo", stamp_s=1.0, state="IDLE", enabled=True,
                                                              connected=True, carrying="tube").to_json()))
        node.publish()
        node.publish()  # nothing new: nothing sent
        assert len(sent) == 1
        marks = {(m.ns, m.id): m for m in sent[0].markers}
        assert {k for k, m in marks.items() if m.action == 0 and k[0] == "payload"} == {("payload", i)
                                                                                       for i in range(4)}
        assert {k for k, m in marks.items() if m.action == 2} == {("payload", 4), ("payload", 5)}
        assert marks[("payload", 3)].text == "tube"
        assert {m.ns for m in sent[0].markers} == {"aubo", "payload"}  # no delta joints yet: no delta drawn
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
