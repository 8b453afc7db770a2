"""The delta's dynamic arm model (aliquot_planner.dynamics) inside delta_emulator and the sim backend:
over Modbus TCP the measured joints lag the streamed setpoints exactly as DynamicJointArm run offline on
the recorded setpoints predicts (and not as the kinematic model would); the driver reports the tracking
error (joint, tool-tip xy and z) in its status and /diagnostics; a model failure (NaN, DynamicsFault) is a
device alarm -> driver FAULT, never a crash."""
from __future__ import annotations

import time

import numpy as np
import pytest

from aliquot_delta_driver.arm_model import make_arm
from aliquot_delta_driver.core import CoreParams, DriverCore
from aliquot_delta_driver.emulator import ALARM_SERVO
from aliquot_delta_driver.modbus_backend import ModbusBackend
from aliquot_delta_driver.register_map import load_register_map
from aliquot_delta_driver.sim_backend import SimBackend
from aliquot_delta_driver.testing import read_record, recheck_events, start_emulator
from aliquot_delta_driver.validation import JOINT_NAMES, Limits, TrajectoryCommand
from aliquot_msgs_py.testing import Processes
from aliquot_planner.config import load_cell_config
from aliquot_planner.dynamics import DynamicsFault
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.zones.guard import ZoneGuard

CELL = load_cell_config()
RM = load_register_map()
G = CELL.delta
LIMITS = (G.joint_min, G.joint_max)
TICK_S = 1.0 / RM.device.tick_hz
# A constant-speed joint line (a velocity step at 0.375 rad/s): the 10 W drives cannot follow the step, so
# the dynamic model lags by tens of mrad while the kinematic servo (40 rad/s²) lags by ~2 mrad.
# The line runs along the delta's dosing work (small tubes toward the used tips, cell.yaml layout), which is
# what the guard's dosing zone holds; its largest joint moves 0.15 rad.
_TOOL = np.array([0.0, 0.0, G.tool_length])
_Q_WORK = dk.ik(np.array([np.add(CELL.raw["layout"]["small_tubes_m"], _TOOL),
                          np.add(CELL.raw["layout"]["used_tips_m"], _TOOL)]), G)[0]
MOVE = 0.15 * (_Q_WORK[1] - _Q_WORK[0]) / np.max(np.abs(_Q_WORK[1] - _Q_WORK[0]))
DURATION_S = 0.4


@pytest.fixture(scope="module")
def guard(zones_dir):
    return ZoneGuard.load(zones_dir, CELL)


@pytest.fixture(scope="module")
def q_in(guard):
    q = _Q_WORK[0]
    assert guard.check_path("delta", q + np.linspace(0, 1, 40)[:, None] * MOVE, "dosing").ok
    return q


def _line(q0, n=10, cid="11.000000001", move=MOVE):
    """A straight joint line q0 -> q0 + move at constant speed over DURATION_S, n knots."""
    f = np.linspace(1.0 / n, 1.0, n)
    return TrajectoryCommand(list(JOINT_NAMES), [list(q0 + x * move) for x in f], list(f * DURATION_S), time.time(), cid)


def _core(backend, guard) -> DriverCore:
    return DriverCore(backend, CELL, Limits(G.joint_min, G.joint_max, 3.0),
                      CoreParams(heartbeat_timeout_s=0.5, settle_timeout_s=3.0), guard=guard)


def _arm_up(core) -> None:
    core.connect()
    core.start_loop()
    core.set_active(True)
    core.set_scenario("dosing", None)
    ok, why = core.enable(True)
    assert ok, why


def _wait(pred, timeout):
    t = time.monotonic() + timeout
    while time.monotonic() < t:
        if pred():
            return True
        time.sleep(0.01)
    return pred()


def _replay(kind: str, q0, setpoints: list[dict]) -> np.ndarray:
    """Offline: the arm model `kind` at rest at q0, stepped at the emulator's servo period and given each
    recorded setpoint at the servo step it took effect (its `model_step`, whose state the emulator logged
    as `actual`); returns the model's angles (N, 3) at those steps."""
    dev = RM.device
    arm = make_arm(kind, q0, max_speed=dev.max_speed_rad_s, max_accel=dev.max_accel_rad_s2,
                   joint_min=G.joint_min, joint_max=G.joint_max, cell=CELL)
    k = setpoints[0]["model_step"]
    out = []
    for rec in setpoints:
        for _ in range(rec["model_step"] - k):
            arm.step(TICK_S)
        k = rec["model_step"]
        out.append(arm.theta.copy())
        arm.set_target(rec["theta"])
    return np.array(out)


