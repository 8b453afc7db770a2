"""`aliquot bag report` on a real bag of a known run: its numbers equal those computed here from the schedule."""
import json
import shutil

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from aliquot_msgs_py import names, payloads
from aliquot_planner.analysis import bagio, crosscheck, report
from aliquot_planner.analysis import cycles as cycles_mod
from aliquot_planner.analysis import events as events_mod
from aliquot_planner.cli.main import main as aliquot
from aliquot_planner.recording.topics import typestore
from aliquot_planner.recording.writer import BagWriter

TS = typestore()
T0 = 1_700_000_000.0            # ROS time of the bag's first message [s]
PHOTO = [0.0, 0.5, -0.95]
ABS = names.absolute

# (t, state, command, pose y) per robot: the schedule of three tubes.
AUBO = [(0.0, "MOVING", "a1", 0.30), (1.0, "IDLE", None, 0.50), (4.0, "MOVING", "a2", 0.45),
        (6.0, "IDLE", None, -0.40), (6.5, "MOVING", "a3", 0.2), (8.0, "IDLE", None, 0.50),
        (9.0, "MOVING", "a4", 0.40), (11.0, "MOVING", "a5", 0.30), (12.5, "IDLE", None, -0.40),
        (13.0, "MOVING", "a6", 0.1), (14.5, "IDLE", None, 0.50), (16.0, "MOVING", "a7", 0.4), (17.5, "IDLE", None, -0.4)]
DELTA = [(0.0, "IDLE", None, 0.45), (1.5, "MOVING", "d1", 0.50), (3.0, "IDLE", None, 0.50),
         (3.2, "MOVING", "d2", 0.50), (5.0, "MOVING", "d3", 0.0), (7.0, "IDLE", None, -0.2),
         (9.5, "MOVING", "d4", 0.35), (12.0, "IDLE", None, 0.35), (15.0, "FAULT", None, 0.35),
         (16.5, "IDLE", None, 0.35), (17.0, "MOVING", "d5", 0.2), (18.25, "IDLE", None, 0.2)]
TUBES = [(1.0, "A", 3, 5e-7), (8.0, "B", 2, 2.5e-7), (14.5, "C", 4, 2e-7)]
RELEASED = [(6.5, "A"), (13.0, "B")]       # C is never released in this bag
PLANS = [(1.1, "A", "photo", None, PHOTO, 3.0, 0.0), (8.1, "B", "stop", "calculated", [0.0, 0.35, -0.95], 11.5, 2.0),
         (14.6, "C", "motion", "calculated+motion", [0.0, 0.30, -0.95], 16.0, 4.0)]


def _status(robot, t, state, cmd, y, extra=None):
    return payloads.RobotStatus(robot=robot, stamp_s=T0 + t, state=state, enabled=True, connected=True,
                                pose_m=[0.0, y, -0.95], active_command=cmd,
                                fault="drive alarm 21" if state == "FAULT" else None, extra=extra or {}).to_json()


def _string(text):
    return TS.serialize_cdr(TS.types["std_msgs/msg/String"](data=text), "std_msgs/msg/String")


def _diag(t, level, name, message, values):
    T = TS.types
    st = T["diagnostic_msgs/msg/DiagnosticStatus"](
        level=level, name=name, message=message, hardware_id="",
        values=[T["diagnostic_msgs/msg/KeyValue"](key=k, value=v) for k, v in values.items()])
    stamp = T["builtin_interfaces/msg/Time"](sec=int(T0 + t), nanosec=0)
    hdr = T["std_msgs/msg/Header"](stamp=stamp, frame_id="")
    msg = T["diagnostic_msgs/msg/DiagnosticArray"](header=hdr, status=[st])
    return TS.serialize_cdr(msg, "diagnostic_msgs/msg/DiagnosticArray")


