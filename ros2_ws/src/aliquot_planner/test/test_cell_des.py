"""The cycle's discrete-event simulation (aliquot_planner.cell.des) against independent arithmetic."""
import dataclasses
import math

import numpy as np
import pytest

from aliquot_planner.cell import cycle as cy
from aliquot_planner.cell import des
from aliquot_planner.cell import experiments as ex
from aliquot_planner.config import load_cell_config

CELL = load_cell_config()
_S = ex.load_setup(cell=CELL, zones_dir=None)
# the model itself, without the cell's measured software latencies (tested separately below)
SETUP = dataclasses.replace(_S, params=dataclasses.replace(_S.params, motion_latency_s=0.0, handshake_s=0.0))
TUBES = ex.tube_list(3, seed=0)


def run(strategy, delay, n=3, setup=SETUP):
    return des.simulate(setup.model(strategy, delay, n), TUBES[:n])


def intake_by_hand(levels):
    tm, p, lay = SETUP.timing, SETUP.params, SETUP.layout
    z_mouth = lay.photo_point[2]
    z_bottom = z_mouth - p.tube_length_m
    z_surf = z_bottom + levels[0] - p.delta_immersion_m
    z_low = min(z_bottom + levels[-1] + tm.aspiration_margin, z_surf)
    z_app = lay.delta_approach_z
    return (z_app - z_surf) / tm.v_approach + (z_surf - z_low) / tm.v_aspiration + (z_app - z_low) / tm.v_approach


def fly_by_hand(planar):
    """A fast move: planar speed v0 with ramps a (trapezoid, or triangle when short)."""
    v, a = SETUP.timing.v_free, SETUP.params.delta_fast_accel_mps2
    if a == 0:
        return planar / v
    return planar / v + v / a if planar >= v * v / a else 2.0 * math.sqrt(planar / a)


def trapezoid_by_hand(d, v, a):
    """Rest-to-rest time over d at speed <= v, acceleration a (triangle when short)."""
    return d / v + v / a if d >= v * v / a else 2.0 * math.sqrt(d / a)


def route_length(a, b):
    from aliquot_planner.cell import motions as mo

    pts = mo.route([a, b], SETUP.params.aubo_base_m[:2])
    return float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))


@pytest.mark.parametrize("delay", [2.0, 4.0, 9.0])
def test_photo_point_cycle_is_the_sum_of_its_segments(delay):
    """Table 2's cycle: photograph -> delay -> flight -> intake -> the delta off the line to the small tubes (the
    AUBO leaves after it, aubo_leaves_after_delta) -> the spent tube carried and put in its rack under the tube
    limits (a, v1) -> released."""
    r = run("photo", delay)
    lay, tm, p = SETUP.layout, SETUP.timing, SETUP.params
    app = lay.photo_point.copy()
    app[2] = lay.delta_approach_z
    above = lay.spent_rack + np.array([0.0, 0.0, p.aubo_rack_lift_m])
    carry = trapezoid_by_hand(route_length(lay.photo_point, above), tm.tube_speed, tm.tube_accel)
    down = trapezoid_by_hand(p.aubo_rack_lift_m, min(p.aubo_rack_speed_mps, tm.tube_speed),
                             min(p.aubo_free_accel_mps2, tm.tube_accel))
    # a height change rides along a fast move: its time is the flight over the larger of planar and vertical
    off_line = fly_by_hand(max(np.linalg.norm((lay.small_tubes - app)[:2]), abs(lay.small_tubes[2] - app[2])))
    assert p.aubo_leaves_after_delta
    for k, c in enumerate(r.cycle_times()):
        planar = np.linalg.norm((app - lay.new_tips)[:2])
        expect = (delay + fly_by_hand(planar) + intake_by_hand(TUBES[k].levels_m) + off_line + carry + down
                  + p.aubo_release_s)
        assert c == pytest.approx(expect, rel=1e-6)
        # the tip is installed (the delta released) exactly t0 after the photograph
        assert r.tips[k] - r.photos[k].t_photo == pytest.approx(delay, abs=1e-9)


@pytest.mark.parametrize("strategy", list(cy.STRATEGIES))
def test_every_move_with_a_tube_keeps_the_tube_limits(strategy):
    """A filled or spent tube in the gripper: speed <= v1 and |acceleration| <= a; the empty gripper may go
    faster (the free limits)."""
    r = run(strategy, 4.0, 2)
    tm = SETUP.timing
    seen = set()
    for iv in r.intervals:
        if iv.robot != "aubo" or iv.motion.duration <= 0.05:
            continue
        t = np.linspace(0.0, iv.motion.duration, 801)
        pts = iv.motion.point(t)
        v = np.linalg.norm(np.diff(pts, axis=0), axis=1) / np.diff(t)
        if iv.scenario[1] == "tube" or iv.motion.carrying == "tube":
            assert np.max(v) <= tm.tube_speed * 1.02, (iv.name, float(np.max(v)))
            acc = np.abs(np.diff(v)) / np.diff(t)[1:]
            assert np.max(acc) <= tm.tube_accel * 1.5 + 1e-9, iv.name
            seen.add(iv.name)
    assert {"carry_to_photo", "to_spent_rack", "into_spent_rack", "out_of_new_rack"} <= seen


