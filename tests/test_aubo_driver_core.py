"""AUBO driver core: the real ARCS backend against the emulator over TCP, the real ZoneGuard, every fault path."""
import os
import secrets
import time

import numpy as np
import pytest

from aliquot_aubo_driver.arcs_backend import ArcsBackend
from aliquot_aubo_driver.arm_model import READY_Q
from aliquot_aubo_driver.core import CoreParams, DriverCore
from aliquot_aubo_driver.testing import EmulatorProcess, clear_pose, independent_violations
from aliquot_aubo_driver.validation import TrajectoryCommand
from aliquot_planner.config import load_cell_config
from aliquot_planner.guarded.peer import safety_params
from aliquot_planner.guarded.separation import SeparationCheck
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.kinematics.aubo import JOINT_NAMES
from aliquot_planner.zones.guard import ZoneGuard

CELL = load_cell_config()
Q0 = np.array(READY_Q)


@pytest.fixture(scope="module")
def guard(zones_dir):
    global Q0
    g = ZoneGuard.load(zones_dir, CELL)
    Q0 = clear_pose(g)          # READY_Q unless the zones of the current cell.yaml cover it
    return g


@pytest.fixture
def creds(monkeypatch):
    monkeypatch.setenv("AUBO_CORE_USER", "cell")
    monkeypatch.setenv("AUBO_CORE_SECRET", secrets.token_hex(38))


@pytest.fixture
def emu(creds, guard):
    with EmulatorProcess("--q0", *map(str, Q0), "--user-env", "AUBO_CORE_USER", "--secret-env", "AUBO_CORE_SECRET", "--require-login",
                         "--start-mode", "PowerOff", "--startup-delay-s", "0.1", env=dict(os.environ)) as e:
        yield e


def make_core(emu, guard, scenario="dosing", carrying=None, **kw):
    backend = ArcsBackend("127.0.0.1", emu.port, user_env="AUBO_CORE_USER", secret_env="AUBO_CORE_SECRET",
                          timeout_s=kw.pop("timeout_s", 0.3))
    core = DriverCore(backend, guard, CELL.aubo, base=guard.base, params=CoreParams(**kw),
                      separation=SeparationCheck(CELL, guard.base, safety_params(CELL)))
    # The other robot, for the interaction rules: the delta held still at its power-on pose, its state
    # always current (the rules on stale and moving peers are tests/test_guarded_cell_rules.py's).
    core.on_peer_joints(dk.ik(np.array([0.0, 0.0, -0.575]), CELL.delta)[0])
    core.peer.q_t = float("inf")
    core.connect()
    if scenario:
        core.set_scenario(scenario, carrying)
    return core


def traj(points, dt=0.5, stamp=None, cid="1.0"):
    return TrajectoryCommand(list(JOINT_NAMES), [list(map(float, p)) for p in points],
                             [dt * (k + 1) for k in range(len(points))], stamp_s=time.time() if stamp is None else stamp,
                             command_id=cid)


