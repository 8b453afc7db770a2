"""The coordinator node over real Fast DDS across processes: events in, the right point and plan out; bad
events in, rejections out, the node alive; reset; diagnostics; latched outputs for late joiners."""
from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import pytest
import yaml

from aliquot_msgs_py import names, payloads, qos
from aliquot_msgs_py.testing import Processes, ros_env, wait_for
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.interaction import solver as sv
from aliquot_planner.interaction.line import line_from_config
from aliquot_planner.interaction.timing import Timing

pytestmark = pytest.mark.ros

# the paper's Section 6.2 case: the coordinator runs on the Figure 26 sites (cell.yaml `figure26:`)
_RAW = load_cell_config().raw
CELL = dataclasses.replace(load_cell_config(), raw={**_RAW, "layout": dict(_RAW["figure26"])})
TM = Timing.from_config(CELL)
LINE = line_from_config(CELL)


class Probe:
    """The test's side of the graph: publishers of the inputs, recorders of the outputs."""

    def __init__(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PointStamped
        from rclpy.executors import SingleThreadedExecutor
        from std_msgs.msg import String
        from std_srvs.srv import Trigger

        self.node = rclpy.create_node("coordinator_probe", namespace=names.NAMESPACE)
        pub = lambda t: self.node.create_publisher(String, t, qos.qos_for(t))  # noqa: E731
        self.tube, self.tip = pub(names.TUBE_PHOTOGRAPHED), pub(names.TIP_INSTALLED)
        self.delta = pub(names.DELTA_STATUS)
        self.points, self.plans, self.rejections, self.diags = [], [], [], []
        sub = self.node.create_subscription
        sub(PointStamped, names.INTERACTION_POINT, self.points.append, qos.qos_for(names.INTERACTION_POINT))
        sub(String, names.INTERACTION_PLAN, lambda m: self.plans.append(payloads.decode(m.data)),
            qos.qos_for(names.INTERACTION_PLAN))
        sub(String, names.REJECTED, lambda m: self.rejections.append(payloads.decode(m.data)),
            qos.qos_for(names.REJECTED))
        sub(DiagnosticArray, names.DIAGNOSTICS, self.diags.append, qos.DIAGNOSTICS_QOS)
        self.reset = self.node.create_client(Trigger, names.COORDINATOR_RESET)
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)

    def spin(self):
        self.ex.spin_once(timeout_sec=0.02)

    def until(self, pred, timeout=10.0):
        return wait_for(pred, timeout, spin=self.spin)

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    import rclpy

    log = tmp_path_factory.mktemp("coord") / "coordinator.log"
    root = repo_root()
    with Processes() as procs:
        paper_cfg = log.parent / "cell_figure26.yaml"
        paper_cfg.write_text(yaml.safe_dump(CELL.raw))
        proc = procs.start(["coordinator", "--ros-args", "-r", "__ns:=/aliquot", "--params-file",
                            str(root / "config" / "coordinator.yaml"), "-p", f"cell_config:={paper_cfg}"],
                           env=ros_env(), log=log)
        rclpy.init()
        probe = Probe()
        try:
            ok = probe.until(lambda: probe.tube.get_subscription_count() >= 1
                             and probe.tip.get_subscription_count() >= 1
                             and probe.delta.get_subscription_count() >= 1
                             and probe.reset.service_is_ready(), 30.0)
            assert ok, f"coordinator did not come up: {Path(log).read_text() if Path(log).exists() else ''}"
            yield probe, proc, log
        finally:
            probe.close()
            rclpy.shutdown()


def tube_event(tube_id, stamp, levels=(0.060, 0.035), n=4, vol=5e-7):
    return json.dumps({"schema": payloads.TubePhotographed.schema(), "tube_id": tube_id, "stamp_s": stamp,
                       "levels_m": list(levels), "aliquot_count": n, "aliquot_volume_m3": vol})


def delta_status(stamp, pose, tip, left=0, vol=5e-7):
    return payloads.RobotStatus(robot="delta", stamp_s=stamp, state="IDLE", enabled=True, connected=True,
                                pose_m=list(pose), extra={"tip": tip, "aliquots_left": left,
                                                          "aliquot_volume_m3": vol}).to_json()


def send(pub, text):
    from std_msgs.msg import String

    pub.publish(String(data=text))


