"""The driver core with the real Modbus backend (TCP frames) against the emulator and the real ZoneGuard:
a motion runs and the measured joints follow it; out-of-zone and ungated motions never reach the arm;
each link/device fault stops, latches FAULT, refuses motions until enable, and never resumes the motion."""
from __future__ import annotations

import time

import numpy as np
import pytest

from aliquot_delta_driver.core import CoreParams, DriverCore
from aliquot_delta_driver.emulator import DeltaDevice
from aliquot_delta_driver.modbus_backend import ModbusBackend
from aliquot_delta_driver.register_map import load_register_map
from aliquot_delta_driver.testing import find_test_poses, recheck_events
from aliquot_delta_driver.validation import JOINT_NAMES, Limits, TrajectoryCommand
from aliquot_planner.config import load_cell_config
from aliquot_planner.zones.guard import ZoneGuard

CELL = load_cell_config()
RM = load_register_map()
G = CELL.delta
LIMITS = (G.joint_min, G.joint_max)


@pytest.fixture(scope="module")
def guard(zones_dir):
    return ZoneGuard.load(zones_dir, CELL)


@pytest.fixture(scope="module")
def poses(guard):
    return find_test_poses(guard, CELL, "dosing")


@pytest.fixture()
def rig(guard, poses):
    """(core, device): an armed core streaming over Modbus TCP to an emulated arm at the in-zone pose."""
    q_in, _ = poses
    dev = DeltaDevice(RM, joint_limits=LIMITS, initial_theta=q_in)
    dev.start()
    port = dev.serve_tcp()
    be = ModbusBackend(RM, transport="tcp", host="127.0.0.1", port=port, timeout_s=0.05, retries=1)
    core = DriverCore(be, CELL, Limits(G.joint_min, G.joint_max, 3.0), CoreParams(heartbeat_timeout_s=0.3,
                      reconnect_backoff_min_s=0.05, reconnect_backoff_max_s=0.4), guard=guard)
    try:
        core.connect()
        core.start_loop()
        core.set_active(True)
        core.set_scenario("dosing", None)
        ok, why = core.enable(True)
        assert ok, why
        yield core, dev
    finally:
        core.release()
        dev.close()


def wait(pred, timeout=3.0):
    t = time.monotonic() + timeout
    while time.monotonic() < t:
        if pred():
            return True
        time.sleep(0.01)
    return pred()


def traj(q_from, q_to, duration=0.6, n=6, cid="1.000000000"):
    s = np.linspace(1.0 / n, 1.0, n)
    pts = [list(np.asarray(q_from) + f * (np.asarray(q_to) - np.asarray(q_from))) for f in s]
    return TrajectoryCommand(list(JOINT_NAMES), pts, list(s * duration), time.time(), cid)


def test_a_motion_runs_and_the_measured_joints_follow(rig, guard):
    core, dev = rig
    q0 = np.array(core.device.theta)
    goal = q0 + np.array([0.03, -0.02, 0.025])
    ok, why = core.submit_trajectory(traj(q0, goal, cid="7.000000001"))
    assert ok, why
    seen = []
    assert wait(lambda: seen.append(core.snapshot()["theta"]) or core.motion is None, 4.0)
    assert core.last_result == "succeeded" and core.last_command == "7.000000001", core.last_reason
    assert np.allclose(core.device.theta, goal, atol=2e-3)
    # The measured joints moved progressively toward the goal (followed the stream, no jump).
    d = [float(np.max(np.abs(np.asarray(t) - goal))) for t in seen if t]
    assert d[0] > 0.02 and d[-1] < 2e-3 and sum(1 for x in d if 0.003 < x < 0.02) >= 3
    sp = [r for r in dev.setpoints if r["accepted"]]
    assert len(sp) >= 50  # 0.6 s at 100 Hz
    n, problems = recheck_events(dev.events, guard, "dosing", LIMITS)
    assert n == len(dev.setpoints) and problems == []