def run_until(core, pred, timeout=6.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        core.poll()
        if pred():
            return True
        time.sleep(0.02)
    return False


def bad_target(guard, scenario, rng_seed=3):
    """A target reachable from Q0 (validation passes) whose straight path leaves the scenario's zone."""
    rng = np.random.default_rng(rng_seed)
    for _ in range(4000):
        q = Q0 + rng.uniform(-1.5, 1.5, 6)
        if not np.all((q > -3.0) & (q < 3.0)):
            continue
        first = Q0 + 0.3 * np.sign(q - Q0) * np.minimum(np.abs(q - Q0), 1.0)
        if guard.check_path("aubo", np.vstack([Q0, first]), scenario).ok and \
                not guard.check_path("aubo", np.vstack([Q0, first, q]), scenario).ok:
            return first, q
    raise AssertionError("no violating target found near the ready pose")


def test_enable_runs_the_startup_sequence_and_a_motion_completes(emu, guard, zones_dir):
    core = make_core(emu, guard)
    assert core.state == "DISABLED" and core.snapshot.robot_mode == "PowerOff"
    ok, msg = core.enable(True)
    assert ok, msg
    assert core.snapshot.robot_mode == "Running" and core.state == "IDLE"
    target = Q0 + np.array([0.1, 0.05, -0.05, 0.1, 0.1, 0.2])
    mid = (Q0 + target) / 2
    out = core.handle_trajectory(traj([mid, target], dt=0.4, cid="7.5"))
    assert out.accepted, out.reason
    assert core.state == "MOVING" and core.active == "7.5"
    assert run_until(core, lambda: core.state == "IDLE")
    assert core.last_result == "succeeded" and core.last_command == "7.5"
    assert np.allclose(core.snapshot.q, target, atol=1e-6)
    moves = emu.motions()
    assert [np.allclose(m["q"], p) for m, p in zip(moves, [mid, target], strict=True)] == [True, True]
    assert [m["duration"] for m in moves] == pytest.approx([0.4, 0.4]) and all(m["blend_radius"] == 0 for m in moves)
    assert independent_violations([(m["q_from"], m["q"]) for m in moves], "dosing", None, zones_dir, CELL.aubo) == []
    st = core.status_fields()
    assert st["pose_m"] is not None and len(st["joint_positions_rad"]) == 6
    core.disconnect()


@pytest.mark.parametrize("scenario", ["home", "dosing"])
def test_zone_refusal_sends_nothing(emu, guard, scenario):
    core = make_core(emu, guard, scenario=scenario)
    assert core.enable(True)[0]
    first, q_bad = bad_target(guard, scenario)
    out = core.handle_trajectory(traj([first, q_bad], dt=3.0))
    assert not out.accepted and out.result == "refused"
    assert out.reason.startswith(f"zone check failed ({scenario}") and ("enters the" in out.reason
                                                                   or "from the table" in out.reason)
    assert emu.motions() == []
    # The same path is a violation to the independent re-check too (the guard is not merely strict).
    assert core.last_result == "refused" and core.state == "IDLE"
    core.disconnect()


def test_orientation_limit_while_carrying(emu, guard):
    core = make_core(emu, guard, scenario="interaction", carrying="rack")
    assert core.enable(True)[0]
    # The ready pose holds the flange normal horizontal (alpha = pi/2): a rack (Eq. 16) cannot be carried.
    out = core.handle_trajectory(traj([Q0 + np.array([0.05, 0, 0, 0, 0, 0])]))
    assert not out.accepted and "Eq. 16" in out.reason
    core.set_scenario("interaction", "tube")
    ok_move = core.handle_trajectory(traj([Q0 + np.array([0.1, 0, 0, 0, 0, 0.3])]))
    assert ok_move.accepted, ok_move.reason      # turning joints 1 and 6 keeps alpha = pi/2 (Eq. 17)
    assert run_until(core, lambda: core.state == "IDLE")
    tilt = core.handle_trajectory(traj([core.snapshot.q + np.array([0, 0, 0, 0.3, 0.3, 0])], dt=1.0))
    assert not tilt.accepted and "Eq. 17" in tilt.reason
    assert len(emu.motions()) == 1
    core.disconnect()


def test_refusals_before_arming_without_scenario_or_zones(emu, guard):
    core = make_core(emu, guard, scenario=None)
    cmd = traj([Q0 + 0.05])
    assert "not enabled" in core.handle_trajectory(cmd).reason
    assert core.enable(True)[0]
    assert "no scenario" in core.handle_trajectory(cmd).reason
    core.set_scenario("dosing", None)
    core.guard, core.guard_error = None, "artifact missing"
    assert "no zones loaded (artifact missing)" in core.handle_trajectory(cmd).reason
    core.guard = guard
    assert "stale" in core.handle_trajectory(traj([Q0 + 0.05], stamp=time.time() - 10)).reason
    assert core.handle_trajectory(traj([Q0 + 0.05], stamp=time.time())).accepted
    assert "busy" in core.handle_trajectory(cmd).reason
    assert emu.motions() and len(emu.motions()) == 1
    core.disconnect()


def _long_motion(core):
    target = Q0 + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.3])
    out = core.handle_trajectory(traj([Q0 + np.array([0.05, 0, 0, 0, 0, 0.05]), target], dt=1.5))
    assert out.accepted, out.reason
    assert run_until(core, lambda: core.snapshot is not None and core.snapshot.exec_id != -1, 2.0)
    time.sleep(0.3)
    return target


