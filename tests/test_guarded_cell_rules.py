"""The rules that hold between the two drivers, on both real cores with their in-process arms (sim
backends) and the real zones artifact: the two-phase scenario switch (an unready robot keeps both in the old
scenario; a stale other robot refuses every switch), separation in `interaction` (a path into the other
robot's measured links is refused, the meeting of tool and tube in the corridor is not), the protective stop
(FAULT until an explicit enable), and a lapsed lease stopping the robot."""
from __future__ import annotations

import time

import numpy as np
import pytest

from aliquot_aubo_driver.arm_model import READY_Q
from aliquot_aubo_driver.core import DriverCore as AuboCore
from aliquot_aubo_driver.sim_backend import SimBackend as AuboSim
from aliquot_delta_driver.core import CoreParams as DeltaParams
from aliquot_delta_driver.core import DriverCore as DeltaCore
from aliquot_delta_driver.register_map import load_register_map
from aliquot_delta_driver.sim_backend import SimBackend as DeltaSim
from aliquot_delta_driver.validation import Limits
from aliquot_planner.config import load_cell_config
from aliquot_planner.guarded.peer import safety_params
from aliquot_planner.guarded.separation import SeparationCheck
from aliquot_planner.guarded.validation import TrajectoryCommand
from aliquot_planner.kinematics import delta as dk
from aliquot_planner.kinematics.aubo import JOINT_NAMES as AUBO_JOINTS
from aliquot_planner.zones.guard import ZoneGuard

CELL = load_cell_config()
G = CELL.delta
SAFETY = safety_params(CELL)
HOME_THETA = dk.ik(np.array([0.0, 0.0, -0.575]), G)[0]


@pytest.fixture(scope="module")
def guard(zones_dir):
    return ZoneGuard.load(zones_dir, CELL)


def make_pair(guard, q_aubo=READY_Q, theta=HOME_THETA, scenario="home"):
    """(delta core, aubo core): both armed in `scenario`, each told the other's joints."""
    sep = SeparationCheck(CELL, guard.base, SAFETY)
    d = DeltaCore(DeltaSim(load_register_map(), joint_limits=(G.joint_min, G.joint_max), initial_theta=list(theta),
                           delta_geometry=G, cell=CELL),
                  CELL, Limits(G.joint_min, G.joint_max, 3.0), DeltaParams(), guard=guard, safety=SAFETY,
                  separation=sep)
    a = AuboCore(AuboSim(q0=q_aubo), guard, CELL.aubo, base=guard.base, safety=SAFETY, separation=sep)
    d.connect()
    a.connect()
    d.set_active(True)
    for c in (d, a):
        assert c.enable(True)[0]
        c.set_scenario(scenario, None)
    exchange(d, a)
    return d, a


def exchange(d, a, rounds=2):
    """What the nodes carry between the drivers: joint_states and the status's switch answer."""
    rd = ra = None
    for _ in range(rounds):
        d.on_peer_joints(a._measured_q())
        a.on_peer_joints(d._measured_q())
        ra = a.on_peer_status(d.scenario, d.carrying, d.switch_answer) or ra
        rd = d.on_peer_status(a.scenario, a.carrying, a.switch_answer) or rd
    return rd, ra


def aubo_pose_in_dosing_zone(guard):
    """An AUBO pose allowed at home but inside the delta's dosing zone (the auditor's parked AUBO)."""
    rng = np.random.default_rng(3)
    for _ in range(20000):
        q = np.array(READY_Q) + rng.uniform(-1.5, 1.5, 6)
        if guard.check_path("aubo", q[None], "home").ok and not guard.check_path("aubo", q[None], "dosing").ok:
            return q
    raise AssertionError("no AUBO pose in the delta's dosing zone")