def test_an_out_of_zone_motion_is_refused_and_nothing_reaches_the_arm(rig, poses):
    core, dev = rig
    _, q_out = poses
    q0 = np.array(core.device.theta)
    before = len(dev.setpoints)
    cmd = TrajectoryCommand(list(JOINT_NAMES), [list(q0 + 0.01), list(q_out)], [0.1, 3.0], time.time(), "8.0")
    ok, why = core.submit_trajectory(cmd)
    assert not ok and "zone check failed (dosing)" in why
    assert core.last_result == "refused" and core.last_command == "8.0"
    time.sleep(0.1)
    assert len(dev.setpoints) == before


def test_cartesian_target_takes_the_same_checked_path(rig, poses):
    core, dev = rig
    from aliquot_delta_driver.streaming import platform_to_tool_tip
    from aliquot_planner.kinematics import delta as dk

    p0, _ = dk.fk(np.array(core.device.theta), G)
    tip = platform_to_tool_tip(p0, G) + np.array([0.01, 0.0, -0.01])
    ok, why = core.submit_cartesian(tip, time.time(), "9.0")
    assert ok, why
    assert wait(lambda: core.motion is None, 3.0) and core.last_result == "succeeded"
    p1, _ = dk.fk(np.array(core.device.theta), G)
    assert np.allclose(platform_to_tool_tip(p1, G), tip, atol=2e-3)
    _, q_out = poses
    pout, _ = dk.fk(q_out, G)
    before = len(dev.setpoints)
    ok, why = core.submit_cartesian(platform_to_tool_tip(pout, G), time.time(), "9.1")
    assert not ok and "zone" in why and len(dev.setpoints) == before
    ok, why = core.submit_cartesian(tip, time.time(), "9.2", frame_id="world")
    assert not ok and "frame_id" in why


def test_gates_refuse_without_scenario_zones_enable_or_while_busy(rig):
    core, dev = rig
    q0 = np.array(core.device.theta)
    before = len(dev.setpoints)
    core.scenario = None
    assert "no scenario" in core.submit_trajectory(traj(q0, q0 + 0.01))[1]
    core.set_scenario("dosing", None)
    g, core.guard = core.guard, None
    assert "no zones loaded" in core.submit_trajectory(traj(q0, q0 + 0.01))[1]
    core.guard = g
    core.enable(False)
    assert "not enabled" in core.submit_trajectory(traj(q0, q0 + 0.01))[1]
    assert len(dev.setpoints) == before
    assert core.enable(True)[0]
    assert core.submit_trajectory(traj(q0, q0 + 0.02, duration=1.0))[0]
    assert "busy" in core.submit_trajectory(traj(q0, q0 + 0.01))[1]
    ok, _ = core.stop()
    assert ok and core.last_result == "stopped" and core.motion is None


FAULTS = [
    ({"fault": "silence"}, "link timeout"),
    ({"fault": "exception", "code": 4}, "exception code 4"),
    ({"fault": "delay", "delay_s": 0.3, "count": 3}, "link timeout"),
    ({"fault": "alarm", "code": 3}, "device alarm 3"),
    ({"fault": "freeze_heartbeat"}, "heartbeat lost"),
]


@pytest.mark.parametrize("spec, reason", FAULTS, ids=[f[0]["fault"] for f in FAULTS])
def test_each_fault_stops_latches_and_needs_enable(rig, spec, reason):
    core, dev = rig
    q0 = np.array(core.device.theta)
    goal = q0 + np.array([0.03, 0.03, -0.03])
    assert core.submit_trajectory(traj(q0, goal, duration=1.5, n=10, cid="5.0"))[0]
    assert wait(lambda: len(dev.setpoints) > 20)
    dev.inject(spec)
    assert wait(lambda: core.fault is not None, 3.0), "no FAULT"
    assert reason in core.fault
    assert core.state_name() == "FAULT" and core.motion is None
    assert core.last_result == "aborted" and core.last_command == "5.0"
    dev.clear()
    # Nothing more is written while FAULT, and new motions are refused.
    time.sleep(0.3)
    n_fault = len(dev.setpoints)
    ok, why = core.submit_trajectory(traj(np.array(core.device.theta), goal, cid="6.0"))
    assert not ok and "FAULT latched" in why
    time.sleep(0.3)
    assert len(dev.setpoints) == n_fault
    # The link comes back by itself (bounded backoff) but the fault stays until enable.
    assert wait(lambda: core.backend.connected, 3.0)
    assert core.fault is not None
    ok, why = core.enable(True)
    assert ok, why
    assert core.state_name() == "IDLE" and core.fault is None
    # The old motion never resumes.
    time.sleep(0.3)
    assert len(dev.setpoints) == n_fault and core.motion is None