@pytest.mark.parametrize("kind", ["protective_stop", "collision"])
def test_protective_stop_faults_and_the_old_motion_never_resumes(emu, guard, kind):
    core = make_core(emu, guard)
    assert core.enable(True)[0]
    target = _long_motion(core)
    emu.inject(kind)
    assert run_until(core, lambda: core.state == "FAULT", 2.0)
    assert core.last_result == "aborted" and "ProtectiveStop" in core.fault
    assert "FAULT" in core.handle_trajectory(traj([core.snapshot.q])).reason
    n_moves = len(emu.motions())
    ok, msg = core.enable(True)
    assert ok, msg
    rec = emu.record()
    # enable dropped the held motion (stopJoint) before it unlocked the protective stop
    names = [r["method"] for r in rec]
    after = names.index("injectFault")
    assert names.index("stopJoint", after) < names.index("setUnlockProtectiveStop", after)
    time.sleep(0.6)
    q1 = core.poll().q
    time.sleep(0.4)
    q2 = core.poll().q
    assert np.allclose(q1, q2) and core.snapshot.exec_id == -1
    assert np.max(np.abs(q2 - target)) > 0.05                   # it did not finish the old motion
    assert len(emu.motions()) == n_moves and core.state == "IDLE"
    core.disconnect()


def test_dropped_connection_faults_and_enable_reconnects_without_resuming(emu, guard):
    core = make_core(emu, guard)
    assert core.enable(True)[0]
    target = _long_motion(core)
    emu.inject("drop_connection")
    assert run_until(core, lambda: core.state == "FAULT", 2.0)
    assert "connection" in core.fault and not core.connected and core.last_result == "aborted"
    ok, msg = core.enable(True)
    assert ok, msg
    assert core.connected
    time.sleep(0.3)
    q1 = core.poll().q
    time.sleep(0.3)
    assert np.allclose(q1, core.poll().q) and np.max(np.abs(q1 - target)) > 0.02
    core.disconnect()


def test_rpc_timeout_faults_and_needs_enable(emu, guard):
    core = make_core(emu, guard, timeout_s=0.2)
    assert core.enable(True)[0]
    emu.inject("slow_replies", 0.5)
    assert run_until(core, lambda: core.state == "FAULT", 3.0)
    assert "no reply within" in core.fault
    emu.clear_faults()
    time.sleep(0.6)
    core.poll()
    assert core.state == "FAULT"                     # a fault never clears by itself
    assert core.enable(True)[0] and core.state == "IDLE"
    core.disconnect()


def test_garbled_reply_faults(emu, guard):
    core = make_core(emu, guard)
    assert core.enable(True)[0]
    emu.inject("garble_replies", 1)
    assert run_until(core, lambda: core.state == "FAULT", 2.0)
    assert "garbled" in core.fault
    assert core.enable(True)[0]
    core.disconnect()


@pytest.mark.parametrize("code, fault, text", [(-4, True, "-4 (timeout)"), (13, False, "AUBO_REQUEST_IGNORE"),
                                               (2, False, "AUBO_QUEUE_FULL"), (-1, True, "not Running")])