def test_a_switch_is_adopted_only_when_both_robots_are_inside(guard):
    d, a = make_pair(guard)
    assert d.request_scenario("dosing", None, "1.0", "*") is None and d.scenario == "home"   # waits for the AUBO
    assert "pending" in d.submit_trajectory(TrajectoryCommand(["theta1", "theta2", "theta3"], [list(HOME_THETA)],
                                                              [0.5], time.time(), "p")).reason
    assert a.request_scenario("dosing", None, "1.0", "*") is None
    exchange(d, a)
    assert d.scenario == "dosing" and a.scenario == "dosing" and d.switch is None and a.switch is None


def test_a_switch_the_aubo_is_not_ready_for_is_refused_by_both_and_nothing_moves(guard):
    q = aubo_pose_in_dosing_zone(guard)
    d, a = make_pair(guard, q_aubo=q)
    assert d.request_scenario("dosing", None, "2.0", "*") is None
    why = a.request_scenario("dosing", None, "2.0", "*")
    assert why and "not inside dosing" in why and a.scenario == "home"
    rd, _ = exchange(d, a)
    assert rd and "aubo robot is not inside dosing" in rd and d.scenario == "home" and d.switch is None
    assert d.motion is None and a.running is None


def test_a_stale_other_robot_refuses_every_switch(guard):
    d, a = make_pair(guard)
    d.peer.q_t -= 10.0
    why = d.request_scenario("dosing", None, "3.0", "*")
    assert why and "aubo robot's state is" in why and "old" in why and d.scenario == "home"


def test_an_unanswered_switch_times_out_and_the_old_scenario_stays(guard):
    d, a = make_pair(guard)
    assert d.request_scenario("dosing", None, "4.0", "*") is None
    d.switch["t"] -= SAFETY.scenario_confirm_timeout_s + 0.1
    why = d.check_peer()
    assert why and "no answer from the aubo driver" in why and d.scenario == "home" and d.switch is None


def _delta_close_to_aubo(guard, sep, q_aubo):
    """A delta pose the interaction zone allows but whose links come within min_separation of the AUBO."""
    rng = np.random.default_rng(7)
    for _ in range(20000):
        tip = np.array([rng.uniform(-0.3, 0.3), rng.uniform(0.2, 0.7), rng.uniform(-0.95, -0.75)])
        th, ok = dk.ik(tip + np.array([0, 0, G.tool_length]), G)
        if not ok or not guard.check_path("delta", th[None], "interaction").ok:
            continue
        gap = sep.check("delta", th[None], None, q_aubo, "tube", 0.0)
        if -0.2 < gap.clearance_m < 0 and gap.own_link != "tool":
            return th, gap
    raise AssertionError("no delta pose near the AUBO")


def test_in_interaction_a_motion_into_the_other_robot_is_refused(guard):
    sep = SeparationCheck(CELL, guard.base, SAFETY)
    q_aubo = np.array(READY_Q)
    th, gap = _delta_close_to_aubo(guard, sep, q_aubo)
    d, a = make_pair(guard, theta=th, scenario="interaction")
    a.set_scenario("interaction", "tube")
    exchange(d, a)
    d.start_loop()
    try:
        step = np.clip(th + 0.005, G.joint_min, G.joint_max)
        out = d.submit_trajectory(TrajectoryCommand(["theta1", "theta2", "theta3"], [list(step)], [0.5],
                                                    time.time(), "sep"))
        assert not out.accepted and out.reason.startswith("interaction:") and "comes within" in out.reason
        d.peer.q_t -= 10.0                                 # the AUBO's state goes stale: refused too
        out = d.submit_trajectory(TrajectoryCommand(["theta1", "theta2", "theta3"], [list(step)], [0.5],
                                                    time.time(), "stale"))
        assert not out.accepted and "separation cannot be checked" in out.reason
    finally:
        d.release()