def test_dynamic_emulator_over_tcp_lags_as_the_model_predicts_and_a_nan_is_a_fault(tmp_path, guard, q_in):
    rec_path = tmp_path / "emu.jsonl"
    with Processes() as procs:
        proc, info, ctl = start_emulator(procs, tmp_path / "emu.log", tcp=True, record=rec_path, initial_theta=q_in,
                                         extra_args=["--arm-model", "dynamic"])
        core = _core(ModbusBackend(RM, transport="tcp", host="127.0.0.1", port=info["tcp_port"], timeout_s=0.2,
                                   retries=1), guard)
        try:
            assert info["arm_model"] == "dynamic" and ctl.call(cmd="state")["arm_model"] == "dynamic"
            _arm_up(core)
            ok, why = core.submit_trajectory(_line(np.asarray(core.device.theta)))
            assert ok, why
            assert _wait(lambda: core.motion is None, 6.0)
            assert core.last_result == "succeeded", core.last_reason
            goal = q_in + MOVE
            assert np.max(np.abs(np.asarray(core.device.theta) - goal)) <= core.params.goal_tolerance_rad
            tracking = core.snapshot()["tracking"]
            events = ctl.call(cmd="record")["events"]

            # A NaN in the model during the next motion: device servo alarm -> driver FAULT, motion aborted.
            ok, why = core.submit_trajectory(_line(np.asarray(core.device.theta), cid="12.000000001", move=-MOVE))
            assert ok, why
            time.sleep(0.1)
            assert ctl.call(cmd="inject", fault="arm_nan")["ok"]
            assert _wait(lambda: core.fault is not None, 3.0)
            assert f"device alarm {ALARM_SERVO}" in core.fault and core.motion is None
            assert core.last_result == "aborted" and core.last_command == "12.000000001"
            st = ctl.call(cmd="state")
            assert st["alarm"] == ALARM_SERVO and not st["enabled"] and np.all(np.isfinite(st["theta"]))
            alarms = [e for e in ctl.call(cmd="record")["events"] if e["event"] == "alarm"]
            assert alarms and "arm model fault" in alarms[-1]["reason"] and "not finite" in alarms[-1]["reason"]
            assert proc.poll() is None  # the emulator still answers
            assert not core.submit_trajectory(_line(np.asarray(core.device.theta), cid="12.2"))[0]
            ok, why = core.enable(True)  # explicit re-enable clears it; the arm holds where it was
            assert ok, why
            assert core.fault is None and np.max(np.abs(np.asarray(core.device.theta) - st["theta"])) < 1e-3
        finally:
            core.release()
            ctl.close()
    assert read_record(rec_path)[:len(events)] == events  # the --record file holds the same log
    sps = [e for e in events if e["event"] == "setpoint" and e["accepted"]]
    assert len(sps) >= 0.5 * DURATION_S * 100, len(sps)  # a loaded machine makes the driver skip some
    n, problems = recheck_events(events, guard, "dosing", LIMITS)
    assert n == len(sps) and problems == []
    # The lag the emulator logged at every setpoint: |setpoint in force - measured|.
    lag = np.array([np.max(np.abs(np.asarray(a["theta"]) - b["actual"])) for a, b in zip(sps[:-1], sps[1:], strict=True)])
    assert lag.max() > 0.01, lag.max()  # ~20 mrad: the drives saturate on the velocity step

    # Offline: DynamicJointArm (DeltaDynamicsSim behind the same servo profile) fed the same setpoints at the
    # same servo steps. The emulator integrates in fixed servo periods whatever its thread's scheduling and
    # logs the step count, so the replay runs the same code on the same (register-quantised) inputs: only
    # floating-point differences could remain (0 measured). 1e-6 rad is the register resolution, 1e-4 of the
    # lag checked; the kinematic model, replayed alike, misses by the lag itself (≥ 10 mrad).
    actual = np.array([r["actual"] for r in sps])
    miss = np.max(np.abs(_replay("dynamic", actual[0], sps) - actual), axis=1)
    assert miss.max() < 1e-6, (miss.max(), int(np.argmax(miss)))
    miss_kin = np.max(np.abs(_replay("kinematic", actual[0], sps) - actual), axis=1)
    assert miss_kin.max() > 0.01  # the comparison tells the two models apart

    # The driver's own tracking report (read at 50 Hz, so it samples about half of the emulator's log).
    assert tracking["command_id"] == "11.000000001" and tracking["samples"] >= 15
    assert 0.7 * lag.max() - 2e-3 <= tracking["joint_max_rad"] <= lag.max() + 0.02
    assert tracking["joint_last_rad"] <= core.params.goal_tolerance_rad
    pairs = np.array([[a["theta"], b["actual"]] for a, b in zip(sps[:-1], sps[1:], strict=True)])
    p, ok = dk.fk(pairs.reshape(-1, 3), G)
    d = (p[0::2] - p[1::2])[ok[0::2] & ok[1::2]]
    xy, z = np.hypot(d[:, 0], d[:, 1]).max(), np.abs(d[:, 2]).max()
    assert xy > 1e-3 and 0.5 * xy <= tracking["xy_max_m"] <= 1.5 * xy + 1e-3, (xy, tracking)
    assert 0.5 * z - 2e-4 <= tracking["z_max_m"] <= 1.5 * z + 1e-3, (z, tracking)