def test_late_delta_gives_the_solvers_point_and_a_tip_event_replans(graph):
    probe, proc, _ = graph
    now = time.time()
    send(probe.delta, delta_status(now, TM.small_tubes, "used", left=2))
    time.sleep(0.2)                        # let the status land first (separate topics are not ordered)
    n0 = len(probe.plans)
    send(probe.tube, tube_event("paper-1", now))
    # (the status and the event travel on separate topics: if the status lands second it replans the tube)
    assert probe.until(lambda: any(p.tube_id == "paper-1" and p.inputs["step"] == 6 for p in probe.plans[n0:])
                       and len(probe.points) > 0)
    plan = [p for p in probe.plans if p.tube_id == "paper-1"][-1]
    assert plan.mode == "motion" and plan.inputs["step"] == 6 and plan.inputs["release_source"] == "prediction"
    # the very numbers the pure solver gives for the same inputs
    x0, y0 = LINE.to_local(plan.inputs["release_point_m"])
    p = sv.Problem(t0=plan.inputs["t_release_s"], t1=plan.inputs["t1_s"], v0=TM.v_free, v1=TM.tube_speed,
                   a=TM.tube_accel, x0=x0, y0=y0, y1=LINE.y1, segment_m=plan.inputs["usable_segment_m"],
                   dwell_s=plan.inputs["dwell_s"])
    sol = sv.solve(p, "motion")
    assert plan.t_meet_s == pytest.approx(sol.t_meet_s, abs=1e-9)
    assert plan.point_m == pytest.approx([0.0, sol.y_m, LINE.approach_z], abs=1e-9)
    assert plan.inputs["t1_s"] == pytest.approx(now + TM.photo_analysis)
    assert plan.predicted_delay_s > 5.0 and plan.saved_s > 0.05
    # the point of this plan (a point of an earlier plan of the tube, made before the status landed, can come
    # first: the fresh-clone run that failed here read that one)
    def its_points():
        return [q for q in probe.points if abs(payloads.stamp_to_s(q.header.stamp) - plan.t_meet_s) <= 1e-6]
    assert probe.until(lambda: len(its_points()) > 0)
    pt = its_points()[-1]
    assert pt.header.frame_id == "cell"
    assert payloads.stamp_to_s(pt.header.stamp) == pytest.approx(plan.t_meet_s, abs=1e-6)
    assert [pt.point.x, pt.point.y, pt.point.z] == pytest.approx(plan.point_m)
    # the real release comes earlier than predicted: learn, replan from the tip event
    k = len(probe.plans)
    tip_t = time.time()
    send(probe.tip, payloads.TipInstalled(stamp_s=tip_t, position_m=list(TM.new_tips), tube_id="paper-1").to_json())
    assert probe.until(lambda: len(probe.plans) > k)
    replan = probe.plans[-1]
    assert replan.tube_id == "paper-1" and replan.inputs["release_source"] == "tip_event"
    assert replan.inputs["t_release_s"] == pytest.approx(tip_t)
    assert replan.t_meet_s < plan.t_meet_s
    assert replan.inputs["predictor"]["n"] == 1 and replan.inputs["predictor"]["bias_s"] > 0
    assert proc.poll() is None


def test_tip_before_the_tube_meets_at_the_photography_point(graph):
    probe, proc, _ = graph
    now = time.time()
    send(probe.tip, payloads.TipInstalled(stamp_s=now - 1.0, position_m=list(TM.new_tips)).to_json())
    time.sleep(0.2)
    send(probe.tube, tube_event("early-tip", now))
    assert probe.until(lambda: any(p.tube_id == "early-tip" for p in probe.plans))
    plan = [p for p in probe.plans if p.tube_id == "early-tip"][-1]
    assert plan.mode == "photo" and plan.inputs["reason"] == "tip_first"
    assert plan.point_m == pytest.approx([LINE.photo[0], LINE.photo[1], LINE.approach_z])