def test_a_delta_path_into_the_other_robot_stops_before_the_first_refused_setpoint(guard):
    """The delta checks a path's start when it takes it and every streamed setpoint before it writes it (its
    later samples meet the AUBO where that one will be, not where it is): a path from a clear pose into the
    AUBO is taken, held at the last clear setpoint, and aborted after separation_hold_s; the arm never stands
    where the check refuses."""
    sep = SeparationCheck(CELL, guard.base, SAFETY)
    q_aubo = np.array(READY_Q)
    th, _gap = _delta_close_to_aubo(guard, sep, q_aubo)
    start = HOME_THETA
    assert sep.check("delta", start[None], None, q_aubo, None, 0.05).ok
    path = start + np.linspace(0.0, 1.0, 41)[1:, None] * (th - start)
    assert guard.check_path("delta", np.vstack([start, path]), "interaction").ok
    d, a = make_pair(guard, theta=start, scenario="interaction")
    d.separation_hold_s = 0.3
    exchange(d, a)
    d.start_loop()
    try:
        out = d.submit_trajectory(TrajectoryCommand(["theta1", "theta2", "theta3"], path.tolist(),
                                                    list(np.linspace(0.3, 3.0, len(path))), time.time(), "into"))
        assert out.accepted, out.reason
        deadline = time.monotonic() + 10.0
        while d.running is not None and time.monotonic() < deadline:
            d.on_peer_joints(q_aubo)                       # the AUBO's state keeps coming, fresh
            time.sleep(0.01)
        assert d.last_result == "aborted" and "comes within" in d.last_reason, (d.last_result, d.last_reason)
        q_end = np.asarray(d._measured_q())
        assert sep.check("delta", q_end[None], None, q_aubo, None, 0.0).ok
        assert np.max(np.abs(q_end - start)) > 0.01            # it went part of the way
    finally:
        d.release()


def test_the_meeting_in_the_corridor_is_exempt_and_only_it(guard, zones_dir):
    """The meeting is the contact monitor's (the tip over the mouth or in the bore, cell.contact.tip_in_meeting)
    with the tube on the line: the tool and platform against the tube and gripper are exempt there; the tip
    beside the tube, still inside the line's corridor, is not (the tool/tube pair was once exempt anywhere in
    the corridor)."""
    from aliquot_planner.cell import experiments as ex
    from aliquot_planner.cell import joints
    from aliquot_planner.kinematics import payload as pl

    sep = SeparationCheck(CELL, guard.base, SAFETY)
    line0 = np.array(CELL.section("layout")["photo_point_m"])
    assert sep.in_corridor(line0) and not sep.in_corridor(line0 + [SAFETY.meeting_corridor_radius_m + 0.01, 0, 0])
    params = ex.load_setup(cell=CELL, zones_dir=zones_dir).params      # the AUBO base of the zones artifact
    q_aubo = joints.aubo_joints(line0[None], np.array([params.grip_turn_line_rad]), CELL, params, None)[0]
    mouth, _ = pl.tube_mouth_axis(q_aubo, CELL.aubo, guard.base)
    assert np.allclose(mouth, line0, atol=1e-3)
    inside = joints.delta_joints((mouth - [0.0, 0.0, 0.03])[None], CELL)      # the tip 30 mm down the bore
    beside = joints.delta_joints((mouth + [0.03, 0.0, -0.02])[None], CELL)    # 30 mm off the axis, below the mouth
    g_in = sep.check("delta", inside, None, q_aubo, "tube", 0.0)
    g_out = sep.check("delta", beside, None, q_aubo, "tube", 0.0)
    exempt = {(d, a) for d in ("tool", "platform_12", "platform_23", "platform_31") for a in ("tube", "gripper")}
    assert (g_in.own_link, g_in.other_link) not in exempt, g_in
    assert not g_out.ok and g_out.other_link in ("tube", "gripper"), g_out
    # the AUBO's side of the same check sees the same meeting
    g_a = sep.check("aubo", q_aubo[None], "tube", inside[0], None, 0.0)
    assert (g_a.other_link, g_a.own_link) not in exempt, g_a