def _joint_state(t, q):
    T = TS.types
    hdr = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=int(T0 + t), nanosec=0), frame_id="cell")
    msg = T["sensor_msgs/msg/JointState"](header=hdr, name=["theta1", "theta2", "theta3"],
                                          position=np.array(q, dtype=np.float64), velocity=np.zeros(0),
                                          effort=np.zeros(0))
    return TS.serialize_cdr(msg, "sensor_msgs/msg/JointState")


def write_run(path, close=True):
    """The schedule above as a real bag: CDR messages, types from the Jazzy store."""
    msgs = []
    for robot, sched in (("aubo", AUBO), ("delta", DELTA)):
        for t, state, cmd, y in sched:
            extra = {"guard": {"margin_m": 0.031}} if (robot, t) == ("aubo", 4.0) else None
            msgs.append((t, ABS(names.robot_topic(robot, "status")), _string(_status(robot, t, state, cmd, y, extra))))
    for t, tube, n, vol in TUBES:
        msgs.append((t, ABS(names.TUBE_PHOTOGRAPHED), _string(payloads.TubePhotographed(
            tube_id=tube, stamp_s=T0 + t, levels_m=[0.08, 0.05], aliquot_count=n, aliquot_volume_m3=vol).to_json())))
    for t, tube, mode, strategy, point, t_meet, delay in PLANS:
        msgs.append((t, ABS(names.INTERACTION_PLAN), _string(payloads.InteractionPlan(
            stamp_s=T0 + t, tube_id=tube, mode=mode, t_meet_s=T0 + t_meet, point_m=point, predicted_delay_s=delay,
            saved_s=0.5, peak_speed_mps=0.0375, inputs={"strategy": strategy} if strategy else {}).to_json())))
    for t in (2.5, 9.2):
        msgs.append((t, ABS(names.TIP_INSTALLED), _string(payloads.TipInstalled(
            stamp_s=T0 + t, position_m=[0.15, 0.45, -0.95]).to_json())))
    msgs.append((9.0, ABS(names.REJECTED), _string(payloads.Rejection(
        stamp_s=T0 + 9.0, node="/aliquot/aubo_driver", topic="aubo/joint_trajectory", reason="NaN in point 3").to_json())))
    msgs.append((9.5, ABS(names.AUBO_STATUS), _string('{"schema": "aliquot/RobotStatus/1", "robot": "aubo"')))
    msgs.append((2.0, names.DIAGNOSTICS, _diag(2.0, 0, "/aliquot/delta_driver", "ok", {"zone_margin_m": "0.042"})))
    msgs.append((10.0, names.DIAGNOSTICS, _diag(10.0, 2, "/aliquot/aubo_driver", "link lost", {})))
    msgs.append((13.0, names.DIAGNOSTICS, _diag(13.0, 0, "/aliquot/aubo_driver", "ok", {"zone_margin_m": "0.027"})))
    for t, tube in RELEASED:      # the sequencer's cycle-end marks (Table 2's cycle: photograph -> release)
        msgs.append((t, names.DIAGNOSTICS, _diag(t, 0, cycles_mod.MARK_STATUS, f"aubo_released tube {tube}",
                                                 {"mark": "aubo_released", "tube": "0", "tube_id": tube})))
    for k in range(19):
        msgs.append((k * 1.0, ABS(names.DELTA_JOINT_STATES), _joint_state(k, [0.1 * k, 0.2, 0.3])))
    msgs.sort(key=lambda m: m[0])
    w = BagWriter(path, fsync=False)
    types = {ABS(names.DELTA_JOINT_STATES): "sensor_msgs/msg/JointState", names.DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray"}
    for t, topic, raw in msgs:
        if w.connection(topic) is None:
            w.add_topic(topic, types.get(topic, "std_msgs/msg/String"), [])
        w.write(topic, int(round((T0 + t) * 1e9)), raw)
    if close:
        w.close()
    else:
        w.flush()
    return len(msgs)


def _state_at(sched, t):
    cur = None
    for ts, state, _c, _y in sched:
        if ts <= t:
            cur = state
    return cur


def _time_in(sched, state, a, b, dt=1e-3):
    """Time spent in `state` during [a, b), by sampling (independent of the report's segment arithmetic)."""
    ts = np.arange(a, b, dt) + dt / 2
    return float(sum(dt for t in ts if _state_at(sched, t) == state))


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    base = tmp_path_factory.mktemp("report")
    n = write_run(base / "bag")
    return base, n


def test_report_numbers_match_the_schedule(run):
    base, n = run
    assert aliquot(["bag", "report", str(base / "bag"), "--out", str(base / "out")]) == 0
    rep = json.loads((base / "out" / "report.json").read_text())
    assert rep["complete"] and rep["messages"] == n
    cs = rep["cycles"]
    assert [c["tube_id"] for c in cs] == ["A", "B", "C"]
    bounds = [(1.0, 8.0, True), (8.0, 14.5, True), (14.5, 18.25, False)]   # last: the end of d5, the last motion
    for c, (a, b, closed) in zip(cs, bounds, strict=True):
        assert c["t_start"] == pytest.approx(a, abs=1e-6) and c["t_end"] == pytest.approx(b, abs=1e-6)
        assert c["closed"] is closed and c["period_s"] == pytest.approx(b - a, abs=1e-6)
        for robot, sched in (("aubo", AUBO), ("delta", DELTA)):
            r = c["robots"][robot]
            assert r["moving_s"] == pytest.approx(_time_in(sched, "MOVING", a, b), abs=5e-3)
            assert r["wait_s"] == pytest.approx(_time_in(sched, "IDLE", a, b), abs=5e-3)
            assert r["fault_s"] == pytest.approx(_time_in(sched, "FAULT", a, b), abs=5e-3)
    assert [c["cycle_time_s"] for c in cs] == [pytest.approx(5.5), pytest.approx(5.0), None]
    assert [c["mode"] for c in cs] == ["photo", "stop", "motion"]
    assert [c["strategy"] for c in cs] == ["photo", "calculated", "calculated+motion"]
    assert cs[1]["point_m"] == [0.0, 0.35, -0.95] and cs[1]["predicted_delay_s"] == 2.0
    assert cs[1]["t_meet_s"] == pytest.approx(T0 + 11.5)
    assert [c["aliquot_count"] for c in cs] == [3, 2, 4]
    assert cs[0]["robots"]["aubo"]["motions"] == 2 and cs[1]["robots"]["aubo"]["motions"] == 3
    assert cs[1]["robots"]["delta"]["motions"] == 1
    assert cs[0]["robots"]["aubo"]["longest_wait_s"] == pytest.approx(3.0)
    # Margins: diagnostics 0.042 (t=2) and status extra 0.031 (t=4) in cycle 1; 0.027 (t=13) in cycle 2.
    assert cs[0]["min_zone_margin_m"] == pytest.approx(0.031)
    assert cs[0]["robots"]["aubo"]["min_zone_margin_m"] == pytest.approx(0.031)
    assert cs[1]["min_zone_margin_m"] == pytest.approx(0.027) and cs[2]["min_zone_margin_m"] is None
    assert rep["min_zone_margin_m"] == {"/aliquot/aubo_driver": pytest.approx(0.027),
                                   "/aliquot/delta_driver": pytest.approx(0.042), "aubo": pytest.approx(0.031)}
    # Faults: rejection (9.0) and diagnostics error (10.0) in cycle 2; the delta FAULT (15.0) in cycle 3.
    assert [(f["kind"], f["t"]) for f in cs[1]["faults"]] == [("rejected", 9.0), ("diagnostics", 10.0)]
    assert [(f["kind"], f["reason"]) for f in cs[2]["faults"]] == [("fault", "drive alarm 21")]
    assert [c["tips"] for c in cs] == [1, 1, 0]
    assert len(rep["decode_errors"]) == 1 and rep["decode_errors"][0]["topic"] == ABS(names.AUBO_STATUS)
    # Per strategy: the cycle is photograph -> release; open windows are not in the period means.
    s = rep["summary"]
    assert s["photo"]["mean_cycle_s"] == pytest.approx(5.5) and s["calculated"]["mean_cycle_s"] == pytest.approx(5.0)
    assert s["photo"]["mean_period_s"] == pytest.approx(7.0) and s["calculated"]["mean_period_s"] == pytest.approx(6.5)
    assert s["photo"]["tubes_per_hour"] == pytest.approx(3600 / 7.0)
    assert s["calculated+motion"]["closed_cycles"] == 0 and s["calculated+motion"]["mean_cycle_s"] is None
    assert s["calculated+motion"]["tubes_per_hour"] is None
    # Figures and the markdown exist and are what they claim.
    for name in rep["figures"]:
        assert (base / "out" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert {f.split("_")[0] for f in rep["figures"]} == {"timeline", "interaction"} and len(rep["figures"]) == 6
    md = (base / "out" / "report.md").read_text()
    assert "| 2 | B | calculated | stop | (0.000, 0.350, -0.950) | 2.00 | 5.00 | 6.50 |" in md


def test_bag_read_independently_with_mcap(run):
    base, n = run
    counts = {}
    with (base / "bag" / "bag.mcap").open("rb") as f:
        for _s, ch, _m, dec in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            counts[ch.topic] = counts.get(ch.topic, 0) + 1
            if ch.topic == ABS(names.TUBE_PHOTOGRAPHED):
                assert payloads.decode(dec.data).tube_id in "ABC"
    assert sum(counts.values()) == n
    data = bagio.load(base / "bag")
    assert {t: i["count"] for t, i in data.topics.items()} == counts
    # The cross-check the end-to-end test runs on the demo's bag agrees with this report...
    rep = json.loads((base / "out" / "report.json").read_text())
    ind = crosscheck.read(base / "bag")
    assert [t for t, _ in ind.photos] == pytest.approx([1.0, 8.0, 14.5])
    assert crosscheck.compare(rep, ind) == []
    # ...and notices a report that does not match its bag.
    rep["cycles"][0]["period_s"] += 0.1
    rep["cycles"][1]["robots"]["aubo"]["wait_s"] -= 0.2
    assert len(crosscheck.compare(rep, ind)) == 2


def test_labels_name_the_strategies(run):
    base, _n = run
    rep, _cs, _tl = report.analyse(base / "bag", labels={"A": "photo@4s", "B": "stop@4s"})
    assert [c["strategy"] for c in rep["cycles"]] == ["photo@4s", "stop@4s", "calculated+motion"]


def test_unfinished_bag_is_reported_from_its_flushed_part(run, tmp_path):
    base, n = run
    write_run(tmp_path / "live", close=False)          # flushed, never closed: what SIGKILL leaves
    shutil.copytree(tmp_path / "live", tmp_path / "killed")
    (tmp_path / "killed" / "live.mcap").rename(tmp_path / "killed" / "killed.mcap")
    rep, _cs, _tl = report.analyse(tmp_path / "killed")
    full = json.loads((base / "out" / "report.json").read_text())
    assert rep["complete"] is False and rep["messages"] == n
    assert [c["period_s"] for c in rep["cycles"]] == pytest.approx([c["period_s"] for c in full["cycles"]])


def test_aubo_track_from_joint_states(tmp_path):
    """With a zones artifact's base O, the AUBO's curve comes from its joint states through the kinematics."""
    from aliquot_planner.analysis import tracks
    from aliquot_planner.config import load_cell_config
    from aliquot_planner.kinematics.aubo import JOINT_NAMES

    g = load_cell_config().aubo
    base = [-0.35, 0.05, -1.10]
    (tmp_path / "zones").mkdir()
    (tmp_path / "zones" / "zones.json").write_text(json.dumps({"placement_O_m": base}))
    T = TS.types
    w = BagWriter(tmp_path / "bag", fsync=False)
    w.add_topic(ABS(names.AUBO_JOINT_STATES), "sensor_msgs/msg/JointState", [])
    for k in range(3):   # joints listed in reverse order: the track must reorder them by name
        msg = T["sensor_msgs/msg/JointState"](
            header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=k, nanosec=0), frame_id="aubo_base"),
            name=list(reversed(JOINT_NAMES)), position=np.zeros(6), velocity=np.zeros(0), effort=np.zeros(0))
        w.write(ABS(names.AUBO_JOINT_STATES), int((T0 + k) * 1e9), TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    w.close()
    data = bagio.load(tmp_path / "bag")
    from aliquot_planner.analysis.events import timeline
    trk, src = tracks.tracks(data, timeline(data), tmp_path / "zones", g)
    assert src["aubo"] == "joint_states+fk" and len(trk["aubo"]) == 3
    # q = 0 by hand (Eqs. 10-15): P = O + (L2 + L3, -(L1 - L3b + L5 + L6), L0 - L4).
    want = [base[0] + g.L2 + g.L3, base[1] - (g.L1 - g.L3b + g.L5 + g.L6), base[2] + g.L0 - g.L4]
    assert [t for t, _p in trk["aubo"]] == pytest.approx([0.0, 1.0, 2.0])
    assert trk["aubo"][1][1] == pytest.approx(want, abs=1e-12)
    _trk, src = tracks.tracks(data, timeline(data), tmp_path / "nozones", g)
    assert src["aubo"] == "status"


# ------------------------------------------------------------- motion names, the margin column, the colours
def _js_named(t, robot, q):
    from aliquot_planner.kinematics import aubo as ak

    T = TS.types
    sec = int(np.floor(T0 + t))
    stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((T0 + t - sec) * 1e9)))
    jn = ["theta1", "theta2", "theta3"] if robot == "delta" else list(ak.JOINT_NAMES)
    msg = T["sensor_msgs/msg/JointState"](header=T["std_msgs/msg/Header"](stamp=stamp, frame_id="cell"), name=jn,
                                          position=np.asarray(q, np.float64), velocity=np.zeros(0), effort=np.zeros(0))
    return TS.serialize_cdr(msg, "sensor_msgs/msg/JointState")