def test_throughput_is_the_photo_to_photo_period():
    r = run("motion", 2.0, 3)
    per = r.periods()
    assert len(per) == 2
    assert per == pytest.approx([r.photos[1].t_photo - r.photos[0].t_photo, r.photos[2].t_photo - r.photos[1].t_photo])
    assert r.tubes_per_hour() == pytest.approx(3600.0 / np.mean(per))
    # a cycle ends when the AUBO lets go of the tube in the spent rack
    for k, c in enumerate(r.cycle_times()):
        rel = [i for i in r.intervals if i.robot == "aubo" and i.name == "release" and i.tube == k][0]
        assert c == pytest.approx(rel.t1 - r.photos[k].t_photo, abs=1e-9)


def test_delay_adds_one_for_one_at_the_photo_point():
    a, b = run("photo", 2.0).cycle_times(), run("photo", 6.0).cycle_times()
    assert np.allclose(np.array(b) - np.array(a), 4.0, atol=1e-9)


@pytest.mark.parametrize("delay", [2.0, 4.0, 9.0])
def test_stop_mode_robots_arrive_together_at_the_planned_point(delay):
    r = run("stop", delay, 2)
    for k in range(2):
        plan = r.plans[k]
        d_arr = [i for i in r.intervals if i.robot == "delta" and i.name == "to_meeting_point" and i.tube == k][0]
        moves = [i for i in r.intervals if i.robot == "aubo" and i.name == "to_meeting_point" and i.tube == k]
        # Eq. 31 flies at constant speed; our flight adds its ramps, v0/a (it is long enough to reach v0)
        v, a = SETUP.timing.v_free, SETUP.params.delta_fast_accel_mps2
        ramps = v / a if a > 0 else 0.0
        assert d_arr.t1 == pytest.approx(plan.t_meet + ramps, abs=1e-6)
        if moves:
            assert moves[0].t1 == pytest.approx(plan.t_meet, abs=1e-6)
            assert moves[0].motion.end[1] == pytest.approx(plan.point[1], abs=1e-9)
        assert plan.point[1] < SETUP.layout.photo_point[1]


@pytest.mark.parametrize("strategy", ["motion", "photo_motion"])
def test_in_motion_the_tip_follows_the_tube(strategy):
    r = run(strategy, 4.0, 2)
    for k in range(2):
        name = "meet_and_intake_in_motion" if strategy == "motion" else "intake_in_motion"
        track = [i for i in r.intervals if i.robot == "delta" and i.name == name and i.tube == k][0]
        aname = "turn_and_along_line" if strategy == "motion" else "along_line"
        line = [i for i in r.intervals if i.robot == "aubo" and i.name == aname and i.tube == k][0]
        # (for "motion" the first part of the chained motion is the flight to the intercept)
        t_from = track.t1 - 0.8 * (track.t1 - track.t0) if strategy == "motion" else track.t0
        ts = np.linspace(t_from, track.t1, 25)
        tip = track.motion.point(ts - track.t0)
        mouth = line.motion.point(ts - line.t0)
        assert np.max(np.abs(tip[:, :2] - mouth[:, :2])) < 1e-9
        # it really moved while aspirating
        assert np.ptp(mouth[:, 1]) > 0.01


def test_every_strategy_and_delay_completes_and_moving_intake_saves_time():
    table = ex.run_table(SETUP, TUBES, (0.0, 2.0, 4.0, 6.0, 9.0))
    for s, row in table.items():
        for d, cell in row.items():
            assert len(cell["cycles_s"]) == len(TUBES), (s, d)
            assert all(math.isfinite(x) and x > 0 for x in cell["cycles_s"])
    for d in (2.0, 4.0, 9.0):
        assert table["photo_motion"][d]["cycle_s"] < table["photo"][d]["cycle_s"]
        assert table["stop"][d]["cycle_s"] <= table["photo"][d]["cycle_s"] + 1e-9


def test_motion_latency_adds_per_moving_motion_on_the_path():
    lat = 0.07
    slow = dataclasses.replace(SETUP, params=dataclasses.replace(SETUP.params, motion_latency_s=lat))
    a = run("photo", 4.0, 2)
    b = run("photo", 4.0, 2, setup=slow)
    # photograph -> release: one delta trajectory (the AUBO is steady at the point when the delta is released,
    # so flight + intake go as one), the delta's move off the line (the AUBO waits for it), then the AUBO's
    # carry to the spent rack and its descent into it (the release is a dwell: no trajectory, no latency)
    assert np.allclose(np.array(b.cycle_times()) - np.array(a.cycle_times()), 4 * lat, atol=1e-9)
    names = [i.name for i in a.intervals if i.robot == "delta" and i.tube == 0]
    assert "meet_and_intake" in names and "to_meeting_point" not in names