def test_in_the_moving_tube_the_drivers_judge_the_tube_and_the_monitor_the_bore(guard, zones_dir):
    """The drivers compare states tens of ms apart: at the tube's speed a tip that is in the bore shows 5-7 mm
    off its axis (the bore's radius is 5.5 mm), and judged on the bore every meeting in motion was refused
    mid-way (one robot stopping with the tip in the moving tube). Below the mouth the drivers take the tube's
    capsule radius; the contact monitor, which pairs both states by stamp, still judges the bore: the same
    tip 7 mm off the axis is a contact there, and 20 mm off it is refused by the drivers too."""
    from aliquot_planner.cell import experiments as ex
    from aliquot_planner.cell import joints
    from aliquot_planner.cell.contact import ClearanceModel
    from aliquot_planner.kinematics import payload as pl

    sep = SeparationCheck(CELL, guard.base, SAFETY)
    line0 = np.array(CELL.section("layout")["photo_point_m"])
    along = np.array(CELL.section("layout")["interaction_direction"], float)
    params = ex.load_setup(cell=CELL, zones_dir=zones_dir).params
    q_aubo = joints.aubo_joints(line0[None], np.array([params.grip_turn_line_rad]), CELL, params, None)[0]
    mouth, _ = pl.tube_mouth_axis(q_aubo, CELL.aubo, guard.base)
    down = np.array([0.0, 0.0, -0.03])
    exempt = {(d, a) for d in ("tool", "platform_12", "platform_23", "platform_31") for a in ("tube", "gripper")}
    off7 = joints.delta_joints((mouth + down + 0.007 * along)[None], CELL)
    off20 = joints.delta_joints((mouth + down + 0.020 * along)[None], CELL)
    g7 = sep.check("delta", off7, None, q_aubo, "tube", 0.02)
    assert (g7.own_link, g7.other_link) not in exempt, g7
    g_a = sep.check("aubo", q_aubo[None], "tube", off7[0], None, 0.02)      # the AUBO's side, the same
    assert (g_a.other_link, g_a.own_link) not in exempt, g_a
    g20 = sep.check("delta", off20, None, q_aubo, "tube", 0.02)
    assert not g20.ok and (g20.own_link, g20.other_link) in exempt, g20
    ev = ClearanceModel(CELL, guard.base).evaluate(off7, q_aubo[None], "tube")
    assert not ev.meeting[0] and ev.least[0] < 0.0, (ev.meeting, ev.least)   # the monitor: a contact


def test_a_protective_stop_faults_until_an_explicit_enable(guard):
    d, a = make_pair(guard)
    for c in (d, a):
        why = c.protective_stop("contact_monitor", "separation below the limit", 0.004)
        assert c.state == "FAULT" and "protective stop from contact_monitor" in why and not c.enabled
    out = a.submit_trajectory(TrajectoryCommand(list(AUBO_JOINTS), [list(np.array(READY_Q) + 0.01)], [0.5],
                                                time.time(), "after"))
    assert not out.accepted and "FAULT" in out.reason
    assert a.enable(True)[0] and a.state == "IDLE"


def test_a_lapsed_lease_stops_and_disarms(guard):
    d, a = make_pair(guard)
    assert a.claim("/aliquot/sequencer", 0.2)[0]
    assert a.enable(True, "/aliquot/panel")[1].startswith("control is held by /aliquot/sequencer")
    time.sleep(0.25)
    assert "lapsed" in a.check_lease() and not a.enabled


def test_the_other_driver_dying_mid_motion_stops_an_interaction_motion(guard):
    d, a = make_pair(guard, scenario="interaction")
    d.start_loop()
    try:
        tip = dk.fk(HOME_THETA, G)[0] + np.array([0.0, 0.0, -0.05])
        goal = dk.ik(tip, G)[0]
        f = np.linspace(0.1, 1.0, 10)
        pts = [list(HOME_THETA + x * (goal - HOME_THETA)) for x in f]
        out = d.submit_trajectory(TrajectoryCommand(["theta1", "theta2", "theta3"], pts, list(3.0 * f),
                                                    time.time(), "long"))
        assert out.accepted, out.reason
        time.sleep(0.3)
        assert d.running == "long" and d.check_peer() is None
        d.peer.q_t -= SAFETY.peer_state_max_age_s + 0.1      # the AUBO's joint_states stopped coming
        why = d.check_peer()
        assert why and "interaction motion stopped" in why and d.running is None and d.last_result == "aborted"
    finally:
        d.release()