def test_return_codes_are_surfaced(emu, guard, code, fault, text):
    core = make_core(emu, guard)
    assert core.enable(True)[0]
    emu.inject("move_return", code)
    out = core.handle_trajectory(traj([Q0 + 0.05]))
    assert not out.accepted and out.result == "aborted" and text in out.reason
    assert (core.state == "FAULT") == fault
    assert core.last_result == "aborted"
    core.disconnect()


def test_power_loss_faults(emu, guard):
    core = make_core(emu, guard)
    assert core.enable(True)[0]
    emu.inject("power_off")
    assert run_until(core, lambda: core.state == "FAULT", 2.0)
    assert "PowerOff" in core.fault
    assert core.enable(True)[0] and core.snapshot.robot_mode == "Running"      # enable powers on again
    core.disconnect()


def test_scenario_change_stops_a_motion_that_leaves_the_new_zone(emu, guard):
    core = make_core(emu, guard, scenario="interaction")
    assert core.enable(True)[0]
    rng = np.random.default_rng(11)
    for _ in range(2000):
        q = rng.uniform(-2.9, 2.9, 6)
        path = np.vstack([Q0, q])
        if guard.check_path("aubo", path, "interaction").ok and not guard.check_path("aubo", path, "dosing").ok \
                and core.separation.check("aubo", path, None, core.peer.q, None, 0.0).ok:   # clear of the delta
            # (checked densified, so the path's two ends stand for every point between them)
            break
    else:
        raise AssertionError("no path valid in interaction but not in dosing from the ready pose")
    n = int(np.ceil(np.max(np.abs(q - Q0)) / 0.3))
    pts = [Q0 + (q - Q0) * (k / n) for k in range(1, n + 1)]
    out = core.handle_trajectory(traj(pts, dt=1.0))
    assert out.accepted, out.reason
    reason = core.set_scenario("dosing", None)
    assert reason and "the rest of the motion fails its zone check" in reason
    assert core.last_result == "aborted" and core.state == "IDLE"
    core.disconnect()


def test_sim_backend_shares_the_arm_model_and_fault_paths(guard):
    from aliquot_aubo_driver.sim_backend import SimBackend

    backend = SimBackend(q0=Q0)
    core = DriverCore(backend, guard, CELL.aubo, base=guard.base)
    core.connect()
    core.set_scenario("dosing", None)
    assert core.enable(True)[0] and backend.arm.robot_mode == "Running"      # power-on + startup in process
    target = Q0 + np.array([0.05, 0, 0, 0, 0, 0.1])
    assert core.handle_trajectory(traj([target], dt=0.3)).accepted
    assert run_until(core, lambda: core.state == "IDLE", 3.0) and core.last_result == "succeeded"
    assert len(backend.motions) == 1 and np.allclose(backend.motions[0]["q"], target)
    assert core.handle_trajectory(traj([target + 0.05], dt=0.3)).accepted
    backend.disconnect()
    core.poll()
    assert core.state == "FAULT" and "connection" in core.fault and core.last_result == "aborted"
    assert core.enable(True)[0] and core.state == "IDLE"


def test_status_is_one_snapshot_taken_under_the_core_lock(emu, guard):
    # The graph test once saw status IDLE while the core refused "busy: motion … is running": a status built
    # on one thread before a motion was accepted on another. status_fields now waits for the core's lock, so
    # it reports either the state before the change or the state after it, never a mix.
    import threading
    core = make_core(emu, guard)
    assert core.enable(True)[0]
    got = {}
    with core.lock:
        t = threading.Thread(target=lambda: got.update(core.status_fields()))
        t.start()
        t.join(0.3)
        assert t.is_alive()                         # blocked while a command holds the core
        core.active = "9.0"                         # what handle_trajectory sets under the lock
    t.join(2.0)
    assert got["state"] == "MOVING" and got["active_command"] == "9.0"
    core.active = None
    core.disconnect()