def test_motions_are_named_by_their_cycle_step_and_the_margin_is_the_least_gap(tmp_path):
    """Two cycles; the sequencer named its motions (`/aliquot/sequencer: motion`); both robots' joint states give
    the least gap between them, per cycle (the min margin column), the same as the monitor's core computes."""
    from aliquot_planner.analysis import figures
    from aliquot_planner.cell import joints
    from aliquot_planner.cell.contact import ClearanceModel
    from aliquot_planner.cell.params import CycleParams
    from aliquot_planner.config import load_cell_config
    from aliquot_planner.kinematics import delta as dk

    cell = load_cell_config()
    base = np.array([-0.25, 0.0, -1.13])
    p = CycleParams(aubo_base_m=tuple(base), gripper_offset_m=cell.aubo.payload.gripper_length_m,
                    grip_below_mouth_m=cell.aubo.payload.grip_below_mouth_m)
    qa = joints.aubo_joints(np.array([[0.05, 0.25, -0.85]]), np.zeros(1), cell, p, None)[0]
    tips = {1: [0.30, 0.25, -0.85], 2: [0.20, 0.25, -0.85]}          # cycle 2 nearer the held tube
    qd = {k: dk.ik(np.array(v) + [0, 0, cell.delta.tool_length], cell.delta)[0] for k, v in tips.items()}
    model = ClearanceModel(cell, base)
    want = {k: float(model.evaluate(qd[k][None], qa[None], "tube").least[0]) for k in qd}
    ids = {"d1": f"{int(T0) + 1}.000000000", "a1": f"{int(T0) + 1}.500000000", "d2": f"{int(T0) + 3}.000000000"}
    msgs = [(0.0, ABS(names.SCENARIO), _string(payloads.Scenario(stamp_s=T0, scenario="interaction",
                                                                 aubo_carrying="tube").to_json()))]
    for t, tube in ((1.0, "A"), (3.0, "B")):
        msgs.append((t, ABS(names.TUBE_PHOTOGRAPHED), _string(payloads.TubePhotographed(
            tube_id=tube, stamp_s=T0 + t, levels_m=[0.08, 0.05], aliquot_count=1, aliquot_volume_m3=1e-7).to_json())))
    for t, robot, state, cmd in ((0.5, "delta", "IDLE", None), (1.2, "delta", "MOVING", "d1"),
                                 (1.4, "aubo", "MOVING", "a1"), (2.0, "delta", "IDLE", None),
                                 (2.5, "aubo", "IDLE", None), (3.2, "delta", "MOVING", "d2"),
                                 (3.8, "delta", "IDLE", None)):
        msgs.append((t, ABS(names.robot_topic(robot, "status")), _string(payloads.RobotStatus(
            robot=robot, stamp_s=T0 + t, state=state, enabled=True, connected=True, pose_m=[0.0, 0.2, -0.85],
            active_command=ids.get(cmd)).to_json())))
    for cmd, robot, name in (("d1", "delta", "to_meeting_point"), ("a1", "aubo", "turn_and_along_line"),
                             ("d2", "delta", "to_small_tubes")):
        t = float(ids[cmd].split(".")[0]) - T0 + float("0." + ids[cmd].split(".")[1])
        msgs.append((t, names.DIAGNOSTICS, _diag(t, 0, events_mod.MOTION_DIAG, f"{robot} {name}",
                                                 {"robot": robot, "command": ids[cmd], "name": name})))
    for k in range(200):
        t = 0.02 * k
        msgs.append((t, ABS(names.DELTA_JOINT_STATES), _js_named(t, "delta", qd[1 if t < 3.0 else 2])))
    for k in range(80):
        t = 0.05 * k + 0.01
        msgs.append((t, ABS(names.AUBO_JOINT_STATES), _js_named(t, "aubo", qa)))
    msgs.sort(key=lambda m: m[0])
    w = BagWriter(tmp_path / "bag", fsync=False)
    types = {ABS(names.DELTA_JOINT_STATES): "sensor_msgs/msg/JointState",
             ABS(names.AUBO_JOINT_STATES): "sensor_msgs/msg/JointState",
             names.DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray"}
    for t, topic, raw in msgs:
        if w.connection(topic) is None:
            w.add_topic(topic, types.get(topic, "std_msgs/msg/String"), [])
        w.write(topic, int(round((T0 + t) * 1e9)), raw)
    w.close()
    rep, cs, tl = report.analyse(tmp_path / "bag")
    c1, c2 = rep["cycles"]
    assert [s["motion"] for s in c1["robots"]["delta"]["segments"] if s["state"] == "MOVING"] == ["to_meeting_point"]
    assert [s["motion"] for s in c1["robots"]["aubo"]["segments"] if s["state"] == "MOVING"] == ["turn_and_along_line"]
    assert [s["motion"] for s in c2["robots"]["delta"]["segments"] if s["state"] == "MOVING"] == ["to_small_tubes"]
    # the margin column: each cycle's least gap (the delta nearer in cycle 2), the overall least the lesser
    assert c1["min_margin_m"] == pytest.approx(want[1], abs=1e-9) and c2["min_margin_m"] == pytest.approx(want[2], abs=1e-9)
    assert want[2] < want[1] and rep["least_gap_m"] == pytest.approx(want[2], abs=1e-9)
    md = report.markdown(rep, [])
    assert "[to_meeting_point]" in md and "[turn_and_along_line]" in md and ids["d1"] not in md
    assert f"| {want[2] * 1e3:.1f} | 0 |" in md
    # the interaction figure draws the two robots in two colours
    fig = figures.interaction_figure(cs, tl, cs[0].strategy)
    colours = {ln.get_label().split()[-1]: ln.get_color() for ln in fig.axes[0].get_lines() if ln.get_label()[0] != "_"}
    assert colours == {"delta": figures.ROBOT_COLORS["delta"], "aubo": figures.ROBOT_COLORS["aubo"]}
    assert figures.ROBOT_COLORS["delta"] != figures.ROBOT_COLORS["aubo"]