def _delta_path_near_the_aubo(guard, sep, q_aubo):
    """A short delta path, allowed in interaction, clear of the AUBO at a new state but refused at an age of
    at most 0.1 s: (path (10, 3), that age [s])."""
    rng = np.random.default_rng(11)
    for _ in range(20000):
        tip = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.5, 0.7), rng.uniform(-0.95, -0.75)])
        th, ok = dk.ik(tip + np.array([0, 0, G.tool_length]), G)
        if not ok or not guard.check_path("delta", th[None], "interaction").ok:
            continue
        path = th + np.linspace(0.0, 1.0, 10)[:, None] * np.array([0.01, -0.01, 0.01])
        if not guard.check_path("delta", path, "interaction").ok:
            continue
        g0 = sep.check("delta", path, None, q_aubo, None, 0.0)
        if g0.ok and not sep.check("delta", path, None, q_aubo, None, 0.1).ok:
            for age in np.arange(0.01, 0.11, 0.01):
                if not sep.check("delta", path, None, q_aubo, None, float(age)).ok:
                    return path, float(age)
    raise AssertionError("no delta path near the AUBO")


@pytest.mark.parametrize("fresh_after_s", [0.1, None])
def test_a_setpoint_refused_for_the_state_age_holds_then_goes_on_or_aborts(guard, fresh_after_s):
    """The AUBO's state goes stale mid-motion (a loaded machine): the delta holds at its last setpoint instead of
    aborting, and goes on to its goal once a newer state clears the path; without one it aborts after
    separation_hold_s. The held arm stays where its last checked setpoint put it."""
    import threading

    sep = SeparationCheck(CELL, guard.base, SAFETY)
    q_aubo = np.array(READY_Q)
    path, age = _delta_path_near_the_aubo(guard, sep, q_aubo)
    d, a = make_pair(guard, theta=path[0], scenario="interaction")
    d.separation_hold_s = 0.6
    feeding = threading.Event()
    feeding.set()
    stop = threading.Event()

    def feed():          # the AUBO's joint_states, as its driver publishes them, while `feeding`
        while not stop.is_set():
            if feeding.is_set():
                d.peer.update(q_aubo, time.monotonic())
            time.sleep(0.005)

    feeder = threading.Thread(target=feed, daemon=True)
    feeder.start()
    d.start_loop()
    try:
        times = list(np.linspace(0.2, 2.0, len(path) - 1))
        out = d.submit_trajectory(TrajectoryCommand(["theta1", "theta2", "theta3"], path[1:].tolist(), times,
                                                    time.time(), "hold"))
        assert out.accepted, out.reason
        time.sleep(0.3)
        feeding.clear()
        time.sleep(0.01)
        d.peer.update(q_aubo, time.monotonic() - age - 0.05)     # stale: the next setpoints are refused by age
        held = time.monotonic() + 2.0
        while d.motion is not None and d.motion.held_since is None and time.monotonic() < held:
            time.sleep(0.005)
        assert d.running == "hold" and d.motion.held_since is not None, (d.last_result, d.last_reason)
        q_held = np.array(d._measured_q())
        if fresh_after_s is None:
            deadline = time.monotonic() + 3.0
            while d.running is not None and time.monotonic() < deadline:
                time.sleep(0.02)
            assert d.last_result == "aborted" and "comes within" in d.last_reason, d.last_reason
            assert np.allclose(d._measured_q(), q_held, atol=0.01)
        else:
            time.sleep(fresh_after_s)
            feeding.set()                                          # newer states clear the path again
            deadline = time.monotonic() + 5.0
            while d.running is not None and time.monotonic() < deadline:
                time.sleep(0.02)
            assert d.last_result == "succeeded", (d.last_result, d.last_reason)
    finally:
        stop.set()
        d.release()