def test_time_scale_is_exact():
    k = 2.5
    fast = ex.load_setup(cell=CELL, zones_dir=None, time_scale=k)
    # the cell's latencies are real seconds, the same at any scale: off here
    fast = dataclasses.replace(fast, params=dataclasses.replace(fast.params, motion_latency_s=0.0, command_lead_s=0.0))
    slow = dataclasses.replace(SETUP, params=dataclasses.replace(SETUP.params, command_lead_s=0.0))
    for s in cy.STRATEGIES:
        slow_c = run(s, 4.0, 2, setup=slow).cycle_times()
        fast_c = des.simulate(fast.model(s, 4.0, 2), TUBES[:2]).cycle_times()
        assert np.allclose(np.array(fast_c) * k, slow_c, rtol=1e-9), s


def test_bad_model_inputs_are_refused():
    with pytest.raises(ValueError):
        SETUP.model("nonsense", 2.0, 1)
    with pytest.raises(ValueError):
        SETUP.model("photo", -1.0, 1)
    with pytest.raises(ValueError):
        des.simulate(SETUP.model("photo", 2.0, 5), TUBES[:2])


# ----------------------------------------------------------------------------------- beyond the paper
def _dosing(setup):
    return dataclasses.replace(setup, params=dataclasses.replace(setup.params, use_dosing_scenario=True))


LAB = ex.load_setup(cell=CELL, zones_dir=None, profile="lab")
LAB = dataclasses.replace(LAB, params=dataclasses.replace(LAB.params, motion_latency_s=0.0, handshake_s=0.0))


def test_pipeline_does_not_overlap_without_the_dosing_scenario():
    """Safety first: without the dosing zones in force the AUBO waits for the delta, as in the paper."""
    s = dataclasses.replace(LAB, params=dataclasses.replace(LAB.params, use_dosing_scenario=False))
    a = des.simulate(s.model("pipeline", 2.0, 4), ex.tube_list(4))
    b = des.simulate(s.model("motion", 2.0, 4), ex.tube_list(4))
    assert a.periods() == pytest.approx(b.periods()) and a.cycle_times() == pytest.approx(b.cycle_times())
    for k in range(1, 4):
        back = [i for i in a.intervals if i.robot == "delta" and i.name == "to_new_tips" and i.tube == k - 1][0]
        go = [i for i in a.intervals if i.robot == "aubo" and i.name == "to_new_rack" and i.tube == k][0]
        assert go.t0 >= back.t1 - 1e-9


def test_pipeline_fetches_the_next_tube_while_the_delta_doses_and_is_faster():
    s = _dosing(LAB)
    tubes = ex.tube_list(8)
    r = des.simulate(s.model("pipeline", 2.0, 8), tubes)
    overlapped = 0
    for k in range(1, 8):
        dose = [i for i in r.intervals if i.robot == "delta" and i.name == "dispense" and i.tube == k - 1][0]
        go = [i for i in r.intervals if i.robot == "aubo" and i.name == "to_new_rack" and i.tube == k][0]
        overlapped += go.t0 < dose.t1
    assert overlapped >= 5
    best = max(des.simulate(s.model(st, 2.0, 8), tubes).tubes_per_hour() for st in cy.PAPER_STRATEGIES)
    assert r.tubes_per_hour() > 1.2 * best
    # the delta never does two things at once, nor the AUBO
    for robot in ("aubo", "delta"):
        iv = sorted((i for i in r.intervals if i.robot == robot), key=lambda i: i.t0)
        assert all(b.t0 >= a.t1 - 1e-9 for a, b in zip(iv[:-1], iv[1:], strict=True))


def test_pipeline_meeting_uses_the_real_profiles():
    """The AUBO plans the meeting from the delta's release and real (ramped) flight; the tip follows the tube
    through the intake (on this layout the tube reaches the red line's end first: see the README)."""
    s = _dosing(LAB)
    r = des.simulate(s.model("pipeline", 4.0, 3), ex.tube_list(3))
    for k in range(3):
        line = [i for i in r.intervals if i.robot == "aubo" and i.name in ("along_line", "turn_and_along_line")
                and i.tube == k][0]
        track = [i for i in r.intervals if i.robot == "delta" and i.name == "meet_and_intake_in_motion"
                 and i.tube == k][0]
        ts = np.linspace(track.t1 - 0.5 * (track.t1 - track.t0), track.t1, 20)
        tip, mouth = track.motion.point(ts - track.t0), line.motion.point(ts - line.t0)
        assert np.max(np.abs(tip[:, :2] - mouth[:, :2])) < 1e-9


@pytest.mark.parametrize("strategy", list(cy.STRATEGIES))
def test_a_motions_own_moving_flag_agrees_with_its_samples(strategy):
    """Motion.moving (set by construction, so the runners need not sample) says what 7 samples say."""
    from aliquot_planner.cell.trajectories import is_still

    r = des.simulate(_dosing(LAB).model(strategy, 4.0, 3), ex.tube_list(3))
    for iv in r.intervals:
        m = iv.motion
        assert m.moving is not None, iv.name
        sampled = dataclasses.replace(m, moving=None)
        assert is_still(m) == is_still(sampled), iv.name