def test_driver_heartbeat_loss_trips_the_device_watchdog(rig):
    core, dev = rig
    core.stop_loop()  # the driver goes silent: no heartbeat reaches the arm
    time.sleep(RM.device.watchdog_s + 0.2)
    assert dev.alarm == 2 and not dev.enabled
    core.start_loop()
    assert wait(lambda: core.fault is not None)
    assert "device alarm 2" in core.fault and "heartbeat" in core.fault
    assert core.enable(True)[0] and dev.enabled and dev.alarm == 0


def test_reconnect_backoff_is_bounded(rig):
    core, dev = rig
    dev.inject({"fault": "silence"})
    assert wait(lambda: core.fault is not None)
    time.sleep(1.5)
    assert core._backoff <= core.params.reconnect_backoff_max_s
    assert not core.backend.connected
    ok, why = core.enable(True)
    assert not ok and "enable failed" in why
    dev.clear()
    assert wait(lambda: core.backend.connected, 2.0)
    assert core.backend.stats().reconnects >= 1
    assert core.enable(True)[0]


def test_a_scenario_change_aborts_a_motion_that_would_leave_the_new_zone(rig, guard):
    core, dev = rig
    from aliquot_planner.kinematics import delta as dk

    q0 = np.array(core.device.theta)
    # A motion that is fine in dosing but whose end leaves the (small) home zone.
    goal = q0 + np.array([0.03, 0.03, -0.03])
    assert not guard.check_path("delta", np.vstack([q0, goal]), "home").ok
    assert dk.within_limits(goal, G)
    assert core.submit_trajectory(traj(q0, goal, duration=1.5, n=10, cid="11.0"))[0]
    assert wait(lambda: len(dev.setpoints) > 10)
    core.set_scenario("home", None)
    assert core.motion is None and core.last_result == "aborted" and "scenario changed to home" in core.last_reason
    n = len(dev.setpoints)
    time.sleep(0.2)
    assert len(dev.setpoints) == n and core.fault is None


def test_the_independent_oracle_tells_in_from_out(poses, zones_dir):
    from aliquot_delta_driver.testing import axis_points_outside

    q_in, q_out = poses
    ev = [{"event": "setpoint", "accepted": True, "theta": list(q_in)},
          {"event": "setpoint", "accepted": True, "theta": list(q_out)},
          {"event": "setpoint", "accepted": False, "theta": list(q_out)}]
    out = axis_points_outside(ev, zones_dir, "dosing", CELL)
    assert len(out) == 1 and str(list(q_out)[0])[:6] in out[0]


def test_a_crc_error_on_rtu_faults_and_enable_recovers(guard, poses):
    from aliquot_msgs_py.pty_pair import PtyPair

    q_in, _ = poses
    with PtyPair(baudrate=115200) as pp:
        dev = DeltaDevice(RM, joint_limits=LIMITS, initial_theta=q_in)
        dev.start()
        dev.serve_serial(pp.a)
        be = ModbusBackend(RM, transport="rtu", serial_port=pp.b, timeout_s=0.1, retries=1)
        core = DriverCore(be, CELL, Limits(G.joint_min, G.joint_max, 3.0), CoreParams(), guard=guard)
        try:
            core.connect()
            core.start_loop()
            core.set_active(True)
            core.set_scenario("dosing", None)
            assert core.enable(True)[0]
            q0 = np.array(core.device.theta)
            assert core.submit_trajectory(traj(q0, q0 + 0.03, duration=1.0, n=5, cid="12.0"))[0]
            assert wait(lambda: len(dev.setpoints) > 10)
            dev.inject({"fault": "corrupt"})
            assert wait(lambda: core.fault is not None)
            assert core.fault.startswith("link crc") and be.stats().crc_errors == 1
            assert core.last_result == "aborted" and core.motion is None
            n = len(dev.setpoints)
            time.sleep(0.2)
            assert len(dev.setpoints) == n
            assert wait(lambda: be.connected) and core.enable(True)[0] and core.state_name() == "IDLE"
        finally:
            core.release()
            dev.close()