def test_a_dynamics_fault_in_the_sim_backend_is_a_fault_not_a_crash(guard, q_in, monkeypatch):
    be = SimBackend(RM, joint_limits=LIMITS, initial_theta=q_in, delta_geometry=G, arm_model="dynamic", cell=CELL,
                    max_speed_rad_s=2.0, max_accel_rad_s2=2.0)
    core = _core(be, guard)
    try:
        dev = be.device
        assert dev.arm_model == "dynamic" and dev.arm.max_accel == 2.0 and dev.arm.max_speed == 2.0
        _arm_up(core)
        ok, why = core.submit_trajectory(_line(np.asarray(core.device.theta), cid="13.000000001"))
        assert ok, why
        time.sleep(0.15)

        def leaves_range(*_a, **_k):
            raise DynamicsFault("the simulated delta left its assemblable range")
        with dev.lock:
            monkeypatch.setattr(dev.arm.sim, "step", leaves_range)
        assert _wait(lambda: core.fault is not None, 3.0)
        assert f"device alarm {ALARM_SERVO}" in core.fault
        ev = [e for e in dev.events if e["event"] == "alarm"]
        assert "DynamicsFault" in ev[-1]["reason"]
        assert all(t.is_alive() for t in dev._threads)  # the servo tick thread survived
        held = np.asarray(dev.state()["theta"])
        assert np.all(np.isfinite(held))
        ok, why = core.enable(True)
        assert ok, why
        snap = core.snapshot()
        assert snap["state"] == "IDLE" and snap["tracking"]["command_id"] == "13.000000001"
        assert snap["tracking"]["samples"] > 0 and snap["tracking"]["joint_max_rad"] > 0
    finally:
        core.release()
        be.shutdown()