BAD = [
    ("bad_json", names.TUBE_PHOTOGRAPHED, lambda now: '{"schema": "aliquot/TubePhotographed/1", ', "bad JSON"),
    ("unknown_schema", names.TUBE_PHOTOGRAPHED,
     lambda now: json.dumps({"schema": "aliquot/Teleport/9", "stamp_s": now}), "unknown schema"),
    ("nan", names.TUBE_PHOTOGRAPHED,
     lambda now: tube_event("nan-tube", now).replace('"aliquot_count": 4', '"aliquot_count": NaN'), "NaN"),
    ("stale", names.TUBE_PHOTOGRAPHED, lambda now: tube_event("old-tube", now - 60.0), "stale stamp"),
    ("future", names.TIP_INSTALLED,
     lambda now: payloads.TipInstalled(stamp_s=now + 60.0, position_m=[0.15, 0.45, -0.95]).to_json(),
     "in the future"),
    ("levels", names.TUBE_PHOTOGRAPHED, lambda now: tube_event("upside-down", now, levels=(0.02, 0.06)),
     "levels_m out of order"),
    ("unknown_tube", names.TIP_INSTALLED,
     lambda now: payloads.TipInstalled(stamp_s=now, position_m=[0.15, 0.45, -0.95], tube_id="ghost").to_json(),
     "unknown tube"),
    ("wrong_topic", names.TIP_INSTALLED, lambda now: tube_event("misrouted", now), "does not belong"),
    ("status_nan_pose", names.DELTA_STATUS,
     lambda now: delta_status(now, (0.1, 0.2, -0.9), "used", left=1).replace("-0.9]", "1e999]"), "finite"),
    ("status_bad_tip", names.DELTA_STATUS, lambda now: delta_status(now, (0.1, 0.2, -0.9), "sticky"), "extra.tip"),
]


def test_bad_events_are_rejected_with_their_reason_and_the_node_lives(graph):
    probe, proc, log = graph
    pubs = {names.TUBE_PHOTOGRAPHED: probe.tube, names.TIP_INSTALLED: probe.tip, names.DELTA_STATUS: probe.delta}
    n_plans = len(probe.plans)
    for label, topic, make, reason in BAD:
        k = len(probe.rejections)
        text = make(time.time())
        send(pubs[topic], text)
        assert probe.until(lambda k=k: len(probe.rejections) > k, 5.0), f"{label}: no rejection"
        rej = probe.rejections[-1]
        assert reason.lower() in rej.reason.lower(), f"{label}: {rej.reason}"
        assert rej.topic == names.absolute(topic) and rej.node == "/aliquot/coordinator"
        assert rej.payload == text[:payloads.MAX_TEXT]
        assert proc.poll() is None, f"coordinator died on {label}: {Path(log).read_text()}"
    assert len(probe.plans) == n_plans          # nothing bad produced a plan
    # and it still answers a good event
    send(probe.tube, tube_event("after-bad", time.time()))
    assert probe.until(lambda: any(p.tube_id == "after-bad" for p in probe.plans))


def test_reset_forgets_tubes_and_diagnostics_report(graph):
    probe, proc, _ = graph
    from std_srvs.srv import Trigger

    fut = probe.reset.call_async(Trigger.Request())
    assert probe.until(fut.done)
    assert fut.result().success
    k = len(probe.rejections)
    send(probe.tip, payloads.TipInstalled(stamp_s=time.time(), position_m=[0.15, 0.45, -0.95],
                                          tube_id="after-bad").to_json())
    assert probe.until(lambda: len(probe.rejections) > k)
    assert "unknown tube" in probe.rejections[-1].reason
    # The status is periodic (1 s): wait for one published after the rejection, not the last one before it.
    n_diag = len(probe.diags)

    def latest():
        sts = [s for d in probe.diags[n_diag:] for s in d.status if s.name == "/aliquot/coordinator"]
        return {kv.key: kv.value for kv in sts[-1].values} if sts else None

    assert probe.until(lambda: latest() is not None, 5.0)
    vals = latest()
    assert {"plans", "rejected", "predictor_mean_abs_error_s", "predictor_scale", "delta_state"} <= set(vals)
    assert int(vals["rejected"]) >= 1
    assert proc.poll() is None


def test_a_late_joiner_gets_the_latched_plan(graph):
    probe, _, _ = graph
    from geometry_msgs.msg import PointStamped

    send(probe.tube, tube_event("latched", time.time()))
    assert probe.until(lambda: any(p.tube_id == "latched" for p in probe.plans))
    got = []
    probe.node.create_subscription(PointStamped, names.INTERACTION_POINT, got.append,
                                   qos.qos_for(names.INTERACTION_POINT))
    assert probe.until(lambda: len(got) >= 1)
    assert got[0].header.frame_id == "cell" and math.isfinite(got[0].point.y)