def _aubo_path_near_the_delta(guard, sep):
    """A short AUBO path from its ready pose and a delta pose, both allowed in interaction, the path clear of
    the delta at a new state but refused at 0.3 s: (path (10, 6), drive angles (3,))."""
    path = np.array(READY_Q) + np.linspace(0.0, 1.0, 10)[:, None] * np.array([0.03, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert guard.check_path("aubo", path, "interaction").ok
    rng = np.random.default_rng(5)
    for _ in range(20000):
        tip = np.array([rng.uniform(-0.4, 0.3), rng.uniform(-0.5, 0.5), rng.uniform(-0.95, -0.6)])
        th, ok = dk.ik(tip + np.array([0, 0, G.tool_length]), G)
        if not ok or not guard.check_path("delta", th[None], "interaction").ok:
            continue
        if sep.check("aubo", path, None, th, None, 0.0).ok and not sep.check("aubo", path, None, th, None, 0.3).ok:
            return path, th
    raise AssertionError("no delta pose near the AUBO's path")


@pytest.mark.parametrize("fresh_after_s", [0.15, None])
def test_a_trajectory_refused_for_the_state_age_is_checked_again_on_newer_states(guard, fresh_after_s):
    """The delta's state is 0.35 s old when the AUBO is sent a path clear of the delta as last measured: the
    AUBO checks it again on each newer state and takes it once one clears it; without one it refuses it
    after separation_hold_s, naming the pair."""
    import threading

    sep = SeparationCheck(CELL, guard.base, SAFETY)
    path, theta = _aubo_path_near_the_delta(guard, sep)
    d, a = make_pair(guard, q_aubo=path[0], theta=theta, scenario="interaction")
    a.separation_hold_s = 0.6
    try:
        a.peer.update(theta, time.monotonic() - 0.35)            # a loaded machine: the state is late
        feeding = threading.Event()
        if fresh_after_s is not None:
            def feed():     # then new states at 50 Hz, as the other driver publishes them (one alone may be
                time.sleep(fresh_after_s)     # too old by the time a loaded machine rechecks it)
                while not feeding.is_set():
                    a.peer.update(theta, time.monotonic())
                    time.sleep(0.02)
            threading.Thread(target=feed, daemon=True).start()
        t0 = time.monotonic()
        out = a.submit_trajectory(TrajectoryCommand(list(AUBO_JOINTS), path[1:].tolist(),
                                                    list(np.linspace(0.5, 2.0, len(path) - 1)), time.time(), "late"))
        waited = time.monotonic() - t0
        if fresh_after_s is None:
            assert not out.accepted and "comes within" in out.reason and "s old" in out.reason, out.reason
            assert waited >= 0.55
        else:
            assert out.accepted, out.reason
            assert waited >= fresh_after_s - 0.01 and a.counts["separation_rechecks"] >= 1
    finally:
        feeding.set()
        a.stop("test over")
        d.release()


def test_a_delta_trajectory_stamped_ahead_starts_at_its_stamp(guard):
    """header.stamp ahead of now (within max_stamp_future_s) is the start time (ROS's JointTrajectory
    convention): the delta holds its pose until then and keeps the trajectory's timing from it (the meeting in
    motion is timed from the stamp)."""
    d, a = make_pair(guard, scenario="home")
    d.start_loop()
    try:
        th0 = np.array(d._measured_q())
        path = th0 + np.linspace(0.0, 1.0, 6)[1:, None] * np.array([0.02, 0.0, 0.0])
        lead = 0.4
        t_send = time.monotonic()
        out = d.submit_trajectory(TrajectoryCommand(["theta1", "theta2", "theta3"], path.tolist(),
                                                    list(np.linspace(0.1, 0.5, len(path))), d.clock.now() + lead,
                                                    "ahead"))
        assert out.accepted, out.reason
        while time.monotonic() < t_send + lead - 0.1:
            assert np.max(np.abs(np.array(d._measured_q()) - th0)) < 1e-3, "moved before its stamp"
            time.sleep(0.01)
        deadline = time.monotonic() + 5.0
        while d.running is not None and time.monotonic() < deadline:
            time.sleep(0.005)
        assert d.last_result == "succeeded", d.last_reason
        assert time.monotonic() - t_send >= lead + 0.5 - 0.02
    finally:
        d.release()


def _run_aubo(a, timeout=8.0):
    """Poll the AUBO core (as its node's tick does) until its motion ends."""
    deadline = time.monotonic() + timeout
    while a.running is not None and time.monotonic() < deadline:
        a.poll()
        time.sleep(0.01)


def test_an_aubo_trajectory_stamped_ahead_is_queued_at_its_stamp(guard):
    """The AUBO's controller queue has no start time: a stamp ahead is kept by queueing the points then, so the
    tube of a meeting in motion starts with the delta. Until then the arm stands and the motion is active."""
    d, a = make_pair(guard, scenario="home")
    try:
        q0 = np.array(a._measured_q())
        path = q0 + np.linspace(0.0, 1.0, 4)[1:, None] * np.array([0.03, 0.0, 0.0, 0.0, 0.0, 0.0])
        lead = 0.4
        t_send = time.monotonic()
        out = a.submit_trajectory(TrajectoryCommand(list(AUBO_JOINTS), path.tolist(), [0.2, 0.4, 0.6],
                                                    a.clock.now() + lead, "ahead"))
        assert out.accepted, out.reason
        assert a.running == "ahead"
        while time.monotonic() < t_send + lead - 0.1:
            a.poll()
            assert np.max(np.abs(a.backend.read_state().q - q0)) < 1e-6, "moved before its stamp"
            assert a.running == "ahead", (a.last_result, a.last_reason)
            time.sleep(0.01)
        _run_aubo(a)
        assert a.last_result == "succeeded", a.last_reason
        assert time.monotonic() - t_send >= lead + 0.6 - 0.02
    finally:
        a.stop("test over")
        d.release()


def test_an_aubo_motion_stopped_before_its_stamp_is_never_sent(guard):
    d, a = make_pair(guard, scenario="home")
    try:
        q0 = np.array(a._measured_q())
        path = q0 + np.linspace(0.0, 1.0, 4)[1:, None] * np.array([0.03, 0.0, 0.0, 0.0, 0.0, 0.0])
        out = a.submit_trajectory(TrajectoryCommand(list(AUBO_JOINTS), path.tolist(), [0.2, 0.4, 0.6],
                                                    a.clock.now() + 0.3, "dropped"))
        assert out.accepted, out.reason
        assert a.stop("operator")[0]
        time.sleep(0.6)
        a.poll()
        assert a.last_command == "dropped" and a.last_result == "stopped"
        snap = a.backend.read_state()
        assert snap.exec_id == -1 and np.max(np.abs(snap.q - q0)) < 1e-6, "a stopped motion reached the arm"
    finally:
        d.release()


def test_an_aubo_motion_the_other_robot_refuses_at_its_start_is_aborted_unsent(guard):
    """Checked when taken against a new delta state, the path is checked again at its start time: the delta's
    state is then 0.4 s old and its growth closes the gap, so the motion ends aborted and nothing moved."""
    sep = SeparationCheck(CELL, guard.base, SAFETY)
    path, theta = _aubo_path_near_the_delta(guard, sep)
    d, a = make_pair(guard, q_aubo=path[0], theta=theta, scenario="interaction")
    try:
        a.peer.update(theta, time.monotonic())
        out = a.submit_trajectory(TrajectoryCommand(list(AUBO_JOINTS), path[1:].tolist(),
                                                    list(np.linspace(0.5, 2.0, len(path) - 1)),
                                                    a.clock.now() + 0.4, "late_start"))
        assert out.accepted, out.reason
        time.sleep(0.6)
        a.poll()
        assert a.last_command == "late_start" and a.last_result == "aborted", (a.last_result, a.last_reason)
        assert "at its start time" in a.last_reason and "comes within" in a.last_reason, a.last_reason
        snap = a.backend.read_state()
        assert snap.exec_id == -1 and np.max(np.abs(snap.q - path[0])) < 1e-6
    finally:
        a.stop("test over")
        d.release()