def test_the_node_reports_the_tracking_error_in_diagnostics_and_status(tmp_path, zones_dir, q_in):
    """delta_driver (sim backend, arm_model:=dynamic) over real DDS: after a motion, /diagnostics and the
    status's extra.tracking carry the tracking error of that motion, consistent with each other."""
    import rclpy
    from builtin_interfaces.msg import Duration
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String
    from std_srvs.srv import SetBool
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from aliquot_msgs_py import names, payloads, qos
    from aliquot_msgs_py.testing import ros_env, wait_for
    from aliquot_planner.config import repo_root

    params = str(repo_root() / "config" / "delta_driver.yaml")
    with Processes() as procs:
        node_proc = procs.start(
            ["delta_driver", "--ros-args", "-r", "__ns:=/aliquot", "--params-file", params,
             "-p", "backend:=sim", "-p", "arm_model:=dynamic", "-p", "autostart:=true",
             "-p", f"zones_dir:={zones_dir}", "-p", "diagnostics_period_s:=0.2",
             "-p", "sim_initial_theta_rad:=[" + ",".join(f"{v:.6f}" for v in q_in) + "]"],
            env=ros_env(), log=tmp_path / "node.log")
        from aliquot_planner.guarded.testing import start_peer
        start_peer(procs, "aubo", tmp_path / "aubo_peer.log", zones_dir)   # the other robot (sim)
        rclpy.init()
        node = rclpy.create_node("delta_dynamic_test", namespace=names.NAMESPACE)
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        status: list[payloads.RobotStatus] = []
        diags: list = []
        try:
            node.create_subscription(String, names.DELTA_STATUS,
                                     lambda m: status.append(payloads.RobotStatus.from_msg(m)), qos.LATCHED_QOS)
            node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, lambda m: diags.extend(
                s for s in m.status if s.name == "/aliquot/delta_driver"), qos.DIAGNOSTICS_QOS)
            scen = node.create_publisher(String, names.SCENARIO, qos.LATCHED_QOS)
            traj = node.create_publisher(JointTrajectory, names.DELTA_TRAJECTORY, qos.STATE_QOS)

            def until(pred, timeout):
                return wait_for(pred, timeout, spin=lambda: ex.spin_once(timeout_sec=0.02))

            from aliquot_planner.guarded.client import ControlClient
            ctl = ControlClient(node, ("delta", "aubo"), lease_s=10.0)
            assert until(lambda: status and status[-1].state == "DISABLED", 25), (tmp_path / "node.log").read_text()
            # scenario and enable: the holder's (both drivers: the switch is two-phase)
            assert until(lambda: ctl.claim(spin=lambda: ex.spin_once(timeout_sec=0.02))[0], 60)
            scen.publish(payloads.Scenario(stamp_s=time.time(), scenario="dosing", reason="test").to_msg())
            cli = node.create_client(SetBool, names.absolute(names.driver_service("delta", "enable")))
            assert until(cli.service_is_ready, 10)
            fut = cli.call_async(SetBool.Request(data=True))
            assert until(fut.done, 10) and fut.result().success, fut.result()
            assert until(lambda: status[-1].state == "IDLE" and status[-1].scenario == "dosing", 5)
            q0 = np.asarray(status[-1].joint_positions_rad)
            cmd = _line(q0)
            m = JointTrajectory()
            m.header.stamp = node.get_clock().now().to_msg()
            m.joint_names = list(JOINT_NAMES)
            for p, t in zip(cmd.positions, cmd.times_s, strict=True):
                m.points.append(JointTrajectoryPoint(positions=[float(v) for v in p],
                                                     time_from_start=Duration(sec=0, nanosec=int(t * 1e9))))
            cid = f"{m.header.stamp.sec}.{m.header.stamp.nanosec:09d}"
            traj.publish(m)
            assert until(lambda: status[-1].last_command == cid and status[-1].last_result == "succeeded", 8), \
                status[-1]
            n_diag = len(diags)
            assert until(lambda: len(diags) > n_diag, 3)
            tr = status[-1].extra["tracking"]
            kv = {v.key: v.value for v in diags[-1].values}
            assert node_proc.poll() is None
        finally:
            ex.shutdown()
            node.destroy_node()
            rclpy.try_shutdown()
    assert tr["command_id"] == cid and tr["samples"] >= 10
    assert tr["joint_max_rad"] > 0.01  # the dynamic model's lag on the velocity step (kinematic: ~2 mrad)
    assert tr["joint_last_rad"] <= 0.002 and tr["xy_max_m"] > 1e-3 and tr["z_max_m"] >= tr["z_last_m"] >= 0
    assert kv["backend"] == "sim" and kv["tracking_command"] == cid and int(kv["tracking_samples"]) >= 10
    for key in ("joint_max_rad", "joint_last_rad", "xy_max_m", "xy_last_m", "z_max_m", "z_last_m"):
        assert float(kv[f"tracking_{key}"]) == pytest.approx(tr[key], rel=1e-5, abs=1e-12), key
